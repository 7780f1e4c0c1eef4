"""Obstacle limits in the SQP: footprint corners kept beyond separating lines.

A plan among obstacles keeps three kinds of footprint clear of them (see
:mod:`pivotgait.geometry.scene` for the obstacles):

* ``sole``: each sole placed by a swing, against every obstacle (low ones block footholds);
* ``swing``: the convex hull of the swing sole at lift-off and at touch-down, against tall
  obstacles;
* ``body``: the convex hull of the body rectangles of two consecutive double-support stances
  (the body sweep between them), against tall obstacles.

Each footprint is the convex hull of a few corner points that are smooth functions of the
decision vector ``z``. A footprint keeps ``clearance_m`` from a convex obstacle piece exactly
when some line separates them with that gap: with a unit normal ``n`` pointing away from the
piece and the piece's support ``h(n) = max n.o`` over its points ``o``, every corner ``P_j``
satisfies ``n.P_j(z) - h(n) >= clearance_m``. For a fixed ``n`` these are smooth rows in ``z``
(:class:`~pivotgait.planning.separation.SeparationRows`, nonlinear rows after the sole
clearance ones, which the SQP linearises at every iteration, compiled in ``_kernels.c`` when it
is built). :func:`obstacle_rows` chooses the lines at the current ``z``: the normal from the
exact nearest points of footprint and piece (or, when they overlap, the axis of least overlap),
compiled as well (``_kernels.separation_rows``; the numpy code here is its reference).
:func:`solve_among` re-chooses them at each solution and solves again until the exact check
(shapely distances, circles as circles) passes. Only footprint-piece pairs within ``NEAR_M`` of
each other get rows, and only their corners within ``PRUNE_M`` of the line; the exact check
after each solve looks at every pair, and a pair that comes closer gets its rows in the next
round.

Without obstacles nothing of this runs: the empty-floor problems and plans are those of a
problem without rows.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray

from ..geometry.shapes import point_hulls
from . import problem as problem_module
from .problem import Problem, Solution
from .separation import SeparationRows

FloatArray = NDArray[np.float64]

__all__ = [
    "NEAR_M",
    "ConvexPiece",
    "Footprints",
    "Pieces",
    "clearances",
    "footprints",
    "obstacle_rows",
    "solve_among",
]

NEAR_M = 0.25
"""Footprint-piece pairs closer than this at the linearisation point get rows [m]."""

PRUNE_M = 0.2
"""A corner farther than this from a separating line gets no row [m]."""

MAX_ROUNDS = 8
"""Re-linearisations of :func:`solve_among` before it gives up on a start."""

STALL_ROUNDS = 3
"""Consecutive rounds of :func:`solve_among` whose solve ends ``"infeasible"`` without a gain of
``ROUND_GAIN`` on the best goal error of the start that end it (the lines, re-chosen, no longer
bring the goal closer). Rounds that end ``"stalled"`` do not count: near the goal they can still
go on to a plan (a start may stall round after round at goal errors of 1e-5, then plan)."""

ROUND_GAIN = 0.8
"""A goal error below this fraction of the best so far counts as a gain for ``STALL_ROUNDS``."""

KINDS = ("sole", "swing", "body")

COMPILED_ROWS = True
"""Choose the lines in the compiled kernels (``_kernels.separation_rows``, the same rows as the numpy
code below) when they are built and the problems evaluate their rows compiled
(:data:`~pivotgait.planning.problem.COMPILED_SEPARATION`)."""


@dataclass(frozen=True)
class ConvexPiece:
    """One convex piece of an obstacle: a convex polygon, or a circle.

    Attributes:
        obstacle: index of the obstacle in its scene (for messages).
        tall: it also blocks the swing sweep and the body.
        vertices: counter-clockwise vertices, shape (m, 2) [m], or None for a circle.
        centre: circle centre (2,) [m], or None for a polygon.
        radius_m: circle radius [m].
    """

    obstacle: int
    tall: bool
    vertices: FloatArray | None = None
    centre: FloatArray | None = None
    radius_m: float = 0.0

    @property
    def geometry(self) -> shapely.Geometry:
        """The polygon, or the circle's centre point (distances subtract the radius)."""
        if self.vertices is not None:
            return shapely.Polygon(self.vertices)
        assert self.centre is not None
        return shapely.Point(self.centre)

    def support(self, n: FloatArray) -> float:
        """``max n.o`` over the piece's points, for a unit normal ``n``."""
        if self.vertices is not None:
            return float((self.vertices @ n).max())
        assert self.centre is not None
        return float(self.centre @ n) + self.radius_m

    def bounding_circle(self) -> tuple[FloatArray, float]:
        if self.vertices is not None:
            c = self.vertices.mean(axis=0)
            return c, float(np.hypot(*(self.vertices - c).T).max())
        assert self.centre is not None
        return self.centre, self.radius_m

    def distance(self, geom: shapely.Geometry) -> float:
        """Exact distance from ``geom`` [m] (0 or less when they overlap; circles exact)."""
        d = float(shapely.distance(geom, self.geometry))
        return d - self.radius_m if self.vertices is None else d


