"""Initial guesses: inside the bounds, and the chain they encode lands where the guess put the feet."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pivotgait.model.robot import HRP2
from pivotgait.planning.guess import initial_guess, stance_length, stance_path
from pivotgait.planning.problem import Problem
from support.strategies import goal_strategies

SHAPES = [("line", False), ("turn", False), ("turn", True), ("stride", False), ("stride", True)]


def _prob(goal, k, turn=None, theta0=0.0):
    start = np.array([0.0, 0.0, theta0, 0.19, 0.19])
    return Problem(robot=HRP2, start=start, goal=np.asarray(goal), k=k, turn=turn)


@settings(max_examples=60, deadline=None)
@given(
    **goal_strategies(),
    k=st.integers(1, 12),
    shape=st.sampled_from(SHAPES),
)
def test_guess_is_inside_the_bounds(x, y, th, k, shape):
    prob = _prob((x, y, th), k)
    z = initial_guess(prob, shape=shape[0], backward=shape[1])
    assert z.shape == (prob.n,)
    assert np.all(z >= prob.lb) and np.all(z <= prob.ub)


@pytest.mark.parametrize(
    "goal", [(0.0, 1.0, 0.0), (0.0, -1.0, 0.0), (0.1, 1.0, 0.2), (-0.1, 0.8, -0.3), (0.0, 1.2, 0.6)]
)
def test_line_guess_reaches_the_goal_foot(goal):
    """A short walk (the robot faces theta + pi/2) in 10 SoW needs no clipping: the chain's
    last left foot is the goal, and every stance is l_d wide, as the guess put its feet."""
    prob = _prob(goal, 10)
    z = initial_guess(prob, shape="line")
    feet = prob.chain(z).feet
    assert feet[-2] == pytest.approx(prob.goal[:2], abs=1e-9)
    # the same walk turned by 3.1 rad: segment angles cross +-pi on the way
    c, s = math.cos(3.1), math.sin(3.1)
    turned = (c * goal[0] - s * goal[1], s * goal[0] + c * goal[1], goal[2] + 3.1)
    prob_t = _prob(turned, 10, theta0=3.1)
    feet_t = prob_t.chain(initial_guess(prob_t, shape="line")).feet
    assert feet_t[-2] == pytest.approx(prob_t.goal[:2], abs=1e-9)
    widths = np.linalg.norm(feet[3:-2:2] - feet[2:-2:2], axis=1)
    assert widths == pytest.approx(np.full(prob.k - 1, stance_length(prob, "line")), abs=1e-9)


def test_path_guess_resamples_an_earlier_stance_path():
    """The "path" guess at k from a stance path at k - 1 keeps its first and last stance."""
    low = _prob((1.5, 0.5, 0.3), 5)
    z_low = initial_guess(low, shape="line")
    path = stance_path(low, z_low)
    prob = _prob((1.5, 0.5, 0.3), 6)
    z = initial_guess(prob, shape="path", path=path)
    centres, sig = stance_path(prob, z)
    assert centres[0] == pytest.approx(path[0][0], abs=1e-9)
    assert sig[0] == pytest.approx(path[1][0], abs=1e-9)


def test_stride_stances_are_longer():
    prob = _prob((2.0, 0.0, 0.0), 6)
    assert stance_length(prob, "stride") > stance_length(prob, "line")


def test_unit_steps_are_linspace_bit_for_bit() -> None:
    from pivotgait.planning.guess import _unit_steps

    for count in range(1, 80):
        assert np.array_equal(_unit_steps(count), np.linspace(0.0, 1.0, count)), count


def _residual_reference(prob: Problem, z, T):
    """The fit's residuals and Jacobian the direct way: the chain's footsteps and derivatives."""
    from pivotgait.planning.guess import GOAL_WEIGHT

    k2 = 2 * prob.k
    ch = prob.chain(z)
    wts = np.ones(k2)
    wts[k2 - 2] = GOAL_WEIGHT
    r_feet = (ch.feet[2:] - T) * wts[:, None]
    r_head = GOAL_WEIGHT * prob.robot.l_max_m * (ch.sigma[-1] - prob.goal[2])
    r = np.concatenate((r_feet.ravel(), [r_head]))
    J = np.zeros((2 * k2 + 1, 2 * k2))
    dp = ch.dfoot_dp_all()[2:] * wts[:, None, None]
    dl = ch.dfoot_dlam_all()[2:] * wts[:, None, None]
    J[: 2 * k2, :k2] = dp.reshape(2 * k2, k2)
    J[: 2 * k2, k2:] = dl.reshape(2 * k2, k2)
    J[-1, :k2] = GOAL_WEIGHT * prob.robot.l_max_m * ch.sign[1:]
    return r, J


@pytest.mark.parametrize("seed", range(4))
def test_route_fit_residual_is_the_reference_bit_for_bit(seed):
    """The route guess's fit (``_Fit``) gives the residuals and Jacobian of the direct form, the
    same numbers bit for bit, at random points of random problems."""
    from pivotgait.planning import guess

    rng = np.random.default_rng(seed)
    k = int(rng.integers(2, 16))
    prob = _prob((rng.uniform(-2, 2), rng.uniform(0.5, 4), rng.uniform(-1.5, 1.5)), k)
    T = rng.uniform(-2.0, 4.0, size=(2 * k, 2))
    fit = guess._Fit(prob, T)
    m = prob.n_p + prob.n_lam
    for _ in range(3):
        z = rng.uniform(prob.lb, prob.ub)
        r_ref, J_ref = _residual_reference(prob, z, T)
        r = fit.residual(z)
        assert r.tobytes() == r_ref.tobytes()
        assert J_ref is not None and fit.jacobian().tobytes() == np.ascontiguousarray(J_ref[:, :m]).tobytes()
