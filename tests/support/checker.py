"""An independent plan checker: every limit re-derived from the footsteps alone.

It imports nothing from pivotgait but reads the robot's numbers from any object
with the profile's field names (or a dict). The geometry is its own: the exact
distance between two sole rectangles is the smallest vertex-to-edge distance in
both directions, after a separate intersection test (edge crossings and vertex
containment), which is exact for two disjoint convex polygons.

Conventions (issue 2): footsteps alternate left, right, ...; the inward axis of a
left foot is ``yaw - pi/2``, of a right foot ``yaw + pi/2``; the swing foot lands
within ``+-sector_half_angle_rad`` of the support foot's inward axis; the
relative yaw ``wrap(yaw_left - yaw_right)`` lies in ``[yaw_rel_min_rad,
yaw_rel_max_rad]``; consecutive soles are at least ``clearance_m`` apart; the
final left foot and the final segment reach the goal within 0.0005.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

GOAL_TOL = 5e-4

Point = tuple[float, float]


def _get(robot: Any, name: str) -> float:
    if isinstance(robot, Mapping):
        return float(robot[name])
    return float(getattr(robot, name))


def wrap(a: float) -> float:
    """Angle wrapped to ``[-pi, pi)`` [rad]."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def sole(x: float, y: float, yaw: float, length: float, width: float) -> list[Point]:
    """Corners of a sole rectangle centred at (x, y) with the toe along ``yaw`` [m]."""
    c, s = math.cos(yaw), math.sin(yaw)
    out = []
    for u, v in ((length / 2, width / 2), (-length / 2, width / 2), (-length / 2, -width / 2),
                 (length / 2, -width / 2)):
        out.append((x + c * u - s * v, y + s * u + c * v))
    return out


def _orient(p: Point, q: Point, r: Point) -> float:
    return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])


def _segments_cross(a: Point, b: Point, c: Point, d: Point, eps: float = 1e-14) -> bool:
    """Proper crossing of two segments (touching and collinear overlap are left to the
    vertex-to-edge distances, which are 0 there)."""
    d1, d2 = _orient(a, b, c), _orient(a, b, d)
    d3, d4 = _orient(c, d, a), _orient(c, d, b)
    return ((d1 > eps and d2 < -eps) or (d1 < -eps and d2 > eps)) and (
        (d3 > eps and d4 < -eps) or (d3 < -eps and d4 > eps)
    )


def _contains(poly: Sequence[Point], p: Point) -> bool:
    s = [_orient(poly[i], poly[(i + 1) % len(poly)], p) for i in range(len(poly))]
    return all(v >= 0 for v in s) or all(v <= 0 for v in s)


def _point_segment(p: Point, a: Point, b: Point) -> float:
    ax, ay = b[0] - a[0], b[1] - a[1]
    den = ax * ax + ay * ay
    t = 0.0 if den == 0 else max(0.0, min(1.0, ((p[0] - a[0]) * ax + (p[1] - a[1]) * ay) / den))
    return math.hypot(p[0] - a[0] - t * ax, p[1] - a[1] - t * ay)


def polygon_distance(P: Sequence[Point], Q: Sequence[Point]) -> float:
    """Exact distance between two convex polygons [m]; 0 when they touch or overlap."""
    n, m = len(P), len(Q)
    for i in range(n):
        for j in range(m):
            if _segments_cross(P[i], P[(i + 1) % n], Q[j], Q[(j + 1) % m]):
                return 0.0
    if _contains(Q, P[0]) or _contains(P, Q[0]):
        return 0.0
    best = math.inf
    for A, B in ((P, Q), (Q, P)):
        for v in A:
            for i in range(len(B)):
                best = min(best, _point_segment(v, B[i], B[(i + 1) % len(B)]))
    return best


