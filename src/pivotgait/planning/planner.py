"""``plan()``: from a start and a goal to footsteps (Fig. 4 with the k search of Sec. II-B).

1. Set up (:func:`pivotgait.planning.task.prepare`, shared with replanning): validate the
   input, choose the heading branch (a commanded turn picks the direction of a half
   turn), bound the step count. A start that already reaches the goal gives a plan
   of 0 SoW.
2. Step counts: Eq. 5's ``k_min`` is reported; the search starts at a rigorous
   lower bound instead, so that no smaller plan is skipped: :func:`k_bounds`, raised
   by the outer bounds of the k-step reachable region (:func:`certified_lower_bound`).
3. For each k: build a :class:`~pivotgait.planning.problem.Problem`, solve it from rough
   initial guesses (and, after a near miss, again with a trust region, except where
   the goal lies at the outer bound's edge), and accept the first plan that passes
   its own check. A k whose plans are impractical (Sec. III-B/C) is followed by k + 1,
   up to ``k_max``.
"""

from __future__ import annotations

import functools
import math
import os
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..bounds.outer import ReachBound, reach_bound
from ..errors import Attempt, InfeasibleError
from ..geometry.scene import Scene
from ..model.footsteps import wrap_angle
from ..model.robot import Robot, get_robot
from ..model.segment import inputs_from_chain, rollout
from ..result import GOAL_TOL, Plan, plan_energy, standing_plan
from .guess import initial_guess, stance_path
from .lookahead import StartKey, Starts, check_threads, default_threads
from .problem import Objective, Problem, Solution
from .scene_search import DEFAULT_TIME_LIMIT_S, SceneSearch, as_scene
from .solvers import paper as paper_solver
from .solvers import sqp as sqp_solver
from .task import (
    CERTIFICATE_TOL,
    DEFAULT_MAX_DISTANCE_M,
    DEFAULT_START,
    METHODS,
    Task,
    certificate_attempts,
    certified_lower_bound,
    check_options,
    heading_branch,
    k_bounds,
    prepare,
    problems,
    validate_start,
)

FloatArray = NDArray[np.float64]

__all__ = [
    "CERTIFICATE_TOL",
    "DEFAULT_MAX_DISTANCE_M",
    "DEFAULT_START",
    "METHODS",
    "SolveFn",
    "certificate_attempts",
    "certified_lower_bound",
    "check_options",
    "heading_branch",
    "k_bounds",
    "k_search",
    "make_plan",
    "plan",
    "plan_options",
    "problems",
    "validate_start",
]


_RETRY_MARGIN = -0.15
"""A k of :data:`_RETRY_MIN_K` SoW or more whose goal lies within this of the outer bound's
edge [m] (:meth:`ReachBound.margin`) gets no near-miss retries: the real reachable region,
smaller than the bound, seldom reaches that far, and retries there cost much and seldom
succeed."""


_RETRY_MIN_K = 4
"""The edge rule of :data:`_RETRY_MARGIN` holds from this k on: below, the bound is looser
(the clearance it leaves out weighs more in a few short steps)."""


def _at_edge(
    bound: ReachBound, start: FloatArray, goal_branch: FloatArray, final_stance: str, k: int
) -> bool:
    """Whether k lies at the outer bound's edge for this goal (:data:`_RETRY_MARGIN`)."""
    if k < _RETRY_MIN_K:
        return False
    tol = CERTIFICATE_TOL
    margin = bound.margin(k, start=start, goal=goal_branch, final_stance=final_stance, tol_m=tol, tol_rad=tol)
    return bool(margin > _RETRY_MARGIN)


SolveFn = Callable[[Problem, FloatArray], Solution]
"""``solve(problem, z0) -> Solution``: one local solve at a fixed k."""


