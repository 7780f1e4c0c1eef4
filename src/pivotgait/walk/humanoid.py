"""A real humanoid (TALOS from ``example-robot-data``) and whole-body IK of a walking pattern.

Needs the ``[sim]`` extra: ``pin`` (pinocchio) and ``example-robot-data``. The
robot files are read from the package's installed share folder (the package has
no Python module; :func:`robot_data_dir` finds the folder from the installed
distribution's file list). Nothing is downloaded.

Model. TALOS is loaded from ``talos_reduced.urdf`` with a free-flyer root and
the SRDF's ``half_sitting`` posture. The arms, grippers, head and torso are
locked at that posture (pinocchio's ``buildReducedModel`` merges their inertia
into the parents), which leaves the 6 root DoF and 12 leg joints (nv = 18).

Whole-body IK (:func:`solve_walk_ik`). At every 5 ms sample a few Gauss-Newton
iterations solve a small QP (daqp):

* equality tasks: both sole frames (6-D each) and the CoM (3-D);
* soft tasks: the pelvis level (roll = pitch = 0) with the yaw of the mean of
  the feet's yaws, and a weak pull toward the half-sitting posture;
* bounds: joint position limits (less a margin) and the joint velocity limits
  over one sample (``|q_k - q_{k-1}| <= v_max dt``).

If the equality tasks cannot be met within the bounds at a sample, that sample
is solved with the equalities as heavily weighted soft tasks instead, and the
result counts it (``n_soft_samples``).

Frames. The pattern's world frame is used as is; TALOS's own x axis (its toe
direction) is turned to each foot's yaw, so a pattern facing +y turns the model
by pi/2 about z.
"""

from __future__ import annotations

import importlib.metadata
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..errors import InputError, PivotgaitError
from .pattern import WalkingPattern

__all__ = [
    "Humanoid",
    "IKResult",
    "foot_placement",
    "load_talos",
    "robot_data_dir",
    "solve_stance_ik",
    "solve_walk_ik",
    "stance_reachable",
]

FloatArray = NDArray[np.float64]

TALOS_LOCKED_PREFIXES: tuple[str, ...] = ("arm_", "gripper_", "head_", "torso_")
"""Joints of TALOS locked at half-sitting for walking (name prefixes)."""

TALOS_SOLE_LENGTH_M = 0.21
"""TALOS sole box along the toe (``talos_reduced_box.urdf``: 0.21 x 0.13) [m]."""
TALOS_SOLE_WIDTH_M = 0.13
"""TALOS sole box across the foot [m]."""


def robot_data_dir() -> Path:
    """The installed ``share/example-robot-data`` folder.

    Raises:
        PivotgaitError: the ``example-robot-data`` distribution is not installed.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise PivotgaitError(
            "example-robot-data is not installed; install the extra: pip install 'pivotgait[sim]'"
        ) from None
    for f in dist.files or ():
        parts = Path(str(f)).parts
        if "example-robot-data" in parts and "robots" in parts:
            i = parts.index("example-robot-data")
            if i + 1 < len(parts) and parts[i + 1] == "robots":
                root = Path(str(dist.locate_file(Path(*parts[: i + 1]))))
                if root.is_dir():
                    return root
    raise PivotgaitError("example-robot-data is installed but its share/robots folder is missing")


@dataclass
class Humanoid:
    """A humanoid model ready for walking IK.

    Attributes:
        name: model name.
        model: the reduced pinocchio model (free-flyer root + legs).
        data: its pinocchio data.
        q_ref: reference (half-sitting) configuration, shape (nq,).
        left_sole: frame id of the left sole (sole centre, on the sole surface).
        right_sole: frame id of the right sole.
        sole_length_m: sole rectangle along the toe [m].
        sole_width_m: sole rectangle across the foot [m].
        urdf_path: the URDF file.
        package_dir: folder that ``package://`` mesh paths resolve against.
        full_model: the unreduced model (for visual meshes).
        locked_q: full-model configuration the locked joints were frozen at.
    """

    name: str
    model: Any
    data: Any
    q_ref: FloatArray
    left_sole: int
    right_sole: int
    sole_length_m: float
    sole_width_m: float
    urdf_path: Path
    package_dir: Path
    full_model: Any = None
    locked_q: FloatArray = field(default_factory=lambda: np.zeros(0))

    @property
    def mass_kg(self) -> float:
        """Total mass [kg]."""
        return float(pin.computeTotalMass(self.model))

    @property
    def actuated(self) -> slice:
        """Slice of the actuated joints in q (velocity indices are 1 lower)."""
        return slice(7, self.model.nq)

    def com(self, q: FloatArray) -> FloatArray:
        """CoM position [m] at configuration q."""
        return np.array(pin.centerOfMass(self.model, self.data, q))

    def sole_pose(self, q: FloatArray, frame: int) -> Any:
        """World placement (``pin.SE3``) of a sole frame at configuration q."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[frame].copy()


