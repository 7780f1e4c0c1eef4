"""The viewer: a viser server that shows a scene and a plan and replans as you drag.

:class:`Viewer` owns the server, the panel (:mod:`.panel`), the drawing (:mod:`.drawing`),
the scene being edited (:mod:`.editing`, wired by :mod:`.obstacle_ui`), the files
(:mod:`.files`), and two workers
(:mod:`.replanner`): one plans the newest request, one makes the newest plan's walking
pattern (for the CoM path and the walk playback, :mod:`.playback`), and with the
``[sim]`` extra a third solves that pattern's whole-body IK on TALOS (the humanoid of
the playback, :mod:`.humanoid`). Its methods are also the viewer's Python API (tests
and the latency benchmark use them).

The goal is given by the final left foot ``(x, y)`` [m] and the heading the robot faces
there [rad]; the plan's goal angle is ``theta = heading - pi/2`` (the robot faces
``theta + pi/2``, see :func:`pivotgait.plan`).
"""

from __future__ import annotations

import math
import threading
import time
from pathlib import Path
from typing import Any

import viser

from ..errors import InfeasibleError, InputError, PivotgaitError
from ..geometry.scene import Scene
from ..model.footsteps import Footstep
from ..model.robot import get_robot
from ..model.segment import Chain
from ..planning.planner import plan as plan_fn
from .drawing import PlanDrawing, PlanView, draw_start, heading_of, place, yaw_quaternion
from .editing import SceneModel
from .files import FileActions
from .humanoid import HumanoidDrawing, HumanoidMeshes, humanoid_available
from .obstacle_ui import ObstacleEditor
from .panel import Panel
from .playback import WalkPlayer
from .replanner import Outcome, Replanner

__all__ = ["DEFAULT_GOAL", "DEFAULT_START", "Viewer"]

DEFAULT_START = (0.0, 0.0, 0.0, 0.19, 0.19)
"""Start state ``(x, y, theta, l1, l2)`` [m, m, rad, m, m]: left foot at the origin, facing +y."""
DEFAULT_GOAL = (0.0, 2.0, math.pi / 2)
"""Initial goal ``(x, y, heading)`` [m, m, rad]: 2 m ahead (through the doorway example's door)."""
_SKIPPED = object()
"""The pattern worker's answer when it left a pattern out for a newer plan."""
HUMANOID_QUIET_S = 0.25
"""Time the humanoid's IK waits for no newer request before it starts [s]."""
PLAN_TIME_LIMIT_S = 3.0
"""Time limit of one plan among obstacles [s], so that a hard goal does not hold the viewer up."""


def start_footsteps(start: tuple[float, ...]) -> list[Footstep]:
    """The two feet of a start state, parallel, perpendicular to its segment."""
    feet = Chain(list(start[:4]), [], []).feet
    yaw = math.pi / 2 + float(start[2])
    return [
        Footstep("left", float(feet[0, 0]), float(feet[0, 1]), yaw),
        Footstep("right", float(feet[1, 0]), float(feet[1, 1]), yaw),
    ]