def _solve_k(
    prob: Problem,
    method: str,
    *,
    record: bool,
    path: tuple[FloatArray, FloatArray] | None = None,
    solve_fn: SolveFn | None = None,
    helper: bool = False,
    retry: bool = True,
) -> tuple[Solution | None, list[Solution]]:
    """Solve one k from the initial guesses in turn; stop at the first success.

    Besides the line and turn guesses, the search tries the warm start from the
    closest try at k - 1 (``"path"``) first and, when a guess came near the goal,
    the long-stride guesses (:mod:`pivotgait.planning.guess`, ``"stride"``); it continues
    once from the end of a solve that ran out of iterations (or stalled) with every
    limit already (nearly) met, or that ended within ``_CONTINUE_GATE`` of the goal
    (:func:`_continue`): at the fewest SoW the clearance tail of such a solve is
    slow, and a fresh start finishes it. A near miss (closest try within
    ``_TRUST_GATE``) is retried with a box trust region (``sqp.solve(trust=...)``),
    a very near one (within ``_TIGHT_GATE``) also with a tighter region. ``solve_fn``
    replaces the SQP solver (the baselines run this same search with their own
    solvers; the trust-region retries are the SQP's own and are left out then).
    ``helper=True`` computes the next starts ahead on a second thread
    (:class:`Starts`; the result is the same). ``retry=False`` leaves the trust-region
    retries out (a k at the edge of the outer bound, :data:`_RETRY_MARGIN`).

    Returns:
        ``(the successful solution or None, every solution tried)``.
    """
    tried: list[Solution] = []
    guesses = [("line", False), ("turn", False), ("turn", True)]
    solve = _solver(method, record=record, solve_fn=solve_fn)
    made: dict[tuple[str, bool], FloatArray] = {}

    def guess(shape: str, backward: bool) -> FloatArray:
        """The rough guess of that shape, made once per k (the near-miss retries reuse it)."""
        z = made.get((shape, backward))
        if z is None:
            z = made.setdefault(
                (shape, backward), initial_guess(prob, shape=shape, backward=backward, path=path)
            )
        return z.copy()

    def run(key: StartKey, cancel: NDArray[np.int32] | None) -> tuple[Solution, ...]:
        """One start, continued once when :func:`_continue` says so."""
        radius, shape, backward = key
        again = solve
        if cancel is not None:  # only with the helper: the SQP, compiled, without record
            again = functools.partial(sqp_solver.solve, cancel=cancel)
        first = again
        if radius is not None:
            first = functools.partial(sqp_solver.solve, trust=radius, record=record, cancel=cancel)
        sol = first(prob, guess(shape, backward))
        if sol.status == "cancelled":
            return (sol,)
        if method != "paper" and _continue(prob, sol):
            return sol, again(prob, sol.z)
        return (sol,)

    if method != "paper":
        if path is not None:
            guesses.insert(0, ("path", False))
        if prob.k >= 3:
            guesses += [("stride", False), ("stride", True)]
    tight = [("line", False), ("turn", False)] + ([("stride", False)] if prob.k >= 3 else [])
    retries = ((_TRUST, _ROUGH), (_TRUST_TIGHT, tight)) if retry else ()
    order: list[StartKey] = [(None, s, b) for s, b in guesses]
    order += [(radius, s, b) for radius, shapes in retries for s, b in shapes]
    starts = Starts(order, run, helper=helper)
    if path is None:
        starts.failed()  # no warm start from k - 1: the first rough guess seldom does it alone
    try:
        return _search_k(prob, method, solve_fn, starts, guesses, retries, tried)
    finally:
        starts.close()


