"""Pictures of a simulated walk: a GIF of the model with its footprints, tracking plots.

Needs the ``[sim]`` extra (mujoco, imageio). Rendering is headless through
MuJoCo's offscreen OpenGL context; set ``MUJOCO_GL=egl`` (or ``osmesa``) where
there is no display. :func:`plot_tracking` needs only matplotlib.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from .humanoid import Humanoid
from .mujoco_sim import SimResult, build_mjcf
from .pattern import WalkingPattern

__all__ = ["plot_tracking", "render_gif"]


def render_gif(
    hum: Humanoid,
    pattern: WalkingPattern,
    sim: SimResult,
    path: str | Path,
    *,
    fps: float = 10.0,
    width: int = 400,
    height: int = 300,
    distance_m: float = 3.2,
    shadows: bool = False,
) -> Path:
    """Render the simulated walk to a GIF, the plan's footprints drawn on the floor.

    Args:
        hum: the humanoid.
        pattern: the walking pattern (its footsteps are drawn).
        sim: the MuJoCo playback (its recorded ``qpos``).
        path: output ``.gif``.
        fps: frames per second of the GIF [1/s].
        width: image width [px].
        height: image height [px].
        distance_m: camera distance from the robot [m].
        shadows: render shadows (about 3 times slower with a software OpenGL).

    Returns:
        The path written.
    """
    import imageio.v2 as imageio
    import mujoco

    prints = [(f.side, f.x, f.y, f.yaw) for f in pattern.footsteps]
    model = mujoco.MjModel.from_xml_string(build_mjcf(hum, meshes=True, footprints=prints))
    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, height, width)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance = distance_m
    cam.elevation = -20.0
    steps = np.array([[f.x, f.y] for f in pattern.footsteps])
    centre = steps.mean(axis=0)
    # look across the walk: from the side of the overall direction of travel
    travel = steps[-1] - steps[0]
    heading = math.atan2(travel[1], travel[0]) if np.hypot(*travel) > 0.1 else 0.0
    cam.azimuth = math.degrees(heading) - 90.0 - 35.0
    dt = float(sim.t[1] - sim.t[0]) if len(sim.t) > 1 else pattern.dt_s
    every = max(1, round(1.0 / (fps * dt)))
    frames = []
    for k in range(0, len(sim.t), every):
        data.qpos[:] = sim.qpos[k]
        mujoco.mj_forward(model, data)
        look = 0.5 * np.array(data.qpos[:2]) + 0.5 * centre
        cam.lookat[:] = [look[0], look[1], 0.6]
        renderer.update_scene(data, camera=cam)
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = shadows
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        frames.append(renderer.render().copy())
    renderer.close()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    imageio.mimsave(out, frames, duration=1.0 / fps, loop=0)
    return out


def plot_tracking(pattern: WalkingPattern, sim: SimResult) -> Figure:
    """Simulated against planned: CoM, centre of pressure against ZMP, normal forces."""
    fig = Figure(figsize=(10.0, 9.0), layout="constrained")
    ax = fig.subplots(4, 1, sharex=True)
    n = min(len(sim.t), pattern.n)
    t = sim.t[:n]
    for axis, name in enumerate("xy"):
        a = ax[axis]
        a.plot(t, pattern.com[:n, axis], "k--", lw=0.9, label="CoM plan")
        a.plot(t, sim.com[:n, axis], color="tab:purple", lw=1.4, label="CoM sim")
        a.plot(t, pattern.zmp_ref[:n, axis], color="0.6", lw=0.8, label="ZMP reference")
        a.plot(t, sim.cop[:n, axis], color="tab:green", lw=0.7, label="CoP sim")
        a.set_ylabel(f"{name} [m]")
    ax[0].legend(loc="upper left", fontsize=7, ncol=4)
    err = np.hypot(*(sim.com[:n, :2] - pattern.com[:n, :2]).T)
    ax[2].plot(t, 1000 * err, color="tab:purple", label="|CoM sim - plan|")
    ax[2].plot(t, 1000 * np.nan_to_num(sim.cop_margin_m[:n]), color="tab:green", label="CoP margin")
    ax[2].axhline(0.0, color="k", lw=0.6)
    ax[2].set_ylabel("[mm]")
    ax[2].legend(loc="upper left", fontsize=7)
    ax[3].plot(t, sim.force_left_n[:n], color="tab:blue", lw=0.9, label="left sole")
    ax[3].plot(t, sim.force_right_n[:n], color="tab:red", lw=0.9, label="right sole")
    ax[3].set_ylabel("normal force [N]")
    ax[3].set_xlabel("t [s]")
    ax[3].legend(loc="upper left", fontsize=7)
    for a in ax:
        for ph in pattern.phases:
            if ph.kind == "double":
                a.axvspan(ph.t0_s, ph.t1_s, color="0.92", lw=0)
        a.grid(True, lw=0.3)
    fig.suptitle(
        f"MuJoCo playback: fell={sim.fell}, final position error "
        f"{1000 * sim.final_position_error_m:.1f} mm, heading "
        f"{math.degrees(sim.final_heading_error_rad):.2f}°"
    )
    return fig