def load_talos() -> Humanoid:
    """Load TALOS (legs + free flyer) from the installed example-robot-data.

    Raises:
        PivotgaitError: the files are missing.
    """
    root = robot_data_dir()
    urdf = root / "robots" / "talos_data" / "robots" / "talos_reduced.urdf"
    srdf = root / "robots" / "talos_data" / "srdf" / "talos.srdf"
    if not urdf.is_file() or not srdf.is_file():
        raise PivotgaitError(f"TALOS files not found under {root}")
    full = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    pin.loadReferenceConfigurations(full, str(srdf), False)
    q_half = np.array(full.referenceConfigurations["half_sitting"], dtype=float)
    locked = [full.getJointId(n) for n in full.names[2:] if n.startswith(TALOS_LOCKED_PREFIXES)]
    model = pin.buildReducedModel(full, locked, q_half)
    keep_idx = [full.joints[full.getJointId(n)].idx_q for n in model.names[2:]]  # actuated joints kept
    q_ref = np.concatenate([q_half[:7], q_half[keep_idx]])
    return Humanoid(
        name="talos",
        model=model,
        data=model.createData(),
        q_ref=q_ref,
        left_sole=model.getFrameId("left_sole_link"),
        right_sole=model.getFrameId("right_sole_link"),
        sole_length_m=TALOS_SOLE_LENGTH_M,
        sole_width_m=TALOS_SOLE_WIDTH_M,
        urdf_path=urdf,
        package_dir=root.parent,
        full_model=full,
        locked_q=q_half,
    )


def foot_placement(x: float, y: float, z: float, yaw: float) -> Any:
    """``pin.SE3`` of a sole at (x, y, z) [m] turned by yaw [rad] about z."""
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return pin.SE3(R, np.array([x, y, z], dtype=float))


def _yaw_rotation(yaw: float) -> FloatArray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass
class _Tasks:
    left: Any
    right: Any
    com: FloatArray
    base_yaw: float


def _ik_step(
    hum: Humanoid,
    q: FloatArray,
    tasks: _Tasks,
    *,
    lower: FloatArray,
    upper: FloatArray,
    w_base: float,
    w_posture: float,
    damping: float,
) -> tuple[FloatArray, bool]:
    """One Gauss-Newton QP step; returns (dq, equality tasks met exactly)."""
    import daqp  # core dependency of pivotgait

    m, d = hum.model, hum.data
    pin.computeJointJacobians(m, d, q)
    pin.framesForwardKinematics(m, d, q)
    rows_eq = []
    rhs_eq = []
    for frame, target in ((hum.left_sole, tasks.left), (hum.right_sole, tasks.right)):
        J = pin.getFrameJacobian(m, d, frame, pin.LOCAL)
        err = pin.log6(d.oMf[frame].actInv(target)).vector
        Jlog = pin.Jlog6(d.oMf[frame].actInv(target).inverse())
        rows_eq.append(Jlog @ J)
        rhs_eq.append(err)
    c = np.array(pin.centerOfMass(m, d, q))
    Jc = pin.jacobianCenterOfMass(m, d, q)
    rows_eq.append(Jc)
    rhs_eq.append(tasks.com - c)
    A_eq = np.vstack(rows_eq)
    b_eq = np.concatenate(rhs_eq)

    nv = m.nv
    H = damping * np.eye(nv)
    f = np.zeros(nv)
    # pelvis level, yaw between the feet: orientation of the root joint (LOCAL)
    R_base = d.oMi[1].rotation
    R_goal = _yaw_rotation(tasks.base_yaw)
    e_base = pin.log3(R_base.T @ R_goal)
    J_base = pin.getJointJacobian(m, d, 1, pin.LOCAL)[3:6]
    H += w_base * J_base.T @ J_base
    f -= w_base * J_base.T @ e_base
    # posture toward the reference
    e_post = hum.q_ref[7:] - q[7:]
    H[6:, 6:] += w_posture * np.eye(nv - 6)
    f[6:] -= w_posture * e_post

    big = 1e9
    lb = np.full(nv, -big)
    ub = np.full(nv, big)
    lb[6:] = lower
    ub[6:] = upper
    A = np.vstack([np.eye(nv), A_eq])
    bu = np.concatenate([ub, b_eq])
    bl = np.concatenate([lb, b_eq])
    sense = np.concatenate([np.zeros(nv), np.full(len(b_eq), 5)]).astype(np.int32)
    x, _, flag, _ = daqp.solve(H, f, A[nv:], bu, bl, sense)
    if flag >= 1:
        return np.asarray(x, dtype=float), True
    # infeasible within the bounds: equalities as heavy soft tasks
    w_eq = 1e4
    H2 = H + w_eq * A_eq.T @ A_eq
    f2 = f - w_eq * A_eq.T @ b_eq
    x, _, flag, _ = daqp.solve(H2, f2, np.zeros((0, nv)), ub, lb, np.zeros(nv, dtype=np.int32))
    if flag < 1:
        raise PivotgaitError(f"IK QP failed (daqp exit flag {flag})")
    return np.asarray(x, dtype=float), False


