"""The viewer's GUI panel: status, plan figures, goal, options, obstacles, files, walk.

:class:`Panel` only builds the widgets and formats text; :mod:`.app` wires them to the
scene and the planner. The status line is markdown: a plan's figures, or the reason
there is no plan (an infeasible goal, a bad value), never a traceback.
"""

from __future__ import annotations

import math
from typing import Any

from ..model.robot import builtin_names
from .drawing import PlanView
from .humanoid import HUMANOID_HINT

__all__ = ["TURNS", "Panel", "plan_summary"]

TURNS = ("auto", "cw", "ccw")
"""Commanded turn choices: ``auto`` leaves the turn to the planner."""
STANCES = ("parallel", "free")
METHODS = ("sqp", "paper")


def _fmt(value: float | None, unit: str = "", digits: int = 1) -> str:
    if value is None or not math.isfinite(value):
        return "-"
    return f"{value:.{digits}f}{unit}"


def plan_summary(view: PlanView, *, seq: int | None = None) -> str:
    """The plan's figures as markdown: SoW, k lower bound, energy, plan time."""
    lb = "-" if view.k_lower_bound is None else str(view.k_lower_bound)
    fewest = " (fewest possible)" if view.k_lower_bound is not None and view.sow == view.k_lower_bound else ""
    tag = "" if seq is None else f" #{seq}"
    return (
        f"**plan{tag}**: SoW **{view.sow}**{fewest}  \n"
        f"k lower bound: {lb}  \n"
        f"energy A: {_fmt(view.energy_A, ' N s')}  \n"
        f"plan time: {_fmt(view.time_ms, ' ms')}"
    )


class Panel:
    """The widgets of the panel (viser GUI handles), grouped in folders.

    Args:
        gui: the server's ``gui`` API.
        robot: name of the initial robot profile.
        goal: initial goal ``(x, y, heading)`` [m, m, rad] (heading: where the robot faces).
        obstacles: names of the obstacles.
        humanoid: whether the humanoid can be shown (the ``[sim]`` extra is installed).
    """

    def __init__(
        self,
        gui: Any,
        *,
        robot: str,
        goal: tuple[float, float, float],
        obstacles: list[str],
        humanoid: bool = False,
    ) -> None:
        self.gui = gui
        self.status = gui.add_markdown("planning ...")
        self.figures = gui.add_markdown("")
        with gui.add_folder("Goal"):
            self.goal_x = gui.add_number("x [m]", float(goal[0]), step=0.01)
            self.goal_y = gui.add_number("y [m]", float(goal[1]), step=0.01)
            self.goal_heading = gui.add_number(
                "heading [rad]", float(goal[2]), step=0.01, hint="where the robot faces at the goal"
            )
        with gui.add_folder("Planner"):
            self.turn = gui.add_dropdown(
                "turn", TURNS, initial_value="auto", hint="commanded turning direction of the first stage"
            )
            self.final_stance = gui.add_dropdown("final stance", STANCES, initial_value="parallel")
            self.method = gui.add_dropdown("method", METHODS, initial_value="sqp")
            names = builtin_names()
            options = names if robot in names else [robot, *names]
            self.robot = gui.add_dropdown("robot", tuple(options), initial_value=robot)
            self.numbers = gui.add_checkbox("step numbers", True)
            self.show_plan = gui.add_checkbox("show plan", True)
        with gui.add_folder("Obstacles"):
            self.selected = gui.add_dropdown("selected", self._choices(obstacles))
            self.add_box = gui.add_button("add box")
            self.add_circle = gui.add_button("add circle")
            self.delete = gui.add_button("delete selected", color="red")
            self.ob_x = gui.add_number("centre x [m]", 0.0, step=0.01)
            self.ob_y = gui.add_number("centre y [m]", 0.0, step=0.01)
            self.ob_yaw = gui.add_number("yaw [rad]", 0.0, step=0.01)
            self.ob_sx = gui.add_number("size factor x", 1.0, step=0.05, hint="polygons: stretch along x")
            self.ob_sy = gui.add_number("size factor y", 1.0, step=0.05, hint="polygons: stretch along y")
            self.ob_radius = gui.add_number("radius [m]", 0.2, step=0.01, hint="circles")
            self.ob_height = gui.add_number("height [m] (0 = tall)", 0.0, step=0.01, min=0.0)
        with gui.add_folder("Files", expand_by_default=False):
            gui.add_markdown("files of the machine that runs the viewer:")
            self.scene_path = gui.add_text("scene file", "scene.toml")
            self.save_scene = gui.add_button("save scene")
            self.load_scene = gui.add_button("load scene")
            self.plan_path = gui.add_text("plan file", "plan.json")
            self.save_plan = gui.add_button("save plan")
            self.load_plan = gui.add_button("load plan")
            gui.add_markdown("files of this browser:")
            self.download_scene = gui.add_button("download scene (TOML)")
            self.download_plan = gui.add_button("download plan (JSON)")
            self.upload_scene = gui.add_upload_button("upload scene", hint="a .toml or .json scene file")
            self.upload_plan = gui.add_upload_button("upload plan", mime_type="application/json")
        with gui.add_folder("Walk"):
            self.time = gui.add_slider("time [s]", 0.0, 1.0, 0.01, 0.0)
            self.play = gui.add_button("play / pause")
            self.humanoid = gui.add_checkbox(
                "humanoid (TALOS)",
                humanoid,
                disabled=not humanoid,
                hint="the walk on TALOS's whole-body IK"
                if humanoid
                else f"needs the [sim] extra: {HUMANOID_HINT}",
            )
            self.walk_info = gui.add_markdown("")
            self.humanoid_info = gui.add_markdown("")

    @staticmethod
    def _choices(names: list[str]) -> tuple[str, ...]:
        return tuple(names) if names else ("(none)",)

    def set_obstacles(self, names: list[str], selected: str | None) -> None:
        """Refresh the obstacle choices and select ``selected`` (None: the first or none)."""
        choices = self._choices(names)
        self.selected.options = choices
        self.selected.value = selected if selected in choices else choices[0]

    def say(self, text: str, *, error: bool = False) -> None:
        """Show ``text`` in the status line (an error in bold)."""
        self.status.content = f"**{text}**" if error else text

    def show_figures(self, view: PlanView | None, *, seq: int | None = None, stale: bool = False) -> None:
        """Show a plan's figures (greyed as "last plan" when stale)."""
        if view is None:
            self.figures.content = ""
            return
        text = plan_summary(view, seq=seq)
        self.figures.content = ("last plan (stale):  \n" + text) if stale else text
