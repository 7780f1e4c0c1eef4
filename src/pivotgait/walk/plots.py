"""Plots of a walking pattern (headless: :class:`matplotlib.figure.Figure`, no pyplot).

* :func:`plot_top_view`: footprints, CoM path, ZMP reference and LIPM ZMP from above;
* :func:`plot_time_series`: x, y and z of the CoM, ZMP and feet over time, with the
  double-support phases shaded.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from .pattern import WalkingPattern

__all__ = ["plot_time_series", "plot_top_view", "write_plots"]


def plot_top_view(pattern: WalkingPattern) -> Figure:
    """Footprints (numbered), CoM, ZMP reference and LIPM ZMP seen from above."""
    fig = Figure(figsize=(7.0, 7.0), layout="constrained")
    ax = fig.add_subplot()
    L, W = pattern.robot.sole_length_m, pattern.robot.sole_width_m
    for i, f in enumerate(pattern.footsteps):
        color = "tab:blue" if f.side == "left" else "tab:red"
        poly = Polygon(
            f.corners(length_m=L, width_m=W),
            closed=True,
            facecolor=color,
            alpha=0.12 if i < 2 else 0.2,
            edgecolor=color,
            lw=1.0,
        )
        ax.add_patch(poly)
        ax.annotate(str(i), (f.x, f.y), ha="center", va="center", fontsize=7, color=color)
    ax.plot(pattern.zmp_ref[:, 0], pattern.zmp_ref[:, 1], "k--", lw=0.8, label="ZMP reference")
    ax.plot(pattern.zmp[:, 0], pattern.zmp[:, 1], color="tab:green", lw=1.0, label="ZMP (LIPM)")
    ax.plot(pattern.com[:, 0], pattern.com[:, 1], color="tab:purple", lw=1.8, label="CoM")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    chk = pattern.check()
    ax.set_title(
        f"{pattern.robot.name}: {len(pattern.footsteps) - 2} swings, {pattern.duration_s:.1f} s, "
        f"ZMP margin {1000 * chk.zmp_margin_m:.1f} mm"
    )
    ax.legend(loc="best", fontsize=8)
    ax.grid(True, lw=0.3)
    return fig


def plot_time_series(pattern: WalkingPattern) -> Figure:
    """x, y and z over time: CoM, ZMP reference, LIPM ZMP and both feet."""
    fig = Figure(figsize=(10.0, 8.0), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    t = pattern.t
    for axis, name in enumerate("xy"):
        ax = axes[axis]
        ax.plot(t, pattern.com[:, axis], color="tab:purple", lw=1.6, label="CoM")
        ax.plot(t, pattern.zmp_ref[:, axis], "k--", lw=0.8, label="ZMP reference")
        ax.plot(t, pattern.zmp[:, axis], color="tab:green", lw=1.0, label="ZMP (LIPM)")
        ax.plot(t, pattern.left[:, axis], color="tab:blue", lw=0.8, label="left foot")
        ax.plot(t, pattern.right[:, axis], color="tab:red", lw=0.8, label="right foot")
        ax.set_ylabel(f"{name} [m]")
    ax = axes[2]
    ax.plot(t, pattern.left[:, 2], color="tab:blue", lw=0.8, label="left foot")
    ax.plot(t, pattern.right[:, 2], color="tab:red", lw=0.8, label="right foot")
    ax.set_ylabel("foot z [m]")
    ax2 = ax.twinx()
    ax2.plot(t, pattern.com[:, 2], color="tab:purple", lw=1.6, label="CoM z")
    ax2.set_ylabel("CoM z [m]")
    lo, hi = pattern.com[:, 2].min(), pattern.com[:, 2].max()
    ax2.set_ylim(lo - 0.05, hi + 0.05)
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        for ph in pattern.phases:
            if ph.kind == "double":
                ax.axvspan(ph.t0_s, ph.t1_s, color="0.9", lw=0)
        ax.grid(True, lw=0.3)
    axes[0].legend(loc="upper left", fontsize=7, ncol=5)
    return fig


def write_plots(pattern: WalkingPattern, out_dir: str | Path) -> list[Path]:
    """Write ``walk_top.png`` and ``walk_xyz.png`` into ``out_dir``.

    Returns:
        The paths written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fig in (
        ("walk_top.png", plot_top_view(pattern)),
        ("walk_xyz.png", plot_time_series(pattern)),
    ):
        p = out / name
        fig.savefig(p, dpi=110)
        paths.append(p)
    return paths
