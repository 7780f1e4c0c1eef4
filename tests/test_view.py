"""``pivotgait view`` in a real browser: headless Chromium driven by Playwright.

Needs the [view] extra (viser), ``playwright`` from PyPI and the Debian ``chromium``
binary; nothing downloads (Playwright launches /usr/bin/chromium, never its own).
"""

from __future__ import annotations

import importlib.util
import io
import json
import math
import os
import socket
import threading
import time
from pathlib import Path

import pytest

from support.browser import CHROMIUM, CHROMIUM_ARGS, QUIET_JS, free_port

_missing = [m for m in ("viser", "playwright") if importlib.util.find_spec(m) is None]
if _missing:
    pytest.skip(f"needs {', '.join(_missing)} (pip install -e '.[view]' playwright)", allow_module_level=True)
if not os.access(CHROMIUM, os.X_OK):
    pytest.skip(
        f"needs the chromium binary at {CHROMIUM} (apt-get install chromium)", allow_module_level=True
    )

import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402
from playwright.sync_api import sync_playwright  # noqa: E402

import pivotgait  # noqa: E402
from pivotgait import cli  # noqa: E402
from pivotgait.view import app as view_app  # noqa: E402
from pivotgait.view import serve  # noqa: E402
from pivotgait.view.drawing import LEFT_RGB, RIGHT_RGB  # noqa: E402
from pivotgait.view.editing import SceneModel  # noqa: E402
from pivotgait.view.replanner import Replanner  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DOORWAY = ROOT / "examples" / "scenes" / "doorway.toml"
WAIT_S = 60.0
VIEWPORT = {"width": 1280, "height": 800}
PANEL_LEFT_PX = 900
GIZMO_X_RGB = (249, 45, 104)  # viser's transform gizmo draws its x axis in this red  # at a 1280 px wide viewport the panel lies right of this


@pytest.fixture(scope="module")
def viewer():
    v = view_app.Viewer(DOORWAY, port=free_port())
    v.wait_drawn(1, timeout_s=WAIT_S)
    yield v
    v.stop()


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def page(viewer, browser):
    p = browser.new_page(viewport=VIEWPORT)
    messages: list[tuple[str, str]] = []
    p.on("console", lambda m: messages.append((m.type, m.text)))
    p.on("pageerror", lambda e: messages.append(("pageerror", str(e))))
    p.on("requestfailed", lambda r: messages.append(("requestfailed", r.url)))
    p.messages = messages  # type: ignore[attr-defined]
    p.goto(viewer.url)
    p.wait_for_selector("text=k lower bound", timeout=WAIT_S * 1000)
    yield p
    p.close()


def go(viewer, x, y, heading):
    seq = viewer.set_goal(x, y, heading)
    assert seq is not None
    return seq, viewer.wait_drawn(seq, timeout_s=WAIT_S)


def shot(page) -> np.ndarray:
    """The 3-D view as pixels (left of the panel, whose buttons are blue too)."""
    img = np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB")).astype(int)
    return img[:, :PANEL_LEFT_PX]


def near(img: np.ndarray, rgb, tol: int = 60) -> int:
    """Pixels whose colour lies within ``tol`` of ``rgb`` (per channel), shading allowed."""
    return int((np.abs(img - np.asarray(rgb)).max(axis=2) <= tol).sum())


def shot_until(page, ok, *, timeout_s: float = WAIT_S) -> np.ndarray:
    """Screenshots until ``ok(pixels)`` holds (the page fades in and renders in software)."""
    deadline = time.monotonic() + timeout_s
    while True:
        img = shot(page)
        if ok(img) or time.monotonic() > deadline:
            return img
        page.wait_for_timeout(250)


