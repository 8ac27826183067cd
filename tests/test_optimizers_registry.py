"""The plugin registry, entry-point discovery, option validation and configured factories."""

from __future__ import annotations

import importlib.metadata
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import optimizers
from optimizers import PSO, QuadraticProblem, registry
from optimizers.base import Optimizer, Option

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SPACE = QuadraticProblem(3).space


@pytest.fixture
def clean_registry(monkeypatch):
    """Registrations made by a test vanish with it."""
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))


class Fixed(Optimizer):
    """Asks the centre of the box, for registry tests."""

    name = "fixed"
    options = {"popsize": Option(2, "points per batch", int, 1)}

    def _setup(self):
        pass

    def _ask(self):
        return np.full((self.config["popsize"], self.space.dim), 0.5)

    def _tell(self, units, fitnesses):
        pass


def test_builtins_are_available_and_created_by_name():
    assert {"pso", "cmaes", "ga", "random"} <= set(optimizers.available())
    for name, cls in (("pso", optimizers.PSO), ("cmaes", optimizers.CMAES), ("ga", optimizers.GA),
                      ("random", optimizers.RandomSearch)):
        opt = optimizers.create(name, SPACE, seed=3)
        assert type(opt) is cls and opt.seed == 3 and opt.name == name


def test_nevergrad_names_create_that_optimiser():
    opt = optimizers.create("ng:TwoPointsDE", SPACE, seed=1, budget=30, popsize=3)
    assert opt.ng.name == "TwoPointsDE" and opt.ng.num_workers == 3 and opt.ng.budget == 30
    with pytest.raises(ValueError, match=r"option 'optimizer' must be a name in nevergrad.optimizers.registry"):
        optimizers.create("ng:NoSuchThing", SPACE)


def test_unknown_name_lists_the_valid_ones():
    with pytest.raises(ValueError) as info:
        optimizers.create("pos", SPACE)
    message = str(info.value)
    assert "unknown optimiser 'pos'" in message
    for name in ("pso", "cmaes", "ga", "random", "ng:<name>"):
        assert name in message


def test_register_makes_a_plugin_available(clean_registry):
    optimizers.register("fixed", Fixed)
    assert "fixed" in optimizers.available()
    result = optimizers.minimize(QuadraticProblem(3), 5, optimizer="fixed", progress=False)
    assert np.allclose(result.history[["x0", "x1", "x2"]].to_numpy(), 0.5)
    with pytest.raises(ValueError, match="already registered"):
        optimizers.register("fixed", Fixed.configure(popsize=3))
    optimizers.register("fixed", Fixed.configure(popsize=3), replace=True)
    assert optimizers.create("fixed", SPACE).config["popsize"] == 3
    with pytest.raises(ValueError, match="already registered"):
        optimizers.register("pso", Fixed)
    with pytest.raises(ValueError, match="not starting with 'ng:'"):
        optimizers.register("ng:mine", Fixed)


def _install_entry_point(tmp_path, monkeypatch, name: str, value: str) -> None:
    """A minimal installed distribution (a ``*.dist-info`` with ``entry_points.txt``) on ``sys.path``."""
    info = tmp_path / "site" / "example_plugin-1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: example-plugin\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(f"[{optimizers.ENTRY_POINT_GROUP}]\n{name} = {value}\n")
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    importlib.invalidate_caches()


def test_entry_point_plugins_are_discovered(tmp_path, monkeypatch, clean_registry):
    assert "one-plus-lambda" not in optimizers.available()
    monkeypatch.syspath_prepend(str(EXAMPLES))
    _install_entry_point(tmp_path, monkeypatch, "one-plus-lambda", "third_party_plugin:OnePlusLambdaES")
    monkeypatch.delitem(sys.modules, "third_party_plugin", raising=False)
    assert "one-plus-lambda" in optimizers.available()
    problem = QuadraticProblem(3, x0=np.ones(3))
    result = optimizers.minimize(problem, 30, optimizer="one-plus-lambda", progress=False)
    assert registry.factory("one-plus-lambda").__module__ == "third_party_plugin"
    assert result.best_fitness < problem.evaluate(problem.space.x0).fitness


def test_a_broken_entry_point_warns_and_is_unknown(tmp_path, monkeypatch, clean_registry):
    _install_entry_point(tmp_path, monkeypatch, "broken", "no_such_module_anywhere:Thing")
    with pytest.warns(UserWarning, match="failed to load"):
        with pytest.raises(ValueError, match="unknown optimiser 'broken'"):
            optimizers.create("broken", SPACE)


