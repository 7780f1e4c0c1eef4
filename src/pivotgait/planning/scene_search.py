"""Planning among obstacles: the route, its lower bound on k, and the k search along it.

The paper's k-step optimisation is local: it finds the best footsteps near an initial guess,
not which side of a wall to pass. So a plan among obstacles takes three steps:

1. **Route.** :func:`pivotgait.geometry.route.find_route` finds the body centre's shortest
   route through the free space of the tall obstacles (a visibility graph on the obstacles
   inflated by what the body needs, frontal or sideways). It fixes the side of each
   obstacle; no route proves that no plan exists.
2. **Bound.** :func:`pivotgait.bounds.route.route_k_lower_bound` turns the shortest way of the
   body centre into a lower bound on k; the k search starts at the larger of it and the
   empty-floor bound.
3. **Footsteps.** At each k the problem is solved from stances spaced along the route (turned
   sideways where the route passes a gap narrower than the body), with the obstacle rows of
   :mod:`pivotgait.planning.obstacles` in the same SQP as every other limit; then from the
   stance path of the closest try at k - 1, or at the first k from the straight line (a start
   from the straight line besides that path wins no plan the two others miss and costs a third
   of the search, see :data:`LINE_WITH_PATH`). A route or path start whose first round ends
   far from the goal (:data:`FAR_M`) ends there. The first plan that passes its exact check
   (:meth:`pivotgait.Plan.check`, obstacles included) is the answer.

A time limit bounds the whole search: the route search gets it, and the k search checks it
before every solve; when it passes, an :class:`~pivotgait.errors.InfeasibleError` says so.

With ``threads=2`` (``plan()``'s default on 2 or more CPUs) the two starts of a k run at once:
the route start on the calling thread, the other on a second thread (the compiled SQP releases
the GIL), which is cancelled when the route start succeeds. The answer is the one the starts
give one after the other (the route start's when it succeeds, else the other's): the same plan,
sooner, since the wall time of a k is that of its longer start rather than their sum.
"""

from __future__ import annotations

import functools
import math
import os
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray

from ..bounds.route import goal_reference, route_k_lower_bound
from ..errors import Attempt, InfeasibleError, InputError
from ..geometry.route import ObstacleSet, Route, find_route
from ..geometry.scene import Circle, Scene
from ..geometry.shapes import body_rectangle, sole_polygon
from ..model.footsteps import Footstep
from ..model.robot import Robot
from ..result import GOAL_TOL, Plan
from .guess import initial_guess, route_guess, stance_path
from .obstacles import ConvexPiece, Pieces, solve_among
from .problem import Problem, Solution
from .solvers import sqp as sqp_solver
from .task import Task

FloatArray = NDArray[np.float64]
SolveFn = Callable[[Problem, FloatArray], Solution]

__all__ = ["DEFAULT_TIME_LIMIT_S", "SceneSearch", "as_scene", "check_stance_clear", "convex_pieces"]

DEFAULT_TIME_LIMIT_S = 5.0
"""Time limit of a plan among obstacles [s]: the route search and the k search together."""


LINE_WITH_PATH = False
"""Try the straight line as a third start also when the closest try at k - 1 gives a path."""

FAR_M = 0.3
"""A start that follows a way around the obstacles (the route stances, or the stance path of the
closest try at k - 1) and whose first round ends infeasible more than this from the goal ends
there [m] (:func:`~pivotgait.planning.obstacles.solve_among`'s ``far_m``). From a third of a
metre short its later rounds, which re-choose the lines at its own solution, seldom reach the goal
at this k (``benchmarks/log/obstacle-p95.md`` counts them); they can still bring it closer and so
give the next k a better start, which is what the rule trades for the time of a hopeless k
(``math.inf`` turns it off). The straight line, the second start at the first k, keeps every
round: it follows no way around the obstacles, and its later rounds are what find one (the lines
re-chosen push it to a side) for the next k to start from."""


def as_scene(scene: object) -> Scene:
    """``scene`` as a :class:`Scene`: a Scene as it is, a path loaded (:meth:`Scene.load`)."""
    if isinstance(scene, Scene):
        return scene
    if isinstance(scene, (str, os.PathLike)):
        return Scene.load(scene)
    raise InputError(
        f"scene must be a Scene or the path of a scene file, got {type(scene).__name__} {scene!r}"
    )


