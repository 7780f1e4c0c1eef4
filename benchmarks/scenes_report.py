#!/usr/bin/env python
"""The obstacle benchmark report: one command writes ``benchmarks/SCENES.md``.

Run: ``python benchmarks/scenes_report.py`` (the full suite of ``benchmarks/scenes/suite.json``),
``--quick`` (five cases, a shorter ARA* budget, to try it), ``--json`` (also the raw numbers to
``benchmarks/log/scenes-<date>.json``), ``--figures DIR`` (the doorway, maze and one clutter plan
as PNGs in DIR, linked from the report). Every case starts from ``(0, 0, 0, 0.19, 0.19)`` on HRP-2.

Per case it runs three planners:

* **pivotgait**: ``pivotgait.plan(goal, scene=..., time_limit_s=...)``; the plan's swings
  (``2 x SoW``), its proved lower bound on k, time, the exact smallest clearances of soles, swing
  sweeps and body sweeps, the energies, and its own exact check (``Plan.check``).
* **IPOPT** (CasADi, the ``[baselines]`` extra) on exactly the problem pivotgait solved last: the
  same k, the same route, the same obstacle rows (``Problem.separation``, as nonlinear
  constraints ``n . P(z) - h >= clearance_m``, :mod:`pivotgait.baselines.ipopt`), from the same
  start (the route guess of :func:`pivotgait.planning.route_guess.route_guess`). For a like-for-like
  time pivotgait's SQP solves that same problem from that same start too; the ratio is IPOPT's
  solve over the SQP's (solver builds excluded). IPOPT's plan then faces the exact check, obstacles
  included: its rows are fixed lines chosen at pivotgait's last round, so a plan that moves far
  from them can fail it.
* **ARA*** (``benchmarks/arastar.py``): an anytime footstep search over a discrete step set within
  HRP-2's limits with exact checks, within its time budget: its swings (the number of swings, the
  final two included, the same count as pivotgait's ``2 x SoW``), the time to its first plan and
  to its best.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import shapely

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT / "src"))

import arastar  # noqa: E402

import pivotgait  # noqa: E402
from pivotgait import HRP2, InfeasibleError, InputError, Scene  # noqa: E402
from pivotgait.model.clearance import footprint_clearances  # noqa: E402
from pivotgait.model.footsteps import Footstep  # noqa: E402
from pivotgait.model.limits import check_footsteps  # noqa: E402
from pivotgait.planning.guess import initial_guess, route_guess  # noqa: E402
from pivotgait.planning.planner import DEFAULT_MAX_DISTANCE_M, make_plan  # noqa: E402
from pivotgait.planning.scene_search import SceneSearch  # noqa: E402
from pivotgait.planning.solvers import sqp as sqp_solver  # noqa: E402
from pivotgait.planning.task import prepare  # noqa: E402

START = (0.0, 0.0, 0.0, 0.19, 0.19)
ARA_EPS0 = 10.0
"""ARA*'s first inflation of the heuristic."""
ARA_EPS_FACTOR = 0.6
"""ARA*'s inflation is multiplied by this after each search, down to 1."""
SCENES = HERE / "scenes"
QUICK = ("door-0.8.toml", "door-0.3.toml", "maze.toml", "disc.toml", "clutter-19.toml")
"""The cases of ``--quick``: the first case of each of these scenes."""
FIGURES = (("door-0.8.toml", "scene_door-0.8.png"), ("maze.toml", "scene_maze.png"),
           ("clutter-19.toml", "scene_clutter-19.png"))  # fmt: skip
"""The plans ``--figures`` draws (the first case of each scene) and their file names."""


def _dims(robot: Any) -> dict[str, float]:
    return {
        "sole_length_m": robot.sole_length_m, "sole_width_m": robot.sole_width_m,
        "body_width_m": robot.body_width_m, "body_depth_m": robot.body_depth_m,
        "step_over_height_m": robot.step_over_height_m,
    }  # fmt: skip


