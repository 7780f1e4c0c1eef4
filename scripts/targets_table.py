"""Print the table of the paper's targets A, B, C, with and without energy, in both methods.

Usage: python scripts/targets_table.py [--methods sqp paper]
"""

from __future__ import annotations

import argparse
import math
import platform
import time

import pivotgait

TARGETS = {"A": ((1.0, 1.0, 0.0), None), "B": ((1.0, 1.0, math.pi), "cw"), "C": ((1.0, -1.0, 0.0), "cw")}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--methods", nargs="+", default=["sqp", "paper"])
    args = ap.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}")
    print("| method | target | energy | SoW | goal error | A [N s] | A' [N^2 s] | iterations | time [ms] | check |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for method in args.methods:
        for name, (goal, turn) in TARGETS.items():
            for energy in (False, True):
                t0 = time.perf_counter()
                try:
                    p = pivotgait.plan(goal, method=method, energy=energy, turn=turn)
                except pivotgait.InfeasibleError as exc:
                    dt = (time.perf_counter() - t0) * 1e3
                    print(f"| {method} | {name} | {energy} | - | {exc.closest_goal_error:.2g} | - | - | - | {dt:.0f} | infeasible: {exc} |")
                    continue
                ok = "pass" if not p.check() else "FAIL"
                print(
                    f"| {method} | {name} | {energy} | {p.sow} | {p.goal_error:.1e} | {p.energy_A:.2f} | "
                    f"{p.energy_A_prime:.1f} | {p.iterations} | {p.time_ms:.0f} | {ok} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
