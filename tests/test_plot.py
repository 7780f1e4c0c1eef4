"""Plan plots: soles to scale at their yaws, two colours, numbers, CoM through each single support."""

from __future__ import annotations

import math
import os

os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np
import pytest
from matplotlib.colors import to_rgba
from matplotlib.patches import Polygon

import pivotgait
from pivotgait.plot import LEFT_COLOR, RIGHT_COLOR, com_trajectory, plot_plan, save_plan_plot


@pytest.fixture(scope="module")
def plan_a() -> pivotgait.Plan:
    return pivotgait.plan((1.0, 1.0, 0.0))


def test_soles_are_drawn_to_scale_at_their_yaws(plan_a: pivotgait.Plan) -> None:
    ax = plot_plan(plan_a)
    polys = [p for p in ax.patches if isinstance(p, Polygon)]
    assert len(polys) == len(plan_a.footsteps)
    r = plan_a.robot
    for poly, f in zip(polys, plan_a.footsteps, strict=True):
        xy = poly.get_xy()[:4]
        np.testing.assert_allclose(xy, f.corners(length_m=r.sole_length_m, width_m=r.sole_width_m), atol=1e-12)
        # the long edge has the sole length and points along the yaw
        edge = xy[0] - xy[3]
        assert math.isclose(np.hypot(*edge), r.sole_width_m, rel_tol=1e-9)
        long_edge = xy[0] - xy[1]
        assert math.isclose(np.hypot(*long_edge), r.sole_length_m, rel_tol=1e-9)
        assert math.isclose(math.atan2(long_edge[1], long_edge[0]) % (2 * math.pi), f.yaw % (2 * math.pi), abs_tol=1e-9)
        expected = LEFT_COLOR if f.side == "left" else RIGHT_COLOR
        assert poly.get_edgecolor()[:3] == pytest.approx(to_rgba(expected)[:3])


def test_step_numbers_equal_axes_and_labels(plan_a: pivotgait.Plan) -> None:
    ax = plot_plan(plan_a)
    texts = {t.get_text() for t in ax.texts}
    assert {str(i) for i in range(len(plan_a.footsteps))} <= texts
    assert ax.get_aspect() == 1.0
    assert "[m]" in ax.get_xlabel() and "[m]" in ax.get_ylabel()
    assert ax.get_legend() is not None


def test_com_path_joins_segment_midpoints(plan_a: pivotgait.Plan) -> None:
    c = com_trajectory(plan_a, samples_per_swing=11)
    F = np.array([(f.x, f.y) for f in plan_a.footsteps])
    mids = 0.5 * (F[:-1] + F[1:])
    assert c.shape == (2 * plan_a.sow, 11, 2)
    for m in range(c.shape[0]):
        np.testing.assert_allclose(c[m, 0], mids[m], atol=1e-12)
        np.testing.assert_allclose(c[m, -1], mids[m + 1], atol=1e-12)
    # the LIPM CoM stays near its support foot: within the larger half segment of the swing
    for m in range(c.shape[0]):
        d = np.linalg.norm(c[m] - F[m + 1], axis=1)
        assert d.max() <= 0.5 * plan_a.robot.l_max_m + 1e-9


def test_without_com_no_com_lines(plan_a: pivotgait.Plan) -> None:
    with_com = len(plot_plan(plan_a, com=True).lines)
    without = len(plot_plan(plan_a, com=False).lines)
    assert with_com - without == 2 * plan_a.sow


def test_save_plan_plot_png_and_svg(plan_a: pivotgait.Plan, tmp_path) -> None:  # type: ignore[no-untyped-def]
    png = save_plan_plot(plan_a, tmp_path / "sub" / "a.png")
    svg = save_plan_plot(plan_a, tmp_path / "a.svg")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert b"<svg" in svg.read_bytes()[:400]
