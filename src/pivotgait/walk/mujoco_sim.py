"""MuJoCo playback of whole-body joint trajectories, with contact and a stabiliser.

Needs the ``[sim]`` extra (mujoco, pinocchio, example-robot-data).

Model. :func:`build_mjcf` writes an MJCF of the *same* reduced model the IK
uses (free-flyer root + 12 leg joints, the locked upper body's inertia merged
into the pelvis): one body per pinocchio joint with pinocchio's placements and
inertias, so both libraries integrate the same multibody system. Each foot has a
sole box (the profile's 0.21 x 0.13 m, 2 cm thick, its underside on the sole
frame) that is the only geometry touching the floor. Meshes from the package are
attached as visual-only geoms (no contact, no mass) for pictures.

Control (:func:`simulate`). Every leg joint has a position servo
``tau = kp (q_cmd - q) + kd (v_cmd - v) + tau_ff``, clipped to the URDF effort
limit, where ``tau_ff`` is the inverse-dynamics torque of the planned motion
(pinocchio RNEA with the contact wrench split between the feet in proportion
to the ZMP's position, see :func:`feedforward_torques`). Physics runs at 1 ms; the
5 ms trajectories are interpolated linearly.

Stabiliser (``stabilize=True``). Open-loop playback drifts: the real ZMP is not
the planned one. The stabiliser is the classic ankle-strategy of
position-controlled bipeds (Kajita et al. 2010, "foot damping control"): each
support ankle's pitch and roll targets are offset by an integrated term driven
by the error between the measured centre of pressure under that foot and the
planned one, plus a CoM (DCM) feedback that moves the planned ZMP: ::

    xi = c + dc / omega            (measured DCM, omega = sqrt(g / z_c))
    p_des = p_plan + k_dcm (xi - xi_plan)

and the ankles are turned to bring the measured CoP to ``p_des``.

Obstacles (``scene=``). The scene's obstacles become static geoms of the world:
each convex piece of a polygon a box (a rectangle) or a prism (a convex mesh), a
circle a cylinder; tall obstacles 1.5 m high, low ones their ``height_m``. The robot
then also carries its URDF collision geometry (meshes, boxes, cylinders, the locked
arms included), which touches only the obstacles, and the simulation counts the
contacts between any robot geom (soles included) and any obstacle geom
(:attr:`SimResult.obstacle_contacts`). The obstacle geoms have no contact margin:
MuJoCo's margin-and-gap pairs, meant to be inactive, do change the solution (a
walk that stands without them fell with them).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import mujoco
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..geometry.scene import Scene
from ..geometry.shapes import convex_hull, polygon_signed_distance
from ..model.footsteps import sole_corners
from .dynamics import finite_difference_motion
from .humanoid import Humanoid, IKResult, visual_geometry
from .mujoco_geoms import OBSTACLE_TALL_HEIGHT_M, collision_geoms, fmt, obstacle_geoms, quat_wxyz
from .pattern import WalkingPattern

__all__ = [
    "OBSTACLE_TALL_HEIGHT_M",
    "SimResult",
    "build_mjcf",
    "feedforward_torques",
    "obstacle_geoms",
    "simulate",
]

FloatArray = NDArray[np.float64]

_AXES = {"RX": "1 0 0", "RY": "0 1 0", "RZ": "0 0 1"}

def build_mjcf(
    hum: Humanoid,
    *,
    timestep_s: float = 0.001,
    friction: float = 1.0,
    armature: float = 0.1,
    joint_damping: float = 0.5,
    meshes: bool = True,
    impratio: float = 10.0,
    noslip_iterations: int = 0,
    kp: float = 10000.0,
    kd: float = 100.0,
    footprints: Sequence[tuple[str, float, float, float]] = (),
    scene: Scene | None = None,
    step_over_height_m: float = 0.05,
) -> str:
    """MJCF text of the humanoid's reduced model on a flat floor, among a scene's obstacles.

    Args:
        hum: the humanoid (its reduced pinocchio model).
        timestep_s: physics time step [s].
        friction: sliding friction coefficient of soles on the floor.
        armature: reflected rotor inertia added to every leg joint [kg m^2].
        joint_damping: viscous joint damping [N m s/rad].
        meshes: attach the package's visual meshes (no contact, no mass).
        impratio: MuJoCo's frictional-to-normal impedance ratio (above 1 stiffens
            friction in elliptic cones and reduces the soft-contact creep).
        noslip_iterations: MuJoCo's post-processing iterations that remove slip.
        kp: servo position gain of every leg joint [N m/rad].
        kd: servo velocity gain [N m s/rad] (implicit in the integrator).
        footprints: ``(side, x, y, yaw)`` of sole outlines drawn on the floor (visual
            only) [m, rad].
        scene: obstacles to add (see :func:`obstacle_geoms`); with a non-empty scene the
            robot also carries its collision geometry, which touches only the obstacles,
            and the soles touch the obstacles too.
        step_over_height_m: the robot's step-over height [m], which tells the tall
            obstacles from the low ones.
    """
    m = hum.model
    children: dict[int, list[int]] = {i: [] for i in range(m.njoints)}
    for i in range(2, m.njoints):
        children[int(m.parents[i])].append(i)

    geoms_by_joint: dict[int, list[str]] = {i: [] for i in range(m.njoints)}
    assets: list[str] = []
    if meshes and hum.full_model is not None:
        vis_red = visual_geometry(hum)
        seen: dict[tuple[str, str], str] = {}
        for g in vis_red.geometryObjects:
            path = Path(g.meshPath)
            if not path.is_file() or path.suffix.lower() != ".stl":
                continue
            key = (str(path), fmt(g.meshScale))
            if key not in seen:
                name = f"mesh{len(seen)}"
                seen[key] = name
                assets.append(
                    f'<mesh name={quoteattr(name)} file={quoteattr(str(path))} scale="{fmt(g.meshScale)}"/>'
                )
            pj = int(g.parentJoint)  # a joint of the reduced model
            geoms_by_joint.setdefault(pj, []).append(
                f'<geom type="mesh" mesh="{seen[key]}" pos="{fmt(g.placement.translation)}" '
                f'quat="{fmt(quat_wxyz(g.placement.rotation))}" contype="0" conaffinity="0" '
                f'group="1" mass="0" rgba="0.75 0.75 0.78 1"/>'
            )

    among = scene is not None and not scene.is_empty
    if among:
        assert scene is not None
        col_assets, col_geoms = collision_geoms(hum)
        ob_assets, ob_geoms = obstacle_geoms(scene, step_over_height_m=step_over_height_m)
        assets += col_assets + ob_assets
        for j, gs in col_geoms.items():
            geoms_by_joint.setdefault(j, []).extend(gs)
    sole_affinity = "3" if among else "1"  # the soles touch the obstacles too
    L, W, T = hum.sole_length_m, hum.sole_width_m, 0.02
    soles = {}
    for frame, name in ((hum.left_sole, "left"), (hum.right_sole, "right")):
        fr = m.frames[frame]
        p = np.array(fr.placement.translation) + fr.placement.rotation @ np.array([0, 0, T / 2])
        soles[int(fr.parentJoint)] = (
            f'<geom name="{name}_sole" type="box" size="{L / 2} {W / 2} {T / 2}" '
            f'pos="{fmt(p)}" quat="{fmt(quat_wxyz(fr.placement.rotation))}" '
            f'friction="{friction} 0.02 0.001" condim="6" contype="1" conaffinity="{sole_affinity}" '
            f'group="2" mass="0" rgba="0.2 0.4 0.8 0.6"/>'
            f'<site name="{name}_sole" pos="{fmt(fr.placement.translation)}" '
            f'quat="{fmt(quat_wxyz(fr.placement.rotation))}" size="0.01"/>'
        )

    def inertial(i: int) -> str:
        Y = m.inertias[i]
        inertia = np.array(Y.inertia)
        full = [inertia[a, b] for a, b in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))]
        return f'<inertial pos="{fmt(Y.lever)}" mass="{Y.mass:.9g}" fullinertia="{fmt(full)}"/>'

    def body(i: int) -> str:
        pl = m.jointPlacements[i]
        kind = m.joints[i].shortname().replace("JointModel", "")
        if kind not in _AXES:
            raise ValueError(f"joint {m.names[i]} of type {kind} is not supported")
        lo, hi = m.lowerPositionLimit[m.joints[i].idx_q], m.upperPositionLimit[m.joints[i].idx_q]
        parts = [
            f"<body name={quoteattr(m.names[i])} pos={quoteattr(fmt(pl.translation))} "
            f"quat={quoteattr(fmt(quat_wxyz(pl.rotation)))}>",
            inertial(i),
            f'<joint name={quoteattr(m.names[i])} type="hinge" axis="{_AXES[kind]}" '
            f'range="{lo:.9g} {hi:.9g}" limited="true" armature="{armature}" '
            f'damping="{joint_damping}"/>',
            *geoms_by_joint.get(i, []),
            soles.get(i, ""),
            *(body(c) for c in children[i]),
            "</body>",
        ]
        return "\n".join(p for p in parts if p)

    root = "\n".join(
        [
            '<body name="pelvis" pos="0 0 1">',
            '<freejoint name="root"/>',
            inertial(1),
            *geoms_by_joint.get(1, []),
            *(body(c) for c in children[1]),
            "</body>",
        ]
    )
    actuators = []
    for i in range(2, m.njoints):
        eff = float(m.effortLimit[m.joints[i].idx_v])
        # servo: force = kp ctrl - kp q - kd v (the -kd v term is integrated implicitly)
        actuators.append(
            f"<general name={quoteattr(m.names[i])} joint={quoteattr(m.names[i])} "
            f'gaintype="fixed" gainprm="{kp:.9g}" biastype="affine" '
            f'biasprm="0 {-kp:.9g} {-kd:.9g}" forcerange="{-eff:.9g} {eff:.9g}" '
            'forcelimited="true"/>'
        )
    decor_parts = []
    for i, (side, fx, fy, fyaw) in enumerate(footprints):
        rgba = "0.2 0.4 0.9 0.55" if side == "left" else "0.9 0.25 0.2 0.55"
        decor_parts.append(
            f'<geom name="footprint{i}" type="box" size="{L / 2} {W / 2} 0.0008" '
            f'pos="{fx:.9g} {fy:.9g} 0.0008" euler="0 0 {fyaw:.9g}" contype="0" '
            f'conaffinity="0" group="0" rgba="{rgba}"/>'
        )
    if among:
        decor_parts.extend(ob_geoms)
    decor = "\n".join(decor_parts)
    return f"""<mujoco model="{hum.name}">
<compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
<option timestep="{timestep_s}" integrator="implicitfast" cone="elliptic" impratio="{impratio}"
 noslip_iterations="{noslip_iterations}"/>
<visual><global offwidth="1280" offheight="960"/><quality shadowsize="2048"/></visual>
<asset>
<texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.80" rgb2="0.72 0.72 0.70"
 width="512" height="512"/>
<material name="grid" texture="grid" texrepeat="8 8" reflectance="0"/>
{chr(10).join(assets)}
</asset>
<worldbody>
<light pos="0 0 4" dir="0 0 -1" directional="true"/>
<geom name="floor" type="plane" size="20 20 0.1" material="grid" contype="1" conaffinity="1"
 friction="{friction} 0.02 0.001"/>
{decor}
{root}
</worldbody>
<actuator>
{chr(10).join(actuators)}
</actuator>
</mujoco>
"""


# ---------------------------------------------------------------------------------
# feed-forward torques
# ---------------------------------------------------------------------------------
def feedforward_torques(
    hum: Humanoid, ik: IKResult, pattern: WalkingPattern, *, gravity_mps2: float = 9.81
) -> FloatArray:
    """Joint torques of the planned motion by inverse dynamics [N m], shape (n, 12).

    The floating base's 6 rows of ``M a + h`` must come from the contacts. In single
    support the stance sole supplies it all; in double support it is split between
    the soles by the ZMP reference's position along the line joining them. The
    leg torques are the remaining rows of ``M a + h - J_c^T lambda``.
    """
    m, d = hum.model, hum.data
    v, a = finite_difference_motion(hum, ik.q, dt_s=pattern.dt_s)
    n = ik.q.shape[0]
    tau = np.zeros((n, m.nv - 6))
    feet = (hum.left_sole, hum.right_sole)
    for k in range(n):
        q = ik.q[k]
        b = pin.rnea(m, d, q, v[k], a[k])
        pin.computeJointJacobians(m, d, q)
        pin.framesForwardKinematics(m, d, q)
        Js = [pin.getFrameJacobian(m, d, f, pin.LOCAL_WORLD_ALIGNED) for f in feet]
        if pattern.contact_left[k] and pattern.contact_right[k]:
            pl = pattern.left[k, :2]
            pr = pattern.right[k, :2]
            seg = pr - pl
            s = float(np.clip(np.dot(pattern.zmp_ref[k] - pl, seg) / max(seg @ seg, 1e-12), 0, 1))
            weights = (1.0 - s, s)
        elif pattern.contact_left[k]:
            weights = (1.0, 0.0)
        else:
            weights = (0.0, 1.0)
        # base rows: b[:6] = sum_i J_i[:, :6]^T lambda_i; give each foot its share
        lam_total = []
        for J, w in zip(Js, weights, strict=True):
            if w <= 0.0:
                lam_total.append(np.zeros(6))
                continue
            Jb = J[:, :6]
            lam_total.append(np.linalg.solve(Jb.T, w * b[:6]))
        tj = b.copy()
        for J, lam in zip(Js, lam_total, strict=True):
            tj -= J.T @ lam
        tau[k] = tj[6:]
    return tau


# ---------------------------------------------------------------------------------
# simulation
# ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class SimResult:
    """Outcome of a MuJoCo playback.

    Attributes:
        t: control sample times, shape (n,) [s].
        qpos: MuJoCo qpos at each control sample, shape (n, nq) (quaternion wxyz).
        com: measured CoM, shape (n, 3) [m].
        cop: measured centre of pressure on the floor, shape (n, 2) [m] (nan without contact).
        force_left_n: normal force under the left sole, shape (n,) [N].
        force_right_n: normal force under the right sole, shape (n,) [N].
        cop_margin_m: signed distance of the CoP to the soles in contact, shape (n,) [m].
        fell: the pelvis dropped below half its start height or tilted past 45 deg.
        fall_time_s: when it fell [s] (nan if it did not).
        final_position_error_m: distance between the final midpoint of the soles and
            the plan's final midpoint [m].
        final_heading_error_rad: error of the final mean sole yaw [rad].
        final_foot_errors_m: final position errors of the left and right soles [m].
        com_tracking_max_m: largest horizontal distance of the CoM from the plan's [m].
        joint_tracking_max_rad: largest joint error against the IK trajectory [rad].
        torque_ratio_max: largest |tau| / effort limit.
        among: the run had obstacles (the two fields below mean something).
        obstacle_contacts: robot-obstacle contacts summed over the physics steps (0: the
            robot never touched an obstacle).
        obstacle_contact_pairs: the ``(robot geom, obstacle geom)`` names that touched.
    """

    t: FloatArray
    qpos: FloatArray
    com: FloatArray
    cop: FloatArray
    force_left_n: FloatArray
    force_right_n: FloatArray
    cop_margin_m: FloatArray
    fell: bool
    fall_time_s: float
    final_position_error_m: float
    final_heading_error_rad: float
    final_foot_errors_m: tuple[float, float]
    com_tracking_max_m: float
    joint_tracking_max_rad: float
    torque_ratio_max: float
    among: bool = False
    obstacle_contacts: int = 0
    obstacle_contact_pairs: tuple[tuple[str, str], ...] = ()

    def summary(self) -> dict[str, float | bool]:
        """The scalar figures (with obstacles: also the number of obstacle contacts)."""
        ok = ~np.isnan(self.cop_margin_m)
        extra: dict[str, float | bool] = {}
        if self.among:
            extra = {
                "obstacle_contacts": float(self.obstacle_contacts),
            }
        return {
            "fell": self.fell,
            "fall_time_s": self.fall_time_s,
            "final_position_error_m": self.final_position_error_m,
            "final_heading_error_rad": self.final_heading_error_rad,
            "final_foot_error_max_m": max(self.final_foot_errors_m),
            "com_tracking_max_m": self.com_tracking_max_m,
            "joint_tracking_max_rad": self.joint_tracking_max_rad,
            "torque_ratio_max": self.torque_ratio_max,
            "cop_margin_min_m": float(np.min(self.cop_margin_m[ok])) if ok.any() else math.nan,
            "force_max_n": float(max(self.force_left_n.max(), self.force_right_n.max())),
            **extra,
        }


def _sole_world(data: Any, site: int) -> tuple[FloatArray, float]:
    p = np.array(data.site_xpos[site])
    R = np.array(data.site_xmat[site]).reshape(3, 3)
    return p, math.atan2(R[1, 0], R[0, 0])


def _pin_to_mj(q: FloatArray) -> FloatArray:
    out = np.array(q, dtype=float)
    out[3:7] = [q[6], q[3], q[4], q[5]]
    return out


def _mj_to_pin(q: FloatArray) -> FloatArray:
    out = np.array(q, dtype=float)
    out[3:7] = [q[4], q[5], q[6], q[3]]
    return out


def simulate(
    hum: Humanoid,
    pattern: WalkingPattern,
    ik: IKResult,
    *,
    kp: float = 10000.0,
    kd: float = 100.0,
    feedforward: bool = True,
    stabilize: bool = True,
    k_dcm: float = 1.0,
    k_ankle: float = 1.0,
    ankle_leak: float = 1.0,
    timestep_s: float = 0.001,
    friction: float = 1.0,
    extra_time_s: float = 1.0,
    record_every: int = 1,
    impratio: float = 10.0,
    noslip_iterations: int = 0,
    armature: float = 0.1,
    joint_damping: float = 0.5,
    scene: Scene | None = None,
) -> SimResult:
    """Play the joint trajectories in MuJoCo from a standing start, among obstacles if given.

    Args:
        hum: the humanoid.
        pattern: the walking pattern (plan, support phases, ZMP reference).
        ik: its joint trajectories.
        kp: joint position gain [N m/rad].
        kd: joint velocity gain [N m s/rad].
        feedforward: add the inverse-dynamics torques.
        stabilize: ankle CoP/DCM feedback (see the module docstring).
        k_dcm: DCM feedback gain on the desired ZMP [-].
        k_ankle: ankle admittance: ankle angle rate per CoP error [rad/(m s)].
        ankle_leak: return rate of the ankle offsets to zero while the foot bears
            weight [1/s] (five times faster in the air).
        timestep_s: physics step [s].
        friction: sole friction coefficient.
        extra_time_s: keep simulating the final pose this long after the pattern [s].
        record_every: keep one control sample in this many (5 ms each).
        impratio: see :func:`build_mjcf`.
        noslip_iterations: see :func:`build_mjcf`.
        armature: rotor inertia of every leg joint [kg m^2] (in the model and in
            the feed-forward).
        joint_damping: viscous joint friction [N m s/rad] (model and feed-forward).
        scene: obstacles in the world (see :func:`build_mjcf`); the result then counts
            the robot's contacts with them.
    """
    model = mujoco.MjModel.from_xml_string(
        build_mjcf(
            hum,
            timestep_s=timestep_s,
            friction=friction,
            meshes=False,
            impratio=impratio,
            noslip_iterations=noslip_iterations,
            kp=kp,
            kd=kd,
            armature=armature,
            joint_damping=joint_damping,
            scene=scene,
            step_over_height_m=pattern.robot.step_over_height_m,
        )
    )
    data = mujoco.MjData(model)
    among = scene is not None and not scene.is_empty
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or "" for g in range(model.ngeom)]
    is_obstacle = np.array([nm.startswith("obstacle") for nm in names], dtype=bool)
    is_robot = np.asarray(model.geom_bodyid) != 0
    n_touch = 0
    pairs: set[tuple[str, str]] = set()
    nj = hum.model.nv - 6
    dt = pattern.dt_s
    sub = max(1, round(dt / timestep_s))
    qref = ik.q
    n_plan = qref.shape[0]
    n_extra = round(extra_time_s / dt)
    n = n_plan + n_extra
    if feedforward:
        # rigid-body torques, plus what the rotor inertia and the joint friction take
        v_fd, a_fd = finite_difference_motion(hum, ik.q, dt_s=pattern.dt_s)
        tau_ff = feedforward_torques(hum, ik, pattern) + armature * a_fd[:, 6:] + joint_damping * v_fd[:, 6:]
    else:
        tau_ff = np.zeros((n_plan, nj))
    vref = np.zeros((n_plan, hum.model.nv))
    for k in range(1, n_plan):
        vref[k] = pin.difference(hum.model, qref[k - 1], qref[k]) / dt
    effort = np.array([hum.model.effortLimit[hum.model.joints[i].idx_v] for i in range(2, 14)])

    data.qpos[:] = _pin_to_mj(qref[0])
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    # settle the contact penetration with the servo holding the start pose
    site_l = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "left_sole")
    site_r = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "right_sole")
    geom_l = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "left_sole")
    geom_r = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "right_sole")
    z0 = float(data.qpos[2])

    omega = math.sqrt(pattern.robot.gravity_mps2 / pattern.robot.com_height_m)
    # leg joint indices in the 12 actuated: ankle pitch (5th) and roll (6th) of each leg
    ank = {"left": (4, 5), "right": (10, 11)}
    offs = {"left": np.zeros(2), "right": np.zeros(2)}
    mass = float(np.sum(model.body_mass))

    rec = list(range(0, n, record_every))
    out_q = np.zeros((len(rec), model.nq))
    out_com = np.zeros((len(rec), 3))
    out_cop = np.full((len(rec), 2), np.nan)
    out_fl = np.zeros(len(rec))
    out_fr = np.zeros(len(rec))
    out_margin = np.full(len(rec), np.nan)
    fell = False
    fall_t = math.nan
    com_err = 0.0
    joint_err = 0.0
    torque_ratio = 0.0
    ri = 0
    c_prev = np.array(data.subtree_com[1])
    L, W = hum.sole_length_m, hum.sole_width_m
    for k in range(n):
        kk = min(k, n_plan - 1)
        q_cmd = qref[kk, 7:].copy()
        v_cmd = vref[kk, 6:].copy() if k < n_plan else np.zeros(nj)
        ff = tau_ff[kk] if k < n_plan else tau_ff[-1]
        # measurements at the control tick
        cop, per_foot = _contact_state(model, data, geom_l, geom_r)
        c = np.array(data.subtree_com[1])
        dc = (c - c_prev) / dt if k > 0 else np.zeros(3)
        c_prev = c
        if stabilize:
            # DCM feedback: where the ZMP should be to bring the DCM back on plan
            xi = c[:2] + dc[:2] / omega
            xi_plan = pattern.com[kk, :2] + pattern.com_vel[kk, :2] / omega
            dp = k_dcm * (xi - xi_plan)
            for side, site in (("left", site_l), ("right", site_r)):
                f_side, cop_side = per_foot[side]
                loaded = f_side > 0.1 * mass * 9.81 and cop_side is not None
                offs[side] *= max(0.0, 1.0 - (ankle_leak if loaded else 5.0 * ankle_leak) * dt)
                if loaded and cop_side is not None:
                    p_site, _ = _sole_world(data, site)
                    R = np.array(data.site_xmat[site]).reshape(3, 3)
                    # this foot's planned CoP: the ZMP reference in single support,
                    # the sole centre in double support; plus the DCM correction,
                    # kept 2 cm inside the sole
                    single = not (pattern.contact_left[kk] and pattern.contact_right[kk])
                    base = pattern.zmp_ref[kk] if single and k < n_plan else p_site[:2]
                    want = R.T @ np.r_[base + dp - p_site[:2], 0.0]
                    want[0] = np.clip(want[0], -L / 2 + 0.02, L / 2 - 0.02)
                    want[1] = np.clip(want[1], -W / 2 + 0.02, W / 2 - 0.02)
                    have = R.T @ np.r_[cop_side - p_site[:2], 0.0]
                    err = want - have  # sole frame: x toe, y left
                    # ankle pitch (about y) moves the CoP along x, roll (about x) along y
                    offs[side][0] += k_ankle * err[0] * dt
                    offs[side][1] -= k_ankle * err[1] * dt
                    offs[side] = np.clip(offs[side], -0.1, 0.1)
                ip, ir = ank[side]
                q_cmd[ip] += offs[side][0]
                q_cmd[ir] += offs[side][1]
        q_next = qref[min(kk + 1, n_plan - 1), 7:] - qref[kk, 7:]
        for j in range(sub):
            # servo target, linearly interpolated within the 5 ms sample; the velocity
            # reference and the feed-forward torque enter as a target offset
            target = q_cmd + (j / sub) * q_next
            data.ctrl[:] = target + (kd * v_cmd + ff) / kp
            mujoco.mj_step(model, data)
            if among and data.ncon:
                gg = np.asarray(data.contact.geom[: data.ncon])
                hit = (is_obstacle[gg[:, 0]] & is_robot[gg[:, 1]]) | (
                    is_obstacle[gg[:, 1]] & is_robot[gg[:, 0]]
                )
                if hit.any():
                    n_touch += int(hit.sum())
                    for a, b in gg[hit]:
                        ra, ob = (a, b) if is_robot[a] else (b, a)
                        pairs.add((names[ra] or f"geom{ra}", names[ob]))
        torque_ratio = max(torque_ratio, float(np.max(np.abs(data.actuator_force) / effort)))
        joint_err = max(joint_err, float(np.max(np.abs(data.qpos[7:] - qref[kk, 7:]))))
        com_err = max(com_err, float(np.hypot(*(c[:2] - pattern.com[kk, :2]))))
        base_z = float(data.qpos[2])
        Rb = np.array(data.xmat[1]).reshape(3, 3)
        if not fell and (base_z < 0.5 * z0 or Rb[2, 2] < math.cos(math.radians(45))):
            fell = True
            fall_t = k * dt
        if ri < len(rec) and rec[ri] == k:
            out_q[ri] = data.qpos
            out_com[ri] = c
            out_fl[ri] = per_foot["left"][0]
            out_fr[ri] = per_foot["right"][0]
            if cop is not None:
                out_cop[ri] = cop
                polys = []
                for side, site in (("left", site_l), ("right", site_r)):
                    if per_foot[side][0] > 1.0:
                        p, yaw = _sole_world(data, site)
                        polys.append(sole_corners(p[0], p[1], yaw, length_m=L, width_m=W))
                if polys:
                    out_margin[ri] = polygon_signed_distance(cop, convex_hull(np.vstack(polys)))
            ri += 1
        if fell and k * dt > fall_t + 0.5:
            break
    pl, yl = _sole_world(data, site_l)
    pr, yr = _sole_world(data, site_r)
    steps = pattern.footsteps
    fl = steps[-2] if steps[-2].side == "left" else steps[-1]
    fr = steps[-1] if steps[-1].side == "right" else steps[-2]
    mid_plan = np.array([(fl.x + fr.x) / 2, (fl.y + fr.y) / 2])
    mid_sim = (pl[:2] + pr[:2]) / 2
    head_plan = math.atan2(math.sin(fl.yaw) + math.sin(fr.yaw), math.cos(fl.yaw) + math.cos(fr.yaw))
    head_sim = math.atan2(math.sin(yl) + math.sin(yr), math.cos(yl) + math.cos(yr))
    t_rec = np.array(rec, dtype=float) * dt
    return SimResult(
        t=t_rec[:ri],
        qpos=out_q[:ri],
        com=out_com[:ri],
        cop=out_cop[:ri],
        force_left_n=out_fl[:ri],
        force_right_n=out_fr[:ri],
        cop_margin_m=out_margin[:ri],
        fell=fell,
        fall_time_s=fall_t,
        final_position_error_m=float(np.hypot(*(mid_sim - mid_plan))),
        final_heading_error_rad=abs(math.remainder(head_sim - head_plan, 2 * math.pi)),
        final_foot_errors_m=(
            float(np.hypot(pl[0] - fl.x, pl[1] - fl.y)),
            float(np.hypot(pr[0] - fr.x, pr[1] - fr.y)),
        ),
        com_tracking_max_m=com_err,
        joint_tracking_max_rad=joint_err,
        torque_ratio_max=torque_ratio,
        among=among,
        obstacle_contacts=n_touch,
        obstacle_contact_pairs=tuple(sorted(pairs)),
    )


def _contact_state(
    model: Any, data: Any, geom_l: int, geom_r: int
) -> tuple[FloatArray | None, dict[str, tuple[float, FloatArray | None]]]:
    """Centre of pressure and per-foot (normal force [N], CoP [m]) from the contacts."""
    f6 = np.zeros(6)
    force = {"left": 0.0, "right": 0.0}
    moment = {"left": np.zeros(2), "right": np.zeros(2)}
    for i in range(data.ncon):
        con = data.contact[i]
        g = {con.geom1, con.geom2}
        side = "left" if geom_l in g else "right" if geom_r in g else None
        if side is None:
            continue
        mujoco.mj_contactForce(model, data, i, f6)
        frame = np.array(con.frame).reshape(3, 3)
        fz = abs(float((frame.T @ f6[:3])[2]))
        force[side] += fz
        moment[side] = moment[side] + fz * np.array(con.pos[:2])
    per: dict[str, tuple[float, FloatArray | None]] = {}
    for side in ("left", "right"):
        f = force[side]
        per[side] = (f, moment[side] / f if f > 1e-6 else None)
    total = force["left"] + force["right"]
    cop = (moment["left"] + moment["right"]) / total if total > 1e-6 else None
    return cop, per