class Viewer:
    """A running viewer.

    Args:
        scene: obstacles (a Scene, a scene file path, or None for an empty floor).
        robot: a built-in profile name or a profile TOML path.
        host: address to bind (``127.0.0.1``: this machine only).
        port: port to bind.
        goal: initial goal ``(x, y, heading)`` [m, m, rad].
        verbose: let viser log its own messages.

    Raises:
        InputError: a bad scene file or robot.
    """

    def __init__(
        self,
        scene: Scene | str | Path | None = None,
        *,
        robot: str = "hrp2",
        host: str = "127.0.0.1",
        port: int = 8080,
        goal: tuple[float, float, float] = DEFAULT_GOAL,
        verbose: bool = False,
    ) -> None:
        model = SceneModel.from_scene(Scene.load(scene) if isinstance(scene, (str, Path)) else scene)
        self.robot_name = str(robot)
        self.robot = get_robot(self.robot_name)
        self.start = DEFAULT_START
        self.lock = threading.RLock()
        """Orders the requests and the drawing (callbacks run on a thread pool)."""
        self._local = threading.local()
        self._drawn = threading.Condition()
        self._drawn_seq = 0
        self._outcomes: dict[int, Outcome] = {}
        self.plans_run = 0
        """Plan requests answered so far (the others were dropped as stale)."""
        self.view: PlanView | None = None
        self.server = viser.ViserServer(host=host, port=port, label="pivotgait", verbose=verbose)
        self.server.gui.configure_theme(control_width="medium", show_share_button=False)
        api = self.server.scene
        api.set_up_direction("+z")
        api.configure_default_lights(cast_shadow=False)  # shadows cost a software-rendered page most
        api.add_grid(
            "/floor",
            width=12.0,
            height=12.0,
            cell_size=0.25,
            section_size=1.0,
            plane_color=(245, 245, 240),
            plane_opacity=1.0,
        )
        self._humanoid_ok = humanoid_available()
        self.panel = Panel(
            self.server.gui,
            robot=self.robot_name,
            goal=goal,
            obstacles=list(model.obstacles),
            humanoid=self._humanoid_ok,
        )
        draw_start(api, start_footsteps(self.start), self.robot)
        self.drawing = PlanDrawing(api)
        self.player = WalkPlayer(api, self.panel.time, self.panel.walk_info, atomic=self.server.atomic)
        self.goal_gizmo = api.add_transform_controls(
            "/goal",
            scale=0.45,
            active_axes=(True, True, False),
            depth_test=False,
            position=(goal[0], goal[1], 0.0),
            wxyz=yaw_quaternion(goal[2]),
        )
        api.add_label("/goal/label", "goal", position=(0.0, 0.0, 0.08))
        self.obstacles = ObstacleEditor(self, model)
        self.files = FileActions(self)
        self._planner = Replanner(self._plan, self._on_plan, name="planner")
        self._patterner = Replanner(self._pattern, self._on_pattern, name="pattern")
        self._ik = Replanner(self._solve_humanoid, self._on_humanoid, name="humanoid")
        self._wire()
        mid = ((goal[0] + self.start[0]) / 2, (goal[1] + self.start[1]) / 2)
        span = max(2.0, math.hypot(goal[0] - self.start[0], goal[1] - self.start[1]))
        self.server.initial_camera.look_at = (mid[0], mid[1], 0.0)
        self.server.initial_camera.position = (mid[0], mid[1] - 0.7 * span, 1.1 * span)
        self.request()

    # -- the Python API --------------------------------------------------------------
    @property
    def host(self) -> str:
        """The address the server is bound to."""
        return str(self.server.get_host())

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return int(self.server.get_port())

    @property
    def url(self) -> str:
        """The viewer's address for a browser."""
        host = self.host
        return f"http://{'localhost' if host in ('127.0.0.1', 'localhost') else host}:{self.port}/"

    @property
    def goal(self) -> tuple[float, float, float]:
        """The goal of the panel ``(x, y, heading)`` [m, m, rad]."""
        p = self.panel
        return (float(p.goal_x.value), float(p.goal_y.value), float(p.goal_heading.value))

    def set_goal(self, x: float, y: float, heading: float) -> int | None:
        """Move the goal (as a drag of the gizmo does); returns the request's number or None."""
        with self.quiet():
            self.panel.goal_x.value = float(x)
            self.panel.goal_y.value = float(y)
            self.panel.goal_heading.value = float(heading)
        return self.request()

    def wait_drawn(self, seq: int, *, timeout_s: float = 30.0) -> Outcome:
        """Wait until request ``seq`` (or a newer one) is drawn; its outcome, or the newer one's.

        Raises:
            TimeoutError: nothing that new was drawn within ``timeout_s`` [s].
        """
        deadline = time.monotonic() + timeout_s
        with self._drawn:
            while self._drawn_seq < seq:
                left = deadline - time.monotonic()
                if left <= 0 or not self._drawn.wait(left):
                    raise TimeoutError(f"request {seq} not drawn within {timeout_s} s")
            return self._outcomes.get(seq) or self._outcomes[self._drawn_seq]

    def wait_walk(self, *, timeout_s: float = 30.0) -> Any:
        """Wait until the newest plan's walking pattern (and its humanoid) is shown; returns it
        (None if none)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self._planner.idle() and self._patterner.idle() and self._ik.idle():
                return self.player.pattern
            time.sleep(0.02)
        raise TimeoutError(f"walk not ready within {timeout_s} s")

    @property
    def status(self) -> str:
        """The status line of the panel (markdown)."""
        return str(self.panel.status.content)

    def stop(self) -> None:
        """Stop the workers and the server."""
        self.player.stop()
        self._planner.close()
        self._patterner.close()
        self._ik.close()
        self.server.stop()

    # -- requests --------------------------------------------------------------------
    def quiet(self) -> Any:
        """A context in which widget updates do not trigger a replan (values set by the viewer)."""
        viewer = self

        class _Quiet:
            def __enter__(self) -> None:
                viewer._local.quiet = getattr(viewer._local, "quiet", 0) + 1

            def __exit__(self, *exc: object) -> None:
                viewer._local.quiet -= 1

        return _Quiet()

    def is_quiet(self) -> bool:
        """Whether widget updates are being set by the viewer itself."""
        return getattr(self._local, "quiet", 0) > 0

    def request(self) -> int | None:
        """Submit a plan of the panel's goal, options and scene; None when a value is bad."""
        with self.lock:
            x, y, heading = self.goal
            try:
                for name, v in (("goal x", x), ("goal y", y), ("goal heading", heading)):
                    if not math.isfinite(v):
                        raise InputError(f"{name} = {v!r} is not finite; valid: a finite number")
                scene = self.obstacles.model.to_scene()
                robot = get_robot(str(self.panel.robot.value))
            except PivotgaitError as exc:
                self._fail(f"bad input: {exc}")
                return None
            place(self.goal_gizmo, x, y, heading)
            if robot != self.robot:
                self.robot = robot
                draw_start(self.server.scene, start_footsteps(self.start), robot)
            turn = str(self.panel.turn.value)
            kwargs = {
                "start": self.start,
                "robot": robot,
                "scene": scene,
                "turn": None if turn == "auto" else turn,
                "final_stance": str(self.panel.final_stance.value),
                "method": str(self.panel.method.value),
                "time_limit_s": PLAN_TIME_LIMIT_S,
            }
            self.panel.say("planning ...")
            return self._planner.submit((x, y, heading - math.pi / 2), **kwargs)

    def _plan(self, goal: tuple[float, float, float], **kwargs: Any) -> Any:
        return plan_fn(goal, **kwargs)

    def _fail(self, message: str, *, seq: int | None = None) -> None:
        """Show why there is no plan and grey the last one."""
        self.panel.say(message, error=True)
        if self.view is not None:
            self.drawing.draw(self.view, stale=True, numbers=bool(self.panel.numbers.value))
            self.panel.show_figures(self.view, stale=True)

    def _on_plan(self, outcome: Outcome) -> None:
        seq = outcome.request.seq
        with self.lock:
            with self.server.atomic():  # the page applies the whole plan at once
                if outcome.error is not None:
                    kind = "infeasible" if isinstance(outcome.error, InfeasibleError) else "cannot plan"
                    self._fail(f"{kind}: {outcome.error}", seq=seq)
                else:
                    self.show(PlanView.of_plan(outcome.result), seq=seq)
                    self._patterner.submit(seq, self.view)
            self.server.flush()
        with self._drawn:
            self.plans_run += 1
            self._outcomes = {seq: outcome}
            self._drawn_seq = max(self._drawn_seq, seq)
            self._drawn.notify_all()

    def show(self, view: PlanView, *, seq: int | None = None) -> None:
        """Draw a plan as the current one (not stale)."""
        with self.lock:
            self.view = view
            self.drawing.clear_com()
            self.drawing.draw(view, numbers=bool(self.panel.numbers.value))
            self.panel.show_figures(view, seq=seq)
            self.panel.say(f"plan #{seq} ready" if seq is not None else "plan loaded")

    def make_walk(self, view: PlanView) -> None:
        """Make a plan's walking pattern in the background (the CoM path, the walk player)."""
        self._patterner.submit(0, view)

    def _pattern(self, seq: int, view: PlanView) -> Any:
        from ..walk import walking_pattern

        if self._planner.has_pending():
            return _SKIPPED  # a drag goes on: keep the CPU for the planner
        if view.sow == 0:
            return None
        return walking_pattern(view.footsteps, robot=view.robot)

    def _on_pattern(self, outcome: Outcome) -> None:
        with self.lock, self.server.atomic():
            if outcome.result is _SKIPPED or self.view is not outcome.request.args[1]:
                return  # a newer plan is on its way; its own pattern follows
            pattern = outcome.result
            if pattern is not None:
                self.drawing.draw_com(pattern.com)
            self.player.set_pattern(pattern, self.view.robot)
            self.panel.humanoid_info.content = ""
            if pattern is not None and bool(self.panel.humanoid.value):
                self.panel.humanoid_info.content = "humanoid: solving its whole-body IK ..."
                self._ik.submit(pattern)

    # -- the humanoid ([sim]) ------------------------------------------------------------
    def _solve_humanoid(self, pattern: Any) -> Any:
        # the IK takes a second or two and shares the CPU with the planner: a short quiet
        # spell first, so that a drag does not start IKs of plans it is already past
        time.sleep(HUMANOID_QUIET_S)
        if self._planner.has_pending() or self._patterner.has_pending() or self._ik.has_pending():
            return _SKIPPED  # a newer plan or pattern is on its way
        if pattern is not self.player.pattern:
            return _SKIPPED
        if self.player.humanoid is None:
            self.player.humanoid = HumanoidDrawing(self.server.scene, HumanoidMeshes())
        t0 = time.perf_counter()
        q = self.player.humanoid.meshes.solve(pattern)
        return q, time.perf_counter() - t0

    def _on_humanoid(self, outcome: Outcome) -> None:
        pattern = outcome.request.args[0]
        with self.lock:
            if outcome.result is _SKIPPED or pattern is not self.player.pattern:
                return
            if not bool(self.panel.humanoid.value):
                return  # turned off while its IK ran
            if outcome.error is not None:
                self.panel.humanoid_info.content = f"**humanoid: {outcome.error}**"
                return
            q, t_s = outcome.result
            if self.player.set_configurations(pattern, q):
                self.panel.humanoid_info.content = (
                    f"humanoid: TALOS, {len(q)} configurations (IK {t_s:.1f} s)"
                )

    def _humanoid_toggled(self) -> None:
        with self.lock:
            if bool(self.panel.humanoid.value):
                if self.player.pattern is not None:
                    self.panel.humanoid_info.content = "humanoid: solving its whole-body IK ..."
                    self._ik.submit(self.player.pattern)
            else:
                if self.player.humanoid is not None:
                    self.player.humanoid.set_configurations(None)
                self.panel.humanoid_info.content = ""

    # -- widgets ---------------------------------------------------------------------
    def _wire(self) -> None:
        p = self.panel

        def replan(_event: Any = None) -> None:
            if not self.is_quiet():
                self.request()

        for handle in (p.goal_x, p.goal_y, p.goal_heading, p.turn, p.final_stance, p.method, p.robot):
            handle.on_update(replan)

        @self.goal_gizmo.on_update
        def _(event: Any) -> None:
            # drag callbacks run on a thread pool, in any order: reading the pose under the
            # lock that also orders the requests makes the newest pose the last request
            with self.lock:
                x, y, _z = (float(v) for v in event.target.position)
                self.set_goal(x, y, heading_of(event.target.wxyz))

        @p.numbers.on_update
        def _(_event: Any) -> None:
            if self.view is not None:
                self.drawing.draw(self.view, numbers=bool(p.numbers.value))

        @p.show_plan.on_update
        def _(_event: Any) -> None:
            self.set_plan_visible(bool(p.show_plan.value))

        p.play.on_click(lambda _event: self.player.toggle())
        p.humanoid.on_update(lambda _event: self._humanoid_toggled())

    def set_plan_visible(self, visible: bool) -> None:
        """Show or hide the plan (soles, bodies, numbers, CoM path) and the walk."""
        with self.lock:
            self.drawing.set_visible(visible)
            self.player.set_visible(visible)
