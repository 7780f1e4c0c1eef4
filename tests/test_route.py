"""The body's route among tall obstacles, its k lower bound, and the initial guess along it."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

import pivotgait
from pivotgait.bounds.route import chord_max_m, midpoint_step_max_m, route_k_lower_bound
from pivotgait.errors import InfeasibleError, InputError
from pivotgait.geometry.route import ObstacleSet, find_route, inflate, sagitta_m
from pivotgait.model.segment import Chain
from pivotgait.planning.guess import limit_turns, route_guess, route_stances
from pivotgait.planning.planner import certified_lower_bound, k_bounds
from pivotgait.planning.problem import Problem
from pivotgait.robot import HRP2

W, D, C = 0.62, 0.36, 0.01  # HRP-2's body width and depth, the clearance [m]
R_THIN, R_WIDE = D / 2 + C, W / 2 + C
BODY = {"body_width_m": W, "body_depth_m": D, "clearance_m": C}


def room_with_door(door_m: float, *, wall_y: float = 1.0, t: float = 0.15) -> list[shapely.Polygon]:
    """A 6 x 6 m room (walls all round) split by a wall at ``wall_y`` with a centred door."""
    h = door_m / 2
    return [
        shapely.box(-3.2, -3.2, 3.2, -3.0), shapely.box(-3.2, 3.0, 3.2, 3.2),
        shapely.box(-3.2, -3.2, -3.0, 3.2), shapely.box(3.0, -3.2, 3.2, 3.2),
        shapely.box(-3.0, wall_y, -h, wall_y + t), shapely.box(h, wall_y, 3.0, wall_y + t),
    ]  # fmt: skip


def clear_of(vertices: np.ndarray, obstacles: list, radius: float) -> float:
    """Smallest distance of the polyline to the obstacles, less ``radius`` [m]."""
    line = shapely.LineString(vertices)
    return min(line.distance(o) for o in obstacles) - radius


def polyline_length(v: np.ndarray) -> float:
    return float(np.hypot(*np.diff(v, axis=0).T).sum())


# -- the route ----------------------------------------------------------------------------------
def test_empty_floor_is_the_straight_line():
    r = find_route((0.0, 0.0), (2.0, 1.0), [], **BODY)
    assert r.length_m == pytest.approx(math.hypot(2.0, 1.0), abs=1e-12)
    assert r.shortest_m == pytest.approx(r.length_m, abs=1e-12)
    assert r.sideways == (False,) and math.isinf(r.narrowest_m)


def test_far_obstacle_keeps_the_straight_line():
    r = find_route((0.0, 0.0), (0.0, 3.0), [shapely.Point(2.0, 1.5).buffer(0.2)], **BODY)
    assert len(r.vertices) == 2 and r.length_m == pytest.approx(3.0, abs=1e-12)


def test_walks_around_a_wall():
    wall = [shapely.box(-1.0, 1.0, 1.5, 1.15)]
    r = find_route((0.0, 0.0), (0.0, 2.5), wall, **BODY)
    assert r.length_m > 2.5 + 0.1
    assert not r.any_sideways
    # around the left end (the shorter way) at the wide inflation, frontally
    assert r.vertices[:, 0].min() < -1.0
    assert clear_of(r.vertices, wall, R_WIDE) >= -sagitta_m(R_WIDE) - 1e-9
    assert r.shortest_m <= r.length_m + 1e-12


@pytest.mark.parametrize("door", [1.0, 0.8])
def test_frontal_door(door):
    obs = room_with_door(door)
    r = find_route((0.3, 0.0), (-0.2, 2.5), obs, **BODY)
    assert not r.any_sideways
    assert clear_of(r.vertices, obs, R_WIDE) >= -sagitta_m(R_WIDE) - 1e-9
    # through the door, whose width is the narrowest passage on the way
    assert r.narrowest_m == pytest.approx(door, abs=0.02)
    assert r.length_m < 3.0


def test_sideways_door():
    obs = room_with_door(0.5)
    r = find_route((0.3, 0.0), (-0.2, 2.5), obs, **BODY)
    assert r.any_sideways
    assert clear_of(r.vertices, obs, R_THIN) >= -sagitta_m(R_THIN) - 1e-9
    # the sideways parts are the ones in the doorway, within the wide inflation
    seg_mid = 0.5 * (r.vertices[1:] + r.vertices[:-1])
    for m, side in zip(seg_mid, r.sideways, strict=True):
        if side:
            assert min(shapely.Point(*m).distance(o) for o in obs) < R_WIDE
            assert abs(m[1] - 1.075) < 0.5
    assert r.narrowest_m == pytest.approx(0.5, abs=0.02)


def test_impossible_door_names_the_gap_and_the_width_needed():
    with pytest.raises(InfeasibleError) as e:
        find_route((0.3, 0.0), (-0.2, 2.5), room_with_door(0.3), **BODY)
    msg = str(e.value)
    assert "0.300 m" in msg and f"{2 * R_THIN:.3f} m" in msg
    assert "\n" not in msg
    # the gap it names is the door: obstacles 4 and 5 near the door's centre
    assert "obstacles 4 and 5" in msg and "near (0.00, 1.1" in msg


def test_enclosed_goal():
    box = [shapely.box(1, 1, 3, 1.1), shapely.box(1, 2.9, 3, 3), shapely.box(1, 1, 1.1, 3), shapely.box(2.9, 1, 3, 3)]
    with pytest.raises(InfeasibleError, match="the goal is enclosed"):
        find_route((0.0, 0.0), (2.0, 2.0), box, **BODY)
    with pytest.raises(InfeasibleError, match="the start is enclosed"):
        find_route((2.0, 2.0), (0.0, 0.0), box, **BODY)


def test_start_too_near_an_obstacle_is_an_input_error():
    with pytest.raises(InputError, match=r"start body centre .* obstacle 0"):
        find_route((0.0, 0.0), (0.0, 3.0), [shapely.Point(0.25, 0.0).buffer(0.1)], **BODY)
    with pytest.raises(InputError, match="body_depth_m"):
        find_route((0.0, 0.0), (0.0, 3.0), [], body_width_m=0.3, body_depth_m=0.4, clearance_m=0.01)


def test_time_limit_ends_the_search():
    with pytest.raises(InfeasibleError, match="timed out"):
        find_route((0.3, 0.0), (-0.2, 2.5), room_with_door(0.8), **BODY, time_limit_s=1e-9)


def test_discs_inflate_to_inscribed_polygons():
    """A buffered point and a point of the same reach inflate alike, inside the exact disc."""
    a = inflate([shapely.Point(0.0, 0.0).buffer(0.1, quad_segs=16)], 0.2)
    b = inflate([shapely.Point(0.0, 0.0)], 0.2 + 0.1 * math.cos(math.pi / 64))
    assert a.symmetric_difference(b).area < 1e-9
    assert shapely.Point(0, 0).buffer(0.3, quad_segs=64).contains(a)
    assert ObstacleSet([shapely.box(0, 0, 1, 1)]).others.size == 1


def grid_length(obstacles, a, b, radius, h=0.1, half=3.2):
    """Length of the shortest 8-connected grid path whose every point keeps ``radius`` from the
    obstacles (cells kept ``radius + h`` clear), with straight ends to ``a`` and ``b``."""
    xs = np.arange(-half, half + 1e-9, h)
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    pts = shapely.points(X.ravel(), Y.ravel())
    union = shapely.union_all(obstacles)
    ok = (shapely.distance(pts, union) >= radius + h).reshape(X.shape)
    n = X.size
    idx = np.arange(n).reshape(X.shape)
    rows, cols, w = [], [], []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
        i0 = slice(max(0, -di), X.shape[0] - max(0, di))
        j0 = slice(max(0, -dj), X.shape[1] - max(0, dj))
        i1 = slice(max(0, di), X.shape[0] - max(0, -di))
        j1 = slice(max(0, dj), X.shape[1] - max(0, -dj))
        m = ok[i0, j0] & ok[i1, j1]
        rows.append(idx[i0, j0][m])
        cols.append(idx[i1, j1][m])
        w.append(np.full(m.sum(), h * math.hypot(di, dj)))
    # ends: straight, clear segments to the cells within 3 h
    extra_r, extra_c, extra_w = [], [], []
    for e, p in ((n, a), (n + 1, b)):
        near = np.nonzero(ok.ravel() & (np.hypot(X.ravel() - p[0], Y.ravel() - p[1]) < 3 * h))[0]
        for c in near:
            seg = shapely.LineString([p, (X.ravel()[c], Y.ravel()[c])])
            if seg.distance(union) >= radius:
                extra_r.append(e)
                extra_c.append(c)
                extra_w.append(seg.length)
    r = np.concatenate([*rows, extra_r]).astype(int)
    c = np.concatenate([*cols, extra_c]).astype(int)
    ww = np.concatenate([*w, extra_w])
    G = coo_matrix((ww, (r, c)), shape=(n + 2, n + 2)).tocsr()
    dist = dijkstra(G, directed=False, indices=n)
    return float(dist[n + 1])


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    count=st.integers(1, 20),
)
def test_random_disc_fields(seed, count):
    rng = np.random.default_rng(seed)
    a, b = np.array([-2.0, -2.0]), np.array([2.0, 2.0])
    c = rng.uniform(-2.8, 2.8, (count, 2))
    rad = rng.uniform(0.05, 0.35, count)
    keep = (np.hypot(*(c - a).T) > rad + R_THIN + 0.05) & (np.hypot(*(c - b).T) > rad + R_THIN + 0.05)
    obs = [shapely.Point(*p).buffer(r) for p, r in zip(c[keep], rad[keep], strict=True)]
    try:
        r = find_route(a, b, obs, **BODY)
    except InfeasibleError:
        # no route is a proof: no grid path of the thin clearance either
        if obs:
            assert math.isinf(grid_length(obs, a, b, R_THIN))
        return
    straight = float(np.hypot(*(b - a)))
    assert r.shortest_m >= straight - 1e-9 and r.length_m >= r.shortest_m - 1e-9
    assert np.allclose(r.vertices[0], a) and np.allclose(r.vertices[-1], b)
    assert r.length_m == pytest.approx(polyline_length(r.vertices), abs=1e-9)
    assert len(r.sideways) == len(r.vertices) - 1
    if obs:
        # within the chords' sagitta, and the discs' own polygons' (64-gons) against their circles
        tol = 0.35 * (1 - math.cos(math.pi / 64)) + 1e-9
        assert clear_of(r.vertices, obs, R_THIN) >= -sagitta_m(R_THIN + 0.35) - tol
        # no shorter way: every grid path clear of the thin inflation is at least as long
        assert r.shortest_m <= grid_length(obs, a, b, R_THIN) + 1e-9
        # frontal parts keep the wide clearance
        for p, q, side in zip(r.vertices[:-1], r.vertices[1:], r.sideways, strict=True):
            if not side:
                assert clear_of(np.array([p, q]), obs, R_WIDE) >= -sagitta_m(R_WIDE + 0.35) - tol


# -- the k lower bound --------------------------------------------------------------------------
def test_chord_max_against_a_grid():
    rng = np.random.default_rng(3)
    for _ in range(20):
        lo, hi = sorted(rng.uniform(0.1, 0.4, 2))
        u = rng.uniform(0.1, math.pi)
        a = np.linspace(lo, hi, 41)[:, None, None]
        bb = np.linspace(lo, hi, 41)[None, :, None]
        w = np.linspace(-u, u, 81)[None, None, :]
        brute = np.sqrt(a * a + bb * bb - 2 * a * bb * np.cos(w)).max()
        assert chord_max_m(lo, hi, lo, hi, u) >= brute - 1e-12
        assert chord_max_m(lo, hi, lo, hi, u) == pytest.approx(brute, abs=1e-9)


def test_midpoint_step_never_exceeded():
    """Random inputs within the bounds (and, for the first SoW, the landing sector) never move the
    stance midpoint by more than the bound."""
    rng = np.random.default_rng(7)
    d = midpoint_step_max_m(HRP2)
    worst, worst_first = 0.0, 0.0
    prob = Problem(robot=HRP2, start=np.array([0.0, 0.0, 0.0, 0.19, 0.19]), goal=np.zeros(3), k=3)
    m = prob.n_p + prob.n_lam
    for _ in range(4000):
        l1 = rng.uniform(HRP2.l_min_m, HRP2.l_max_m)
        z = rng.uniform(prob.lb, prob.ub)
        if rng.random() < 0.5:  # the extremes, where the bound is reached
            z[:m] = np.where(rng.random(m) < 0.5, prob.lb[:m], prob.ub[:m])
        p, lam, _ = prob.unpack(z)
        F = Chain(np.array([0.0, 0.0, rng.uniform(-3, 3), l1]), p, lam).feet
        mid = 0.5 * (F[0::2] + F[1::2])
        step = np.hypot(*np.diff(mid, axis=0).T)
        worst = max(worst, float(step[1:].max()))
        assert np.all(step[1:] <= d + 1e-12)
        if np.all(prob.A_lin @ z <= prob.b_lin + 1e-12):
            d1 = midpoint_step_max_m(HRP2, first=True, l1_start_m=l1)
            worst_first = max(worst_first, float(step[0] / d1))
            assert step[0] <= d1 + 1e-12
    assert worst > 0.99 * d  # the bound is reached, not just held


def body_hulls(plan) -> list[shapely.Polygon]:
    """Body rectangles of every stance of ``plan`` and the hulls of consecutive ones."""
    fs = plan.footsteps
    rects = []
    for t in range(len(fs) // 2):
        a, b = fs[2 * t], fs[2 * t + 1]
        c = ((a.x + b.x) / 2, (a.y + b.y) / 2)
        yaw = math.atan2(math.sin(a.yaw) + math.sin(b.yaw), math.cos(a.yaw) + math.cos(b.yaw))
        box = shapely.box(-D / 2, -W / 2, D / 2, W / 2)
        rects.append(shapely.affinity.translate(shapely.affinity.rotate(box, yaw, use_radians=True), *c))
    return rects + [r1.union(r2).convex_hull for r1, r2 in itertools.pairwise(rects)]


def test_bound_below_the_plans_k():
    """On empty floors, and with random discs placed clear of the plan's body (so the plan keeps
    the body's clearance), the route's bound never exceeds the k of the plan found."""
    rng = np.random.default_rng(11)
    start = np.array([0.0, 0.0, 0.0, 0.19, 0.19])
    tight = 0
    for _ in range(10):
        r = rng.uniform(0.5, 3.5)
        ang = rng.uniform(-math.pi, math.pi)
        goal = (r * math.cos(ang), r * math.sin(ang), rng.uniform(-math.pi, math.pi))
        plan = pivotgait.plan(goal, threads=1)
        g = np.array([goal[0], goal[1], plan.states[-1, 2]])
        k0 = route_k_lower_bound(start, g, [], robot=HRP2, **BODY)
        assert k0 <= plan.sow
        # the combination with the heading-aware bounds, as the planner takes it
        _, k_simple = k_bounds(start, g, HRP2, final_stance="parallel", l_goal_m=0.23)
        k_cert = certified_lower_bound(start, g, HRP2, final_stance="parallel", k_lb=max(k_simple, k0), k_cap=40)
        assert max(k_cert, k0) <= plan.sow
        tight += k0 == plan.sow
        body = shapely.union_all(body_hulls(plan))
        discs = [shapely.Point(*p).buffer(q) for p, q in zip(rng.uniform(-4, 4, (60, 2)), rng.uniform(0.05, 0.4, 60), strict=True)]
        scene = [o for o in discs if o.distance(body) >= C]
        k1 = route_k_lower_bound(start, g, scene, robot=HRP2, **BODY)
        assert k0 <= k1 <= plan.sow
    assert tight >= 1


def test_bound_grows_behind_a_wall_and_proves_enclosure():
    start = np.array([0.0, 0.0, 0.0, 0.19, 0.19])
    goal = np.array([0.0, 3.0, 0.0])
    k_free = route_k_lower_bound(start, goal, [], robot=HRP2, **BODY)
    wall = [shapely.box(-1.5, 1.4, 1.5, 1.6)]
    k_wall = route_k_lower_bound(start, goal, wall, robot=HRP2, **BODY)
    assert k_wall > k_free
    box = [shapely.box(-1, 2, 1, 2.1), shapely.box(-1, 3.9, 1, 4), shapely.box(-1, 2, -0.9, 4), shapely.box(0.9, 2, 1, 4)]
    with pytest.raises(InfeasibleError, match="no way"):
        route_k_lower_bound(start, goal, box, robot=HRP2, **BODY)


# -- the guess along the route --------------------------------------------------------------------
@pytest.mark.parametrize("shape", ["straight", "L"])
def test_guess_follows_the_route(shape):
    if shape == "straight":
        walls = [shapely.box(-0.55, -0.5, -0.45, 4.0), shapely.box(0.45, -0.5, 0.55, 4.0)]
        start, goal = np.array([-0.095, 0.0, 0.0, 0.19, 0.19]), np.array([-0.115, 3.2, 0.0])
    else:
        walls = [shapely.box(-0.55, -0.5, -0.45, 3.45), shapely.box(0.45, -0.5, 0.55, 2.55),
                 shapely.box(-0.55, 3.45, 3.0, 3.55), shapely.box(0.45, 2.45, 3.0, 2.55)]  # fmt: skip
        start, goal = np.array([-0.095, 0.0, 0.0, 0.19, 0.19]), np.array([2.5, 3.115, -math.pi / 2])
    l_d = 0.23
    c0 = start[:2] + np.array([0.095, 0.0])
    cd = goal[:2] + 0.5 * l_d * np.array([math.cos(goal[2]), math.sin(goal[2])])
    route = find_route(c0, cd, walls, **BODY)
    assert not route.any_sideways
    k = route_k_lower_bound(start, goal, walls, robot=HRP2, **BODY) + 2
    prob = Problem(robot=HRP2, start=start, goal=goal, k=k)
    z = route_guess(prob, route)
    assert np.all(z >= prob.lb - 1e-12) and np.all(z <= prob.ub + 1e-12)
    F = prob.chain(z).feet
    line = shapely.LineString(route.vertices)
    mid = 0.5 * (F[0::2] + F[1::2])
    assert max(line.distance(shapely.Point(*m)) for m in mid) < 0.15
    assert max(line.distance(shapely.Point(*f)) for f in F) < HRP2.l_max_m / 2 + 0.15
    assert np.hypot(*(F[-2] - goal[:2])) < 0.15
    # the stances advance along the route, roughly evenly
    s = np.array([line.project(shapely.Point(*m)) for m in mid])
    assert np.all(np.diff(s) > -0.05)


def test_guess_turns_the_body_sideways_in_a_narrow_door():
    obs = room_with_door(0.5)
    start, goal = np.array([0.205, 0.0, 0.0, 0.19, 0.19]), np.array([-0.315, 2.5, 0.0])
    route = find_route(start[:2] + np.array([0.095, 0]), goal[:2] + np.array([0.115, 0]), obs, **BODY)
    assert route.any_sideways
    prob = Problem(robot=HRP2, start=start, goal=goal, k=24)

    centres, sig = route_stances(prob, route)
    in_door = np.abs(centres[:, 1] - 1.075) < 0.1
    assert in_door.any()
    # in the doorway the segment (the body's width) runs along the way (+y), not across it
    assert np.all(np.abs(np.cos(sig[in_door])) < 0.5)
    z = route_guess(prob, route)
    assert np.all(z >= prob.lb - 1e-12) and np.all(z <= prob.ub + 1e-12)


@settings(max_examples=60, deadline=None)
@given(
    sig=st.lists(st.floats(-4.0, 4.0), min_size=2, max_size=16),
    seed=st.integers(0, 2**16),
    rate=st.floats(0.1, 1.5),
)
def test_limit_turns_keeps_the_fixed_stances_and_the_rate(sig, seed, rate):
    """The kept stances (first, last, fixed) keep their angle; between two kept ones whose angles
    the rate can join, no two consecutive stances differ by more than the rate."""
    a = np.array(sig)
    fixed = np.random.default_rng(seed).random(len(a)) < 0.3
    out = a.copy()
    limit_turns(out, fixed, rate)
    keep = fixed.copy()
    keep[0] = keep[-1] = True
    assert np.array_equal(out[keep], a[keep])
    for i, j in itertools.pairwise(np.nonzero(keep)[0]):
        if abs(a[j] - a[i]) <= rate * (j - i):
            assert np.all(np.abs(np.diff(out[i : j + 1])) <= rate + 1e-9)


def test_guess_spreads_the_turns_around_a_sideways_door():
    """Around the sideways stretch of a 0.5 m door the guessed stances turn at most what the feet
    can turn per SoW, and the sideways stances keep the segment along the way."""
    obs = room_with_door(0.5)
    start, goal = np.array([0.205, 0.0, 0.0, 0.19, 0.19]), np.array([-0.315, 2.5, 0.0])
    route = find_route(start[:2] + np.array([0.095, 0]), goal[:2] + np.array([0.115, 0]), obs, **BODY)
    prob = Problem(robot=HRP2, start=start, goal=goal, k=16)
    _, sig = route_stances(prob, route)
    assert np.all(np.abs(np.diff(sig)) <= HRP2.yaw_turn_per_swing_rad + 1e-9)
