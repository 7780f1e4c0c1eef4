"""The walk played on a humanoid: TALOS's URDF meshes moved through its whole-body joint trajectories.

With the ``[sim]`` extra (pinocchio, pink, example-robot-data) the viewer solves the
whole-body IK of each new walking pattern (:func:`pivotgait.walk.humanoid.solve_walk_ik`,
TALOS's legs and free-flyer root, the rest locked at half-sitting) in the background, and
the walk player shows the robot at the slider's time: every visual mesh of the URDF is a
node placed by pinocchio's forward kinematics of that sample's configuration.

The meshes are sent once; a frame of the playback only moves the nodes (one atomic bundle
of poses). Without the extra the viewer runs without the robot and says which extra adds it.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["HUMANOID_HINT", "HumanoidDrawing", "HumanoidMeshes", "humanoid_available"]

HUMANOID_HINT = "pip install 'pivotgait[sim,view]'"
"""How to install what the humanoid needs."""
MESH_RGB = (190, 190, 200)
"""Colour of the robot's meshes."""

FloatArray = NDArray[np.float64]


def humanoid_available() -> bool:
    """Whether the ``[sim]`` extra (pinocchio, pink, example-robot-data) and trimesh are installed."""
    if any(importlib.util.find_spec(m) is None for m in ("pinocchio", "pink", "trimesh")):
        return False
    try:
        importlib.metadata.distribution("example-robot-data")  # robot files only, no module
    except importlib.metadata.PackageNotFoundError:
        return False
    return True


@dataclass(frozen=True)
class _Mesh:
    joint: int
    """Joint of the reduced model the mesh hangs on."""
    vertices: NDArray[np.float32]
    faces: NDArray[np.uint32]


class HumanoidMeshes:
    """TALOS for the viewer: the model, its IK and its meshes (loaded once; a second or so).

    Raises:
        PivotgaitError: the robot files are missing.
    """

    def __init__(self) -> None:
        import pinocchio as pin
        import trimesh

        from ..walk.humanoid import load_talos, visual_geometry

        self._pin = pin
        self.hum = load_talos()
        self.geometry = visual_geometry(self.hum)
        self.geometry_data = pin.GeometryData(self.geometry)
        meshes: dict[int, _Mesh] = {}
        cache: dict[tuple[str, tuple[float, ...]], tuple[Any, Any]] = {}
        for i, g in enumerate(self.geometry.geometryObjects):
            path = Path(g.meshPath)
            if path.suffix.lower() != ".stl" or not path.is_file():
                continue  # primitive shapes of the URDF: none among TALOS's visuals but markers
            key = (str(path), tuple(float(v) for v in g.meshScale))
            if key not in cache:
                m = trimesh.load(path, force="mesh")
                cache[key] = (
                    (np.asarray(m.vertices) * np.asarray(g.meshScale)).astype(np.float32),
                    np.asarray(m.faces, dtype=np.uint32),
                )
            verts, faces = cache[key]
            meshes[i] = _Mesh(int(g.parentJoint), verts, faces)
        self.meshes = meshes
        """The meshes by their geometry index (in the geometry's own frame)."""

    def solve(self, pattern: Any) -> FloatArray:
        """The whole-body configurations ``(n, nq)`` of a walking pattern's samples.

        Raises:
            InputError: the pattern's first stance is out of the robot's reach.
        """
        from ..walk.humanoid import solve_walk_ik

        return np.asarray(solve_walk_ik(self.hum, pattern).q, dtype=float)

    def poses(self, q: FloatArray) -> dict[int, tuple[FloatArray, FloatArray]]:
        """Each mesh's world pose at configuration ``q``: position [m] and quaternion ``(w, x, y, z)``."""
        pin = self._pin
        pin.forwardKinematics(self.hum.model, self.hum.data, q)
        pin.updateGeometryPlacements(self.hum.model, self.hum.data, self.geometry, self.geometry_data)
        out = {}
        for i in self.meshes:
            m = self.geometry_data.oMg[i]
            xyzw = pin.Quaternion(m.rotation).coeffs()
            out[i] = (np.array(m.translation), np.array([xyzw[3], xyzw[0], xyzw[1], xyzw[2]]))
        return out


class HumanoidDrawing:
    """The robot's nodes under ``/walk/humanoid`` and the configurations they play.

    Args:
        api: the server's ``scene`` API.
        meshes: the robot.
    """

    def __init__(self, api: Any, meshes: HumanoidMeshes) -> None:
        self._api = api
        self.meshes = meshes
        self._nodes: dict[int, Any] = {}
        self._q: FloatArray | None = None
        self._visible = True

    @property
    def q(self) -> FloatArray | None:
        """The configurations played ``(n, nq)`` (None: no robot shown)."""
        return self._q

    def set_configurations(self, q: FloatArray | None) -> None:
        """Play these configurations (one per pattern sample); None hides the robot."""
        self._q = None if q is None else np.asarray(q, dtype=float)
        if self._q is None:
            for node in self._nodes.values():
                node.visible = False
            return
        if not self._nodes:
            for i, m in self.meshes.meshes.items():
                self._nodes[i] = self._api.add_mesh_simple(
                    f"/walk/humanoid/{i}",
                    m.vertices,
                    m.faces,
                    color=MESH_RGB,
                    flat_shading=False,
                    cast_shadow=False,
                    receive_shadow=False,
                    visible=False,
                )

    def set_visible(self, visible: bool) -> None:
        """Show or hide the robot (it stays hidden while it has no configurations)."""
        self._visible = visible
        for node in self._nodes.values():
            node.visible = visible and self._q is not None

    def show(self, k: int) -> None:
        """Put the robot at sample ``k`` of its configurations."""
        if self._q is None or not self._nodes:
            return
        q = self._q[int(np.clip(k, 0, len(self._q) - 1))]
        for i, (pos, wxyz) in self.meshes.poses(q).items():
            node = self._nodes[i]
            node.position = tuple(float(v) for v in pos)
            node.wxyz = tuple(float(v) for v in wxyz)
            node.visible = self._visible
