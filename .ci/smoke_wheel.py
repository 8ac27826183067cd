"""Smoke test of an installed wheel, run by .ci/run from outside the checkout in a clean virtual environment.

It checks that the package imports from the environment (not from a checkout), carries its data files, registers
its Gymnasium ids, runs one episode, and that the console script evaluates a design.
"""

import subprocess
import sys
from importlib import metadata, resources
from pathlib import Path

import gymnasium as gym
import numpy as np

import hexapod_gym

site = Path(hexapod_gym.__file__).resolve()
assert "site-packages" in site.parts, f"hexapod_gym imported from {site}, not from the installed wheel"
assert metadata.version("hexapod-gym") == hexapod_gym.__version__
for name in ("parameters.csv", "paper_table7.csv"):
    assert resources.files("hexapod_gym").joinpath("data", name).is_file(), name
files = metadata.files("hexapod-gym")
assert not [f for f in files if f.parts[0] == "tests"], "the wheel carries the tests"

env = gym.make("Szabadka3-Flat-v0", measured_cycles=1)
obs, info = env.reset(seed=0)
ret, done = 0.0, False
while not done:
    obs, reward, terminated, truncated, info = env.step(np.zeros(24, np.float32))
    ret, done = ret + reward, terminated or truncated
assert abs(ret + info["fitness"]) < 1e-6 and abs(info["fitness"] - 3.0) < 1e-9, (ret, info["fitness"])

script = Path(sys.executable).with_name("hexapod-gym")
out = subprocess.run([str(script), "evaluate", "--cycles", "1"], capture_output=True, text=True, check=True)
assert "initial structure on this set: 12" in out.stdout, out.stdout
print(f"wheel smoke test passed: hexapod-gym {hexapod_gym.__version__} from {site.parent}")