# -- pivotgait -----------------------------------------------------------------------------
def run_pivotgait(
    case: dict[str, Any], scene: Scene, *, time_limit_s: float, repeats: int = 1
) -> tuple[dict[str, Any], Any]:
    """Plan one case ``repeats`` times (the same plan each time: the planner is deterministic);
    its wall and CPU times are the medians of the runs."""
    walls: list[float] = []
    cpus: list[float] = []
    error: Exception | None = None
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        c0 = time.process_time()
        try:
            plan = pivotgait.plan(case["goal"], scene=scene, time_limit_s=time_limit_s)
        except (InfeasibleError, InputError) as e:
            walls.append((time.perf_counter() - t0) * 1e3)
            cpus.append((time.process_time() - c0) * 1e3)
            error = e
            continue
        walls.append(plan.time_ms)
        cpus.append((time.process_time() - c0) * 1e3)
        error = None
    if error is not None:
        msg = str(error)
        reason = (
            "no route" if msg.startswith("no route") else "timed out" if "time limit" in msg else "no plan"
        )
        return {"ok": False, "error": type(error).__name__, "reason": reason, "message": msg,
                "time_ms": statistics.median(walls), "cpu_ms": statistics.median(cpus)}, None  # fmt: skip
    cpu_ms = statistics.median(cpus)
    c = plan.clearances()
    rec = {
        "ok": True,
        "check_ok": not plan.check(),
        "sow": plan.sow,
        "swings": 2 * plan.sow,
        "k_lower_bound": plan.k_lower_bound,
        "at_bound": plan.k_lower_bound is not None and plan.sow == plan.k_lower_bound,
        "time_ms": statistics.median(walls),
        "cpu_ms": cpu_ms,
        "clearance_m": {k: v.distance_m for k, v in c.items()},
        "energy_A_Ns": plan.energy_A,
        "energy_A_prime_N2s": plan.energy_A_prime,
        "separation_rows": 0
        if plan.solution.problem.separation is None
        else len(plan.solution.problem.separation),
    }
    return rec, plan


# -- IPOPT on the same problem ---------------------------------------------------------------
def _route_start(case: dict[str, Any], scene: Scene, prob: Any) -> tuple[Any, str]:
    """The route guess pivotgait's scene search starts from at ``prob``'s k (the route found
    again, as :class:`SceneSearch` finds it), and ``"route"``; should the planner's internals
    have moved, the straight-line guess and ``"line"``, so that the report still runs."""
    try:
        task = prepare(
            robot=HRP2, start=START, goal=case["goal"], method="sqp", energy=True, turn=None,
            final_stance="parallel", forward=False, objective=None, max_distance_m=DEFAULT_MAX_DISTANCE_M,
            k_max=None,
        )  # fmt: skip
        route = SceneSearch(task, scene, time_limit_s=60.0).route
        return route_guess(prob, route), "route"
    except (TypeError, AttributeError, ValueError) as e:
        print(
            f"route guess unavailable ({e!r}): IPOPT and the SQP start from the straight line",
            file=sys.stderr,
        )
        return initial_guess(prob, shape="line"), "line"


def run_ipopt(case: dict[str, Any], scene: Scene, plan: Any, *, plan_cpu_ms: float) -> dict[str, Any]:
    from pivotgait.baselines import ipopt

    prob = plan.solution.problem
    z0, start = _route_start(case, scene, prob)
    ipopt._build(prob)  # the one-off CasADi build, kept out of the solve time
    t = time.process_time()
    sol = ipopt.solve(prob, z0)
    ip_ms = (time.process_time() - t) * 1e3
    t = time.process_time()
    ours = sqp_solver.solve(prob, z0)
    sqp_ms = (time.process_time() - t) * 1e3
    out: dict[str, Any] = {
        "k": prob.k,
        "start": start,
        "rows": 0 if prob.separation is None else len(prob.separation),
        "time_ms": ip_ms,
        "status": sol.status,
        "iterations": sol.iterations,
        "success": bool(sol.success),
        "sqp_time_ms": sqp_ms,
        "sqp_success": bool(ours.success),
        "ratio": ip_ms / sqp_ms if sqp_ms > 0 else math.nan,
        "ratio_plan": ip_ms / plan_cpu_ms if plan_cpu_ms > 0 else math.nan,
    }
    for name, s in (("", sol), ("sqp_", ours)):
        p = make_plan(prob, s, np.asarray(case["goal"], dtype=float), method="ipopt", iterations=s.iterations)
        p.scene = scene
        viol = p.check()
        out[f"{name}check_ok"] = not viol
        out[f"{name}violations"] = [str(v) for v in viol[:3]]
        gaps = [v.value for v in viol if v.limit == "clearance"]
        out[f"{name}min_sole_gap_m"] = min(gaps) if gaps else None
        out[f"{name}energy_A_prime_N2s"] = p.energy_A_prime
        out[f"{name}min_clearance_m"] = min(c.distance_m for c in p.clearances().values())
    return out