def check_plan(
    data: Mapping[str, Any],
    robot: Any,
    *,
    tol: float = 1e-6,
    start_feet: Sequence[Mapping[str, Any]] | None = None,
) -> list[str]:
    """Every problem of a plan, from its JSON form (``Plan.to_dict()``); empty when valid.

    Args:
        data: the plan contract: ``sow``, ``start``, ``goal``, ``inputs``, ``states``,
            ``footsteps``.
        robot: the profile (a Robot or a dict of its fields).
        tol: tolerance on every limit [m, rad].
        start_feet: the two footsteps the plan must start from (a replan keeps the
            stance's feet); None = the parallel feet of ``data["start"]``.
    """
    out: list[str] = []
    l_min, l_max = _get(robot, "l_min_m"), _get(robot, "l_max_m")
    sector = _get(robot, "sector_half_angle_rad")
    rel_lo, rel_hi = _get(robot, "yaw_rel_min_rad"), _get(robot, "yaw_rel_max_rad")
    length, width = _get(robot, "sole_length_m"), _get(robot, "sole_width_m")
    clearance = _get(robot, "clearance_m")
    fs = list(data["footsteps"])
    k = int(data["sow"])
    if len(fs) != 2 + 2 * k:
        out.append(f"{len(fs)} footsteps for {k} SoW (expected {2 + 2 * k})")
    if len(data["inputs"]) != k or len(data["states"]) != k + 1:
        out.append("inputs/states rows do not match sow")
    for i, f in enumerate(fs):
        want = "left" if i % 2 == 0 else "right"
        if f["side"] != want:
            out.append(f"footstep {i} is {f['side']}, expected {want} (alternation)")
        if not all(math.isfinite(float(f[c])) for c in ("x", "y", "yaw")):
            out.append(f"footstep {i} is not finite")
    if out:
        return out
    for m in range(1, len(fs)):
        s, w = fs[m - 1], fs[m]
        d = math.hypot(w["x"] - s["x"], w["y"] - s["y"])
        if not l_min - tol <= d <= l_max + tol:
            out.append(f"distance {m}: {d:.6f} not in [{l_min}, {l_max}]")
        gap = polygon_distance(
            sole(s["x"], s["y"], s["yaw"], length, width), sole(w["x"], w["y"], w["yaw"], length, width)
        )
        if gap < clearance - tol:
            out.append(f"sole clearance {m}: {gap:.6f} < {clearance}")
        if m == 1:
            continue
        inward = s["yaw"] - math.pi / 2 if s["side"] == "left" else s["yaw"] + math.pi / 2
        off = wrap(math.atan2(w["y"] - s["y"], w["x"] - s["x"]) - inward)
        if abs(off) > sector + tol:
            out.append(f"landing sector {m}: {off:.6f} outside +-{sector:.6f}")
        left, right = (w, s) if w["side"] == "left" else (s, w)
        rel = wrap(left["yaw"] - right["yaw"])
        if not rel_lo - tol <= rel <= rel_hi + tol:
            out.append(f"relative yaw {m}: {rel:.6f} not in [{rel_lo:.6f}, {rel_hi:.6f}]")
    L, R = fs[-2], fs[-1]
    gx, gy, gth = (float(v) for v in data["goal"])
    th = math.atan2(R["y"] - L["y"], R["x"] - L["x"])
    err = math.sqrt((L["x"] - gx) ** 2 + (L["y"] - gy) ** 2 + wrap(th - gth) ** 2)
    if err > GOAL_TOL:
        out.append(f"goal error {err:.3g} > {GOAL_TOL}")
    if start_feet is None:
        x0, y0, th0, l10, _ = (float(v) for v in data["start"])
        start_feet = [
            {"side": "left", "x": x0, "y": y0, "yaw": th0 + math.pi / 2},
            {"side": "right", "x": x0 + l10 * math.cos(th0), "y": y0 + l10 * math.sin(th0),
             "yaw": th0 + math.pi / 2},
        ]
    for i in (0, 1):
        a, b = fs[i], start_feet[i]
        if math.hypot(a["x"] - b["x"], a["y"] - b["y"]) > 1e-9 or abs(wrap(a["yaw"] - b["yaw"])) > 1e-9:
            out.append(f"initial {b['side']} foot moved")
    return out