def drag_red_arrow(page, *, columns: slice, dx: int, dy: int) -> None:
    """Drag the red x-axis arrow of the gizmo seen in ``columns`` of the page by (dx, dy) px."""

    def red(im):
        return np.abs(im - np.asarray(GIZMO_X_RGB)).max(axis=2) <= 20

    page.evaluate(QUIET_JS)  # the page has drawn the gizmo where the server put it
    img = shot_until(page, lambda im: red(im)[:, columns].sum() > 20)
    ys, xs = np.nonzero(red(img)[:, columns])
    assert len(xs) > 20, "the gizmo is not on screen"
    x0, y0 = float(np.median(xs)) + columns.start, float(np.median(ys))
    page.mouse.move(x0 + 30, y0 + 30)
    page.wait_for_timeout(300)
    page.mouse.move(x0, y0)  # hover first: the gizmo picks its handle on pointer moves
    page.wait_for_timeout(1000)
    page.mouse.down()
    page.wait_for_timeout(500)
    for i in range(1, 16):
        page.mouse.move(x0 + dx * i / 15, y0 + dy * i / 15)
        page.wait_for_timeout(150)
    page.mouse.up()


def wait_text(page, text: str) -> None:
    page.wait_for_function("t => document.body.innerText.includes(t)", arg=text, timeout=WAIT_S * 1000)


# -- the page ------------------------------------------------------------------------
def test_page_loads_without_console_error(page, viewer):
    wait_text(page, "SoW")
    errors = [m for m in page.messages if m[0] in ("error", "pageerror", "requestfailed")]
    assert errors == []
    assert "Connected!" in " ".join(text for _, text in page.messages)


def test_screenshot_shows_the_soles(page, viewer):
    seq, outcome = go(viewer, 0.0, 2.0, math.pi / 2)
    assert outcome.error is None
    wait_text(page, f"plan #{seq}")
    img = shot_until(page, lambda im: min(near(im, LEFT_RGB), near(im, RIGHT_RGB)) > 150)
    assert img.std() > 10.0, "blank screenshot"
    shown = near(img, LEFT_RGB), near(img, RIGHT_RGB)
    viewer.set_plan_visible(False)
    hidden_img = shot_until(page, lambda im: near(im, LEFT_RGB) < shown[0] / 4)
    viewer.set_plan_visible(True)
    hidden = near(hidden_img, LEFT_RGB), near(hidden_img, RIGHT_RGB)
    if os.environ.get("VIEW_DEBUG"):
        Image.fromarray(img.astype(np.uint8)).save("/tmp/vw/shown.png")
        Image.fromarray(hidden_img.astype(np.uint8)).save("/tmp/vw/hidden.png")
    # both sole colours are on screen, and they come from the plan's soles
    assert shown[0] > 150 and shown[1] > 150, (shown, hidden)
    assert shown[0] > 3 * hidden[0] + 50 and shown[1] > 3 * hidden[1] + 50, (shown, hidden)


def test_moving_the_goal_changes_the_plan_shown(page, viewer):
    _, first = go(viewer, 0.0, 2.0, math.pi / 2)
    seq2, second = go(viewer, 1.0, 0.5, math.pi / 2 + 0.3)
    assert first.error is None and second.error is None
    a = [(f.x, f.y) for f in first.result.footsteps]
    b = [(f.x, f.y) for f in second.result.footsteps]
    assert a != b
    assert viewer.view.footsteps == tuple(second.result.footsteps)
    last = second.result.footsteps[-2]
    assert math.hypot(last.x - 1.0, last.y - 0.5) < 1e-3
    wait_text(page, f"plan #{seq2}")
    wait_text(page, f"SoW {second.result.sow}")