def _search_k(
    prob: Problem,
    method: str,
    solve_fn: SolveFn | None,
    starts: Starts,
    guesses: Sequence[tuple[str, bool]],
    retries: Sequence[tuple[float, Sequence[tuple[str, bool]]]],
    tried: list[Solution],
) -> tuple[Solution | None, list[Solution]]:
    """:func:`_solve_k`'s decisions: which start next, and when to stop."""

    def attempt(key: StartKey) -> Solution:
        sols = starts.get(key)
        tried.extend(sols)
        if not sols[-1].success:
            starts.failed()
        return sols[-1]

    for shape, backward in guesses:
        if shape == "stride" and min(s.goal_error for s in tried) >= _STRIDE_GATE:
            # far from the goal with every rough guess: this k is out of reach
            starts.skip([(None, s, b) for s, b in guesses if s == "stride"])
            break
        sol = attempt((None, shape, backward))
        if sol.success:
            return sol, tried
        if method == "paper" and shape == "turn":
            return None, tried  # two rough trajectories, then Fig. 4 adds a step
    best = min(s.goal_error for s in tried)
    if method != "paper" and solve_fn is None and best < _TRUST_GATE:
        # a near miss: the rough guesses again, with a trust region on the first steps;
        # a very near one also with a tighter region and the long stride
        for radius, shapes in retries:
            if radius == _TRUST_TIGHT and min(s.goal_error for s in tried) >= _TIGHT_GATE:
                break  # not very near, before or with the first region
            for shape, backward in shapes:
                sol = attempt((radius, shape, backward))
                if sol.success:
                    return sol, tried
    return None, tried


def _solver(method: str, *, record: bool, solve_fn: SolveFn | None) -> SolveFn:
    if solve_fn is not None:
        return solve_fn
    if method == "paper":
        return lambda p, z: paper_solver.solve(p, z, record=record)
    return lambda p, z: sqp_solver.solve(p, z, record=record)


_TRUST_GATE = 0.3
"""A k whose closest try came this close to the goal [m, rad] is retried with a trust region."""

_TRUST = 1.0
_TIGHT_GATE = 0.05
"""A k whose closest try came this close [m, rad] is also retried with a tighter region."""
_TRUST_TIGHT = 0.3
_ROUGH = (("line", False), ("turn", False), ("turn", True))
"""Initial trust radius of the near-miss retries [rad; lengths in length_scale_m]."""

_DOWN_GATE = 0.1
"""A k whose closest try came this close to the goal [m, rad] is retried from the plan at k + 1."""

_STRIDE_GATE = 0.1
"""The long-stride guesses are tried only when another guess came this close to the goal [m, rad]."""

_NEAR_TOL = 1e-4
"""A solve that stops at the iteration cap within this of every limit is continued [m, rad]."""


_CONTINUE_GATE = 0.01
"""A solve that ends this close to the goal [m, rad] without meeting it is continued once."""


def _nearly_feasible(prob: Problem, z: FloatArray) -> bool:
    viol = prob.violations(z)
    return max(viol["goal"], viol["clearance"], viol["linear"], viol["bounds"]) < _NEAR_TOL


def _continue(prob: Problem, sol: Solution) -> bool:
    """Continue a failed solve from where it ended: at the iteration cap (or stalled) with every
    limit nearly met, or ended within ``_CONTINUE_GATE`` of the goal (a fresh start, with its
    multipliers, separating axes and stall window reset, may finish such a solve)."""
    if sol.success or sol.status == "limit":
        return False
    if sol.status in ("max_iter", "stalled") and _nearly_feasible(prob, sol.z):
        return True
    return sol.goal_error < _CONTINUE_GATE


