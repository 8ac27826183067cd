import os

import pytest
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