def test_dragging_the_goal_gizmo_in_the_browser_replans(page, viewer):
    _, first = go(viewer, 0.0, 2.0, math.pi / 2)
    viewer.wait_walk(timeout_s=WAIT_S)
    # the gizmo's red arrow (its x axis: the heading, here +y) near the middle of the page,
    # where the camera looks (the obstacle gizmo's arrow is far left, on wall-left)
    centre = slice(VIEWPORT["width"] // 2 - 100, VIEWPORT["width"] // 2 + 100)
    seq0 = viewer._planner.last_seq
    drag_red_arrow(page, columns=centre, dx=0, dy=-60)
    deadline = time.monotonic() + WAIT_S
    while viewer._planner.last_seq == seq0 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert viewer._planner.last_seq > seq0, "the drag sent no request"
    x, y, heading = viewer.goal
    assert y > 2.0 + 1e-3 and abs(x) < 0.05 and heading == pytest.approx(math.pi / 2, abs=0.05)
    outcome = viewer.wait_drawn(viewer._planner.last_seq, timeout_s=WAIT_S)
    if outcome.error is None:
        last = outcome.result.footsteps[-2]
        assert math.hypot(last.x - x, last.y - y) < 1e-3
        assert [(f.x, f.y) for f in outcome.result.footsteps] != [(f.x, f.y) for f in first.result.footsteps]
    else:
        assert str(outcome.error) in viewer.status


def test_dragging_an_obstacle_in_the_browser_replans(page, viewer):
    go(viewer, 0.0, 2.0, math.pi / 2)
    viewer.wait_walk(timeout_s=WAIT_S)
    viewer.obstacles.select("wall-left")  # its gizmo stands at its centre, far left of the page
    x_before = viewer.obstacles.model.get("wall-left").x
    seq0 = viewer._planner.last_seq
    drag_red_arrow(page, columns=slice(0, VIEWPORT["width"] // 2 - 150), dx=60, dy=0)
    deadline = time.monotonic() + WAIT_S
    while viewer._planner.last_seq == seq0 and time.monotonic() < deadline:
        time.sleep(0.05)
    moved = viewer.obstacles.model.get("wall-left")
    assert moved.x > x_before + 1e-3 and moved.y == pytest.approx(1.075, abs=1e-6)
    outcome = viewer.wait_drawn(viewer._planner.last_seq, timeout_s=WAIT_S)
    assert outcome.request.kwargs["scene"].obstacles[0].geometry.centroid.x == pytest.approx(moved.x)
    # put it back
    viewer.obstacles.change("wall-left", x=x_before)
    assert viewer.wait_drawn(viewer._planner.last_seq, timeout_s=WAIT_S).error is None


def test_planner_options_of_the_panel_replan(page, viewer):
    go(viewer, 0.4, 0.5, math.pi / 2 + 0.5)  # before the wall
    for handle, value in ((viewer.panel.robot, "talos"), (viewer.panel.turn, "ccw"), (viewer.panel.final_stance, "free")):
        seq0 = viewer._planner.last_seq
        handle.value = value  # as a choice in the page does
        assert viewer._planner.last_seq == seq0 + 1
    outcome = viewer.wait_drawn(viewer._planner.last_seq, timeout_s=WAIT_S)
    assert outcome.error is None, outcome.error
    plan = outcome.result
    assert plan.robot.name == "talos" and plan.options["turn"] == "ccw" and plan.options["final_stance"] == "free"
    assert plan.states[1, 2] > plan.states[0, 2]  # the first stage turns counter-clockwise
    wait_text(page, f"plan #{outcome.request.seq}")
    for handle, value in ((viewer.panel.robot, "hrp2"), (viewer.panel.turn, "auto"), (viewer.panel.final_stance, "parallel")):
        handle.value = value
    outcome = viewer.wait_drawn(viewer._planner.last_seq, timeout_s=WAIT_S)
    assert outcome.error is None and outcome.result.robot.name == "hrp2"


def test_a_new_plan_changes_the_drawn_nodes_in_place(viewer):
    """A shorter plan after a longer one: the same nodes, holding exactly the new soles, and the
    numbers past its last step hidden."""
    from pivotgait.model.footsteps import sole_corners

    _, long_plan = go(viewer, 0.0, 2.6, math.pi / 2)
    nodes = dict(viewer.drawing._nodes)
    labels = list(viewer.drawing._labels)
    _, short = go(viewer, 0.3, 0.5, math.pi / 2)
    assert long_plan.error is None and short.error is None
    swings = short.result.footsteps[2:]
    assert len(swings) < len(long_plan.result.footsteps[2:])
    assert viewer.drawing._nodes["left"] is nodes["left"] and viewer.drawing._nodes["bodies"] is nodes["bodies"]
    robot = short.result.robot
    want = np.vstack([
        sole_corners(f.x, f.y, f.yaw, length_m=robot.sole_length_m, width_m=robot.sole_width_m)
        for f in swings
        if f.side == "left"
    ])
    np.testing.assert_allclose(np.asarray(nodes["left"].vertices)[:, :2], want, atol=1e-6)
    assert len(nodes["left"].faces) == 2 * len(want) // 4
    assert viewer.drawing._labels[: len(labels)] == labels
    shown = [label.visible for label in viewer.drawing._labels]
    assert shown[: len(swings)] == [True] * len(swings) and not any(shown[len(swings) :])
    for label, f in zip(viewer.drawing._labels, swings, strict=False):
        assert tuple(label.position[:2]) == pytest.approx((f.x, f.y))


def test_dragging_coalesces_requests(viewer):
    seqs = [viewer.set_goal(0.3 + 0.01 * i, 1.9, math.pi / 2) for i in range(30)]
    outcome = viewer.wait_drawn(seqs[-1], timeout_s=WAIT_S)
    assert outcome.request.seq == seqs[-1]
    last = outcome.result.footsteps[-2]
    assert math.hypot(last.x - 0.59, last.y - 1.9) < 1e-3


def test_infeasible_goal_shows_its_reason(page, viewer):
    go(viewer, 0.0, 2.0, math.pi / 2)
    before = viewer.view
    _, outcome = go(viewer, 0.0, 1.07, math.pi / 2)  # the left foot inside the wall
    assert isinstance(outcome.error, pivotgait.PivotgaitError)
    reason = str(outcome.error)
    assert "infeasible" in viewer.status or "cannot plan" in viewer.status
    assert reason in viewer.status
    wait_text(page, reason[:40])
    wait_text(page, "last plan (stale)")
    assert viewer.view is before  # the last plan stays, greyed


def test_bad_input_is_a_message_and_the_server_keeps_running(page, viewer):
    assert viewer.set_goal(float("nan"), 1.0, 0.0) is None
    assert "not finite" in viewer.status
    wait_text(page, "not finite")
    assert go(viewer, 0.0, 2.0, math.pi / 2)[1].error is None
    # an obstacle dragged onto the start: the planner's message, not a traceback
    name = viewer.obstacles.add("box", x=3.0, y=-2.0)
    seq_before = viewer._planner.last_seq
    assert viewer.obstacles.change(name, x=0.1, y=0.0)
    outcome = viewer.wait_drawn(viewer._planner.last_seq, timeout_s=WAIT_S)
    assert viewer._planner.last_seq > seq_before
    assert isinstance(outcome.error, pivotgait.InputError)
    assert "start" in str(outcome.error)
    wait_text(page, "cannot plan")
    # a NaN size is refused, the obstacle keeps its last shape
    assert not viewer.obstacles.change(name, sx=float("nan"))
    assert viewer.obstacles.model.get(name).sx == 1.0
    viewer.obstacles.delete(name)
    seq, outcome = go(viewer, 0.0, 2.0, math.pi / 2)
    assert outcome.error is None
    wait_text(page, f"plan #{seq}")


# -- editing and files ---------------------------------------------------------------
def test_obstacles_add_move_resize_delete(viewer):
    n0 = len(viewer.obstacles.model.obstacles)
    box = viewer.obstacles.add("box", x=1.5, y=0.3)
    circle = viewer.obstacles.add("circle", x=-1.5, y=0.3)
    assert viewer.obstacles.change(box, x=1.6, yaw=0.4, sx=2.0)
    assert viewer.obstacles.change(circle, radius_m=0.3, height_m=0.03)
    scene = viewer.obstacles.model.to_scene()
    assert len(scene) == n0 + 2
    poly = scene.obstacles[n0].geometry
    assert poly.area == pytest.approx(0.4 * 0.4 * 2.0)
    assert poly.centroid.x == pytest.approx(1.6)
    assert scene.obstacles[n0 + 1].circle.radius == 0.3
    viewer.obstacles.delete(box)
    viewer.obstacles.delete(circle)
    assert len(viewer.obstacles.model.obstacles) == n0
    assert viewer.wait_drawn(viewer._planner.last_seq, timeout_s=WAIT_S).error is None


def test_scene_and_plan_save_and_load(viewer, tmp_path):
    go(viewer, 0.0, 2.0, math.pi / 2)
    viewer.obstacles.change("wall-left", yaw=0.1, sx=0.9)
    viewer.wait_drawn(viewer._planner.last_seq, timeout_s=WAIT_S)
    scene_file, plan_file = tmp_path / "scene.toml", tmp_path / "plan.json"
    viewer.panel.scene_path.value = str(scene_file)
    viewer.panel.plan_path.value = str(plan_file)
    viewer.files.run(viewer.files.save_scene)
    assert "saved" in viewer.status
    saved = pivotgait.Scene.load(scene_file)
    assert saved.to_dict() == viewer.obstacles.model.to_scene().to_dict()
    viewer.files.run(viewer.files.save_plan)
    data = json.loads(plan_file.read_text())
    assert data["footsteps"] == viewer.view.data["footsteps"]
    # load the doorway back, then the saved plan
    viewer.panel.scene_path.value = str(DOORWAY)
    viewer.files.run(viewer.files.load_scene)
    assert (
        viewer.obstacles.model.to_scene().to_dict()["obstacles"]
        == pivotgait.Scene.load(DOORWAY).to_dict()["obstacles"]
    )
    viewer.wait_drawn(viewer._planner.last_seq, timeout_s=WAIT_S)
    viewer.files.run(viewer.files.load_plan)
    assert "plan loaded" in viewer.status
    assert [f.to_dict() for f in viewer.view.footsteps] == data["footsteps"]
    # a broken file is a message
    plan_file.write_text("{not json")
    viewer.files.run(viewer.files.load_plan)
    assert "JSONDecodeError" in viewer.status
    go(viewer, 0.0, 2.0, math.pi / 2)


def test_download_and_upload_through_the_browser(page, viewer, tmp_path):
    go(viewer, 0.0, 2.0, math.pi / 2)
    page.get_by_text("Files", exact=True).click()
    with page.expect_download(timeout=WAIT_S * 1000) as info:
        page.get_by_role("button", name="download scene (TOML)").click()
    path = tmp_path / "down.toml"
    info.value.save_as(path)
    assert pivotgait.Scene.load(path).to_dict()["obstacles"] == viewer.obstacles.model.to_scene().to_dict()["obstacles"]
    with page.expect_download(timeout=WAIT_S * 1000) as info:
        page.get_by_role("button", name="download plan (JSON)").click()
    info.value.save_as(tmp_path / "down.json")
    assert json.loads((tmp_path / "down.json").read_text())["footsteps"] == viewer.view.data["footsteps"]
    # upload a scene with one circle: the page's file input, then the viewer replans in it
    up = tmp_path / "one-circle.toml"
    up.write_text("[[obstacles]]\ncircle = { centre = [1.5, 1.0], radius = 0.25 }\n")
    seq0 = viewer._planner.last_seq
    page.locator("input[type=file]").first.set_input_files(str(up))
    deadline = time.monotonic() + WAIT_S
    while viewer._planner.last_seq == seq0 and time.monotonic() < deadline:
        time.sleep(0.05)
    outcome = viewer.wait_drawn(viewer._planner.last_seq, timeout_s=WAIT_S)
    assert outcome.error is None
    assert list(viewer.obstacles.model.obstacles) == ["obstacle-0"]
    # a bad upload is a message
    assert "not valid TOML" in _message(viewer, lambda: viewer.files.load_scene_text("[[x", filename="bad.toml"))
    viewer.files.load_scene_text(DOORWAY.read_text(), filename=DOORWAY.name)
    assert viewer.wait_drawn(viewer._planner.last_seq, timeout_s=WAIT_S).error is None


def _message(viewer, action) -> str:
    viewer.files.run(action)
    return viewer.status


def test_scene_model_roundtrip(tmp_path):
    model = SceneModel.load(DOORWAY)
    model.add_circle(x=1.0, y=0.5, radius_m=0.1)
    path = model.save(tmp_path / "s.toml")
    assert pivotgait.Scene.load(path).to_dict()["obstacles"] == model.to_scene().to_dict()["obstacles"]


# -- the walk ------------------------------------------------------------------------
def test_walk_playback_moves_the_feet(page, viewer):
    _, outcome = go(viewer, 0.0, 2.0, math.pi / 2)
    pattern = viewer.wait_walk(timeout_s=WAIT_S)
    assert pattern is not None and pattern.duration_s > 1.0
    assert viewer.panel.time.max == pytest.approx(pattern.duration_s, abs=0.01)
    nodes = viewer.player._nodes
    viewer.panel.time.value = 0.0
    start = tuple(nodes["left"].position)
    viewer.panel.time.value = round(pattern.duration_s, 2)
    end = tuple(nodes["left"].position)
    final_left = outcome.result.footsteps[-2]
    assert math.hypot(end[0] - final_left.x, end[1] - final_left.y) < 1e-3
    assert start != end
    wait_text(page, "walk:")


# -- the server ----------------------------------------------------------------------
def test_humanoid_checkbox_follows_the_sim_extra(viewer):
    """Without the [sim] extra the humanoid box is off, disabled, and its hint names the extra."""
    from pivotgait.view.humanoid import humanoid_available

    box = viewer.panel.humanoid
    assert box.disabled is (not humanoid_available())
    if not humanoid_available():
        assert box.value is False and "[sim" in box.hint


def test_default_bind_is_loopback(viewer, capsys):
    assert viewer.host == "127.0.0.1"
    assert cli.build_parser().parse_args(["view"]).host == "127.0.0.1"
    # not reachable through another address of this machine
    try:
        other = socket.gethostbyname(socket.gethostname())
    except OSError:
        other = "127.0.0.1"
    if not other.startswith("127."):
        with pytest.raises(OSError), socket.create_connection((other, viewer.port), timeout=2.0):
            pass
    v = serve(scene=None, robot="hrp2", host="0.0.0.0", port=free_port(), block=False)
    try:
        assert "anyone on that network can use it" in capsys.readouterr().err
    finally:
        v.stop()


def test_cli_without_viser_names_the_extra(monkeypatch, capsys):
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "viser" else real(name, *a)
    )
    assert cli.main(["view", "--port", str(free_port())]) == 2
    err = capsys.readouterr().err
    assert "pip install 'pivotgait[view]'" in err
    assert "Traceback" not in err


def test_replanner_plans_the_newest_request_only():
    done: list[int] = []
    gate = threading.Event()

    def slow(x):
        gate.wait(5.0)
        return x

    got = threading.Event()
    r = Replanner(slow, lambda o: (done.append(o.result), got.set() if o.result == 19 else None))
    try:
        for i in range(20):
            r.submit(i)
            time.sleep(0.001)
        gate.set()
        assert got.wait(10.0)
        assert done[-1] == 19
        assert len(done) <= 3  # the first, perhaps one in flight, the newest
    finally:
        r.close()