def plan(
    goal: Sequence[float],
    *,
    start: Sequence[float] | None = None,
    robot: Robot | str | None = None,
    method: str | None = None,
    energy: bool = True,
    turn: str | None = None,
    final_stance: str = "parallel",
    k_max: int | None = None,
    objective: Objective | None = None,
    max_distance_m: float = DEFAULT_MAX_DISTANCE_M,
    forward: bool | None = None,
    record: bool = False,
    threads: int | None = None,
    scene: Scene | str | os.PathLike[str] | None = None,
    time_limit_s: float | None = None,
) -> Plan:
    """Plan footsteps from ``start`` to ``goal`` (Sec. II-B, Fig. 4), among obstacles if given.

    Args:
        goal: ``(x_d, y_d, theta_d)`` of the final state [m, m, rad]: the final left
            foot and the final segment angle (the robot then faces ``theta_d + pi/2``).
        start: initial state ``(x, y, theta, l1, l2)``; None = (0, 0, 0, 0.19, 0.19).
        robot: a :class:`Robot`, ``"hrp2"``, a TOML path, or None (HRP-2).
        method: ``"sqp"`` (default, exact and fast) or ``"paper"`` (Fig. 4 literally).
        energy: optimise the energy A' (Eq. 25) in the null space; False = f_B alone.
        turn: ``"cw"`` or ``"ccw"`` commands the first stage's turning direction (Sec. III-E).
        final_stance: ``"parallel"`` (the final two feet parallel) or ``"free"``.
        k_max: largest number of SoW to try; None = lower bound + 10.
        objective: weights and desired inputs of V; None = :class:`Objective` defaults.
        max_distance_m: goals farther than this from the start are refused [m].
        forward: forbid backward swings after the first stage; None = True when a
            turn is commanded (the robot turns, then walks forward, as in Fig. 11).
        record: keep the objective history of the accepted solve (for Fig. 12).
        threads: 2 = a helper thread computes the k search's next starts ahead (among
            obstacles: runs the two starts of a k at once); the same plan, sooner on 2 CPUs;
            1 = none; None = :func:`default_threads`
            (``$PIVOTGAIT_THREADS``, else 2 on 2 or more CPUs). Batch workers use 1.
        scene: obstacles to plan among: a :class:`~pivotgait.Scene`, the path of a scene file
            (TOML, JSON or a map_server ``.yaml``), or None for an empty floor (an empty scene
            plans exactly as None does). See :mod:`pivotgait.planning.scene_search`.
        time_limit_s: time limit of a plan among obstacles [s]; None =
            :data:`~pivotgait.planning.scene_search.DEFAULT_TIME_LIMIT_S`. The search then ends
            with an :class:`InfeasibleError` that says it timed out.

    Returns:
        A :class:`Plan` that passed its own check; of 0 SoW when the start already
        stands at the goal. ``plan.k_lower_bound`` is the proved lower bound the k search
        started from.

    Raises:
        InputError: a bad argument (the message names it and its valid range), or a start or
            goal stance within ``clearance_m`` of an obstacle (naming it and the distance).
        InfeasibleError: no plan within ``k_max`` SoW (carries the attempts), no route among
            the obstacles, or the time limit passed.
    """
    t0 = time.perf_counter()
    rob = get_robot(robot)
    obstacles = None if scene is None else as_scene(scene)
    meth = "sqp" if method is None else method
    # a commanded turn (Sec. III-E) sets the desired inputs of Eq. 27 and a first-stage
    # limit (a penalty in the paper method); the default method then also walks forward
    fwd = (turn is not None and meth == "sqp") if forward is None else bool(forward)
    task = prepare(
        robot=rob, start=DEFAULT_START if start is None else start, goal=goal, method=meth, energy=energy,
        turn=turn, final_stance=final_stance, forward=fwd, objective=objective,
        max_distance_m=max_distance_m, k_max=k_max,
    )  # fmt: skip
    n_threads = default_threads() if threads is None else check_threads(threads)
    q0, g_branch, stance = task.start, task.goal_branch, task.final_stance
    among = obstacles is not None and not obstacles.is_empty
    if among and time_limit_s is None:
        time_limit_s = DEFAULT_TIME_LIMIT_S
    search = (
        SceneSearch(task, obstacles, time_limit_s=time_limit_s, t0=t0, threads=n_threads)  # type: ignore[arg-type]
        if among
        else None
    )
    if task.reached():
        standing = _standing(task, t0)
        standing.scene = obstacles
        return standing
    k_simple = task.k_lb
    k_lb = k_simple
    if meth == "sqp":  # the paper method starts at Eq. 5, as Fig. 4 does
        cap = k_simple + 10 if k_max is None else int(k_max)
        k_lb = certified_lower_bound(q0, g_branch, rob, final_stance=stance, k_lb=k_simple, k_cap=cap)
    k_hi = k_lb + 10 if k_max is None else int(k_max)
    k_first = task.k_eq5 if meth == "paper" else k_lb
    attempts = certificate_attempts(min(k_first, k_hi + 1), k_simple)
    if k_first > k_hi:
        raise InfeasibleError(
            f"no plan within k_max = {k_hi} SoW: the goal needs at least {k_lb} SoW "
            f"({task.distance_m:.3f} m away, heading change {math.degrees(g_branch[2] - q0[2]):.1f} deg)",
            tuple(attempts),
        )
    if search is not None:

        def build(prob: Problem, sol: Solution, iterations: int, att: Sequence[Attempt]) -> Plan:
            return make_plan(prob, sol, task.goal, method=meth, iterations=iterations, attempts=att,
                             k_min_eq5=task.k_eq5)  # fmt: skip

        return search.run(k_first=k_first, k_hi=k_hi, attempts=attempts, make_plan=build)
    edge = functools.partial(_at_edge, reach_bound(rob), q0, g_branch, stance) if meth == "sqp" else None
    result = k_search(
        task.problems(), task.goal, k_first=k_first, k_hi=k_hi, method=meth, record=record,
        attempts=attempts, k_min_eq5=task.k_eq5, t0=t0, threads=n_threads, edge=edge,
    )  # fmt: skip
    result.k_lower_bound = k_first
    result.scene = obstacles
    return result


