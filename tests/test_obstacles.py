"""Obstacle rows of the SQP: footprint derivatives, separating lines, the re-linearising solve."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given
from hypothesis import strategies as st

import pivotgait
from pivotgait.planning import obstacles as ob
from pivotgait.planning.guess import initial_guess
from pivotgait.planning.problem import Problem, Solution
from pivotgait.planning.solvers import sqp
from support import fd

START = np.array([0.0, 0.0, 0.0, 0.19, 0.19])
BODY = {"body_width_m": 0.62, "body_depth_m": 0.36}


def _problem(k: int, goal: tuple[float, float, float] = (0.0, 2.0, 0.0)) -> Problem:
    return Problem(robot=pivotgait.HRP2, start=START, goal=np.array(goal), k=k)


def _random_z(prob: Problem, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    z = initial_guess(prob, shape="line")
    return np.clip(z + 0.05 * rng.standard_normal(prob.n), prob.lb, prob.ub)


@pytest.mark.parametrize("seed", range(3))
def test_footprint_jacobians_match_finite_differences(seed: int) -> None:
    prob = _problem(4)
    z = _random_z(prob, seed)
    fps = ob.footprints(prob, z, **BODY)
    for f, fp in enumerate(fps):
        num = fd.jacobian(lambda x, f=f: ob.footprints(prob, x, **BODY)[f].points, z)
        np.testing.assert_allclose(fp.jac, num, atol=1e-6, err_msg=fp.kind)


def test_footprints_are_the_soles_bodies_and_sweeps() -> None:
    prob = _problem(3)
    z = _random_z(prob, 7)
    sole, swing, body = ob.footprints(prob, z, **BODY)
    feet = prob.footsteps(z)
    r = pivotgait.HRP2
    for s, m in enumerate(sole.index):
        f = feet[m]
        exact = shapely.affinity.rotate(
            shapely.box(f.x - r.sole_length_m / 2, f.y - r.sole_width_m / 2, f.x + r.sole_length_m / 2,
                        f.y + r.sole_width_m / 2),
            f.yaw, origin=(f.x, f.y), use_radians=True,
        )  # fmt: skip
        assert sole.hull(s).symmetric_difference(exact).area < 1e-12
        assert swing.hull(s).contains(exact.buffer(-1e-9))
        lift = feet[m - 2]
        assert swing.hull(s).contains(shapely.Point(lift.x, lift.y))
        mid = ((feet[m - 1].x + feet[m].x) / 2, (feet[m - 1].y + feet[m].y) / 2)
        assert body.hull(s).contains(shapely.Point(mid))
        assert body.hull(s).area >= 0.62 * 0.36 - 1e-12


def _piece(kind: str, cx: float, cy: float, size: float) -> ob.ConvexPiece:
    if kind == "circle":
        return ob.ConvexPiece(0, True, centre=np.array([cx, cy]), radius_m=size)
    sq = np.array([[cx - size, cy - size], [cx + size, cy - size], [cx + size, cy + size], [cx - size, cy + size]])
    return ob.ConvexPiece(0, True, vertices=sq)


@given(
    kind=st.sampled_from(["circle", "square"]),
    cx=st.floats(-1.0, 1.0),
    cy=st.floats(0.0, 2.0),
    size=st.floats(0.05, 0.3),
    seed=st.integers(0, 100),
)
def test_separating_rows_measure_the_exact_distance(kind: str, cx: float, cy: float, size: float, seed: int) -> None:
    """At the point where the lines are chosen, the smallest row is the smallest exact distance
    of a footprint to the piece when they are apart (the nearest-points line), and never more
    than it; the rows' Jacobian matches finite differences."""
    prob = _problem(3)
    z = _random_z(prob, seed)
    piece = _piece(kind, cx, cy, size)
    rows = ob.obstacle_rows(prob, z, [piece], near_m=math.inf, prune_m=math.inf, **BODY)
    assert rows is not None and len(rows) > 0
    fps = ob.footprints(prob, z, **BODY)
    exact = [piece.distance(fp.hull(s)) for fp in fps for s in range(fp.points.shape[0])]
    vals, J = rows.jacobian(prob.chain(z), prob.yaws(z), prob.Ly, prob.n)
    np.testing.assert_allclose(vals, rows.values(prob.chain(z), prob.yaws(z)), atol=1e-12)
    if min(exact) > 1e-6:
        assert math.isclose(float(vals.min()), min(exact), abs_tol=1e-9)
    assert float(vals.min()) <= min(exact) + 1e-9
    num = fd.jacobian(lambda x: rows.values(prob.chain(x), prob.yaws(x)), z)
    np.testing.assert_allclose(J, num, atol=1e-6)