# -- ARA* ------------------------------------------------------------------------------------
def run_arastar(case: dict[str, Any], scene: Scene, *, time_limit_s: float) -> tuple[dict[str, Any], Any]:
    t0 = time.process_time()
    obs = arastar.Obstacles.of_scene(scene, step_over_height_m=HRP2.step_over_height_m)
    search = arastar.Search(HRP2, obs, START, case["goal"])
    setup_s = time.process_time() - t0
    res = search.run(
        time_limit_s=time_limit_s, eps0=ARA_EPS0, eps_factor=ARA_EPS_FACTOR, clock=time.process_time
    )
    rec: dict[str, Any] = {
        "ok": res.footsteps is not None,
        "setup_ms": setup_s * 1e3,
        "expansions": res.expansions,
        "timed_out": res.timed_out,
        "budget_s": time_limit_s,
    }
    if res.footsteps is None:
        rec["total_ms"] = (setup_s + res.total_s) * 1e3
        return rec, None
    feet = [Footstep("left" if f.side == "left" else "right", f.x, f.y, f.yaw) for f in res.footsteps]
    c = footprint_clearances(feet, scene, **_dims(HRP2))
    lim = check_footsteps(feet, robot=HRP2)
    rec.update(
        swings=res.swings,
        first_swings=res.first_swings,
        first_ms=(setup_s + res.first_s) * 1e3,
        best_ms=(setup_s + res.history[-1][1]) * 1e3 if res.history else math.nan,
        total_ms=(setup_s + res.total_s) * 1e3,
        clearance_m={k: v.distance_m for k, v in c.items()},
        obstacles_ok=min(v.distance_m for v in c.values()) >= HRP2.clearance_m - 1e-6,
        limit_violations=[str(v) for v in lim[:3]],
    )
    return rec, feet


# -- the report ------------------------------------------------------------------------------
def _f(v: Any, fmt: str = ".0f", none: str = "-") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return none
    return format(v, fmt)


def _yn(v: Any) -> str:
    return "-" if v is None else ("yes" if v else "**no**")


def _pct(xs: list[float], q: float) -> float:
    if not xs:
        return math.nan
    return float(np.percentile(np.asarray(xs), q))


def _machine() -> dict[str, str]:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                text=True, check=True).stdout.strip()  # fmt: skip
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                                capture_output=True, text=True, check=True).stdout  # fmt: skip
        # the report's own outputs (this report, its figures, its logs) do not count as changes
        dirty = [
            line[3:]
            for line in status.splitlines()
            if line[3:].strip()
            and not line[3:].startswith(
                ("benchmarks/SCENES.md", "docs/media/scene_", "benchmarks/log/scenes-")
            )
        ]
        commit += f" (with uncommitted changes: {', '.join(dirty[:5])})" if dirty else ""
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    try:
        load = " / ".join(f"{v:.1f}" for v in os.getloadavg())
    except OSError:
        load = "unknown"
    try:
        import casadi

        cas = str(getattr(casadi, "__version__", "?"))
    except ImportError:
        cas = "not installed"
    return {
        "nproc": str(os.cpu_count()), "cpu": cpu, "commit": commit, "python": platform.python_version(),
        "numpy": np.__version__, "casadi": cas, "pivotgait": str(getattr(pivotgait, "__version__", "?")), "load": load,
        "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
    }  # fmt: skip