@dataclass(frozen=True)
class Footprints:
    """Corner points of every footprint of one kind, and their derivatives.

    Attributes:
        kind: ``"sole"``, ``"swing"`` or ``"body"``.
        index: the footstep each footprint belongs to (the swing that places it), shape (S,).
        points: corners, shape (S, q, 2) [m].
        jac: ``d points / d z``, shape (S, q, 2, n).
        foot_a, foot_b, weight_a, offset: each corner as a rectangle's corner, shape (S, q)
            and (S, q, 2) (see :class:`~pivotgait.planning.separation.SeparationRows`).
    """

    kind: str
    index: NDArray[np.int64]
    points: FloatArray
    jac: FloatArray
    foot_a: NDArray[np.int64]
    foot_b: NDArray[np.int64]
    weight_a: FloatArray
    offset: FloatArray

    def hull(self, s: int) -> shapely.Geometry:
        return shapely.MultiPoint(self.points[s]).convex_hull


def _offsets(half: tuple[float, float]) -> FloatArray:
    a, w = half
    return np.array([[a, w], [-a, w], [-a, -w], [a, -w]])


def _rect_corners(
    centre: FloatArray,
    heading: FloatArray,
    dcentre: FloatArray,
    dheading: FloatArray,
    half: tuple[float, float],
) -> tuple[FloatArray, FloatArray]:
    """Corners (N, 4, 2) of rectangles with half sizes ``half`` (along, across the heading),
    and their derivatives (N, 4, 2, n) from those of the centres (N, 2, n) and headings (N, n)."""
    off = _offsets(half)
    c, s = np.cos(heading)[:, None], np.sin(heading)[:, None]
    rx = c * off[None, :, 0] - s * off[None, :, 1]
    ry = s * off[None, :, 0] + c * off[None, :, 1]
    pts = centre[:, None, :] + np.stack((rx, ry), axis=-1)
    drot = np.stack((-ry, rx), axis=-1)  # d(R o)/d heading
    jac = dcentre[:, None, :, :] + drot[:, :, :, None] * dheading[:, None, None, :]
    return pts, jac