def _bounds(
    hum: Humanoid, q: FloatArray, q_prev: FloatArray | None, *, dt_s: float, margin_rad: float
) -> tuple[FloatArray, FloatArray]:
    m = hum.model
    lo = m.lowerPositionLimit[7:] + margin_rad
    hi = m.upperPositionLimit[7:] - margin_rad
    if q_prev is not None:
        vmax = m.velocityLimit[6:] * dt_s
        lo = np.maximum(lo, q_prev[7:] - vmax)
        hi = np.minimum(hi, q_prev[7:] + vmax)
    lower = lo - q[7:]
    upper = hi - q[7:]
    # never ask for the impossible when already past a bound: allow staying put
    lower = np.minimum(lower, 0.0)
    upper = np.maximum(upper, 0.0)
    return lower, upper


def _pelvis_error(hum: Humanoid, q: FloatArray, tasks: _Tasks) -> float:
    """Rotation of the pelvis away from level at the feet's mean yaw [rad]."""
    quat = pin.Quaternion(np.asarray(q[3:7], dtype=float).reshape(4, 1))
    R = quat.toRotationMatrix()
    return float(np.linalg.norm(pin.log3(R.T @ _yaw_rotation(tasks.base_yaw))))


def _task_errors(hum: Humanoid, q: FloatArray, tasks: _Tasks) -> tuple[float, float, float]:
    """(largest foot position error [m], foot rotation error [rad], CoM error [m])."""
    pin.framesForwardKinematics(hum.model, hum.data, q)
    pos = 0.0
    rot = 0.0
    for frame, target in ((hum.left_sole, tasks.left), (hum.right_sole, tasks.right)):
        M = hum.data.oMf[frame]
        pos = max(pos, float(np.linalg.norm(M.translation - target.translation)))
        rot = max(rot, float(np.linalg.norm(pin.log3(M.rotation.T @ target.rotation))))
    c = np.array(pin.centerOfMass(hum.model, hum.data, q))
    return pos, rot, float(np.linalg.norm(c - tasks.com))


def _mean_yaw(a: float, b: float) -> float:
    return math.atan2(math.sin(a) + math.sin(b), math.cos(a) + math.cos(b))


