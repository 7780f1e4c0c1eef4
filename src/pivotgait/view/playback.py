"""Playing the walk: the walking pattern's feet and CoM at a time the slider picks.

The pattern (:func:`pivotgait.walk.walking_pattern`) is sampled every ``dt_s``; the
player shows the sample nearest the slider's time: the two soles at their poses
(lifted while they swing), the CoM as a ball at its height, the ZMP as a dot on the
floor and, once its whole-body IK is solved, the humanoid (:mod:`.humanoid`). "Play"
advances the slider in real time on a thread of its own.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import Any

import numpy as np

from ..model.robot import Robot
from .drawing import COM_RGB, LEFT_RGB, RIGHT_RGB, SOLE_Z_M, yaw_quaternion

__all__ = ["WalkPlayer"]

FRAME_S = 1.0 / 30.0
"""Time between two frames of the playback [s]."""


def _sole(length_m: float, width_m: float) -> tuple[np.ndarray, np.ndarray]:
    a, b = length_m / 2, width_m / 2
    verts = np.array([[a, b, 0.0], [-a, b, 0.0], [-a, -b, 0.0], [a, -b, 0.0]])
    return verts, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)


class WalkPlayer:
    """The walk's moving parts under ``/walk`` and the slider that drives them.

    Args:
        api: the server's ``scene`` API.
        slider: the time slider [s].
        info: a markdown handle for the pattern's figures.
        atomic: makes a context whose messages the page applies at once (the server's
            ``atomic``), so that a frame moves every part together.
    """

    def __init__(
        self,
        api: Any,
        slider: Any,
        info: Any,
        *,
        atomic: Callable[[], AbstractContextManager[Any]] = contextlib.nullcontext,
    ) -> None:
        self._api = api
        self._atomic = atomic
        self.humanoid: Any = None
        """The robot played with the pattern (a :class:`~.humanoid.HumanoidDrawing`), or None."""
        self._slider = slider
        self._info = info
        self._lock = threading.Lock()
        self._pattern: Any = None
        self._nodes: dict[str, Any] = {}
        self._playing = False
        self._thread: threading.Thread | None = None
        self._visible = True
        slider.on_update(lambda _event: self.show(float(self._slider.value)))

    @property
    def pattern(self) -> Any:
        """The pattern shown (None before the first plan's pattern is ready)."""
        return self._pattern

    def set_pattern(self, pattern: Any, robot: Robot) -> None:
        """Show a new pattern (None hides the walk) from its start."""
        with self._lock:
            self._pattern = pattern
            if self.humanoid is not None:
                self.humanoid.set_configurations(None)  # until this pattern's IK is solved
            if pattern is None:
                for node in self._nodes.values():
                    node.visible = False
                self._info.content = ""
                return
            verts, faces = _sole(robot.sole_length_m, robot.sole_width_m)
            for side, rgb in (("left", LEFT_RGB), ("right", RIGHT_RGB)):
                node = self._nodes.get(side)
                if node is None:  # made once, then changed in place (a new node costs the page most)
                    self._nodes[side] = self._api.add_mesh_simple(
                        f"/walk/{side}", verts, faces, color=tuple(int(c * 0.6) for c in rgb), side="double"
                    )
                else:
                    node.vertices = verts  # the robot's sole size
            if "com" not in self._nodes:
                self._nodes["com"] = self._api.add_icosphere("/walk/com", radius=0.04, color=COM_RGB)
                self._nodes["zmp"] = self._api.add_icosphere("/walk/zmp", radius=0.015, color=(20, 20, 20))
            self._info.content = f"walk: {pattern.duration_s:.2f} s, {pattern.n} samples"
        self._slider.max = round(float(pattern.duration_s), 2)
        if float(self._slider.value) != 0.0:
            self._slider.value = 0.0
        else:
            self.show(0.0)

    def set_configurations(self, pattern: Any, q: Any) -> bool:
        """Play the humanoid through ``q`` (one configuration per sample of ``pattern``).

        Returns False (and shows nothing) when ``pattern`` is no longer the one played.
        """
        with self._lock:
            if self.humanoid is None or pattern is not self._pattern:
                return False
            self.humanoid.set_configurations(q)
        self.show(float(self._slider.value))
        return True

    def set_visible(self, visible: bool) -> None:
        """Show or hide the walk's feet, CoM, ZMP and humanoid."""
        with self._lock:
            self._visible = visible
            for node in self._nodes.values():
                node.visible = visible
            if self.humanoid is not None:
                self.humanoid.set_visible(visible)

    def show(self, t_s: float) -> None:
        """Put the feet, the CoM and the ZMP where the pattern has them at ``t_s`` [s]."""
        with self._lock, self._atomic():
            p = self._pattern
            if p is None or not self._nodes:
                return
            k = int(np.clip(np.searchsorted(p.t, t_s), 0, p.n - 1))
            if self.humanoid is not None:
                self.humanoid.show(k)
            for side, pose in (("left", p.left[k]), ("right", p.right[k])):
                node = self._nodes[side]
                node.position = (float(pose[0]), float(pose[1]), float(pose[2]) + 2 * SOLE_Z_M)
                node.wxyz = yaw_quaternion(float(pose[3]))
                node.visible = self._visible
            self._nodes["com"].position = tuple(float(v) for v in p.com[k])
            self._nodes["zmp"].position = (float(p.zmp[k, 0]), float(p.zmp[k, 1]), 2 * SOLE_Z_M)
            self._nodes["com"].visible = self._nodes["zmp"].visible = self._visible

    def toggle(self) -> None:
        """Start the playback (from the start when at the end) or pause it."""
        with self._lock:
            if self._playing:
                self._playing = False
                return
            if self._pattern is None:
                return
            self._playing = True
        self._thread = threading.Thread(target=self._play, name="pivotgait-view-walk", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the playback."""
        with self._lock:
            self._playing = False

    def _play(self) -> None:
        t = float(self._slider.value)
        end = float(self._slider.max)
        if t >= end - 1e-9:
            t = 0.0
        t0 = time.perf_counter() - t
        while True:
            with self._lock:
                if not self._playing or self._pattern is None:
                    return
            t = min(end, time.perf_counter() - t0)
            self._slider.value = round(t, 2)
            if t >= end:
                with self._lock:
                    self._playing = False
                return
            time.sleep(FRAME_S)