def _standing(task: Task, t0: float) -> Plan:
    """The plan of 0 SoW of a task whose start already reaches the goal (:meth:`Task.reached`)."""
    err = task.start_error()
    result = standing_plan(
        robot=task.robot, start=task.start, goal=task.goal, footsteps=task.start_footsteps(),
        method=task.method, attempts=(Attempt(0, "ok", err, "the start reaches the goal"),),
        k_min_eq5=task.k_eq5, options=plan_options(task),
    )  # fmt: skip
    result.time_ms = (time.perf_counter() - t0) * 1e3
    return result


def plan_options(task: Task | Problem) -> dict[str, Any]:
    """The ``options`` a plan records of its task or problem."""
    return {
        "energy": task.energy,
        "turn": task.turn,
        "final_stance": task.final_stance,
        "forward": task.forward,
    }


def k_search(
    make_problem: Callable[[int], Problem],
    goal: FloatArray,
    *,
    k_first: int,
    k_hi: int,
    method: str,
    record: bool = False,
    attempts: Sequence[Attempt] = (),
    k_min_eq5: int = 0,
    t0: float | None = None,
    solve_fn: SolveFn | None = None,
    label: str | None = None,
    threads: int = 1,
    edge: Callable[[int], bool] | None = None,
) -> Plan:
    """The k search of Sec. II-B: the first k from ``k_first`` up whose plan passes its check.

    At each k, :func:`_solve_k` tries its initial guesses; a k whose closest try
    came within ``_DOWN_GATE`` of the goal is retried once from the next k's plan
    (its stance path squeezed into k stances), so that a plan with one SoW fewer
    is not missed for want of a good guess.

    Args:
        make_problem: the :class:`Problem` at a given k.
        goal: the goal as requested (for the plan's goal error) [m, m, rad].
        k_first: first k tried.
        k_hi: last k tried.
        method: ``"sqp"`` or ``"paper"`` (which solver, which guesses).
        record: keep the objective history of the accepted solve.
        attempts: attempts so far (the certificates below ``k_first``).
        k_min_eq5: Eq. 5's k_min, reported in the plan.
        t0: ``time.perf_counter()`` at the start of planning; None = now.
        solve_fn: replaces the method's solver (the baselines); None = the method's.
        label: the plan's ``method`` field; None = ``method``.
        threads: 2 = a helper thread computes starts ahead (the default SQP without
            ``record`` only; the same plan), 1 = none.
        edge: ``edge(k)``: k lies at the edge of the outer bound of the k-step reachable
            region, where the near-miss retries are left out (:data:`_RETRY_MARGIN`);
            None = never.

    Raises:
        InfeasibleError: no plan within ``k_hi`` SoW.
    """
    t_start = time.perf_counter() if t0 is None else t0
    name = label or method
    g = np.asarray(goal, dtype=float)
    attempts = list(attempts)
    solve = _solver(method, record=record, solve_fn=solve_fn)
    iterations = 0
    best_err = math.inf
    path: tuple[FloatArray, FloatArray] | None = None
    near_miss: tuple[Problem, float] | None = None
    helper = threads == 2 and method == "sqp" and solve_fn is None and not record
    helper = helper and sqp_solver.compiled_loop()
    for k in range(k_first, k_hi + 1):
        prob = make_problem(k)
        retry = edge is None or not edge(k)
        sol, tried = _solve_k(
            prob, method, record=record, path=path, solve_fn=solve_fn, helper=helper, retry=retry
        )
        iterations += sum(s.iterations for s in tried)
        err_k = min(s.goal_error for s in tried)
        best_err = min(best_err, err_k)
        closest = min(tried, key=lambda s: s.goal_error)
        # the warm start of k + 1 from the closest try, made only when k + 1 comes
        path = None
        next_path = functools.partial(stance_path, prob, closest.z) if closest.goal_error < 0.3 else None
        if sol is None:
            path = next_path() if next_path else None
            worst = tried[-1]
            detail = f"{worst.status} after {len(tried)} start(s)"
            detail += "" if retry else "; no retries: at the outer bound's edge"
            attempts.append(Attempt(k, "infeasible", err_k, detail))
            near_miss = (prob, err_k) if method != "paper" and err_k < _DOWN_GATE else None
            continue
        if near_miss is not None and near_miss[0].k == k - 1:
            # k - 1 came close: try it once more from this plan's stance path squeezed
            # into k - 1 stances (the long strides a fewest-steps plan needs)
            low = near_miss[0]
            z_low = solve(low, initial_guess(low, shape="path", path=stance_path(prob, sol.z)))
            iterations += z_low.iterations
            if z_low.success:
                down = make_plan(
                    low, z_low, g, method=name, iterations=iterations, attempts=attempts, k_min_eq5=k_min_eq5
                )
                if not down.check():
                    attempts[-1] = Attempt(k - 1, "ok", down.goal_error, "solved from the k + 1 plan")
                    down.attempts = tuple(attempts)
                    down.time_ms = (time.perf_counter() - t_start) * 1e3
                    return down
        result = make_plan(
            prob, sol, g, method=name, iterations=iterations, attempts=attempts, k_min_eq5=k_min_eq5
        )
        problems = result.check()
        if problems:
            attempts.append(Attempt(k, "limit", err_k, "; ".join(str(v) for v in problems[:3])))
            path = next_path() if next_path else None
            continue
        attempts.append(Attempt(k, "ok", result.goal_error, sol.status))
        result.attempts = tuple(attempts)
        result.time_ms = (time.perf_counter() - t_start) * 1e3
        return result
    raise InfeasibleError(
        f"no plan within k_max = {k_hi} SoW meets every limit; closest goal error "
        f"{best_err:.4g} (needs <= {GOAL_TOL}); tried k = {k_first}..{k_hi}",
        tuple(attempts),
        best_err,
    )