def convex_pieces(scene: Scene, *, step_over_height_m: float) -> tuple[ConvexPiece, ...]:
    """The scene's obstacles as convex pieces (circles exact), each marked tall or low."""
    out: list[ConvexPiece] = []
    for j, ob in enumerate(scene.obstacles):
        tall = ob.is_tall(step_over_height_m=step_over_height_m)
        for piece in ob.convex_pieces():
            if isinstance(piece, Circle):
                out.append(
                    ConvexPiece(j, tall, centre=np.array(piece.centre, dtype=float), radius_m=piece.radius)
                )
            else:
                ring = np.asarray(shapely.get_coordinates(shapely.orient_polygons(piece).exterior))[:-1]
                out.append(ConvexPiece(j, tall, vertices=ring))
    return tuple(out)


def _describe(scene: Scene, j: int) -> str:
    name = scene.obstacles[j].name
    return f"obstacle {j}" + (f" ({name!r})" if name else "")


def check_stance_clear(
    what: str, footsteps: Sequence[Footstep], scene: Scene, robot: Robot, *, with_body: bool
) -> None:
    """Raise :class:`InputError` when the soles of ``footsteps`` (and the body of the stance
    on the first two, ``with_body``) come within ``clearance_m`` of an obstacle (of a tall one
    for the body); the message names the obstacle and the distance."""
    clr = robot.clearance_m
    shapes = [
        (
            "sole",
            sole_polygon(f.x, f.y, f.yaw, length_m=robot.sole_length_m, width_m=robot.sole_width_m),
            False,
        )
        for f in footsteps
    ]
    if with_body and len(footsteps) >= 2:
        body = body_rectangle(
            footsteps[0], footsteps[1], body_width_m=robot.body_width_m, body_depth_m=robot.body_depth_m
        )
        shapes.append(("body", body, True))
    tall = set(scene.tall(step_over_height_m=robot.step_over_height_m))
    for kind, shape, tall_only in shapes:
        d = scene.distances(shape)
        for j in np.argsort(d):
            if tall_only and int(j) not in tall:
                continue
            if d[j] < clr:
                raise InputError(
                    f"the {what} stance's {kind} is {d[j]:.4f} m from {_describe(scene, int(j))}; "
                    f"valid: >= clearance_m = {clr} m"
                )
            break


GOAL_LENGTHS = 65
"""Final stance lengths tried by :func:`check_goal_body_clear`, evenly over ``[l_min, l_max]``."""


def check_goal_body_clear(left: Footstep, theta_rad: float, scene: Scene, robot: Robot) -> None:
    """Raise :class:`InputError` when the body of a parallel final stance comes within
    ``clearance_m`` of a tall obstacle at every final length.

    The goal fixes the final left foot and the segment angle ``theta_rad``; the right foot lies
    at a length ``l`` in ``[l_min, l_max]`` along it, so the body slides along its width axis
    with ``l``. Lengths are tried every ``(l_max - l_min) / (GOAL_LENGTHS - 1)`` (about 1 mm for
    HRP-2); when none is clear, no plan can end there.
    """
    tall = np.asarray(scene.tall(step_over_height_m=robot.step_over_height_m), dtype=np.intp)
    if tall.size == 0:
        return
    best, worst_j = -math.inf, -1
    c, s = math.cos(theta_rad), math.sin(theta_rad)
    for length in np.linspace(robot.l_min_m, robot.l_max_m, GOAL_LENGTHS):
        right = Footstep("right", left.x + length * c, left.y + length * s, left.yaw)
        body = body_rectangle(left, right, body_width_m=robot.body_width_m, body_depth_m=robot.body_depth_m)
        d = scene.distances(body)[tall]
        j = int(np.argmin(d))
        if d[j] >= robot.clearance_m:
            return
        if d[j] > best:
            best, worst_j = float(d[j]), int(tall[j])
    raise InputError(
        f"the goal stance's body is at most {best:.4f} m from {_describe(scene, worst_j)} at every "
        f"final stance length in [{robot.l_min_m:g}, {robot.l_max_m:g}] m; valid: >= clearance_m = "
        f"{robot.clearance_m} m (move the goal, or plan with final_stance='free')"
    )


@dataclass
class _Tries:
    """What the k search keeps between k."""

    path: tuple[FloatArray, FloatArray] | None = None
    iterations: int = 0
    best_error: float = math.inf


