"""Latency of ``pivotgait view``: a goal change until the new plan is drawn.

For each of N goals beyond and before the doorway of examples/scenes/doorway.toml the
viewer's goal is moved through its Python API (the path a drag of the gizmo takes), and
three times are taken from the change:

* ``plan``: the planner's own time (``Plan.time_ms``);
* ``server``: the plan drawn on the server (soles, numbers, bodies and panel sent);
* ``page``: the page has applied the new plan: the panel in headless Chromium shows the new
  plan's number, timed in the page by a MutationObserver armed just before the change (the
  server sends the plan's nodes and its panel in one atomic bundle, so the panel changes
  when the page's scene holds the new plan; the websocket round included);
* ``frame``: the frame after that one has been rendered (two animation frames after the
  panel changed), which on this machine is software WebGL (SwiftShader, no GPU);
* ``render``: for scale, the longest frame interval after a change of nothing but one small
  marker: what one frame costs this page's software renderer at this size.

Before each goal the benchmark waits until the page is quiet (its frames back to the
display's rate), as a user looking at a plan before dragging again.

Then a drag: 60 goal updates at 60 Hz along a line; it reports how many plans ran (the
worker drops stale requests) and the time from the last update to its plan drawn.

Printed as a markdown table, not asserted. Needs the [view] extra; the browser column
needs ``playwright`` and /usr/bin/chromium (else it is left out).

    .venv-view/bin/python benchmarks/view_latency.py [--goals 20] [--out FILE.md] [--screenshot FILE.png]

``--screenshot`` also saves the page with its first plan (docs/media/viewer-doorway.png).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from support.browser import CHROMIUM, CHROMIUM_ARGS, QUIET_JS, free_port  # noqa: E402

SCENE = ROOT / "examples" / "scenes" / "doorway.toml"


def goals(n: int, seed: int = 7) -> list[tuple[float, float, float]]:
    """Goals (x, y, heading): two in three beyond the door, one in three before it."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        far = i % 3 != 2
        x = float(rng.uniform(-0.8, 0.8))
        y = float(rng.uniform(1.7, 3.0) if far else rng.uniform(0.3, 0.6))
        heading = math.pi / 2 + float(rng.uniform(-0.6, 0.6))
        out.append((round(x, 3), round(y, 3), round(heading, 3)))
    return out


def stats(values: list[float]) -> str:
    if not values:
        return "- | - | -"
    v = sorted(values)
    p90 = v[min(len(v) - 1, math.ceil(0.9 * len(v)) - 1)]
    return f"{statistics.median(v):.0f} | {p90:.0f} | {v[-1]:.0f}"


ARM = """text => {
  window.__seen = null;
  window.__frame = null;
  const t0 = performance.now();
  const check = () => {
    if (window.__seen === null && document.body.innerText.includes(text)) {
      window.__seen = performance.now() - t0;
      window.__obs.disconnect();
      requestAnimationFrame(() => requestAnimationFrame(() => { window.__frame = performance.now() - t0; }));
    }
  };
  if (window.__obs) window.__obs.disconnect();
  window.__obs = new MutationObserver(check);
  window.__obs.observe(document.body, {subtree: true, childList: true, characterData: true});
}"""