def footprints(prob: Problem, z: FloatArray, *, body_width_m: float, body_depth_m: float) -> list[Footprints]:
    """The sole, swing-sweep and body-sweep footprints of ``z``, with derivatives."""
    ch = prob.chain(z)
    F = ch.feet
    yaw = prob.yaws(z)
    n_feet, n = prob.n_feet, prob.n
    dF = np.zeros((n_feet, 2, n))
    dF[:, :, : prob.n_p] = ch.dfoot_dp_all()
    dF[:, :, prob.n_p : prob.n_p + prob.n_lam] = ch.dfoot_dlam_all()
    r = prob.robot
    sole_half = (r.sole_length_m / 2, r.sole_width_m / 2)
    body_half = (body_depth_m / 2, body_width_m / 2)
    sole, dsole = _rect_corners(F, yaw, dF, prob.Ly, sole_half)
    mids = 0.5 * (F[:-1] + F[1:])
    dmids = 0.5 * (dF[:-1] + dF[1:])
    psi = 0.5 * (yaw[:-1] + yaw[1:])
    dpsi = 0.5 * (prob.Ly[:-1] + prob.Ly[1:])
    body, dbody = _rect_corners(mids, psi, dmids, dpsi, body_half)
    m = np.arange(2, n_feet)
    S = m.size
    so, bo = _offsets(sole_half), _offsets(body_half)

    def desc(a: NDArray[np.int64], b: NDArray[np.int64], w: float, off: FloatArray) -> tuple[FloatArray, ...]:
        q = off.shape[0]
        return (np.repeat(a[:, None], q, 1), np.repeat(b[:, None], q, 1), np.full((S, q), w),
                np.broadcast_to(off, (S, q, 2)))  # fmt: skip

    def join(
        *parts: tuple[FloatArray, ...],
    ) -> tuple[NDArray[np.int64], NDArray[np.int64], FloatArray, FloatArray]:
        fa, fb, wa, off = (np.concatenate([p[i] for p in parts], axis=1) for i in range(4))
        return fa.astype(np.int64), fb.astype(np.int64), wa, off

    # body[i] is the stance of feet (i, i + 1); the swing placing foot m moves the body from
    # stance (m - 2, m - 1) to stance (m - 1, m)
    return [
        Footprints("sole", m, sole[2:], dsole[2:], *join(desc(m, m, 1.0, so))),
        Footprints(
            "swing",
            m,
            np.concatenate((sole[:-2], sole[2:]), axis=1),
            np.concatenate((dsole[:-2], dsole[2:]), axis=1),
            *join(desc(m - 2, m - 2, 1.0, so), desc(m, m, 1.0, so)),
        ),
        Footprints(
            "body",
            m,
            np.concatenate((body[:-1], body[1:]), axis=1),
            np.concatenate((dbody[:-1], dbody[1:]), axis=1),
            *join(desc(m - 2, m - 1, 0.5, bo), desc(m - 1, m, 0.5, bo)),
        ),
    ]  # fmt: skip


def _applies(kind: str, piece: ConvexPiece) -> bool:
    return kind == "sole" or piece.tall


class _Pieces:
    """The pieces as arrays: shapely geometries, radii, padded vertices, bounding circles (made
    once for the rounds of :func:`solve_among`)."""

    def __init__(self, pieces: Sequence[ConvexPiece]) -> None:
        self.pieces = list(pieces)
        self.geoms = np.array([p.geometry for p in pieces], dtype=object)
        self.radius = np.array([p.radius_m for p in pieces])
        self.circle = np.array([p.vertices is None for p in pieces])
        self.tall = np.array([p.tall for p in pieces])
        m = max([len(p.vertices) for p in pieces if p.vertices is not None], default=1)
        V = np.zeros((len(pieces), m, 2))
        for i, p in enumerate(pieces):
            if p.vertices is not None:
                V[i, : len(p.vertices)] = p.vertices
                V[i, len(p.vertices) :] = p.vertices[0]
            else:
                assert p.centre is not None
                V[i] = p.centre
        self.vertices = V
        bc = [p.bounding_circle() for p in pieces]
        self.centre = np.array([c for c, _ in bc]).reshape(-1, 2)
        self.extent = np.array([r for _, r in bc])
        self.tall_f = self.tall.astype(np.float64)  # what the kernels read

    def __len__(self) -> int:
        return len(self.pieces)

    def support(self, j: NDArray[np.int64], n: FloatArray) -> FloatArray:
        """``max n.o`` over piece ``j[i]`` for normal ``n[i]``, shape (P,)."""
        return np.einsum("pmi,pi->pm", self.vertices[j], n).max(axis=1) + self.radius[j]


Pieces = _Pieces
"""The pieces as the rounds of :func:`solve_among` read them (made once for a scene)."""


def _as_pieces(pieces: Sequence[ConvexPiece] | _Pieces) -> _Pieces:
    return pieces if isinstance(pieces, _Pieces) else _Pieces(pieces)


def _near(fp: Footprints, pc: _Pieces, near_m: float) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """``(footprint, piece)`` index pairs whose bounding circles are within ``near_m``."""
    c = fp.points.mean(axis=1)
    rad = np.linalg.norm(fp.points - c[:, None, :], axis=2).max(axis=1)
    gap = np.linalg.norm(c[:, None, :] - pc.centre[None, :, :], axis=2) - rad[:, None] - pc.extent[None, :]
    ok = gap < near_m
    if fp.kind != "sole":
        ok &= pc.tall[None, :]
    s, j = np.nonzero(ok)
    return s, j


