"""The package layers import downward only: ``hexapod_gym`` (simulation) ← ``optimizers`` (generic)
← ``hexapod_gym.app``.

The simulation knows nothing of optimisers, the optimisers nothing of the robot, and the application (main job,
Pareto run, command line, the problems binding the simulation to the optimiser protocol) sits on both.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: The one module that imports upward by design: ``python -m hexapod_gym``, which runs the application's command
#: line.
SHIMS = {"hexapod_gym/__main__.py"}


def _modules(package: str) -> list[Path]:
    return sorted(p for p in (ROOT / package).rglob("*.py") if str(p.relative_to(ROOT)) not in SHIMS)


def _imported(path: Path) -> list[tuple[str, bool]]:
    """Absolute names of the modules ``path`` imports, each with whether the import is at module level."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = ".".join(path.relative_to(ROOT).with_suffix("").parts)
    if path.name != "__init__.py":
        package = package.rpartition(".")[0]
    top = {id(node) for node in tree.body}
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(alias.name, id(node) in top) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module
            out.append((name, id(node) in top))
            out += [(f"{name}.{alias.name}", id(node) in top) for alias in node.names]
    return out


def _reaches(name: str, target: str) -> bool:
    return name == target or name.startswith(target + ".")


def test_the_simulation_package_imports_neither_optimizers_nor_the_application():
    core = [p for p in _modules("hexapod_gym") if "app" not in p.relative_to(ROOT / "hexapod_gym").parts]
    assert len(core) > 20
    bad = [(str(p.relative_to(ROOT)), name) for p in core for name, _ in _imported(p)
           if _reaches(name, "optimizers") or _reaches(name, "hexapod_gym.app")]
    assert bad == []


def test_the_optimizer_package_imports_no_robot():
    bad = [(str(p.relative_to(ROOT)), name) for p in _modules("optimizers") for name, _ in _imported(p)
           if _reaches(name, "hexapod_gym")]
    assert bad == []


def test_the_application_imports_the_optimizers_at_module_level():
    """An import of ``optimizers`` inside a function would be the sign of a cycle dodged, not a layer."""
    app = _modules("hexapod_gym/app")
    assert {p.name for p in app} >= {"runs.py", "pareto_run.py", "cli.py", "problem.py", "mo_problem.py"}
    nested = [(str(p.relative_to(ROOT)), name) for p in app for name, top in _imported(p)
              if _reaches(name, "optimizers") and not top]
    assert nested == []


@pytest.mark.parametrize("code, absent", [
    ("import hexapod_gym, hexapod_gym.envs, hexapod_gym.envs.multi_objective, hexapod_gym.validation, "
     "hexapod_gym.export, gymnasium as gym; gym.make('Szabadka3-Flat-v0').reset(seed=0); "
     "gym.make('Szabadka3MO-v0')", ("optimizers", "hexapod_gym.app")),
    ("import optimizers, optimizers.registry, optimizers.executors, optimizers.store; optimizers.PSO; "
     "optimizers.registry.factory('random')", ("hexapod_gym",)),
])
def test_importing_a_lower_layer_loads_nothing_above_it(code, absent):
    probe = (f"{code}; import sys; "
             "print(sorted(m for m in sys.modules if m.split('.')[0] in {'optimizers', 'hexapod_gym'}))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 0, out.stderr
    loaded = eval(out.stdout.strip().splitlines()[-1])
    assert [m for m in loaded if any(_reaches(m, a) for a in absent)] == []


def test_no_module_of_an_old_import_path_is_left():
    """The package has one import path per module: the application's modules live in ``hexapod_gym.app`` only."""
    for old in ("hexapod_gym/runs.py", "hexapod_gym/pareto_run.py", "hexapod_gym/cli.py", "optimizers/hexapod.py",
                "optimizers/hexapod_mo.py"):
        assert not (ROOT / old).exists(), old


def test_the_console_script_is_the_applications_cli():
    tomllib = pytest.importorskip("tomllib")
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"hexapod-gym": "hexapod_gym.app.cli:main"}
