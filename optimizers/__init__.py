"""Black-box optimiser plugins for hexapod-gym (SPEC §7)."""
