"""The paper's PSO: defaults, the update rule term by term, velocity clamp, bound handling, partial batches."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, strategies as st

import optimizers
from optimizers import PSO, QuadraticProblem

SPACE = QuadraticProblem(3, lower=[-1.0, 0.0, 10.0], upper=[1.0, 2.0, 20.0]).space


def test_defaults_are_the_authors_settings():
    c = PSO(SPACE).config
    assert (c["inertia"], c["cognitive"], c["social"], c["popsize"]) == (0.9, 0.5, 1.5, 80)
    assert PSO(SPACE, popsize=120, generations=40).default_budget() == 4800


def test_first_particle_starts_at_x0_in_the_box():
    space = QuadraticProblem(2, x0=[-5.0, 0.5]).space  # x0[0] outside the box
    assert np.array_equal(PSO(space, popsize=4).ask()[0], [0.0, 0.5])
    assert not np.array_equal(PSO(space, popsize=4, start_at_x0=False).ask()[0], [0.0, 0.5])


def _one_step(x, v, fitness, **options):
    """Tell a swarm at unit positions ``x`` with velocities ``v``; return the new positions and velocities."""
    opt = PSO(SPACE, popsize=len(x), **options)
    opt.x, opt.v = np.array(x, float), np.array(v, float)
    opt.tell(opt.ask(), fitness)
    return opt.x, opt.v


def test_pure_inertia_moves_by_the_damped_velocity():
    x, v = np.full((2, 3), 0.5), np.array([[0.1, -0.1, 0.05], [0.0, 0.2, -0.2]])
    new_x, new_v = _one_step(x, v, [1.0, 2.0], inertia=0.5, cognitive=0.0, social=0.0)
    assert np.allclose(new_v, 0.5 * v) and np.allclose(new_x, x + 0.5 * v)


def test_social_term_pulls_towards_the_swarm_best_by_a_random_fraction():
    x = np.array([[0.1, 0.2, 0.3], [0.9, 0.8, 0.7]])
    new_x, _ = _one_step(x, np.zeros((2, 3)), [5.0, 1.0], inertia=0.0, cognitive=0.0, social=1.0, vmax=1.0)
    g = x[1]  # the better particle
    t = (new_x[0] - x[0]) / (g - x[0])
    assert np.all((t >= 0) & (t <= 1)) and np.allclose(new_x[1], g)


def test_cognitive_term_pulls_towards_the_particle_best():
    opt = PSO(SPACE, popsize=2, inertia=0.0, cognitive=1.0, social=0.0, vmax=1.0)  # particle 1: a bystander
    opt.x = np.array([[0.2, 0.2, 0.2], [0.9, 0.9, 0.9]])
    opt.tell(opt.ask(), [1.0, 5.0])  # personal best (0.2, …); the particle does not move (p = x)
    assert np.allclose(opt.x[0], 0.2)
    opt.x = np.array([[0.6, 0.6, 0.6], [0.9, 0.9, 0.9]])
    opt.tell(opt.ask(), [3.0, 5.0])  # worse: the best stays at 0.2, the particle moves towards it
    assert np.all((opt.x[0] >= 0.2) & (opt.x[0] <= 0.6)) and np.allclose(opt.p[0], 0.2)


def test_a_swarm_has_at_least_two_particles_in_the_api_as_on_the_command_line():
    with pytest.raises(ValueError, match=r"pso: option 'popsize' must be an integer in \[2, inf\], got 1"):
        PSO(SPACE, popsize=1)


@given(st.floats(0.0, 1.0), st.floats(0.0, 4.0), st.floats(0.0, 4.0), st.floats(0.01, 1.0),
       st.sampled_from(["clip", "reflect"]), st.integers(0, 2**31))
def test_velocity_clamp_and_box_hold_for_any_settings(w, c1, c2, vmax, bounds, seed):
    problem = QuadraticProblem(3, x0=np.ones(3))
    opt = PSO(problem.space, seed, popsize=5, inertia=w, cognitive=c1, social=c2, vmax=vmax, bounds=bounds)
    for _ in range(4):
        xs = opt.ask()
        assert all(problem.space.contains(x) for x in xs)
        opt.tell(xs, [problem.evaluate(x).fitness for x in xs])
        assert np.all(np.abs(opt.v) <= vmax) and np.all((opt.x >= 0) & (opt.x <= 1))


def test_clip_stops_at_the_bound_and_zeroes_that_velocity_component():
    x, v = np.full((2, 3), 0.95), np.array([[0.2, 0.0, -0.2]] * 2)  # component 0 pushes out, 2 inwards
    new_x, new_v = _one_step(x, v, [1.0, 1.0], inertia=0.9, bounds="clip")  # p = g = x: pure inertia
    assert np.allclose(new_x[:, 0], 1.0) and np.all(new_v[:, 0] == 0.0)
    assert np.allclose(new_x[:, 2], 0.95 - 0.18) and np.allclose(new_v[:, 2], -0.18)


def test_reflect_mirrors_back_and_reverses_that_velocity_component():
    x, v = np.full((2, 3), 0.95), np.array([[0.2, 0.0, -0.2]] * 2)
    new_x, new_v = _one_step(x, v, [1.0, 1.0], inertia=0.9, bounds="reflect")
    assert np.allclose(new_x[:, 0], 2.0 - (0.95 + 0.18)) and np.allclose(new_v[:, 0], -0.18)
    assert np.allclose(new_x[:, 2], 0.95 - 0.18) and np.allclose(new_v[:, 2], -0.18)


def test_velocity_is_clamped_to_vmax_before_the_move():
    x, v = np.full((2, 3), 0.5), np.array([[0.9, -0.9, 0.05]] * 2)  # p = g = x: pure inertia
    new_x, new_v = _one_step(x, v, [1.0, 1.0], inertia=1.0, vmax=0.1)
    assert np.allclose(new_v, [[0.1, -0.1, 0.05]] * 2) and np.allclose(new_x, 0.5 + new_v)


def test_partial_generation_updates_only_the_evaluated_particles():
    opt = PSO(SPACE, popsize=4)
    xs = opt.ask()
    opt.tell(xs[:2], [3.0, 2.0])
    assert np.array_equal(opt.p_fitness, [3.0, 2.0, np.inf, np.inf])
    assert np.isfinite(opt.ask()).all()


@pytest.mark.parametrize("bounds", ["clip", "reflect"])
def test_pso_converges_on_the_quadratic(bounds):
    problem = QuadraticProblem(5, x0=np.ones(5))
    result = optimizers.minimize(problem, 600, optimizer="pso", options={"popsize": 20, "bounds": bounds},
                                 seed=4, progress=False)
    assert result.best_fitness < problem.offset + 0.01
    assert np.allclose(result.best_x, problem.optimum, atol=0.06)
