"""hexapod-gym: the Szabad(ka)-III structural optimisation of Burkus et al. (Machines 2022) on MuJoCo."""
