"""Rough initial input series (Fig. 4: "first defines a rough trajectory").

The stance (the midpoint of the segment and its angle) is interpolated from the
start to the goal; footstep ``m`` of stance ``t = m // 2`` is put at
``centre(t/k) -+ l/2 (cos sigma, sin sigma)`` (left -, right +). The chain
variables follow from the footsteps by geometry and are clipped into the
bounds. Three shapes are offered: ``"line"`` interpolates the heading linearly
along the straight line; ``"turn"`` turns toward the goal first, walks, and
turns to the final heading (the way a person walks to a far goal);
``"stride"`` is ``"turn"`` with a walk the chain can actually make in that
many SoW (long strides, see :func:`_stride`).

Why ``"stride"``: with the stance feet ``l_d`` apart and square to the walking
direction, a stance-to-stance advance ``s`` needs swings of ``sqrt(s^2 +
l_d^2)``, more than ``l_max`` once ``s > 0.14 m`` for HRP-2, so at the fewest
SoW the clipped ``"line"`` and ``"turn"`` guesses fall far short of the goal
and the SQP starts with long Newton jumps. A straight walk with pivots ``u``
and lengths ``L`` advances ``2 L sin(u/2)`` per SoW at ``u/2`` from the
facing direction (toward the swing side), so ``"stride"`` picks ``u`` from the
distance and tilts the walking heading by ``u/2``: its swings are ``L`` long.

Along a route among obstacles (:func:`route_guess`, the rough trajectory on a curve), the
stance midpoints are spaced evenly along the route in *effort*: a metre passed sideways counts
``sideways_weight`` metres, since a pivoting segment moves much less per SoW sideways (at most
``l_max - l_min``) than forward. Each stance faces along the route (segment angle = tangent -
pi/2) or, on a sideways part, turns its segment along the route (the body's width along the
way, its depth across the gap), on the branch nearest the previous stance; around a sideways
part the turns are spread to what the feet can turn per SoW (:func:`limit_turns`).

From those target stances the footsteps follow (:func:`initial_guess`
with ``shape="path"``), but the chain is open: clipping one length or pivot into its bounds
shifts every later footstep. So the guess is then fitted to the target footsteps by a
projected Levenberg-Marquardt on the chain's closed-form Jacobians
(:class:`pivotgait.model.segment.Chain`), inside the bounds: the shortfall is spread over the
chain instead of piling up at the goal.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numpy.typing import NDArray

from ..geometry.route import Route
from ..model.footsteps import wrap_angle
from ..model.robot import Robot
from .problem import Problem

FloatArray = NDArray[np.float64]

__all__ = [
    "GOAL_WEIGHT",
    "initial_guess",
    "limit_turns",
    "route_guess",
    "route_stances",
    "sideways_weight",
    "stance_length",
    "stance_path",
]


def _unit_steps(count: int) -> FloatArray:
    """``np.linspace(0, 1, count)``, the same numbers, without its overhead (a plan makes
    several guesses a k; the planner's time per start matters)."""
    s = np.arange(count, dtype=float)
    if count > 1:
        s *= 1.0 / (count - 1)
        s[-1] = 1.0
    return s


def stance_length(prob: Problem, shape: str) -> float:
    """Distance between the two feet of every guessed stance [m]: ``l_d``, longer for ``"stride"``."""
    if shape == "stride":
        return 0.5 * (prob.l_desired + prob.robot.l_max_m)
    return prob.l_desired


def _stride(prob: Problem, walk_sow: float, distance_m: float, length_m: float) -> float:
    """Pivot ``u`` of a straight walk of ``walk_sow`` SoW over ``distance_m`` with lengths ``length_m`` [rad].

    Each SoW of a walk with pivots ``uA = uB = u`` moves the stance by the chord
    ``2 L sin(u/2)``; ``u`` is capped by the pivot bound.
    """
    chord = distance_m / max(walk_sow, 1e-9)
    u = 2.0 * math.asin(min(1.0, chord / (2.0 * length_m)))
    return min(u, prob.robot.pivot_max_rad)


def _stances(prob: Problem, shape: str, backward: bool) -> tuple[FloatArray, FloatArray]:
    k = prob.k
    x0, y0, th0, l10, _ = prob.start
    xd, yd, thd = prob.goal
    l_goal = stance_length(prob, shape)
    c0 = np.array([x0 + 0.5 * l10 * math.cos(th0), y0 + 0.5 * l10 * math.sin(th0)])
    cd = np.array([xd + 0.5 * l_goal * math.cos(thd), yd + 0.5 * l_goal * math.sin(thd)])
    if shape == "line" or k < 3:
        s = _unit_steps(k + 1)
        centres = c0[None, :] + s[:, None] * (cd - c0)[None, :]
        sig = th0 + s * (thd - th0)
        return centres, sig
    # "turn": face the goal direction (segment angle = bearing - pi/2), walk, turn back
    dvec = cd - c0
    bearing = math.atan2(dvec[1], dvec[0])
    t1 = max(1, round(k * 0.3))
    t2 = max(t1 + 1, k - max(1, round(k * 0.3)))
    tilt = 0.0
    if shape == "stride":
        # walk as long as possible, turn to the final heading in the last SoW; the walk
        # of pivot u heads u/2 off the facing direction (backward: the other way)
        t2 = max(t1 + 1, k - 1)
        walk_sow = (t2 + (k - t2) / 2) - t1 / 2
        tilt = 0.5 * _stride(prob, walk_sow, float(np.linalg.norm(dvec)), l_goal)
    mid = bearing - math.pi / 2 + (math.pi - tilt if backward else tilt)
    mid = th0 + wrap_angle(mid - th0)
    if prob.turn == "cw" and mid > th0:
        mid -= 2 * math.pi
    if prob.turn == "ccw" and mid < th0:
        mid += 2 * math.pi
    # per stance t (a few of them: plain floats, the same arithmetic as numpy's, less overhead)
    span, walk = max(1, k - t2), max(1e-9, (t2 + (k - t2) / 2) - t1 / 2)
    sig_t = [
        th0 + (mid - th0) * t / t1 if t <= t1 else (mid if t <= t2 else mid + (thd - mid) * (t - t2) / span)
        for t in map(float, range(k + 1))
    ]
    f = np.array([min(max((t - t1 / 2) / walk, 0.0), 1.0) for t in map(float, range(k + 1))])
    centres = c0[None, :] + f[:, None] * dvec[None, :]
    return centres, np.array(sig_t)


def _resample(prob: Problem, path: tuple[FloatArray, FloatArray]) -> tuple[FloatArray, FloatArray]:
    """Stances of an earlier attempt resampled to ``k + 1`` stances, ending at the goal."""
    centres_in, sig_in = path
    k = prob.k
    s_in = _unit_steps(centres_in.shape[0])
    s = _unit_steps(k + 1)
    centres = np.empty((k + 1, 2))
    centres[:, 0] = np.interp(s, s_in, centres_in[:, 0])
    centres[:, 1] = np.interp(s, s_in, centres_in[:, 1])
    sig = np.interp(s, s_in, sig_in)
    return centres, sig


def stance_path(prob: Problem, z: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Segment centres and angles of every stance of ``z`` (for warm starts at another k)."""
    ch = prob.chain(z)
    F = ch.feet
    centres = 0.5 * (F[0::2] + F[1::2])
    return centres, ch.sigma[0::2].copy()


def initial_guess(
    prob: Problem,
    *,
    shape: str = "line",
    backward: bool = False,
    path: tuple[FloatArray, FloatArray] | None = None,
) -> FloatArray:
    """A rough decision vector ``z`` for ``prob`` (not necessarily feasible).

    Args:
        prob: the problem (its ``goal[2]`` sets the heading branch).
        shape: ``"line"``, ``"turn"``, ``"stride"`` or ``"path"`` (resample ``path``).
        backward: for ``"turn"`` and ``"stride"``: face away from the goal and walk backwards.
        path: stance centres and angles of an earlier attempt (:func:`stance_path`),
            for ``shape="path"``: the warm start of k + 1 from the closest try at k.
    """
    k = prob.k
    if shape == "path" and path is not None:
        centres, sig = _resample(prob, path)
    else:
        centres, sig = _stances(prob, shape, backward)
    x0, y0, th0, l10, _ = prob.start
    l_mid = stance_length(prob, shape)
    feet = np.empty((2 * k + 2, 2))
    feet[0] = (x0, y0)
    feet[1] = (x0 + l10 * math.cos(th0), y0 + l10 * math.sin(th0))
    half = np.empty((k, 2))
    half[:, 0] = np.cos(sig[1:])
    half[:, 1] = np.sin(sig[1:])
    half *= 0.5 * l_mid
    feet[2::2] = centres[1:] - half
    feet[3::2] = centres[1:] + half
    feet[2 * k] = prob.goal[:2]
    # segment angles (left -> right) and lengths from the footsteps
    vec = feet[1:] - feet[:-1]
    vec[1::2] *= -1.0
    lam_all = np.hypot(vec[:, 0], vec[:, 1])
    ang = np.arctan2(vec[:, 1], vec[:, 0])
    # sigma_j = sigma_{j-1} + wrap(ang_j - sigma_{j-1}) from sigma_0 = theta_0: the
    # wrapped increments of the angle sequence, summed
    ang[0] = th0
    w = math.pi - np.remainder(math.pi - (ang[1:] - ang[:-1]), 2.0 * math.pi)  # wrapped into (-pi, pi]
    w[::2] *= -1.0  # the chain's sign pattern: the even entries negated
    z = np.zeros(prob.n)
    z[: prob.n_p] = w
    z[prob.n_p : prob.n_p + prob.n_lam] = lam_all[1:]
    return np.minimum(np.maximum(z, prob.lb), prob.ub)


GOAL_WEIGHT = 5.0
"""Weight of the final left foot's and heading's residuals against the other footsteps'."""


def sideways_weight(robot: Robot) -> float:
    """Metres of forward walking worth one metre sideways: the largest straight-walk advance
    per SoW (``2 l_max sin(u_max/2)``) over the sideways one (``l_max - l_min``) [-]."""
    side = max(robot.l_max_m - robot.l_min_m, 1e-3)
    return max(1.0, 2.0 * robot.step_lx_m / side)


def route_stances(
    prob: Problem, route: Route, *, weight: float | None = None
) -> tuple[FloatArray, FloatArray]:
    """Target stance midpoints (k + 1, 2) [m] and segment angles (k + 1,) [rad] along ``route``.

    Stance 0 is the start, stance k the goal (at the desired length); the ones between sit at
    even steps of effort along the route (``weight`` = :func:`sideways_weight` by default).
    """
    k = prob.k
    w = sideways_weight(prob.robot) if weight is None else float(weight)
    x0, y0, th0, l10, _ = prob.start
    xd, yd, thd = prob.goal
    l_goal = prob.l_desired
    c0 = np.array([x0 + 0.5 * l10 * math.cos(th0), y0 + 0.5 * l10 * math.sin(th0)])
    cd = np.array([xd + 0.5 * l_goal * math.cos(thd), yd + 0.5 * l_goal * math.sin(thd)])
    V = np.asarray(route.vertices, dtype=float).copy()
    V[0], V[-1] = c0, cd
    seg = np.diff(V, axis=0)
    lens = np.hypot(seg[:, 0], seg[:, 1])
    side = np.asarray(route.sideways, dtype=bool)
    effort = lens * np.where(side, w, 1.0)
    cum_e = np.concatenate(([0.0], np.cumsum(effort)))
    cum_s = np.concatenate(([0.0], np.cumsum(lens)))
    e_t = np.arange(k + 1) * (cum_e[-1] / k)
    s_t = np.interp(e_t, cum_e, cum_s)
    centres, tangent, flags = _at(V, side, s_t)
    centres[0], centres[-1] = c0, cd
    # facing along the way: segment angle = walking direction - pi/2, the direction taken from
    # the previous target stance to the next (smooth at the route's corners)
    phi = np.empty(k + 1)
    for t in range(1, k):
        d = centres[t + 1] - centres[t - 1]
        phi[t] = math.atan2(d[1], d[0]) if np.hypot(*d) > 1e-9 else float(tangent[t])
    sig = np.empty(k + 1)
    sig[0] = th0
    for t in range(1, k):
        prev = float(sig[t - 1])
        if not flags[t]:
            sig[t] = prev + math.remainder(phi[t] - 0.5 * math.pi - prev, 2.0 * math.pi)
            continue
        # sideways: the segment along the way, on the side nearer the previous stance and the
        # heading the robot faces after the sideways stretch
        after = next((phi[u] - 0.5 * math.pi for u in range(t + 1, k) if not flags[u]), thd)
        near = [prev + math.remainder(o - prev, 2.0 * math.pi) for o in (phi[t], phi[t] - math.pi)]
        sig[t] = min(near, key=lambda a: abs(a - prev) + abs(math.remainder(a - after, 2.0 * math.pi)))
    sig[k] = thd
    if bool(flags[1:k].any()):
        limit_turns(sig, flags, prob.robot.yaw_turn_per_swing_rad)
    return centres, sig


def limit_turns(sig: FloatArray, fixed: NDArray[np.bool_], rate_rad: float) -> None:
    """Spread the turns of the stance angles ``sig`` (k + 1,) [rad] so that consecutive stances
    differ by at most ``rate_rad`` [rad] where they can, in place.

    The first and last stances and those where ``fixed`` is set (the sideways ones) keep their
    angle. Between two kept ones ``a < b`` whose angles the rate can join, the stances are taken
    in turn, each clipped into the range within ``rate_rad`` of the one before and within reach
    of both ``sig_a`` and ``sig_b`` at that rate (a range never empty, and at ``b - 1`` within
    the rate of ``sig_b``); where the rate cannot join them, the angles between are interpolated.

    Why: a sideways stretch turns the stance by a quarter turn where it begins and ends, and the
    stances face along the route up to the last one before it, so the guess turns it in one SoW.
    A foot's yaw changes by at most ``yaw_rel_max - yaw_rel_min`` over one of its swings
    (:attr:`~pivotgait.model.robot.Robot.yaw_turn_per_swing_rad`, pi/3 for HRP-2), so the stance
    turns at most that much a SoW: the guess now starts turning before the gap and ends after it.
    """
    k = len(sig) - 1
    keep = np.asarray(fixed, dtype=bool).copy()
    keep[0] = keep[k] = True
    for a, b in itertools.pairwise(np.nonzero(keep)[0].tolist()):
        sa, sb = float(sig[a]), float(sig[b])
        if abs(sb - sa) > rate_rad * (b - a):
            for t in range(a + 1, b):
                sig[t] = sa + (sb - sa) * (t - a) / (b - a)
            continue
        prev = sa
        for t in range(a + 1, b):
            lo = max(sa - rate_rad * (t - a), sb - rate_rad * (b - t), prev - rate_rad)
            hi = min(sa + rate_rad * (t - a), sb + rate_rad * (b - t), prev + rate_rad)
            prev = sig[t] = min(max(float(sig[t]), lo), hi)


def _at(
    V: FloatArray, side: NDArray[np.bool_], s: FloatArray
) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Points, tangent angles [rad] and sideways flags of the polyline ``V`` at arc lengths ``s``."""
    seg = np.diff(V, axis=0)
    lens = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.concatenate(([0.0], np.cumsum(lens)))
    i = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(lens) - 1)
    f = np.clip((s - cum[i]) / np.maximum(lens[i], 1e-300), 0.0, 1.0)
    return V[i] + f[:, None] * seg[i], np.arctan2(seg[i, 1], seg[i, 0]), side[i]


def _targets(prob: Problem, centres: FloatArray, sig: FloatArray) -> FloatArray:
    """Target footsteps ``F_2 .. F_{2k+1}`` (2k, 2) of the stances [m]."""
    k = prob.k
    half = 0.5 * prob.l_desired * np.column_stack((np.cos(sig[1:]), np.sin(sig[1:])))
    T = np.empty((2 * k, 2))
    T[0::2] = centres[1:] - half
    T[1::2] = centres[1:] + half
    T[2 * k - 2] = prob.goal[:2]
    T[2 * k - 1] = prob.goal[:2] + 2.0 * half[-1]
    return T


class _Fit:
    """Weighted residuals of the chain's footsteps against the targets ``T`` and of its final
    heading, and their Jacobian in ``(p, lam)``, for one problem: what does not change between
    the iterations of the fit (signs, weights, the footstep-after-pivot mask) is made once, so
    that an iteration takes a few array operations (a plan among obstacles fits a guess at every
    k it tries). The test keeps the direct form (the chain's footsteps and derivatives) and
    checks this one against it bit for bit.

    ``residual(z)`` returns the residuals and keeps the chain's footsteps, so that
    ``jacobian()`` after it needs no second pass of the chain.
    """

    __slots__ = ("J", "T", "dirs_buf", "feet", "head", "lam_full", "m", "mw", "n", "neg_s1", "prob", "s1",
                 "sigma", "sign", "th0", "wts2")  # fmt: skip

    def __init__(self, prob: Problem, T: FloatArray) -> None:
        self.prob, self.T = prob, T
        n = self.n = 2 * prob.k
        self.m = prob.n_p + prob.n_lam
        x0, y0, th0, l10 = (float(v) for v in np.asarray(prob.start, dtype=float)[:4])
        self.th0 = th0
        sign = np.ones(n + 1)
        sign[1::2] = -1.0
        self.sign, self.s1 = sign, sign[1:]
        self.neg_s1 = -self.s1
        self.lam_full = np.empty(n + 1)
        self.lam_full[0] = l10
        wts = np.ones(n)
        wts[n - 2] = GOAL_WEIGHT
        self.wts2 = wts[:, None]
        # footstep m = 2 .. n+1 against pivot / length i = 1 .. n: i < m, times the row weight
        mask = (np.arange(1, n + 1)[None, :] < np.arange(2, n + 2)[:, None]).astype(float)
        self.mw = mask * self.wts2
        self.head = GOAL_WEIGHT * prob.robot.l_max_m
        J = np.zeros((2 * n + 1, 2 * n))
        J[-1, :n] = self.head * self.s1
        self.J = J
        self.sigma = np.empty(n + 1)
        self.dirs_buf = np.empty((n + 1, 2))
        self.feet = np.empty((n + 2, 2))
        self.feet[0] = (x0, y0)

    def residual(self, z: FloatArray) -> FloatArray:
        """Weighted residuals of the footsteps and the final heading at ``z``."""
        n = self.n
        p, lam = z[:n], z[n : 2 * n]
        sigma = self.sigma
        sigma[0] = self.th0 + 0.0
        sigma[1:] = self.th0 + np.cumsum(self.s1 * p)
        self.lam_full[1:] = lam
        dirs = self.dirs_buf
        dirs[:, 0] = np.cos(sigma)
        dirs[:, 1] = np.sin(sigma)
        steps = (self.sign * self.lam_full)[:, None] * dirs
        self.feet[1:] = self.feet[0] + np.cumsum(steps, axis=0)
        r = np.empty(2 * n + 1)
        r[: 2 * n] = ((self.feet[2:] - self.T) * self.wts2).ravel()
        r[-1] = self.head * (sigma[-1] - self.prob.goal[2])
        return r

    def jacobian(self) -> FloatArray:
        """The residuals' Jacobian in ``(p, lam)`` at the ``z`` of the last :meth:`residual`."""
        n, F, J = self.n, self.feet, self.J
        dx = F[2:, 0][:, None] - F[1 : n + 1, 0][None, :]
        dy = F[2:, 1][:, None] - F[1 : n + 1, 1][None, :]
        J[0 : 2 * n : 2, :n] = (self.neg_s1 * dy) * self.mw
        J[1 : 2 * n : 2, :n] = (self.s1 * dx) * self.mw
        sd = self.s1[:, None] * self.dirs_buf[1:]
        J[0 : 2 * n : 2, n:] = self.mw * sd[None, :, 0]
        J[1 : 2 * n : 2, n:] = self.mw * sd[None, :, 1]
        return J.copy()


def route_guess(
    prob: Problem, route: Route, *, weight: float | None = None, iterations: int = 12
) -> FloatArray:
    """A decision vector ``z`` for ``prob`` whose stances follow ``route`` (within the bounds).

    Args:
        prob: the problem at its k (its goal heading sets the branch).
        route: the body centre's route (:func:`pivotgait.geometry.route.find_route`), from the
            start's stance midpoint to the goal's.
        weight: effort of a metre sideways in forward metres; None = :func:`sideways_weight`.
        iterations: Levenberg-Marquardt iterations of the fit to the target footsteps.
    """
    centres, sig = route_stances(prob, route, weight=weight)
    z = initial_guess(prob, shape="path", path=(centres, sig))
    fit = _Fit(prob, _targets(prob, centres, sig))
    m = fit.m
    lb, ub = prob.lb[:m], prob.ub[:m]
    r = fit.residual(z)
    J = fit.jacobian()
    cost = float(r @ r)
    mu = 1e-3
    for _ in range(iterations):
        g = J.T @ r
        x = z[:m]
        # variables held at a bound that the gradient pushes outward stay there
        free = ~(((x <= lb + 1e-12) & (g > 0)) | ((x >= ub - 1e-12) & (g < 0)))
        Jf = J[:, free]
        H = Jf.T @ Jf
        d = np.arange(H.shape[0])
        H[d, d] += mu * (1.0 + H[d, d])
        step = np.zeros(m)
        step[free] = np.linalg.solve(H, -g[free])
        z_new = z.copy()
        z_new[:m] = np.minimum(np.maximum(x + step, lb), ub)
        r_new = fit.residual(z_new)
        c_new = float(r_new @ r_new)
        if c_new < cost:
            z, cost, r = z_new, c_new, r_new
            J = fit.jacobian()
            mu = max(mu / 3.0, 1e-9)
            if cost < 1e-12:
                break
        else:
            mu *= 10.0
    return z