def _point_segment(
    X: FloatArray, S0: FloatArray, S1: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The points ``X`` (P, x, 2) from their nearest points on the segments ``S0[:, b] S1[:, b]``
    (P, s, 2): ``(dx, dy, squared distance)``, each (P, x, s); a segment of length 0 is its point."""
    ex, ey = S1[..., 0] - S0[..., 0], S1[..., 1] - S0[..., 1]
    ee = ex * ex + ey * ey
    inv = np.where(ee > 0.0, 1.0 / np.where(ee > 0.0, ee, 1.0), 0.0)[:, None, :]
    ex, ey = ex[:, None, :], ey[:, None, :]
    wx = X[..., 0][:, :, None] - S0[..., 0][:, None, :]
    wy = X[..., 1][:, :, None] - S0[..., 1][:, None, :]
    t = np.clip((wx * ex + wy * ey) * inv, 0.0, 1.0)
    dx = wx - t * ex
    dy = wy - t * ey
    return dx, dy, dx * dx + dy * dy


_PAIRS = {q: np.array([(a, b) for a in range(q) for b in range(a + 1, q)]).T for q in (4, 8)}
"""Every pair of corners of a footprint, shape (2, q (q - 1) / 2): segments that include its hull's edges."""


def _nearest_normals(
    Q: FloatArray, pc: _Pieces, j: NDArray[np.int64]
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Unit normals of the nearest points between the hulls of the corners ``Q`` (P, q, 2) and the
    pieces ``j`` (P,), pointing from the piece to the footprint, and whether the two are apart.

    Two disjoint convex polygons have their nearest points at a vertex of one and on an edge of
    the other; the segments between every two corners of a footprint include its hull's edges, and
    a segment inside the hull is no nearer, so the smallest vertex-segment distance both ways is
    the hulls' distance (a circle is its centre, its radius off the distance). They are apart when
    the footprint lies beyond the piece's support along that normal."""
    V = pc.vertices[j]  # polygons padded with their first vertex (segments of length 0), circles their centre
    P = Q.shape[0]
    ax, ay, a2 = _point_segment(Q, V, np.roll(V, -1, axis=1))  # footprint corners from piece edges
    pa, pb = _PAIRS[Q.shape[1]]
    bx, by, b2 = _point_segment(V, Q[:, pa], Q[:, pb])  # piece vertices from corner segments
    a2, b2 = a2.reshape(P, -1), b2.reshape(P, -1)
    ia, ib = a2.argmin(axis=1), b2.argmin(axis=1)
    rows = np.arange(P)
    use_a = a2[rows, ia] <= b2[rows, ib]
    dx = np.where(use_a, ax.reshape(P, -1)[rows, ia], -bx.reshape(P, -1)[rows, ib])
    dy = np.where(use_a, ay.reshape(P, -1)[rows, ia], -by.reshape(P, -1)[rows, ib])
    dist = np.hypot(dx, dy)
    ok = dist > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, dist, 1.0), 0.0)
    n = np.column_stack((dx * inv, dy * inv))
    gap = (Q[..., 0] * n[:, :1] + Q[..., 1] * n[:, 1:]).min(axis=1) - pc.support(j, n)
    return n, ok & (gap > 1e-9)