def _ipopt_cap() -> int:
    try:
        from pivotgait.baselines import ipopt

        return int(ipopt.IPOPT_OPTIONS["ipopt.max_iter"])
    except ImportError:
        return 0


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    feas = [r for r in rows if r["feasible"]]
    imp = [r for r in rows if not r["feasible"]]
    planned = [r for r in feas if r["pivotgait"]["ok"] and r["pivotgait"]["check_ok"]]
    times = [r["pivotgait"]["time_ms"] for r in planned]
    cpu = [r["pivotgait"]["cpu_ms"] for r in planned]
    ip = [r["ipopt"] for r in planned if r.get("ipopt")]
    both = [r for r in planned if r.get("arastar", {}).get("ok")]
    both_ok = [x for x in ip if x["check_ok"] and x["sqp_success"] and x["sqp_check_ok"]]
    fails = [x for x in ip if not x["check_ok"]]
    cap = _ipopt_cap()
    return {
        "feasible": len(feas),
        "feasible_planned": len(planned),
        "at_bound": sum(1 for r in planned if r["pivotgait"]["at_bound"]),
        "impossible": len(imp),
        "impossible_reported": sum(1 for r in imp if not r["pivotgait"]["ok"]),
        "impossible_times_ms": [r["pivotgait"]["time_ms"] for r in imp],
        "impossible_reasons": [r["pivotgait"].get("reason", "planned!") for r in imp],
        "median_ms": _pct(times, 50),
        "p95_ms": _pct(times, 95),
        "max_ms": max(times) if times else math.nan,
        "median_cpu_ms": _pct(cpu, 50),
        "p95_cpu_ms": _pct(cpu, 95),
        "ipopt_runs": len(ip),
        "ipopt_success": sum(1 for x in ip if x["success"]),
        "ipopt_check_ok": sum(1 for x in ip if x["check_ok"]),
        "median_ipopt_ratio": _pct([x["ratio"] for x in ip], 50),
        "both_solve": len(both_ok),
        "median_ipopt_ratio_both": _pct([x["ratio"] for x in both_ok], 50),
        "ipopt_iteration_cap": cap,
        "ipopt_failures": len(fails),
        "ipopt_failures_at_cap": sum(1 for x in fails if x["iterations"] >= cap),
        "ipopt_worst_sole_gap_m": min(
            (x["min_sole_gap_m"] for x in fails if x.get("min_sole_gap_m") is not None), default=math.nan
        ),
        "ipopt_failures_sole_gap": sum(
            1 for x in fails if x["violations"] and x["violations"][0].startswith("clearance")
        ),
        "median_ipopt_ratio_plan": _pct([x["ratio_plan"] for x in ip], 50),
        "sqp_same_success": sum(1 for x in ip if x["sqp_success"] and x["sqp_check_ok"]),
        "arastar_planned": sum(1 for r in feas if r.get("arastar", {}).get("ok")),
        "both": len(both),
        "median_swing_ratio": _pct([r["pivotgait"]["swings"] / r["arastar"]["swings"] for r in both], 50),
        "min_swing_ratio": min(
            (r["pivotgait"]["swings"] / r["arastar"]["swings"] for r in both), default=math.nan
        ),
        "max_swing_ratio": max(
            (r["pivotgait"]["swings"] / r["arastar"]["swings"] for r in both), default=math.nan
        ),
    }


def _case_name(r: dict[str, Any]) -> str:
    name = r["scene"].removesuffix(".toml")
    return name if r["index"] == 0 else f"{name} #{r['index']}"