class SceneSearch:
    """The k search of one planning task among the obstacles of ``scene``.

    Args:
        task: the task after its set-up (:func:`pivotgait.planning.task.prepare`).
        scene: the obstacles (not empty).
        time_limit_s: for the route search and the k search together [s].
        t0: ``time.perf_counter()`` when planning began; None = now.
        threads: 2 = the two starts of a k run at once (the same plan, sooner on 2 CPUs),
            1 = one after the other.

    Raises:
        InputError: the start stance (soles and body) or the goal's left sole within
            ``clearance_m`` of an obstacle.
        InfeasibleError: no route for the body, or the time limit passed.
    """

    def __init__(
        self, task: Task, scene: Scene, *, time_limit_s: float, t0: float | None = None, threads: int = 1
    ) -> None:
        if isinstance(time_limit_s, bool) or not (
            isinstance(time_limit_s, (int, float)) and math.isfinite(time_limit_s) and time_limit_s > 0
        ):
            raise InputError(f"time_limit_s = {time_limit_s!r}; valid: a finite number > 0 [s]")
        self.t0 = time.perf_counter() if t0 is None else t0
        self.deadline = self.t0 + float(time_limit_s)
        self.time_limit_s = float(time_limit_s)
        self.task, self.scene = task, scene
        self.threads = int(threads)
        rob = self.robot = task.robot
        start_feet = task.start_footsteps()
        check_stance_clear("start", start_feet, scene, rob, with_body=True)
        xd, yd, thd = (float(v) for v in task.goal_branch)
        goal_left = Footstep("left", xd, yd, thd + math.pi / 2)
        check_stance_clear("goal", [goal_left], scene, rob, with_body=False)
        if task.final_stance == "parallel":
            check_goal_body_clear(goal_left, thd, scene, rob)
        self.pieces = convex_pieces(scene, step_over_height_m=rob.step_over_height_m)
        tall = [scene.obstacles[j] for j in scene.tall(step_over_height_m=rob.step_over_height_m)]
        self.obstacles = ObstacleSet([o.geometry for o in tall])
        c_ref, _, _ = goal_reference(
            task.goal_branch, rob, body_width_m=rob.body_width_m, body_depth_m=rob.body_depth_m,
            final_stance=task.final_stance,
        )  # fmt: skip
        x0, y0, th0, l10, _ = task.start
        c0 = np.array([x0 + 0.5 * l10 * math.cos(th0), y0 + 0.5 * l10 * math.sin(th0)])
        dims = {
            "body_width_m": rob.body_width_m,
            "body_depth_m": rob.body_depth_m,
            "clearance_m": rob.clearance_m,
        }
        self.route: Route = find_route(
            c0, c_ref, self.obstacles, time_limit_s=self._left("the route search"), **dims
        )
        self.k_route = route_k_lower_bound(
            task.start, task.goal_branch, self.obstacles, robot=rob, final_stance=task.final_stance,
            time_limit_s=self._left("the route's lower bound"), **dims,
        )  # fmt: skip
        self._pieces = Pieces(self.pieces)

    # -- time ------------------------------------------------------------------------
    def _left(self, what: str) -> float:
        left = self.deadline - time.perf_counter()
        if left <= 0.0:
            raise InfeasibleError(
                f"no plan: the time limit of {self.time_limit_s:g} s passed during {what} "
                "(raise time_limit_s to search longer)"
            )
        return left

    # -- solving ---------------------------------------------------------------------
    def solve_at(
        self,
        prob: Problem,
        *,
        solve: SolveFn | None = None,
        path: tuple[FloatArray, FloatArray] | None = None,
    ) -> tuple[Solution | None, list[Solution]]:
        """Solve ``prob`` among the obstacles from the route guess, then from ``path`` (the closest
        try at k - 1) or, without one, the straight line; stop at the first success. The route
        and path starts end after their first round when that ends more than :data:`FAR_M` from
        the goal.

        Returns:
            ``(the successful solution or None, every solution tried)``.
        """
        fn = sqp_solver.solve if solve is None else solve
        # (start, how far its first round may end from the goal and the start go on)
        guesses = [(route_guess(prob, self.route), FAR_M)]
        if path is not None:
            guesses.append((initial_guess(prob, shape="path", path=path), FAR_M))
        if path is None or LINE_WITH_PATH:
            guesses.append((initial_guess(prob, shape="line"), math.inf))

        if self.threads == 2 and solve is None and path is not None and len(guesses) == 2:
            self._left(f"the solve at k = {prob.k}")
            return self._solve_both(prob, guesses[0], guesses[1])
        tried: list[Solution] = []
        for z0, far_m in guesses:
            self._left(f"the solve at k = {prob.k}")
            sol = self._solve_start(prob, z0, far_m, fn)
            tried.append(sol)
            if sol.success:
                return sol, tried
        return None, tried

    def _solve_start(self, prob: Problem, z0: FloatArray, far_m: float, fn: SolveFn) -> Solution:
        rob = self.robot
        return solve_among(
            prob, z0, self._pieces, solve=fn, body_width_m=rob.body_width_m,
            body_depth_m=rob.body_depth_m, clearance_m=rob.clearance_m, far_m=far_m,
        )  # fmt: skip

    def _solve_both(
        self, prob: Problem, first: tuple[FloatArray, float], second: tuple[FloatArray, float]
    ) -> tuple[Solution | None, list[Solution]]:
        """The two starts at once, the second on a thread of its own; the outcome of solving
        them one after the other."""
        cancel = np.zeros(1, dtype=np.int32)
        out: list[Solution | BaseException] = []

        solve_second = functools.partial(sqp_solver.solve, cancel=cancel)

        def work() -> None:
            try:
                out.append(self._solve_start(prob, *second, solve_second))
            except BaseException as exc:  # handed to the calling thread
                out.append(exc)

        helper = threading.Thread(target=work, name="pivotgait-scene-start", daemon=True)
        helper.start()
        try:
            a = self._solve_start(prob, *first, sqp_solver.solve)
        except BaseException:
            cancel[0] = 1
            helper.join()
            raise
        if a.success:
            cancel[0] = 1  # the second is not needed: it ends at its next iteration
            helper.join()
            return a, [a]
        helper.join()
        b = out[0]
        if isinstance(b, BaseException):
            raise b
        return (b if b.success else None), [a, b]

    def run(
        self,
        *,
        k_first: int,
        k_hi: int,
        attempts: Sequence[Attempt],
        make_plan: Callable[[Problem, Solution, int, Sequence[Attempt]], Plan],
    ) -> Plan:
        """The k search from ``k_first`` (at least the route's bound) to ``k_hi``.

        ``make_plan(problem, solution, iterations, attempts)`` builds the plan of a solution;
        the first whose :meth:`~pivotgait.Plan.check` passes is returned, with its
        ``k_lower_bound`` and time set.

        Raises:
            InfeasibleError: no plan within ``k_hi`` SoW, or the time limit passed.
        """
        att = list(attempts)
        tries = _Tries()
        k_lb = max(k_first, self.k_route)
        if k_lb > k_hi:
            raise InfeasibleError(
                f"no plan within k_max = {k_hi} SoW: the way around the obstacles needs at least {k_lb} SoW "
                f"(the body centre's shortest free route is {self.route.shortest_m:.3f} m)",
                tuple(att),
            )
        for k in range(k_first, min(k_lb, k_hi + 1)):
            att.append(Attempt(k, "certificate", math.nan, "below the route's lower bound"))
        make_problem = self.task.problems()
        for k in range(k_lb, k_hi + 1):
            prob = make_problem(k)
            sol, tried = self.solve_at(prob, path=tries.path)
            tries.iterations += sum(s.iterations for s in tried)
            closest = min(tried, key=lambda s: s.goal_error)
            tries.best_error = min(tries.best_error, closest.goal_error)
            tries.path = stance_path(prob, closest.z)
            if sol is None:
                att.append(
                    Attempt(
                        k, "infeasible", closest.goal_error, f"{tried[-1].status} after {len(tried)} start(s)"
                    )
                )
                continue
            result = make_plan(sol.problem, sol, tries.iterations, att)
            result.scene = self.scene
            problems = result.check()
            if problems:
                att.append(Attempt(k, "limit", sol.goal_error, "; ".join(str(v) for v in problems[:3])))
                continue
            att.append(Attempt(k, "ok", result.goal_error, sol.status))
            result.attempts = tuple(att)
            result.k_lower_bound = k_lb
            result.time_ms = (time.perf_counter() - self.t0) * 1e3
            return result
        narrow = self.route.narrowest_m
        where = f"; the narrowest passage on the route is {narrow:.3f} m" if math.isfinite(narrow) else ""
        raise InfeasibleError(
            f"no plan within k_max = {k_hi} SoW keeps every limit among the obstacles; closest goal error "
            f"{tries.best_error:.4g} (needs <= {GOAL_TOL}); tried k = {k_lb}..{k_hi}{where}",
            tuple(att),
            tries.best_error,
        )
