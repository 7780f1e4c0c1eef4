"""The default SQP solver: trust region, termination, infeasibility."""

from __future__ import annotations

import numpy as np
import pytest

from pivotgait.guess import initial_guess
from pivotgait.problem import Problem
from pivotgait.robot import HRP2
from pivotgait.solvers import sqp

START = np.array([0.0, 0.0, 0.0, 0.19, 0.19])


def _problem(goal=(1.0, 1.0, 0.0), k=4) -> Problem:
    return Problem(robot=HRP2, start=START, goal=np.array(goal), k=k)


def test_trust_region_bounds_the_first_step():
    # from a plan that meets every limit, toward a goal moved by 0.2 m: the region binds
    z0 = sqp.solve(_problem(), initial_guess(_problem())).z
    prob = _problem(goal=(1.2, 1.0, 0.0))
    radius = 0.05
    one = sqp.solve(prob, z0, trust=radius, max_iter=1)
    step = np.abs(one.z - z0)
    scale = np.ones(prob.n)
    scale[prob.n_p : prob.n_p + prob.n_lam] = prob.objective.length_scale_m
    assert np.all(step <= radius * scale + 1e-12)
    free = sqp.solve(prob, z0, max_iter=1)
    assert np.any(np.abs(free.z - z0) > radius * scale)  # without it the first step is longer


def test_trust_region_gives_way_to_the_linear_rows():
    """From a rough guess that breaks the linear rows, a tiny region would leave no step at all."""
    prob = _problem()
    z0 = initial_guess(prob)
    assert (prob.A_lin @ z0 - prob.b_lin).max() > 0.05
    sol = sqp.solve(prob, z0, trust=0.01)
    assert sol.success


@pytest.mark.parametrize("trust", [None, 1.0])
def test_solves_target_a_with_and_without_trust_region(trust):
    prob = _problem()
    sol = sqp.solve(prob, initial_guess(prob), trust=trust)
    assert sol.success
    v = sol.violations()
    assert v["goal"] <= 1e-6 and max(v["bounds"], v["linear"], v["clearance"]) <= 1e-8


def test_both_reach_the_same_optimum_on_target_a():
    prob = _problem()
    a = sqp.solve(prob, initial_guess(prob))
    b = sqp.solve(prob, initial_guess(prob), trust=1.0)
    assert a.success and b.success
    assert b.objective == pytest.approx(a.objective, rel=1e-4)


def test_too_few_steps_end_as_infeasible_quickly():
    prob = _problem(goal=(2.5, 0.0, 0.0), k=2)  # 2.5 m in two SoW: out of reach
    sol = sqp.solve(prob, initial_guess(prob))
    assert not sol.success and sol.status == "infeasible"
    assert sol.iterations < 30
    assert sol.goal_error > 0.5