def make_plan(
    prob: Problem,
    sol: Solution,
    goal: FloatArray,
    *,
    method: str,
    iterations: int,
    attempts: Sequence[Attempt] = (),
    k_min_eq5: int = 0,
) -> Plan:
    """A :class:`Plan` from a solution: inputs, states (Eq. 3-4), footsteps, energies, goal error.

    ``time_ms`` is left to the caller (NaN here); every planner (the default, the
    baselines, replanning) builds its plans through this one function.
    """
    p, lam, _ = prob.unpack(sol.z)
    U = inputs_from_chain(prob.start, p, lam)
    states = rollout(prob.start, U)
    A, Ap, _, _ = plan_energy(prob.start, U, robot=prob.robot)
    res = states[-1, :3] - goal
    res[2] = wrap_angle(float(res[2]))
    return Plan(
        robot=prob.robot,
        start=prob.start.copy(),
        goal=np.asarray(goal, dtype=float).copy(),
        inputs=U,
        states=states,
        footsteps=prob.footsteps(sol.z),
        goal_error=float(np.linalg.norm(res)),
        energy_A=A,
        energy_A_prime=Ap,
        iterations=iterations,
        time_ms=math.nan,
        method=method,
        attempts=tuple(attempts),
        k_min_eq5=k_min_eq5,
        options=plan_options(prob),
        solution=sol,
    )