@pytest.mark.parametrize("options, message", [
    ({"popsize": 0}, "pso: option 'popsize' must be an integer in [2, inf], got 0"),
    ({"popsize": 2.5}, "pso: option 'popsize' must be an integer in [2, inf], got 2.5"),
    ({"inertia": 1.2}, "pso: option 'inertia' must be a number in [0, 1], got 1.2"),
    ({"social": float("nan")}, "pso: option 'social' must be a number in [0, 4], got nan"),
    ({"bounds": "wrap"}, "pso: option 'bounds' must be one of 'clip', 'reflect', got 'wrap'"),
    ({"start_at_x0": 1}, "pso: option 'start_at_x0' must be True or False, got 1"),
    ({"generations": 0}, "pso: option 'generations' must be None or an integer in [1, inf], got 0"),
    ({"popsiz": 8}, "pso: unknown option(s) 'popsiz'; valid options: popsize, generations"),
])
def test_bad_options_name_the_option_and_the_valid_range(options, message):
    with pytest.raises(ValueError) as info:
        optimizers.create("pso", SPACE, **options)
    assert str(info.value).startswith(message) and "\n" not in str(info.value)


@pytest.mark.parametrize("name, options, word", [("cmaes", {"sigma0": 0}, "sigma0"), ("ga", {"popsize": 1}, "popsize"),
                                                 ("random", {"popsize": -1}, "popsize"),
                                                 ("ng:DE", {"popsize": 0}, "popsize")])
def test_every_plugin_validates_its_options(name, options, word):
    with pytest.raises(ValueError, match=f"option '{word}' must be"):
        optimizers.create(name, SPACE, **options)


def test_configured_factory_presets_and_validates_at_once():
    conf = PSO.configure(popsize=12, generations=3)
    assert conf.name == "pso" and "popsize=12" in repr(conf)
    opt = conf(SPACE, 5)
    assert (opt.config["popsize"], opt.seed, opt.default_budget()) == (12, 5, 36)
    assert conf(SPACE, popsize=4).config["popsize"] == 4  # call-time options override the preset
    with pytest.raises(ValueError, match="option 'popsize'"):
        PSO.configure(popsize=0)
    result = optimizers.minimize(QuadraticProblem(3), optimizer=conf, progress=False)  # budget from generations
    assert result.n_evaluations == 36 and result.optimizer == "pso"


def test_budget_is_required_without_a_default():
    with pytest.raises(ValueError, match="budget is required for optimizer 'cmaes'"):
        optimizers.minimize(QuadraticProblem(3), optimizer="cmaes", progress=False)
    with pytest.raises(ValueError, match=r"budget must be an integer in \[1, inf\), got 0"):
        optimizers.minimize(QuadraticProblem(3), 0, progress=False)


def test_ask_tell_protocol_is_enforced():
    opt = optimizers.create("pso", SPACE, popsize=4)
    with pytest.raises(RuntimeError, match="tell\\(\\) without a preceding ask"):
        opt.tell([SPACE.x0], [1.0])
    xs = opt.ask()
    with pytest.raises(RuntimeError, match="ask\\(\\) called twice"):
        opt.ask()
    with pytest.raises(ValueError, match="points of the last ask"):
        opt.tell(xs[::-1], [1.0] * 4)
    with pytest.raises(ValueError, match="finite"):
        opt.tell(xs, [1.0, np.inf, 1.0, 1.0])
    opt.tell(xs[:2], [2.0, 1.0])  # a prefix is fine
    assert np.array_equal(opt.recommend(), xs[1]) and opt.n_told == 2


def test_a_plugin_whose_extra_is_missing_names_the_extra(monkeypatch, clean_registry):
    monkeypatch.delitem(registry._REGISTRY, "ga", raising=False)
    for module in [m for m in sys.modules if m == "pymoo" or m.startswith("pymoo.") or m == "optimizers.ga"]:
        monkeypatch.delitem(sys.modules, module)
    monkeypatch.setitem(sys.modules, "pymoo", None)  # as if pymoo were not installed
    message = "optimizer 'ga' needs pymoo, which is not installed: pip install 'hexapod-gym[ga]'"
    with pytest.raises(optimizers.MissingExtraError, match=re.escape(message)):
        registry.factory("ga")
    with pytest.raises(ValueError, match=re.escape(message)):  # a ValueError too: the CLI prints it in one line
        optimizers.minimize(QuadraticProblem(3), 4, optimizer="ga", progress=False)
    assert registry.factory("ng:DE") is not None  # nevergrad is part of the core install
