"""The Minari dataset command in its quick form, loaded back with ``minari.load_dataset``."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hexapod_gym.envs.bodies import body_set, body_set_rows, normalised_morphology

minari = pytest.importorskip("minari")
SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "rl_dataset.py"


def test_the_quick_dataset_loads_back_with_the_built_in_gait_of_each_train_body(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    done = subprocess.run([sys.executable, str(SCRIPT), "--quick"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    data = minari.load_dataset("szabadka3/flat/built-in-gait-v0")
    assert data.total_episodes == 3 and data.spec.observation_space.shape == (86,)
    rows, bodies = body_set_rows("train"), body_set("train")
    for ep in data.iterate_episodes():
        i = int(ep.id)
        assert np.array_equal(ep.actions, np.zeros_like(ep.actions))  # the built-in gait: the zero action
        assert len(ep.observations) == len(ep.rewards) + 1 and (ep.terminations[-1] or ep.truncations[-1])
        assert np.array_equal(ep.observations[:, 67:], np.tile(normalised_morphology(bodies[i]), (len(ep.observations),
                                                                                                 1)))
        # the episode's return is the built-in gait's, measured when the body set was made (−fitness)
        assert f"{float(np.sum(ep.rewards)):.6f}" == rows[i]["flat_return"]
    env = data.recover_environment()
    assert env.unwrapped.observe_morphology and env.observation_space.shape == (86,)
