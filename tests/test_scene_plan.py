"""Planning among obstacles: what a plan keeps, what is refused, and how.

Every plan here is checked by the independent checker (``tests/support/checker.py``) from its
JSON footsteps and the scene file's obstacles alone (shapely distances, circles exact).
"""

from __future__ import annotations

import json
import math
import pickle
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pivotgait
from pivotgait import HRP2, InfeasibleError, InputError, Scene
from pivotgait.cli import main
from pivotgait.geometry.scene import Circle, Obstacle
from support.checker import check_plan, obstacle_clearances

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "benchmarks" / "scenes"
EXAMPLES = ROOT / "examples" / "scenes"


def _independent(plan: pivotgait.Plan, scene: Scene) -> list[str]:
    data = plan.to_dict()
    return check_plan(data, HRP2, obstacles=scene.to_dict()["obstacles"], final_stance="parallel")


def _independent_from_stance(plan: pivotgait.Plan, scene: Scene, walked: pivotgait.Plan) -> list[str]:
    data = plan.to_dict()
    stance = walked.to_dict()["footsteps"][2:4]
    return check_plan(
        data, HRP2, obstacles=scene.to_dict()["obstacles"], final_stance="parallel", start_feet=stance
    )


def test_empty_scene_plans_exactly_as_no_scene() -> None:
    for goal in ((1.0, 1.0, 0.0), (-0.6, 1.4, 1.2), (2.0, -0.5, -0.4)):
        bare = pivotgait.plan(goal).to_dict()
        empty = pivotgait.plan(goal, scene=Scene.empty()).to_dict()
        for d in (bare, empty):
            d.pop("time_ms")
            d.pop("scene", None)
        assert json.dumps(bare) == json.dumps(empty)


def test_a_far_obstacle_changes_nothing_but_the_report() -> None:
    far = Scene(obstacles=(Obstacle(circle=Circle(centre=(8.0, 8.0), radius=0.2)),))
    bare = pivotgait.plan((1.0, 1.0, 0.0))
    among = pivotgait.plan((1.0, 1.0, 0.0), scene=far)
    assert among.sow == bare.sow
    assert among.check() == [] and _independent(among, far) == []


@pytest.mark.parametrize(
    ("name", "goal"),
    [("door-1.0", (0.0, 2.5, 0.0)), ("door-0.8", (0.0, 2.5, 0.0))],
)
def test_doorways_are_crossed_with_every_footprint_clear(name: str, goal: tuple[float, float, float]) -> None:
    scene = Scene.load(SCENES / f"{name}.toml")
    plan = pivotgait.plan(goal, scene=scene)
    assert plan.check() == []
    assert _independent(plan, scene) == []
    assert plan.k_lower_bound is not None and plan.k_lower_bound <= plan.sow
    mins = obstacle_clearances(plan.to_dict()["footsteps"], HRP2, scene.to_dict()["obstacles"])
    reported = plan.to_dict()["scene"]["min_clearance_m"]
    for kind in ("sole", "swing", "body"):
        assert mins[kind] >= HRP2.clearance_m - 1e-6
        assert reported[kind] == pytest.approx(mins[kind], abs=1e-9)
    # the wall is on the straight line: the plan reaches the far side through the door
    assert any(f.y > 1.5 for f in plan.footsteps)


def test_narrow_door_is_impossible_and_says_why() -> None:
    with pytest.raises(InfeasibleError) as exc:
        pivotgait.plan((0.0, 2.5, 0.0), scene=SCENES / "door-0.3.toml")
    msg = str(exc.value)
    assert "0.300 m" in msg and "body needs" in msg


def test_enclosed_goal_is_impossible() -> None:
    case = next(c for c in json.loads((SCENES / "suite.json").read_text()) if c["scene"] == "enclosed.toml")
    with pytest.raises(InfeasibleError, match=r"enclosed|no route"):
        pivotgait.plan(tuple(case["goal"]), scene=SCENES / "enclosed.toml")