def solve_stance_ik(
    hum: Humanoid,
    *,
    left: tuple[float, float, float, float],
    right: tuple[float, float, float, float],
    com: tuple[float, float, float],
    q0: FloatArray | None = None,
    margin_rad: float = 0.0,
    iterations: int = 60,
    tol: float = 1e-6,
) -> tuple[FloatArray, tuple[float, float, float, float]]:
    """Static whole-body IK: feet at ``(x, y, z, yaw)`` and the CoM at ``com`` [m].

    Args:
        hum: the humanoid.
        left: left sole pose (x, y, z [m], yaw [rad]).
        right: right sole pose.
        com: CoM target [m].
        q0: start configuration (default: half-sitting placed over the feet).
        margin_rad: keep joints this far inside their position limits [rad].
        iterations: Gauss-Newton iterations.
        tol: stop when every task error is below this [m, rad].

    Returns:
        ``(q, (foot_pos_err_m, foot_rot_err_rad, com_err_m, pelvis_tilt_rad))``; the last
        is the pelvis orientation error (a soft task: large when the legs cannot
        reach with a level pelvis).
    """
    tasks = _Tasks(
        left=foot_placement(*left),
        right=foot_placement(*right),
        com=np.array(com, dtype=float),
        base_yaw=_mean_yaw(left[3], right[3]),
    )
    if q0 is None:
        q = hum.q_ref.copy()
        q[0] = (left[0] + right[0]) / 2
        q[1] = (left[1] + right[1]) / 2
        quat = pin.Quaternion(_yaw_rotation(tasks.base_yaw))
        q[3:7] = quat.coeffs()
    else:
        q = np.array(q0, dtype=float)
    errs = _task_errors(hum, q, tasks)
    for _ in range(iterations):
        lower, upper = _bounds(hum, q, None, dt_s=0.0, margin_rad=margin_rad)
        dq, _ = _ik_step(hum, q, tasks, lower=lower, upper=upper, w_base=1.0, w_posture=1e-3, damping=1e-6)
        q = pin.integrate(hum.model, q, dq)
        errs = _task_errors(hum, q, tasks)
        if max(errs) < tol:
            break
    return q, (*errs, _pelvis_error(hum, q, tasks))


@dataclass
class IKResult:
    """Joint trajectories of a walking pattern.

    Attributes:
        t: sample times, shape (n,) [s].
        q: configurations, shape (n, nq) (root position [m], quaternion xyzw, joints [rad]).
        v: velocities by finite differences, shape (n, nv) [m/s, rad/s].
        foot_error_m: largest sole position error per sample, shape (n,) [m].
        foot_rot_error_rad: largest sole rotation error per sample, shape (n,) [rad].
        com_error_m: CoM error per sample, shape (n,) [m].
        n_soft_samples: samples where the tasks could not be met within the bounds.
        joint_names: names of the actuated joints (q[7:]).
    """

    t: FloatArray
    q: FloatArray
    v: FloatArray
    foot_error_m: FloatArray
    foot_rot_error_rad: FloatArray
    com_error_m: FloatArray
    n_soft_samples: int
    joint_names: tuple[str, ...]

    def summary(self, hum: Humanoid) -> dict[str, float]:
        """Largest errors and the tightest joint position and velocity margins."""
        m = hum.model
        qa = self.q[:, 7:]
        pos_margin = float(
            min(
                (qa - m.lowerPositionLimit[7:]).min(),
                (m.upperPositionLimit[7:] - qa).min(),
            )
        )
        vel_ratio = float(np.max(np.abs(self.v[:, 6:]) / m.velocityLimit[6:]))
        return {
            "foot_error_max_m": float(self.foot_error_m.max()),
            "foot_rot_error_max_rad": float(self.foot_rot_error_rad.max()),
            "com_error_max_m": float(self.com_error_m.max()),
            "joint_limit_margin_min_rad": pos_margin,
            "joint_velocity_ratio_max": vel_ratio,
            "n_soft_samples": float(self.n_soft_samples),
        }