def render(
    rows: list[dict[str, Any]], s: dict[str, Any], meta: dict[str, Any], figures: list[tuple[str, str]]
) -> str:
    m = meta["machine"]
    out = [
        "# Obstacle benchmark: pivotgait, IPOPT on the same problem, ARA*",
        "",
        "Written by `benchmarks/scenes_report.py` (do not edit by hand). The scenes, their sources and",
        "how to run: [scenes/README.md](scenes/README.md). Every case starts from `(0, 0, 0, 0.19, 0.19)`",
        "on HRP-2 (the robot facing +y).",
        "",
        "## Summary",
        "",
        f"- Feasible cases planned: **{s['feasible_planned']} / {s['feasible']}** (each plan passes its own",
        f"  exact check, obstacles included); at the proved lower bound on k: {s['at_bound']} of them.",
        f"- Impossible cases reported impossible: **{s['impossible_reported']} / {s['impossible']}** "
        f"({', '.join(f'{rs}, {_f(t)} ms' for rs, t in zip(s['impossible_reasons'], s['impossible_times_ms'], strict=True))}).",
        f"- pivotgait plan time over the planned cases: median **{_f(s['median_ms'])} ms**, "
        f"p95 **{_f(s['p95_ms'])} ms**, max {_f(s['max_ms'])} ms wall time;",
        f"  CPU time median {_f(s['median_cpu_ms'])} ms, p95 {_f(s['p95_cpu_ms'])} ms "
        f"(time limit {meta['time_limit_s']:g} s of wall time).",
        f"- IPOPT on the same final problem (same k, route, start and obstacle rows): solved "
        f"{s['ipopt_success']} / {s['ipopt_runs']},",
        f"  its plan passes the exact check in {s['ipopt_check_ok']} / {s['ipopt_runs']} (pivotgait's SQP, one solve of that",
        f"  same problem from that same start: {s['sqp_same_success']} / {s['ipopt_runs']}). Median CPU time ratio",
        f"  **IPOPT / pivotgait SQP = {_f(s['median_ipopt_ratio_both'], '.1f')}** on the {s['both_solve']} cases both solve "
        f"({_f(s['median_ipopt_ratio'], '.1f')} over all {s['ipopt_runs']});",
        f"  IPOPT's one solve / pivotgait's whole plan (route, bound, k search, re-linearisations):"
        f" {_f(s['median_ipopt_ratio_plan'], '.2f')}.",
        f"- ARA* ({meta['arastar_s']:g} s CPU budget): planned {s['arastar_planned']} / {s['feasible']} feasible cases; "
        f"on the {s['both']} both plan,",
        f"  median swing ratio **pivotgait / ARA* = {_f(s['median_swing_ratio'], '.2f')}** "
        f"(range {_f(s['min_swing_ratio'], '.2f')} .. {_f(s['max_swing_ratio'], '.2f')}).",
        f"- Machine: {m['nproc']} CPUs, {m['cpu']}; load average at the start {m['load']}; Python {m['python']},",
        f"  numpy {m['numpy']}, casadi {m['casadi']}, pivotgait {m['pivotgait']}.",
        f"- Date: {m['date']}; commit: `{m['commit']}`.",
        f"- Command: `{meta['command']}`.",
        "",
        "Swings: pivotgait's are `2 x SoW`; ARA*'s are its number of swings, the final two onto the",
        "goal stance included: the same count. The machine is shared with other work, so wall times",
        "vary with its load: pivotgait's time limit is wall time (`--time-limit`), each of its times is",
        f"the median of {meta.get('repeats', 1)} runs of the case (the same plan each run), and the report gives",
        "its CPU time beside it; IPOPT, the SQP on the same problem and ARA* (its budget too) are",
        "timed in CPU time (`time.process_time`), which the load changes far less. Compare the",
        "numbers within this report, not with other runs.",
        "",
        "## pivotgait",
        "",
        "| case | goal (x, y, theta) | feasible | planned | swings (2 x SoW) | k bound | k = bound | time [ms] "
        "| CPU [ms] | sole [m] | swing [m] | body [m] | A' [N² s] | A [N s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        p = r["pivotgait"]
        g = ", ".join(f"{v:.2f}" for v in r["goal"])
        if p["ok"]:
            c = p["clearance_m"]
            planned = "yes" if p["check_ok"] else "**check fails**"
            out.append(
                f"| {_case_name(r)} | {g} | {'yes' if r['feasible'] else 'no'} | {planned} | {p['swings']} "
                f"| {p['k_lower_bound']} | {'yes' if p['at_bound'] else 'no'} | {_f(p['time_ms'])} | {_f(p['cpu_ms'])} "
                f"| {c['sole']:.3f} | {c['swing']:.3f} | {c['body']:.3f} | {p['energy_A_prime_N2s']:,.0f} "
                f"| {p['energy_A_Ns']:,.1f} |"
            )
        else:
            out.append(
                f"| {_case_name(r)} | {g} | {'yes' if r['feasible'] else 'no'} | no: {p['reason']} | - | - | - "
                f"| {_f(p['time_ms'])} | {_f(p['cpu_ms'])} | - | - | - | - | - |"
            )
    out += ["", "Failures and refusals:", ""]
    for r in rows:
        if not r["pivotgait"]["ok"]:
            out.append(f"- {_case_name(r)}: {r['pivotgait']['message']}")
    out += [
        "",
        "## IPOPT on the same problem",
        "",
        "The final problem pivotgait solved (its k, its obstacle rows as nonlinear constraints), solved by",
        "IPOPT and again by pivotgait's SQP, both from the route guess"
        + (
            ""
            if all(r["ipopt"].get("start", "route") == "route" for r in rows if r.get("ipopt"))
            else " (the straight line where the route guess was unavailable)"
        )
        + "; `check` is the plan's exact check",
        "(limits, goal, obstacles with exact distances).",
        "",
        "| case | k | obstacle rows | IPOPT CPU [ms] | IPOPT status | iterations | IPOPT solved | IPOPT check "
        "| SQP CPU [ms] | SQP check | ratio IPOPT / SQP | IPOPT A' [N² s] | SQP A' [N² s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        x = r.get("ipopt")
        if not x:
            continue
        out.append(
            f"| {_case_name(r)} | {x['k']} | {x['rows']} | {_f(x['time_ms'])} | {x['status']} | {x['iterations']} "
            f"| {_yn(x['success'])} | {_yn(x['check_ok'])} | {_f(x['sqp_time_ms'])} "
            f"| {_yn(x['sqp_success'] and x['sqp_check_ok'])} | {_f(x['ratio'], '.1f')} "
            f"| {x['energy_A_prime_N2s']:,.0f} | {x['sqp_energy_A_prime_N2s']:,.0f} |"
        )
    bad = [r for r in rows if r.get("ipopt") and not r["ipopt"]["check_ok"]]
    if bad:
        out += [
            "",
            f"IPOPT plans that fail the exact check: {s['ipopt_failures']}; {s['ipopt_failures_at_cap']} of them stop at",
            f"IPOPT's iteration cap ({s['ipopt_iteration_cap']}, `pivotgait.baselines.ipopt.IPOPT_OPTIONS`), and in "
            f"{s['ipopt_failures_sole_gap']} the first",
            "limit broken is the clearance of the two soles of a swing (`clearance`: the separating-axis gap,",
            "a maximum over four axes, which is not smooth where the axis changes); the smallest such gap is",
            f"{_f(s['ipopt_worst_sole_gap_m'] * 1e3, '.2f')} mm (the limit: 10 mm). pivotgait's SQP keeps a memory of the separating axis (with hysteresis) for",
            "that row; IPOPT sees the derivative of whichever axis is active. The failures:",
            "",
        ]
        for r in bad:
            out.append(
                f"- {_case_name(r)}: {r['ipopt']['status']}; {'; '.join(r['ipopt']['violations']) or '-'}"
            )
    out += [
        "",
        "## ARA*",
        "",
        f"`benchmarks/arastar.py` with a budget of {meta['arastar_s']:g} s of CPU time (the heuristic inflated by "
        f"{meta.get('arastar_eps0', ARA_EPS0):g} first, then",
        f"by {meta.get('arastar_eps_factor', ARA_EPS_FACTOR):g} times the last after each search, down to 1, "
        "while the budget lasts); its times are CPU time, the",
        "set-up of its distance grids included. `obstacles` is its plan's exact clearance check (circles",
        "exact). A case it does not plan within the budget is not proved impossible: the search ran out",
        "of time.",
        "",
        "| case | feasible | ARA* planned | first plan swings | first plan CPU [ms] | best swings | best at CPU [ms] "
        "| expansions | obstacles | pivotgait swings | swing ratio pivotgait / ARA* |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        a = r.get("arastar")
        if not a:
            continue
        p = r["pivotgait"]
        ps = p["swings"] if p["ok"] else None
        if a["ok"]:
            ratio = _f(ps / a["swings"], ".2f") if ps is not None else "-"
            out.append(
                f"| {_case_name(r)} | {'yes' if r['feasible'] else 'no'} | yes | {a['first_swings']} | {_f(a['first_ms'])} "
                f"| {a['swings']} | {_f(a['best_ms'])} | {a['expansions']} | {_yn(a['obstacles_ok'])} | {_f(ps, 'd')} "
                f"| {ratio} |"
            )
        else:
            out.append(
                f"| {_case_name(r)} | {'yes' if r['feasible'] else 'no'} | no (in {_f(a['total_ms'])} ms) | - | - | - | - "
                f"| {a['expansions']} | - | {_f(ps, 'd')} | - |"
            )
    if figures:
        out += ["", "## Figures", "",
                "Tall obstacles dark, left soles blue, right soles red (the start stance dashed), swing sweeps",
                "green dashed, the body rectangle of every stance orange, the body centre's path grey.", ""]  # fmt: skip
        for title, rel in figures:
            out += [f"![{title}]({rel})", ""]
    return "\n".join(out).rstrip() + "\n"


def draw(case: dict[str, Any], scene: Scene, plan: Any, ara_feet: Any, path: Path) -> None:
    from pivotgait.plot import new_figure, save_figure
    from pivotgait.plot_scene import plot_footsteps_among, plot_obstacles, plot_scene_plan, scene_legend

    panels = 2 if ara_feet is not None else 1
    fig = new_figure(width_in=5.0 * panels, height_in=5.4)
    axes = [fig.add_subplot(1, panels, i + 1) for i in range(panels)]
    x0, y0, x1, y1 = (float(v) for v in _bounds(scene, plan))
    view = (x0, x1, y0, y1)
    name = case["scene"].removesuffix(".toml")
    plot_scene_plan(plan, scene, axes[0], view=view, legend=True,
                    title=f"{name}: pivotgait, {plan.sow} SoW ({2 * plan.sow} swings), {plan.time_ms:.0f} ms")  # fmt: skip
    if ara_feet is not None:
        ax = axes[1]
        plot_obstacles(scene, ax, step_over_height_m=HRP2.step_over_height_m)
        plot_footsteps_among(ara_feet, HRP2, ax)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.set_title(f"{name}: ARA*, {len(ara_feet) - 2} swings", fontsize=8)
        ax.legend(handles=scene_legend(), loc="best", fontsize=6)
    save_figure(fig, path, dpi=130)


def _bounds(scene: Scene, plan: Any) -> tuple[float, float, float, float]:
    """``(x0, y0, x1, y1)``: a square about the plan's footsteps with a margin, kept inside the
    scene's obstacles' bounding box where that is smaller [m]."""
    F = np.array([(f.x, f.y) for f in plan.footsteps])
    lo, hi = F.min(axis=0), F.max(axis=0)
    centre = 0.5 * (lo + hi)
    half = 0.5 * float((hi - lo).max()) + 0.7
    b = np.asarray(shapely.union_all([o.geometry for o in scene.obstacles]).bounds)
    x0, x1 = max(centre[0] - half, b[0] - 0.05), min(centre[0] + half, b[2] + 0.05)
    y0, y1 = max(centre[1] - half, b[1] - 0.05), min(centre[1] + half, b[3] + 0.05)
    return float(x0), float(y0), float(x1), float(y1)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="five cases and a 3 s ARA* budget, to try it")
    ap.add_argument("--json", action="store_true", help="also write the raw numbers to benchmarks/log/")
    ap.add_argument(
        "--figures", metavar="DIR", help="draw the doorway, maze and one clutter plan as PNGs in DIR"
    )
    ap.add_argument("--out", default=str(HERE / "SCENES.md"), help="the report to write")
    ap.add_argument(
        "--time-limit", type=float, default=20.0, help="pivotgait's time limit per case [s] (wall time)"
    )
    ap.add_argument(
        "--arastar-time", type=float, default=None, help="ARA*'s budget per case [s] (10; 3 quick)"
    )
    ap.add_argument(
        "--repeats", type=int, default=3, help="runs of pivotgait per case; its times are their medians (3)"
    )
    ap.add_argument("--no-ipopt", action="store_true", help="skip IPOPT")
    ap.add_argument("--no-arastar", action="store_true", help="skip ARA*")
    ap.add_argument("--from-json", metavar="FILE", help="only render the report again from a --json log")
    args = ap.parse_args(argv)
    if args.from_json:
        data = json.loads(Path(args.from_json).read_text())
        logged = data["cases"]
        Path(args.out).write_text(
            render(logged, summary(logged), data["meta"], data["meta"].get("figures", []))
        )
        print(f"wrote {args.out}")
        return 0
    ara_s = args.arastar_time if args.arastar_time is not None else (3.0 if args.quick else 10.0)
    suite = json.loads((SCENES / "suite.json").read_text())
    seen: dict[str, int] = {}
    cases = []
    for c in suite:
        i = seen.get(c["scene"], 0)
        seen[c["scene"]] = i + 1
        if args.quick and (c["scene"] not in QUICK or i > 0):
            continue
        cases.append({**c, "index": i})
    meta = {
        "machine": _machine(),
        "command": " ".join(
            ["python benchmarks/scenes_report.py", *(argv if argv is not None else sys.argv[1:])]
        ),
        "time_limit_s": args.time_limit,
        "repeats": args.repeats,
        "arastar_s": ara_s,
        "arastar_eps0": ARA_EPS0,
        "arastar_eps_factor": ARA_EPS_FACTOR,
    }
    want_ipopt = not args.no_ipopt
    if want_ipopt:
        try:
            import casadi  # noqa: F401
        except ImportError:
            print("casadi is not installed (the [baselines] extra): IPOPT skipped", file=sys.stderr)
            want_ipopt = False
    fig_dir = Path(args.figures) if args.figures else None
    fig_for = {s: f for s, f in FIGURES}
    figures: list[tuple[str, str]] = []
    rows: list[dict[str, Any]] = []
    pivotgait.plan((0.3, 0.3, 0.0))  # warm-up: first imports and kernel loads out of the first case
    for c in cases:
        scene = Scene.load(SCENES / c["scene"])
        row: dict[str, Any] = {
            "scene": c["scene"],
            "index": c["index"],
            "goal": c["goal"],
            "feasible": c["feasible"],
        }
        row["pivotgait"], plan = run_pivotgait(c, scene, time_limit_s=args.time_limit, repeats=args.repeats)
        if want_ipopt and plan is not None:
            row["ipopt"] = run_ipopt(c, scene, plan, plan_cpu_ms=row["pivotgait"]["cpu_ms"])
        ara_feet = None
        if not args.no_arastar:
            row["arastar"], ara_feet = run_arastar(c, scene, time_limit_s=ara_s)
        rows.append(row)
        p = row["pivotgait"]
        print(
            f"{_case_name(row):16s} pivotgait {'ok ' + str(p['swings']) if p['ok'] else p['reason']:12s} "
            f"{p['time_ms']:8.0f} ms"
            + (f" | IPOPT {row['ipopt']['status']} {row['ipopt']['time_ms']:.0f} ms check "
               f"{row['ipopt']['check_ok']}" if row.get("ipopt") else "")
            + (f" | ARA* {row['arastar'].get('swings')}" if row.get("arastar") else ""),
            flush=True,
        )  # fmt: skip
        if fig_dir is not None and plan is not None and c["index"] == 0 and c["scene"] in fig_for:
            path = fig_dir / fig_for[c["scene"]]
            draw(c, scene, plan, ara_feet, path)
            rel = os.path.relpath(path.resolve(), Path(args.out).resolve().parent)
            figures.append((c["scene"].removesuffix(".toml"), rel))
    meta["figures"] = figures
    s = summary(rows)
    out = Path(args.out)
    out.write_text(render(rows, s, meta, figures))
    print(f"wrote {out}")
    if args.json:
        log = (
            HERE
            / "log"
            / f"scenes-{_dt.datetime.now(_dt.UTC).strftime('%Y-%m-%d')}{'-quick' if args.quick else ''}.json"
        )
        log.parent.mkdir(exist_ok=True)
        log.write_text(
            json.dumps({"meta": meta, "summary": s, "cases": rows}, indent=1, default=float) + "\n"
        )
        print(f"wrote {log}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