def _overlap_normals(pts: FloatArray, pc: _Pieces, j: NDArray[np.int64]) -> FloatArray:
    """The axis of least overlap of overlapping pairs: footprint corners ``pts`` (P, q, 2)
    against pieces ``j`` (P,); shape (P, 2). The candidates, in this order: the centroids'
    direction, the piece's edge normals, the sole's or body's edge normals; the one whose gap
    (the corners' smallest projection less the piece's support) is largest is kept."""
    P, q = pts.shape[:2]
    V = pc.vertices[j]  # (P, m, 2), polygons padded with their first vertex, circles their centre

    def edge_normals(poly: FloatArray) -> list[FloatArray]:
        e = np.roll(poly, -1, axis=1) - poly
        out = np.stack((e[..., 1], -e[..., 0]), axis=-1)
        return [out, -out]

    axes = [(pts.mean(axis=1) - pc.centre[j])[:, None, :], *edge_normals(V), *edge_normals(pts[:, :4])]
    if q >= 8:
        axes += edge_normals(pts[:, 4:8])
    ax = np.concatenate(axes, axis=1)  # (P, A, 2)
    nrm = np.hypot(ax[..., 0], ax[..., 1])
    ok = nrm >= 1e-12
    u = ax / np.where(ok, nrm, 1.0)[..., None]
    lo = np.einsum("pqi,pai->pqa", pts, u).min(axis=1)
    hi = np.einsum("pmi,pai->pma", V, u).max(axis=1) + pc.radius[j][:, None]
    gap = np.where(ok, lo - hi, -math.inf)
    best = np.argmax(gap, axis=1)
    out = u[np.arange(P), best]
    out[~ok.any(axis=1)] = (1.0, 0.0)
    return out


def obstacle_rows(
    prob: Problem,
    z: FloatArray,
    pieces: Sequence[ConvexPiece] | _Pieces,
    *,
    body_width_m: float,
    body_depth_m: float,
    near_m: float | None = None,
    prune_m: float | None = None,
) -> SeparationRows | None:
    """Separating-line rows for every footprint-piece pair near at ``z`` (None when none is):
    the line's normal from the pair's exact nearest points (or, when they overlap, the axis of
    least overlap), its offset the piece's support along it.

    ``near_m``: pairs whose bounding circles are farther apart get no rows [m]; ``prune_m``:
    corners farther than this beyond their line get no row [m]; None = :data:`NEAR_M`,
    :data:`PRUNE_M`."""
    near_m = NEAR_M if near_m is None else near_m
    prune_m = PRUNE_M if prune_m is None else prune_m
    z = np.ascontiguousarray(z, dtype=float)
    if not len(pieces):
        return None
    pc = _as_pieces(pieces)
    kern = problem_module._kernels
    if _compiled(prob) and kern is not None:
        args = _kernel_args(prob, z, pc, body_width_m, body_depth_m)
        raw = kern.separation_rows(*args, float(near_m), float(prune_m))
        return SeparationRows.from_packed(np.frombuffer(raw, dtype=np.float64).reshape(-1, 8))
    fps = footprints(prob, z, body_width_m=body_width_m, body_depth_m=body_depth_m)
    parts: list[SeparationRows] = []
    for fp in fps:
        s, j = _near(fp, pc, near_m)
        if s.size == 0:
            continue
        n, apart = _nearest_normals(fp.points[s], pc, j)
        over = np.nonzero(~apart)[0]
        if over.size:
            n[over] = _overlap_normals(fp.points[s[over]], pc, j[over])
        h = pc.support(j, n)
        g0 = np.einsum("pqi,pi->pq", fp.points[s], n) - h[:, None]
        keep = g0 < prune_m
        q = fp.points.shape[1]
        parts.append(
            SeparationRows(
                fp.foot_a[s][keep],
                fp.foot_b[s][keep],
                fp.weight_a[s][keep],
                fp.offset[s][keep],
                np.repeat(n[:, None, :], q, axis=1)[keep],
                np.repeat(h[:, None], q, axis=1)[keep],
            )
        )
    rows = SeparationRows.concat(parts) if parts else None
    return rows if rows is not None and len(rows) else None


def clearances(
    prob: Problem,
    z: FloatArray,
    pieces: Sequence[ConvexPiece] | _Pieces,
    *,
    body_width_m: float,
    body_depth_m: float,
) -> dict[str, float]:
    """Smallest exact distance of each kind of footprint to the pieces it must avoid [m]
    (``inf`` when none applies; 0 or less when they touch or overlap)."""
    out = dict.fromkeys(KINDS, math.inf)
    if not len(pieces):
        return out
    fps = footprints(prob, np.asarray(z, dtype=float), body_width_m=body_width_m, body_depth_m=body_depth_m)
    pc = _as_pieces(pieces)
    for fp in fps:
        cols = np.arange(len(pc.pieces)) if fp.kind == "sole" else np.nonzero(pc.tall)[0]
        if cols.size == 0:
            continue
        d = shapely.distance(point_hulls(fp.points)[:, None], pc.geoms[None, cols]) - pc.radius[None, cols]
        out[fp.kind] = float(d.min())
    return out