LONGEST_FRAME = """() => new Promise(done => {
  const t = [performance.now()];
  const tick = () => {
    t.push(performance.now());
    if (t.length < 8) requestAnimationFrame(tick);
    else done(Math.max(...t.slice(1).map((v, i) => v - t[i])));
  };
  requestAnimationFrame(tick);
})"""
"""The longest of the next seven frame intervals [ms] (the one that rendered a change)."""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--goals", type=int, default=20)
    ap.add_argument("--out", help="also write the markdown into this file")
    ap.add_argument("--screenshot", help="also save the page with its first plan as this PNG")
    ap.add_argument(
        "--dpr", type=float, help="render at this fixed device-pixel ratio (viser's ?fixedDpr=; default: adaptive)"
    )
    args = ap.parse_args()

    from pivotgait.view.app import Viewer

    load_before = os.getloadavg()[0]

    viewer = Viewer(SCENE, port=free_port())
    viewer.wait_drawn(1, timeout_s=60)
    page = browser = pw = None
    if os.access(CHROMIUM, os.X_OK):
        try:
            from playwright.sync_api import sync_playwright

            pw = sync_playwright().start()
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(viewer.url + (f"?fixedDpr={args.dpr}" if args.dpr else ""))
            page.wait_for_selector("text=k lower bound", timeout=60_000)
        except ImportError:
            page = None
    viewer.wait_walk(timeout_s=60)
    if page is not None and args.screenshot:
        close = page.locator(".mantine-Notification-closeButton")  # the "software WebGL" notice
        if close.count():
            close.first.click()
        page.wait_for_timeout(2000)
        page.screenshot(path=args.screenshot)
    warm = viewer.set_goal(0.0, 2.0, math.pi / 2 + 0.1)  # not counted: the page's first plan
    viewer.wait_drawn(warm or 1, timeout_s=60)
    viewer.wait_walk(timeout_s=60)
    rows = []
    plan_ms, server_ms, browser_ms, frame_ms, render_ms = [], [], [], [], []
    failed = 0
    marker = viewer.server.scene.add_icosphere("/bench/marker", radius=0.01, color=(0, 0, 0), position=(5, 5, 0))
    for g in goals(args.goals):
        if page is not None:
            page.evaluate(QUIET_JS)
            marker.position = (5.0, 5.0 + 0.01 * len(rows), 0.0)
            render_ms.append(float(page.evaluate(LONGEST_FRAME)))
            page.evaluate(QUIET_JS)
        if page is not None:  # the next request's number, shown when its plan is drawn
            page.evaluate(ARM, f"plan #{viewer._planner.last_seq + 1}:")
        t0 = time.perf_counter()
        seq = viewer.set_goal(*g)
        assert seq is not None
        outcome = viewer.wait_drawn(seq, timeout_s=60)
        t_server = (time.perf_counter() - t0) * 1e3
        t_browser = t_frame = math.nan
        if page is not None and outcome.error is None:
            page.wait_for_function("() => window.__frame !== null", timeout=60_000)
            t_browser, t_frame = (float(v) for v in page.evaluate("() => [window.__seen, window.__frame]"))
        if outcome.error is None:
            plan_ms.append(outcome.result.time_ms)
            server_ms.append(t_server)
            if page is not None:
                browser_ms.append(t_browser)
                frame_ms.append(t_frame)
            rows.append((g, outcome.result.sow, outcome.result.time_ms, t_server, t_browser, t_frame))
        else:
            failed += 1
            rows.append((g, None, math.nan, t_server, t_browser, t_frame))
        viewer.wait_walk(timeout_s=60)  # the next goal starts from a quiet viewer

    # a drag: 60 updates at 60 Hz
    viewer.set_goal(-0.6, 2.0, math.pi / 2)
    viewer.wait_walk(timeout_s=60)
    runs_before = viewer.plans_run
    seq = 0
    for i in range(60):
        seq = viewer.set_goal(-0.6 + 0.02 * i, 2.0, math.pi / 2) or seq
        time.sleep(1 / 60)
    t_last = time.perf_counter()
    out = viewer.wait_drawn(seq, timeout_s=60)
    drag_ms = (time.perf_counter() - t_last) * 1e3
    drag_runs = viewer.plans_run - runs_before

    lines = [
        f"# view latency: goal change -> new plan drawn ({len(rows)} goals, doorway scene)",
        "",
        f"python {platform.python_version()}, {platform.machine()}, {os.cpu_count()} CPUs "
        f"(load average {load_before:.1f} before, {os.getloadavg()[0]:.1f} after: the CPUs are shared); "
        f"browser: {'headless Chromium, software WebGL (SwiftShader)' if page is not None else 'none'}"
        f"{f', fixed device-pixel ratio {args.dpr}' if args.dpr else ''}",
        "",
        f"command: `{' '.join(['python', *sys.argv])}`",
        "",
        "| time from the goal change [ms] | median | p90 | max |",
        "|---|---|---|---|",
        f"| plan (Plan.time_ms) | {stats(plan_ms)} |",
        f"| drawn on the server | {stats(server_ms)} |",
        f"| applied in the page (panel and scene) | {stats(browser_ms)} |",
        f"| next frame rendered (software WebGL) | {stats(frame_ms)} |",
        f"| for scale: one frame after a one-marker change | {stats(render_ms)} |",
        "",
        f"infeasible goals: {failed} of {len(rows)}.",
        "",
        "The page applies the plan within the first rows; the frame rows add the rendering of this "
        "1280 x 800 page by a software rasteriser (SwiftShader: this machine has no GPU), whose "
        "cost the last row gives for a change of nothing but one marker.",
        "",
        f"drag: 60 goal updates at 60 Hz; last update -> its plan drawn: {drag_ms:.0f} ms; "
        f"plans run during the drag: {drag_runs} of 60 requests; "
        f"last plan {'ok' if out.error is None else 'failed: ' + str(out.error)}",
        "",
        "| goal (x, y, heading) | SoW | plan [ms] | server [ms] | page [ms] | frame [ms] |",
        "|---|---|---|---|---|---|",
    ]
    for g, sow, p, ts, tb, tf in rows:
        lines.append(
            f"| {g} | {sow if sow is not None else 'infeasible'} | {p:.0f} | {ts:.0f} | {tb:.0f} | {tf:.0f} |"
        )
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        Path(args.out).write_text(text)
    if browser is not None:
        browser.close()
    if pw is not None:
        pw.stop()
    viewer.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