def test_cli_reports_impossible_scene_with_exit_1(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", "0", "2.5", "0", "--scene", str(SCENES / "door-0.3.toml")]) == 1
    err = capsys.readouterr().err
    assert "infeasible" in err and "Traceback" not in err


def test_cli_json_plan_has_the_scene_block(tmp_path: Path) -> None:
    out = tmp_path / "plan.json"
    assert main(["plan", "0", "2.5", "0", "--scene", str(SCENES / "door-1.0.toml"), "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["scene"]["name"] == "door-1.0"
    assert set(data["scene"]["min_clearance_m"]) == {"sole", "swing", "body"}
    assert data["k_lower_bound"] <= data["sow"]


def test_cli_plot_draws_the_obstacles(tmp_path: Path) -> None:
    """The plot of a plan among obstacles shows them: pixels of the tall obstacles' fill."""
    import numpy as np
    from matplotlib.image import imread

    out = tmp_path / "plan.png"
    assert main(["plan", "0", "2.5", "0", "--scene", str(SCENES / "door-1.0.toml"), "--plot", str(out)]) == 0
    rgb = imread(out)[..., :3]
    # the tall obstacles' fill renders as grey 42/255 in each channel
    fill = np.all(np.abs(rgb - 42 / 255) < 0.01, axis=-1)
    assert fill.sum() > 1000


def test_start_on_an_obstacle_is_an_input_error_naming_it() -> None:
    scene = Scene(obstacles=(Obstacle(circle=Circle(centre=(0.1, 0.25), radius=0.1), name="crate"),))
    with pytest.raises(InputError) as exc:
        pivotgait.plan((0.0, 2.0, 0.0), scene=scene)
    msg = str(exc.value)
    assert "start" in msg and "obstacle 0" in msg and " m" in msg


def test_goal_on_an_obstacle_is_an_input_error() -> None:
    scene = Scene(obstacles=(Obstacle(circle=Circle(centre=(0.0, 2.0), radius=0.2)),))
    with pytest.raises(InputError, match="goal"):
        pivotgait.plan((0.0, 2.0, 0.0), scene=scene)


def test_goal_whose_final_body_cannot_fit_is_an_input_error() -> None:
    """In the 0.9 m corridor the goal's left foot 0.14 m from the corridor's centre line puts
    the parallel final body on the wall at every final stance length."""
    with pytest.raises(InputError, match="goal stance's body") as exc:
        pivotgait.plan((2.8, 2.85, -math.pi / 2), scene=SCENES / "corridor-L.toml")
    assert "obstacle 3" in str(exc.value) and "[0.19, 0.27]" in str(exc.value)


def test_time_limit_ends_the_search_with_an_infeasible_error() -> None:
    with pytest.raises(InfeasibleError, match="time limit"):
        pivotgait.plan((0.0, 2.5, 0.0), scene=SCENES / "wall.toml", time_limit_s=1e-4)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_bad_time_limit_is_an_input_error(bad: float) -> None:
    with pytest.raises(InputError, match="time_limit_s"):
        pivotgait.plan((0.0, 2.5, 0.0), scene=SCENES / "door-1.0.toml", time_limit_s=bad)


def test_a_low_obstacle_blocks_footholds_but_not_the_body() -> None:
    """A 0.03 m high plate on the way: no sole on it; swings and the body may pass over it."""
    plate = Obstacle(circle=Circle(centre=(0.1, 1.0), radius=0.08), height_m=0.03)
    scene = Scene(obstacles=(plate,))
    plan = pivotgait.plan((0.0, 2.0, 0.0), scene=scene)
    assert _independent(plan, scene) == []
    clear = plan.clearances()
    assert clear["sole"].distance_m >= HRP2.clearance_m - 1e-9
    assert clear["swing"].distance_m == math.inf and clear["body"].distance_m == math.inf


def test_plan_among_obstacles_pickles_with_its_scene() -> None:
    plan = pivotgait.plan((0.0, 2.5, 0.0), scene=SCENES / "door-1.0.toml")
    back = pickle.loads(pickle.dumps(plan))
    assert back.scene is not None and back.scene.to_dict() == plan.scene.to_dict()
    assert back.check() == []


def test_plan_many_with_a_scene_equals_plan() -> None:
    scene = Scene.load(SCENES / "door-1.0.toml")
    goals = [(0.0, 2.5, 0.0), (0.3, 2.4, 0.2)]
    many = pivotgait.plan_many(goals, scene=scene)
    for goal, got in zip(goals, many, strict=True):
        one = pivotgait.plan(goal, scene=scene)
        assert isinstance(got, pivotgait.Plan)
        assert [(f.x, f.y, f.yaw) for f in got.footsteps] == [(f.x, f.y, f.yaw) for f in one.footsteps]


def test_replan_around_a_new_obstacle() -> None:
    """The plan is walked for one SoW; then a post appears on the rest of its way."""
    first = pivotgait.plan((0.0, 2.0, 0.0))
    post = Scene(obstacles=(Obstacle(circle=Circle(centre=(0.1, 1.2), radius=0.12)),))
    # the old plan's remaining footsteps run into the post
    old = obstacle_clearances(first.to_dict()["footsteps"], HRP2, post.to_dict()["obstacles"])
    assert min(old.values()) < HRP2.clearance_m
    again = pivotgait.replan(first, 1, (0.0, 2.0, 0.0), scene=post)
    assert again.check() == []
    assert again.scene is post
    assert [(f.x, f.y, f.yaw) for f in again.footsteps[:2]] == [
        (f.x, f.y, f.yaw) for f in first.footsteps[2:4]
    ]
    assert _independent_from_stance(again, post, first) == []


# -- random scenes ---------------------------------------------------------------------------


@st.composite
def _scenes_and_goals(draw: st.DrawFn) -> tuple[Scene, tuple[float, float, float]]:
    goal = (
        draw(st.floats(-1.5, 1.5)),
        draw(st.floats(0.8, 2.5)),
        draw(st.floats(-math.pi / 2, math.pi / 2)),
    )
    obstacles = []
    for _ in range(draw(st.integers(1, 4))):
        centre = (draw(st.floats(-1.5, 1.5)), draw(st.floats(0.4, 2.2)))
        size = draw(st.floats(0.05, 0.3))
        height = draw(st.sampled_from([None, None, 0.03]))
        if draw(st.booleans()):
            obstacles.append(Obstacle(circle=Circle(centre=centre, radius=size), height_m=height))
        else:
            x, y = centre
            yaw = draw(st.floats(0.0, math.pi))
            c, s = math.cos(yaw), math.sin(yaw)
            half = ((size, 0.6 * size), (-size, 0.6 * size), (-size, -0.6 * size), (size, -0.6 * size))
            poly = tuple((x + c * a - s * b, y + s * a + c * b) for a, b in half)
            obstacles.append(Obstacle(polygon=poly, height_m=height))
    return Scene(obstacles=tuple(obstacles)), goal


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_scenes_and_goals())
def test_random_scene_gives_a_valid_plan_or_a_clear_refusal(case: tuple[Scene, tuple[float, float, float]]) -> None:
    scene, goal = case
    plan: pivotgait.Plan | None = None
    refusal = ""
    try:
        plan = pivotgait.plan(goal, scene=scene, time_limit_s=3.0)
    except (InfeasibleError, InputError) as exc:
        refusal = str(exc)
    if plan is None:
        assert refusal  # a refusal says why, in one line
        assert "\n" not in refusal
    else:
        assert plan.check() == []
        assert _independent(plan, scene) == []
        assert plan.k_lower_bound is not None and plan.k_lower_bound <= plan.sow


@pytest.mark.parametrize(
    ("name", "goal"),
    [
        ("maze", (0.0, 3.0, 0.0)),
        ("corridor-L", (2.8, 2.99, -math.pi / 2)),
        ("bollards", (0.0, 2.5, 0.0)),
        ("clutter-19", (0.0, 4.0, 1.4333214869461472)),
        ("clutter-16", (-0.29, 3.52, 0.80)),
    ],
)
def test_far_starts_cut_short_would_not_have_planned(
    name: str, goal: tuple[float, float, float], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A route or path start that ends after a first round farther than ``FAR_M`` from the goal:
    solved again with every round, it finds no plan either (the cut is no verdict the full
    start would have overturned), and the search ends with a valid plan."""
    from pivotgait.planning import scene_search

    cut: list[tuple[int, bool]] = []
    full = scene_search.solve_among

    def among(prob, z0, pieces, **kw):  # type: ignore[no-untyped-def]
        sol = full(prob, z0, pieces, **kw)
        if kw.get("far_m", math.inf) < math.inf and not sol.success and sol.goal_error > kw["far_m"]:
            again = full(prob, z0, pieces, **{**kw, "far_m": math.inf})
            cut.append((prob.k, again.success))
        return sol

    monkeypatch.setattr(scene_search, "solve_among", among)
    scene = Scene.load(SCENES / f"{name}.toml")
    plan = pivotgait.plan(goal, scene=scene)
    assert plan.check() == []
    assert cut and not any(ok for _, ok in cut)


def test_sideways_door_is_crossed_by_a_valid_plan_of_at_most_11_sow() -> None:
    """The 0.5 m door, narrower than the body: the plan walks it sideways, keeps every footprint
    clear (the independent checker agrees), and with the turns into and out of the gap spread
    over the stances around it takes no more than 11 SoW."""
    scene = Scene.load(SCENES / "door-0.5.toml")
    plan = pivotgait.plan((0.0, 2.5, 0.0), scene=scene)
    assert plan.check() == [] and _independent(plan, scene) == []
    assert plan.k_lower_bound is not None and plan.k_lower_bound <= plan.sow <= 11


@pytest.mark.parametrize("name", ["maze", "corridor-L", "door-0.5", "clutter-19"])
def test_two_threads_give_the_plan_of_one(name, monkeypatch):
    """With threads=2 the two starts of a k run at once; the plan is the one of threads=1, bit
    for bit, and no thread of the search outlives the plan."""
    import threading

    from pivotgait.planning import scene_search

    case = next(c for c in json.loads((SCENES / "suite.json").read_text()) if c["scene"] == f"{name}.toml")
    scene = Scene.load(SCENES / case["scene"])
    one = pivotgait.plan(tuple(case["goal"]), scene=scene, threads=1)
    both = []
    real = scene_search.SceneSearch._solve_both

    def counted(self, *args):
        both.append(args[0].k)
        return real(self, *args)

    monkeypatch.setattr(scene_search.SceneSearch, "_solve_both", counted)
    two = pivotgait.plan(tuple(case["goal"]), scene=scene, threads=2)
    assert both, "the concurrent starts were not used"
    assert two.sow == one.sow and two.k_lower_bound == one.k_lower_bound
    assert [(f.side, f.x, f.y, f.yaw) for f in two.footsteps] == [(f.side, f.x, f.y, f.yaw) for f in one.footsteps]
    assert two.check() == [] and _independent(two, scene) == []
    assert not [t for t in threading.enumerate() if t.name == "pivotgait-scene-start"]