def test_no_pieces_no_rows() -> None:
    prob = _problem(3)
    assert ob.obstacle_rows(prob, _random_z(prob, 0), [], **BODY) is None
    assert prob.with_separation(None).n_gap == 2 * prob.k
    assert ob.clearances(prob, _random_z(prob, 0), [], **BODY) == dict.fromkeys(ob.KINDS, math.inf)


def test_low_pieces_block_only_soles() -> None:
    prob = _problem(3)
    z = _random_z(prob, 1)
    low = ob.ConvexPiece(0, False, centre=np.array([0.1, 1.0]), radius_m=0.1)
    c = ob.clearances(prob, z, [low], **BODY)
    assert math.isfinite(c["sole"]) and c["swing"] == math.inf and c["body"] == math.inf


def test_solve_among_goes_around_a_post() -> None:
    """A tall post on the straight line: the solve starts from a stance path that passes it and
    ends with every footprint clear of it, exactly."""
    post = [ob.ConvexPiece(0, True, centre=np.array([0.1, 1.0]), radius_m=0.15)]
    poly = np.array([(0.095, 0.0), (0.6, 0.7), (0.6, 1.3), (0.095, 2.0)])
    cum = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(poly, axis=0), axis=1))))
    s = np.linspace(0.0, cum[-1], 50)
    path = (np.column_stack((np.interp(s, cum, poly[:, 0]), np.interp(s, cum, poly[:, 1]))), np.zeros(50))
    prob = _problem(8)  # the detour around the post needs 8 SoW (the straight line 6)
    z0 = initial_guess(prob, shape="path", path=path)
    sol = ob.solve_among(prob, z0, post, solve=sqp.solve, clearance_m=0.01, **BODY)
    assert sol.success
    got = ob.clearances(prob, sol.z, post, **BODY)
    assert min(got.values()) >= 0.01 - 1e-9
    assert sol.problem.violations(sol.z)["clearance"] == 0.0
    # the straight guess goes through the post
    assert min(ob.clearances(prob, initial_guess(prob, shape="line"), post, **BODY).values()) < 0.0


def _scripted_solve(statuses: list[str], errors: list[float], calls: list[int]) -> ob.SolveFn:
    """A solve that ends each round as scripted (status, goal error), moving ``z`` a little."""

    def solve(prob: Problem, z: np.ndarray) -> Solution:
        i = len(calls)
        calls.append(i)
        return Solution(prob, np.asarray(z) + 1e-3, False, statuses[i], 10, errors[i], 0.0)

    return solve


def test_infeasible_rounds_without_gain_end_a_start() -> None:
    """A first round, then ``STALL_ROUNDS`` infeasible rounds without a gain on its goal error:
    the start ends there; with a gain every round, or rounds that stall, it goes on to the
    last round."""
    prob = _problem(6)
    post = [ob.ConvexPiece(0, True, centre=np.array([3.0, 1.0]), radius_m=0.1)]
    n = ob.MAX_ROUNDS
    for statuses, errors, rounds in (
        (["infeasible"] * n, [1e-3] * n, 1 + ob.STALL_ROUNDS),
        (["infeasible"] * n, [0.5**i for i in range(n)], n),
        (["stalled"] * n, [1e-5] * n, n),
    ):
        calls: list[int] = []
        solve = _scripted_solve(statuses, errors, calls)
        sol = ob.solve_among(prob, initial_guess(prob), post, solve=solve, clearance_m=0.01, **BODY)
        assert not sol.success and sol.status == statuses[0]
        assert len(calls) == rounds


@pytest.mark.parametrize(("far_m", "rounds"), [(0.3, 1), (2.0, 1 + ob.STALL_ROUNDS), (math.inf, 1 + ob.STALL_ROUNDS)])
def test_far_first_round_ends_the_start(far_m: float, rounds: int) -> None:
    """``far_m``: a first round that ends infeasible farther than it from the goal is the last."""
    prob = _problem(6)
    calls: list[int] = []
    n = ob.MAX_ROUNDS
    solve = _scripted_solve(["infeasible"] * n, [1.0] * n, calls)
    post = [ob.ConvexPiece(0, True, centre=np.array([3.0, 1.0]), radius_m=0.1)]
    ob.solve_among(prob, initial_guess(prob), post, solve=solve, clearance_m=0.01, far_m=far_m, **BODY)
    assert len(calls) == rounds