def solve_walk_ik(
    hum: Humanoid,
    pattern: WalkingPattern,
    *,
    margin_rad: float = 0.02,
    iterations: int = 4,
    tol: float = 1e-7,
) -> IKResult:
    """Whole-body IK of every sample of a walking pattern.

    Args:
        hum: the humanoid.
        pattern: the walking pattern (its CoM height is the CoM task's z).
        margin_rad: keep joints this far inside their position limits [rad].
        iterations: Gauss-Newton iterations per sample (at most).
        tol: per-sample stopping tolerance on the task errors [m, rad].

    Returns:
        The joint trajectories and their task errors.

    Raises:
        InputError: the pattern's first stance cannot be reached.
    """
    n = pattern.n
    dt = pattern.dt_s
    L, R, C = pattern.left, pattern.right, pattern.com

    def tasks_at(k: int) -> _Tasks:
        return _Tasks(
            left=foot_placement(*L[k]),
            right=foot_placement(*R[k]),
            com=C[k].copy(),
            base_yaw=_mean_yaw(L[k, 3], R[k, 3]),
        )

    q, errs0 = solve_stance_ik(
        hum,
        left=(float(L[0, 0]), float(L[0, 1]), float(L[0, 2]), float(L[0, 3])),
        right=(float(R[0, 0]), float(R[0, 1]), float(R[0, 2]), float(R[0, 3])),
        com=(float(C[0, 0]), float(C[0, 1]), float(C[0, 2])),
        margin_rad=margin_rad,
        iterations=200,
        tol=1e-9,
    )
    if max(errs0[:3]) > 1e-4 or errs0[3] > 0.02:
        raise InputError(
            f"{hum.name} cannot stand on the pattern's initial feet with the CoM at "
            f"{C[0].tolist()} (errors {errs0})"
        )
    qs = np.empty((n, hum.model.nq))
    foot_err = np.empty(n)
    rot_err = np.empty(n)
    com_err = np.empty(n)
    n_soft = 0
    q_prev: FloatArray | None = None
    for k in range(n):
        tasks = tasks_at(k)
        exact = True
        for _ in range(iterations):
            lower, upper = _bounds(hum, q, q_prev, dt_s=dt, margin_rad=margin_rad)
            dq, ok = _ik_step(
                hum,
                q,
                tasks,
                lower=lower,
                upper=upper,
                w_base=1.0,
                w_posture=1e-3,
                damping=1e-6,
            )
            exact = exact and ok
            q = pin.integrate(hum.model, q, dq)
            errs = _task_errors(hum, q, tasks)
            if max(errs) < tol:
                break
        errs = _task_errors(hum, q, tasks)
        foot_err[k], rot_err[k], com_err[k] = errs
        n_soft += 0 if exact else 1
        qs[k] = q
        q_prev = q.copy()
    v = np.zeros((n, hum.model.nv))
    for k in range(1, n):
        v[k] = pin.difference(hum.model, qs[k - 1], qs[k]) / dt
    return IKResult(
        t=pattern.t.copy(),
        q=qs,
        v=v,
        foot_error_m=foot_err,
        foot_rot_error_rad=rot_err,
        com_error_m=com_err,
        n_soft_samples=n_soft,
        joint_names=tuple(hum.model.names[2:]),
    )


def stance_reachable(
    hum: Humanoid,
    *,
    distance_m: float,
    direction_rad: float,
    yaw_rel_rad: float,
    com_height_m: float,
    margin_rad: float = 0.05,
    com_fractions: tuple[float, ...] = (0.25, 0.5, 0.75),
    max_pelvis_tilt_rad: float = 0.02,
) -> bool:
    """Whether both legs reach a double-support stance with a level pelvis.

    The left foot stands at the origin facing +x; the right foot lands at
    ``distance_m`` from it in the direction ``direction_rad`` measured from the left
    foot's inward axis (-y), with ``wrap(yaw_left - yaw_right) = yaw_rel_rad``. The
    stance is reachable if, for every CoM placed at each fraction of the way from
    the left to the right foot at ``com_height_m``, whole-body IK meets the feet and
    the CoM within 10 um with the pelvis level within ``max_pelvis_tilt_rad`` and
    every joint at least ``margin_rad`` inside its limits.

    Args:
        hum: the humanoid.
        distance_m: foot distance [m].
        direction_rad: landing direction from the inward axis [rad].
        yaw_rel_rad: relative yaw of the feet [rad].
        com_height_m: CoM height [m].
        margin_rad: joint-limit margin [rad].
        com_fractions: CoM positions between the feet to test.
        max_pelvis_tilt_rad: largest pelvis roll/pitch accepted [rad].
    """
    d = -math.pi / 2 + direction_rad
    rx, ry = distance_m * math.cos(d), distance_m * math.sin(d)
    for a in com_fractions:
        _, errs = solve_stance_ik(
            hum,
            left=(0.0, 0.0, 0.0, 0.0),
            right=(rx, ry, 0.0, -yaw_rel_rad),
            com=(a * rx, a * ry, com_height_m),
            margin_rad=margin_rad,
            iterations=80,
            tol=1e-7,
        )
        if max(errs[:3]) > 1e-5 or errs[3] > max_pelvis_tilt_rad:
            return False
    return True
