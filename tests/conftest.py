import os
import platform

# NumPy's OpenBLAS picks its dot-product kernel by CPU, and the AVX2 (Haswell) and AVX-512 (SkylakeX) kernels round
# differently in the last bit; the shipped results the tests compare bit for bit (the best-known values, the main
# job's history) were made on the AVX2 kernel, which every x86-64 host since 2013 has, so the tests ask for it
# (before NumPy is loaded) to reproduce them on any such host.
if platform.machine() in ("x86_64", "AMD64"):
    os.environ["OPENBLAS_CORETYPE"] = "Haswell"

import pytest  # noqa: E402
from hypothesis import HealthCheck, settings

os.environ.setdefault("MUJOCO_GL", "egl")

settings.register_profile("default", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("default")


@pytest.fixture(scope="session")
def initial_traces():
    """Traces of the initial structure on the paper's three scenarios (computed once per session)."""
    from hexapod_gym.scenario import Scenario
    from hexapod_gym.simulation import simulate

    return {s: simulate(None, Scenario(slope_deg=s)) for s in (0.0, 30.0, -30.0)}