def _compiled(prob: Problem) -> bool:
    return COMPILED_ROWS and problem_module.COMPILED_SEPARATION and problem_module._kernels is not None


def _kernel_args(
    prob: Problem, z: FloatArray, pc: _Pieces, body_width_m: float, body_depth_m: float
) -> tuple[object, ...]:
    """What ``_kernels.separation_rows`` and ``separation_clearances`` take before their own options."""
    r, ka = prob.robot, prob.kernel
    dims = np.array([r.sole_length_m / 2, r.sole_width_m / 2, body_depth_m / 2, body_width_m / 2])
    return (2 * prob.k, np.ascontiguousarray(z, dtype=float), ka.prm, ka.Ly, ka.yc, pc.vertices, pc.radius,
            pc.tall_f, pc.centre, pc.extent, dims)  # fmt: skip


def _worst_clearance(
    prob: Problem, z: FloatArray, pc: _Pieces, *, body_width_m: float, body_depth_m: float
) -> float:
    """The smallest value of :func:`clearances` [m]; compiled (``_kernels.separation_clearances``:
    the same exact distances, nearest points as :func:`_nearest_normals` finds them) when
    :func:`obstacle_rows` is."""
    kern = problem_module._kernels
    if _compiled(prob) and kern is not None and len(pc):
        return float(min(kern.separation_clearances(*_kernel_args(prob, z, pc, body_width_m, body_depth_m))))
    return min(clearances(prob, z, pc, body_width_m=body_width_m, body_depth_m=body_depth_m).values())


SolveFn = Callable[[Problem, FloatArray], Solution]


def solve_among(
    prob: Problem,
    z0: FloatArray,
    pieces: Sequence[ConvexPiece] | _Pieces,
    *,
    solve: SolveFn,
    body_width_m: float,
    body_depth_m: float,
    clearance_m: float,
    max_rounds: int | None = None,
    stall_rounds: int | None = None,
    far_m: float = math.inf,
) -> Solution:
    """Solve ``prob`` with every footprint kept ``clearance_m`` from ``pieces``.

    Each round chooses the separating lines at the current point (:func:`obstacle_rows`),
    solves the problem with them from there, and checks the result exactly
    (:func:`clearances`); it stops at the first solution that meets every limit and the exact
    clearance, after ``max_rounds``, or after ``stall_rounds`` consecutive infeasible rounds
    without a gain on the goal error (see :data:`STALL_ROUNDS`), or after a first round that
    ends infeasible more than ``far_m`` [m] from the goal (the caller's verdict that this start
    is hopeless at this k; the default never ends a start so). The returned :class:`Solution`
    belongs to the problem with the last round's rows; ``success`` is False when no round passed.
    None = :data:`MAX_ROUNDS`, :data:`STALL_ROUNDS`.
    """
    max_rounds = MAX_ROUNDS if max_rounds is None else max_rounds
    stall_rounds = STALL_ROUNDS if stall_rounds is None else stall_rounds
    z = np.asarray(z0, dtype=float)
    sol: Solution | None = None
    dims = {"body_width_m": body_width_m, "body_depth_m": body_depth_m}
    pc = _as_pieces(pieces)
    best = math.inf
    stall = 0
    for r in range(max_rounds):
        rows = obstacle_rows(prob, z, pc, **dims)
        sol = solve(prob.with_separation(rows), z)
        if sol.status == "cancelled":
            break
        moved = float(np.abs(sol.z - z).max())
        z = sol.z
        if sol.success:
            worst = _worst_clearance(prob, z, pc, **dims)
            if worst >= clearance_m - 1e-9:
                return sol
            sol.success = False
            sol.status = "obstacle"
        elif moved < 1e-9:
            break
        if r == 0 and sol.status == "infeasible" and sol.goal_error > far_m:
            break
        if sol.goal_error < ROUND_GAIN * best:
            stall = 0
        elif sol.status == "infeasible":
            stall += 1
            if stall >= stall_rounds:
                break
        best = min(best, sol.goal_error)
    assert sol is not None
    return sol
