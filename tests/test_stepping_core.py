"""One stepping core: every control period of every simulation is stepped by ``hexapod_gym.stepper``, a single
simulation as a stepper of one row, and no module of the stepping reads another object's private members."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
from mujoco import batch as mj_batch

import hexapod_gym
from hexapod_gym.batch import BatchSimulation
from hexapod_gym.morphology import Morphology
from hexapod_gym.scenario import Scenario
from hexapod_gym.simulation import Simulation

PKG = Path(hexapod_gym.__file__).parent
#: what a reader of ``data`` between periods may use: the state and what the last step computed
FIELDS = ("qpos", "qvel", "act", "time", "qacc_warmstart", "sensordata", "xpos", "xquat", "geom_xpos", "cvel",
          "actuator_force", "qfrc_constraint")
STEPPING = ["stepper.py", "simulation.py", "batch.py", "envs/vector.py", "envs/szabadka.py"]


def _tree(name: str) -> ast.AST:
    return ast.parse((PKG / name).read_text(encoding="utf-8"))


def test_only_the_stepper_calls_mujocos_physics():
    """``mj_step`` and MuJoCo's rollout modules appear in the stepper only: no second copy of the loop."""
    found = []
    for path in sorted(PKG.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Attribute) and node.attr in {"mj_step", "mj_step1", "mj_step2"}:
                found.append((path.relative_to(PKG).as_posix(), node.attr))
            if isinstance(node, ast.ImportFrom) and node.module == "mujoco":
                found += [(path.relative_to(PKG).as_posix(), a.name) for a in node.names
                          if a.name in {"rollout", "batch"}]
            if isinstance(node, ast.Import):
                found += [(path.relative_to(PKG).as_posix(), a.name) for a in node.names
                          if a.name in {"mujoco.rollout", "mujoco.batch"}]
    assert found and {f for f, _ in found} == {"stepper.py"}, found


def test_the_stepping_modules_read_no_other_objects_private_members():
    offenders = []
    for name in STEPPING:
        for node in ast.walk(_tree(name)):
            if (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
                    and not (isinstance(node.value, ast.Name) and node.value.id in {"self", "cls"})):
                offenders.append(f"{name}:{node.lineno} .{node.attr}")
    assert offenders == []


def test_a_simulation_steps_as_one_row_of_the_batched_physics(monkeypatch):
    """Each period of a single simulation is one call of ``mujoco.batch``'s rollout over one simulation."""
    real, seen = mj_batch.Batch.rollout, []

    def counting(self, nstep, *a, **kw):
        seen.append((self.nsim, nstep))
        return real(self, nstep, *a, **kw)

    monkeypatch.setattr(mj_batch.Batch, "rollout", counting)
    sim = Simulation(None, Scenario(), measured_cycles=1)
    for _ in range(7):
        sim.advance()
    assert seen == [(1, sim.substeps)] * 7


def test_a_simulation_and_a_batch_of_it_leave_the_same_data_after_each_period():
    """``data`` after a period is what ``mj_step`` leaves (end state, positions, forces, sensors of the last step),
    the same from a simulation alone, from a batch and from a Python loop."""
    cases = [Morphology(), Morphology(body_height=0.095)]
    alone = [Simulation(m, Scenario(slope_deg=30), measured_cycles=1) for m in cases]
    together = [Simulation(m, Scenario(slope_deg=30), measured_cycles=1) for m in cases]
    python = Simulation(cases[0], Scenario(slope_deg=30), measured_cycles=1)
    python.use_rollout = False
    batch = BatchSimulation(together)
    for _ in range(25):
        for s in alone + [python]:
            s.advance()
        batch.advance()
    for a, b in zip(alone, together):
        for field in FIELDS:
            np.testing.assert_array_equal(getattr(a.data, field), getattr(b.data, field), err_msg=field)
    for field in FIELDS:
        np.testing.assert_array_equal(getattr(alone[0].data, field), getattr(python.data, field), err_msg=field)
    assert alone[0].data.ncon == python.data.ncon > 0
