"""The same design gives the same bits whatever kernels NumPy and its BLAS pick for the host's CPU.

NumPy dispatches its elementary functions to AVX2 or AVX-512 versions by CPU, and OpenBLAS its dot products and
matrix products; each rounds some results differently.  The simulation path avoids them (``hexapod_gym._numerics``).
Here fresh processes evaluate one design with the kernels of other CPUs forced (the ones this host can run), and a
static check keeps the CPU-dependent calls out of the simulation path's modules.
"""

import ast
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "hexapod_gym"

_CODE = ("import json; import numpy as np; from hexapod_gym import evaluate, SzabadkaEnv;"
         "from hexapod_gym.fitness import EvaluationSettings;"
         "r = evaluate({'body_height': 0.095, 'trajectory_height': 0.03}, scenarios=['flat', 'uphill30'],"
         " settings=EvaluationSettings(measured_cycles=1));"
         "env = SzabadkaEnv(slope_deg=30.0, measured_cycles=1); env.reset(seed=0);"
         "rewards = [env.step(np.full(24, 0.1, np.float32))[1] for _ in range(150)];"
         "print(json.dumps({'fitness': {k: v.hex() for k, v in r.fitness.items()},"
         " 'rewards': [float(x).hex() for x in rewards]}))")


def _run(env_vars: dict) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES")}
    env.update(env_vars)
    out = subprocess.run([sys.executable, "-c", _CODE], capture_output=True, text=True, env=env, check=True)
    return json.loads(out.stdout)


def _variants() -> list[dict]:
    """Kernel choices this host can run besides its own: NumPy without its AVX-512 dispatch targets (an AVX2
    host's NumPy; its SSE-only baseline, for CPUs without AVX2 and FMA, is out of scope), and OpenBLAS's AVX2 and
    SSE3 kernels."""
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    wide = [f for f in __cpu_dispatch__ if __cpu_features__.get(f) and f.startswith(("X86_V4", "AVX512"))]
    variants = [{"OPENBLAS_CORETYPE": "Haswell"}, {"OPENBLAS_CORETYPE": "Prescott"}]
    if wide:
        variants.append({"NPY_DISABLE_CPU_FEATURES": " ".join(wide)})
    return variants


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="the kernel names are x86-64's")
def test_fitness_and_rewards_have_the_same_bits_under_every_cpu_kernel_this_host_can_run():
    mine = _run({})
    for variant in _variants():
        assert _run(variant) == mine, variant


#: The package's modules that compute nothing a fitness, an objective or a reward is made of, and may use NumPy's
#: CPU-dependent functions: pictures, and figures reported beside the fitness (the premises' foot-tracking error,
#: the validation's fitted slope coefficient).
OUTSIDE_THE_SIMULATION_PATH = {"render.py", "diagnostics.py", "validation.py"}
#: NumPy calls whose bits depend on the CPU (dispatched elementary functions, BLAS and LAPACK).
CPU_DEPENDENT = {"sin", "cos", "tan", "arcsin", "arccos", "arctan", "arctan2", "hypot", "exp", "expm1", "log",
                 "log2", "log10", "log1p", "sinh", "cosh", "tanh", "power", "cbrt", "dot", "vdot", "inner", "matmul",
                 "einsum", "tensordot", "polyfit", "linalg"}


def test_the_simulation_path_calls_no_cpu_dependent_numpy_function():
    found = []
    modules = [p for p in sorted(PACKAGE.rglob("*.py")) if p.name not in OUTSIDE_THE_SIMULATION_PATH]
    assert len(modules) > 40  # the whole package, not a folder that moved
    for path in modules:
        rel = path.relative_to(PACKAGE)
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and (
                    node.attr in CPU_DEPENDENT and isinstance(node.value, ast.Name) and node.value.id == "np"
                    or node.attr == "dot"):  # np.dot, and the method a.dot(b)
                found.append(f"{rel}:{node.lineno} {ast.unparse(node)}")
            if isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
                found.append(f"{rel}:{node.lineno} @")
            if (isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow)
                    and not (isinstance(node.right, ast.Constant) and node.right.value in (2, 0.5, -1, 1))):
                found.append(f"{rel}:{node.lineno} ** {ast.unparse(node.right)}")
    assert not found, found
