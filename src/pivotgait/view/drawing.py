"""Drawing a scene and a plan with viser: floor, obstacles, soles, bodies, CoM path.

Everything lies in the plan's world frame (metres, z up, the floor at z = 0). The soles
of one side are one mesh (a plan of 20 steps is two meshes, not 40), so that a new plan
costs a few messages. A stale plan (the newest request failed) is drawn grey.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import Polygon

from ..geometry.shapes import body_rectangle
from ..model.footsteps import Footstep, sole_corners
from ..model.robot import Robot
from .editing import EditableObstacle

__all__ = [
    "COM_RGB",
    "LEFT_RGB",
    "RIGHT_RGB",
    "SOLE_Z_M",
    "STALE_RGB",
    "PlanDrawing",
    "PlanView",
    "com_segments",
    "draw_com_path",
    "draw_obstacle",
    "draw_plan",
    "draw_start",
    "drawn_height",
    "heading_of",
    "place",
    "prism",
    "yaw_quaternion",
]

LEFT_RGB = (30, 100, 235)
"""Colour of the left soles (blue)."""
RIGHT_RGB = (240, 110, 20)
"""Colour of the right soles (orange)."""
STALE_RGB = (150, 150, 150)
"""Colour of a plan that no longer answers the request (grey)."""
START_RGB = (40, 40, 40)
"""Colour of the start stance's outline."""
BODY_RGB = (110, 110, 110)
"""Colour of the body rectangles."""
COM_RGB = (200, 20, 160)
"""Colour of the CoM path (magenta)."""
OBSTACLE_RGB = (95, 95, 105)
"""Colour of a tall obstacle."""
LOW_OBSTACLE_RGB = (150, 130, 90)
"""Colour of an obstacle low enough to step over (footholds only)."""
SELECTED_RGB = (70, 140, 105)
"""Colour of the selected obstacle (the one the obstacle gizmo moves)."""
TALL_DRAW_HEIGHT_M = 0.6
"""Drawn height of a tall obstacle (one without a height) [m]."""
CIRCLE_DRAW_VERTICES = 48
"""Vertices of the polygon a circle obstacle is drawn as."""
SOLE_Z_M = 0.003
"""Height the soles are drawn at, just above the floor [m]."""

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PlanView:
    """What the viewer draws and reports of a plan (a :class:`~pivotgait.Plan` or its JSON).

    Attributes:
        footsteps: the 2 + 2k footsteps.
        goal: ``(x, y, theta)`` [m, m, rad].
        sow: number of Steps-of-Walking.
        k_lower_bound: proved lower bound on k (None when unknown).
        energy_A: Eq. 10 [N s].
        time_ms: planning time [ms].
        robot: the profile (for the sole and body sizes).
        data: the JSON form (written by "save plan").
    """

    footsteps: tuple[Footstep, ...]
    goal: tuple[float, float, float]
    sow: int
    k_lower_bound: int | None
    energy_A: float
    time_ms: float
    robot: Robot
    data: dict[str, Any]

    @classmethod
    def of_plan(cls, plan: Any) -> PlanView:
        """The view of a :class:`~pivotgait.Plan`."""
        g = (float(plan.goal[0]), float(plan.goal[1]), float(plan.goal[2]))
        return cls(
            tuple(plan.footsteps),
            g,
            plan.sow,
            plan.k_lower_bound,
            float(plan.energy_A),
            float(plan.time_ms),
            plan.robot,
            plan.to_dict(),
        )

    @classmethod
    def of_dict(cls, data: dict[str, Any], *, robot: Robot) -> PlanView:
        """The view of a plan's JSON (``Plan.to_dict``); KeyError/TypeError/ValueError when bad."""
        steps = tuple(
            Footstep(str(f["side"]), float(f["x"]), float(f["y"]), float(f["yaw"]))  # type: ignore[arg-type]
            for f in data["footsteps"]
        )
        if len(steps) < 2 or any(f.side not in ("left", "right") for f in steps):
            raise ValueError("a plan needs at least the two start footsteps, each 'left' or 'right'")
        raw = [float(v) for v in data["goal"]]
        if len(raw) != 3 or not all(math.isfinite(v) for v in (*raw, *(f.x for f in steps))):
            raise ValueError("the plan's goal must be 3 finite numbers")
        goal = (raw[0], raw[1], raw[2])
        energy = data.get("energy", {})
        k_lb = data.get("k_lower_bound")
        return cls(
            steps,
            goal,
            int(data.get("sow", (len(steps) - 2) // 2)),
            None if k_lb is None else int(k_lb),
            float(energy.get("A", math.nan)),
            float(data.get("time_ms", math.nan)),
            robot,
            dict(data),
        )


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """The quaternion ``(w, x, y, z)`` of a rotation by ``yaw`` [rad] about z."""
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


def heading_of(wxyz: Any) -> float:
    """The yaw [rad] of a quaternion ``(w, x, y, z)`` (its rotation about z)."""
    w, x, y, z = (float(v) for v in wxyz)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def place(gizmo: Any, x: float, y: float, yaw: float, *, z: float = 0.0) -> None:
    """Put a gizmo at ``(x, y, z)`` [m] turned by ``yaw`` [rad], unless it already stands there
    (so that the gizmo being dragged gets no pose of its own back)."""
    p = gizmo.position
    if math.hypot(float(p[0]) - x, float(p[1]) - y) > 1e-9 or abs(float(p[2]) - z) > 1e-9:
        gizmo.position = (x, y, z)
    if abs(math.remainder(heading_of(gizmo.wxyz) - yaw, 2 * math.pi)) > 1e-9:
        gizmo.wxyz = yaw_quaternion(yaw)


def prism(
    vertices: Sequence[tuple[float, float]], *, z0: float, z1: float
) -> tuple[FloatArray, NDArray[Any]]:
    """Vertices (n, 3) and triangles (m, 3) of a polygon extruded from ``z0`` to ``z1`` [m].

    The caps are the polygon's constrained Delaunay triangles (non-convex polygons too).
    """
    poly = Polygon(vertices)
    ring = np.asarray(vertices, dtype=float)
    n = len(ring)
    index = {(float(x), float(y)): i for i, (x, y) in enumerate(ring)}
    tris: list[tuple[int, int, int]] = []
    for tri in shapely.constrained_delaunay_triangles(poly).geoms:
        ids = [index.get((float(x), float(y))) for x, y in tri.exterior.coords[:3]]
        if None not in ids:
            a, b, c = (int(i) for i in ids)  # type: ignore[arg-type]
            tris.append((a, b, c))
    verts = np.vstack([np.column_stack([ring, np.full(n, z0)]), np.column_stack([ring, np.full(n, z1)])])
    faces = [(a, c, b) for a, b, c in tris] + [(a + n, b + n, c + n) for a, b, c in tris]
    for i in range(n):
        j = (i + 1) % n
        faces += [(i, j, j + n), (i, j + n, i + n)]
    return verts, np.asarray(faces, dtype=np.uint32)


def _soles_mesh(steps: Sequence[Footstep], robot: Robot, z: float) -> tuple[FloatArray, NDArray[Any]]:
    verts, faces = [], []
    for i, f in enumerate(steps):
        c = sole_corners(f.x, f.y, f.yaw, length_m=robot.sole_length_m, width_m=robot.sole_width_m)
        verts.append(np.column_stack([c, np.full(4, z)]))
        faces += [(4 * i, 4 * i + 1, 4 * i + 2), (4 * i, 4 * i + 2, 4 * i + 3)]
    if not verts:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.uint32)
    return np.vstack(verts), np.asarray(faces, dtype=np.uint32)


def _outline_segments(rings: Sequence[FloatArray], z: float) -> FloatArray:
    segs = []
    for ring in rings:
        r = np.column_stack([ring, np.full(len(ring), z)])
        segs.append(np.stack([r, np.roll(r, -1, axis=0)], axis=1))
    return np.concatenate(segs) if segs else np.zeros((0, 2, 3))


def drawn_height(o: EditableObstacle) -> float:
    """The height an obstacle is drawn at [m] (:data:`TALL_DRAW_HEIGHT_M` for a tall one)."""
    return TALL_DRAW_HEIGHT_M if o.height_m is None else float(o.height_m)


def draw_obstacle(api: Any, o: EditableObstacle, *, selected: bool = False) -> Any:
    """Draw one obstacle as ``/obstacles/<name>`` (a prism or a cylinder) and return its handle."""
    tall = o.height_m is None
    height = drawn_height(o)
    rgb = OBSTACLE_RGB if tall else LOW_OBSTACLE_RGB
    if selected:
        rgb = SELECTED_RGB
    name = f"/obstacles/{o.name}"
    if o.base is None:
        r, n = float(o.radius_m or 0.0), CIRCLE_DRAW_VERTICES
        ring = [
            (o.x + r * math.cos(2 * math.pi * i / n), o.y + r * math.sin(2 * math.pi * i / n))
            for i in range(n)
        ]
    else:
        ring = o.vertices()
    verts, faces = prism(ring, z0=0.0, z1=height)
    return api.add_mesh_simple(name, verts, faces, color=rgb, side="double", flat_shading=True)


def draw_start(api: Any, steps: Sequence[Footstep], robot: Robot) -> None:
    """Draw the start stance: its soles' outlines, thick and dark, under ``/start``."""
    rings = [
        sole_corners(f.x, f.y, f.yaw, length_m=robot.sole_length_m, width_m=robot.sole_width_m) for f in steps
    ]
    api.add_line_segments(
        "/start/outline", _outline_segments(rings, SOLE_Z_M * 2), colors=START_RGB, thickness=0.012
    )
    verts, faces = _soles_mesh(steps, robot, SOLE_Z_M / 2)
    api.add_mesh_simple("/start/soles", verts, faces, color=(225, 225, 225), side="double")
    api.add_label("/start/label", "start", position=(steps[0].x, steps[0].y, 0.05))


class PlanDrawing:
    """The nodes of the plan under ``/plan``: soles, step numbers, bodies, CoM path.

    The nodes are made once and then changed in place (new vertices, points, positions):
    a page builds a node's geometry and material when the node is new, which costs a
    software-rendered page far more than new vertices do. The step numbers are a pool of
    labels, label ``i`` always showing ``i + 1``, so that a new plan only moves them.
    """

    def __init__(self, api: Any) -> None:
        self._api = api
        self._labels: list[Any] = []
        self._labels_shown = 0
        self._com: Any = None
        self._com_xyz: FloatArray | None = None
        self._nodes: dict[str, Any] = {}
        self._filled: dict[str, bool] = {}
        """Whether a node has something to show (a side without steps has not)."""
        self._visible = True

    def set_visible(self, visible: bool) -> None:
        """Show or hide every node of the plan (new plans follow the setting)."""
        self._visible = visible
        for name, node in self._nodes.items():
            node.visible = visible and self._filled.get(name, False)
        for node in self._labels[: self._labels_shown]:
            node.visible = visible
        if self._com is not None and self._com_xyz is not None:
            self._com.visible = visible

    def _soles(
        self, side: str, steps: Sequence[Footstep], robot: Robot, rgb: tuple[int, int, int], *, stale: bool
    ) -> None:
        verts, faces = _soles_mesh(steps, robot, SOLE_Z_M)
        filled = self._filled[side] = len(faces) > 0
        node = self._nodes.get(side)
        if not filled:  # nothing of this side: hide the node (a new one is a hidden triangle)
            if node is None:
                self._nodes[side] = self._api.add_mesh_simple(
                    f"/plan/{side}", np.zeros((3, 3)), np.array([[0, 1, 2]], dtype=np.uint32), visible=False
                )
            else:
                node.visible = False
            return
        color = STALE_RGB if stale else rgb
        opacity = 0.55 if stale else None
        if node is None or node.material != "toon3":
            if node is not None:
                node.remove()
            self._nodes[side] = self._api.add_mesh_simple(
                f"/plan/{side}",
                verts,
                faces,
                color=color,
                side="double",
                opacity=opacity,
                material="toon3",
                receive_shadow=False,
                cast_shadow=False,
                visible=self._visible,
            )
            return
        node.vertices = verts
        node.faces = faces
        node.color = color
        node.opacity = opacity
        node.visible = self._visible

    def draw(self, view: PlanView, *, stale: bool = False, numbers: bool = True) -> None:
        """Draw (or redraw) a plan; ``stale`` greys it (the newest request failed)."""
        api, robot = self._api, view.robot
        swings = view.footsteps[2:]
        for side, rgb in (("left", LEFT_RGB), ("right", RIGHT_RGB)):
            self._soles(side, [f for f in swings if f.side == side], robot, rgb, stale=stale)
        rings = [
            np.asarray(
                body_rectangle(
                    a, b, body_width_m=robot.body_width_m, body_depth_m=robot.body_depth_m
                ).exterior.coords[:-1]
            )
            for a, b in itertools.pairwise(view.footsteps)
        ]
        segs = _outline_segments(rings, SOLE_Z_M)
        color = STALE_RGB if stale else BODY_RGB
        bodies = self._nodes.get("bodies")
        filled = self._filled["bodies"] = len(segs) > 0
        if bodies is None:
            self._nodes["bodies"] = api.add_line_segments(
                "/plan/bodies",
                segs if filled else np.zeros((1, 2, 3)),
                colors=color,
                thickness=0.006,
                visible=self._visible and filled,
            )
        else:
            if filled:
                bodies.points = segs
                bodies.colors = _colors(color, segs.shape)
            bodies.visible = self._visible and filled
        wanted = len(swings) if numbers else 0
        while len(self._labels) < wanted:
            i = len(self._labels)
            self._labels.append(
                api.add_label(f"/plan/steps/{i}", str(i + 1), position=(0.0, 0.0, 0.02), visible=False)
            )
        for i, label in enumerate(self._labels):
            if i < wanted:
                f = swings[i]
                label.position = (f.x, f.y, 0.02)
                label.visible = self._visible
            elif i < self._labels_shown:
                label.visible = False
        self._labels_shown = wanted
        if stale and self._com_xyz is not None:
            self._com_points(self._com_xyz, STALE_RGB)

    def clear_com(self) -> None:
        """Hide the CoM path (a new plan waits for its walking pattern)."""
        if self._com is not None:
            self._com.visible = False
        self._com_xyz = None

    def draw_com(self, com_xyz: FloatArray) -> None:
        """Draw the CoM path ``(n, 3)`` [m] at its height."""
        self._com_xyz = np.asarray(com_xyz, dtype=float)
        self._com_points(self._com_xyz, COM_RGB)

    def _com_points(self, com_xyz: FloatArray, rgb: tuple[int, int, int]) -> None:
        segs = com_segments(com_xyz)
        if self._com is None:
            self._com = draw_com_path(self._api, com_xyz, rgb=rgb)
        else:
            self._com.points = segs
            self._com.colors = _colors(rgb, segs.shape)
        self._com.visible = self._visible


def _colors(rgb: tuple[int, int, int], shape: tuple[int, ...]) -> NDArray[np.uint8]:
    """One colour per point of line segments of ``shape`` ``(m, 2, 3)``."""
    return np.broadcast_to(np.asarray(rgb, dtype=np.uint8), shape).copy()


def com_segments(com_xyz: FloatArray) -> FloatArray:
    """The CoM path ``(n, 3)`` [m] as line segments ``(m, 2, 3)`` on the floor (every tenth sample)."""
    pts = np.asarray(com_xyz, dtype=float)[::10].copy()
    if len(pts) < 2:
        pts = np.asarray(com_xyz, dtype=float)[[0, -1]].copy()
    pts[:, 2] = 2 * SOLE_Z_M
    return np.stack([pts[:-1], pts[1:]], axis=1)


def draw_com_path(api: Any, com_xyz: FloatArray, *, rgb: tuple[int, int, int] = COM_RGB) -> Any:
    """Draw the CoM path on the floor as line segments ``/plan/com`` (every tenth sample)."""
    return api.add_line_segments("/plan/com", com_segments(com_xyz), colors=rgb, thickness=0.012)


def draw_plan(api: Any, view: PlanView, *, stale: bool = False) -> PlanDrawing:
    """Draw a plan once (a new :class:`PlanDrawing`)."""
    d = PlanDrawing(api)
    d.draw(view, stale=stale)
    return d
