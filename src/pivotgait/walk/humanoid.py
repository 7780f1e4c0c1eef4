"""A real humanoid (TALOS from ``example-robot-data``) and whole-body IK of a walking pattern.

Needs the ``[sim]`` extra: ``pin`` (pinocchio), ``pin-pink`` and
``example-robot-data``. The robot files are read from the package's installed
share folder (the package has no Python module; :func:`robot_data_dir` finds the
folder from the installed distribution's file list). Nothing is downloaded.

Model. TALOS is loaded from ``talos_reduced.urdf`` with a free-flyer root and
the SRDF's ``half_sitting`` posture. The arms, grippers, head and torso are
locked at that posture (pinocchio's ``buildReducedModel`` merges their inertia
into the parents), which leaves the 6 root DoF and 12 leg joints (nv = 18).

Whole-body IK (:func:`solve_walk_ik`) on pink. At every 5 ms sample a few
Gauss-Newton iterations each call :func:`pink.solve_ik` (QP backend daqp):

* hard equality constraints (pink ``constraints``): both sole frames
  (``FrameTask``, 6-D each) and the CoM (``ComTask``, 3-D);
* soft tasks: the pelvis level (roll = pitch = 0) with the yaw of the mean of
  the feet's yaws (``FrameTask`` on the root joint, orientation only), and a
  weak pull toward the half-sitting posture (``PostureTask``);
* limits: pink's ``ConfigurationLimit`` on the joint position limits less a
  margin, and the joint velocity limits over one sample
  (``|q_k - q_{k-1}| <= v_max dt``, :class:`SampleVelocityLimit`), held over
  all the iterations of that sample.

If the equality constraints cannot be met within the limits at a sample, that
sample is solved with them as heavily weighted soft tasks instead, and the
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
from pink import Configuration, solve_ik
from pink.exceptions import NoSolutionFound
from pink.limits import ConfigurationLimit, Limit
from pink.tasks import ComTask, FrameTask, PostureTask

from ..errors import InputError, PivotgaitError
from .pattern import WalkingPattern

__all__ = [
    "Humanoid",
    "IKResult",
    "SampleVelocityLimit",
    "foot_placement",
    "load_talos",
    "robot_data_dir",
    "solve_stance_ik",
    "solve_walk_ik",
    "stance_reachable",
    "visual_geometry",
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


def visual_geometry(hum: Humanoid) -> Any:
    """The visual geometry (URDF meshes) of ``hum`` on its reduced model (``pin.GeometryModel``).

    The meshes of the locked joints hang on the joints they were merged into, placed at the
    locked posture, so that ``pin.updateGeometryPlacements`` on the reduced model's
    configuration places every mesh of the robot.

    Raises:
        PivotgaitError: ``hum`` carries no full model (its meshes are unknown).
    """
    if hum.full_model is None:
        raise PivotgaitError(f"{hum.name} has no full model, so no visual meshes")
    vis = pin.buildGeomFromUrdf(
        hum.full_model, str(hum.urdf_path), pin.GeometryType.VISUAL, package_dirs=[str(hum.package_dir)]
    )
    full = hum.full_model
    locked = [full.getJointId(n) for n in full.names[2:] if not hum.model.existJointName(n)]
    _, reduced = pin.buildReducedModel(hum.full_model, vis, locked, hum.locked_q)
    return reduced


def foot_placement(x: float, y: float, z: float, yaw: float) -> Any:
    """``pin.SE3`` of a sole at (x, y, z) [m] turned by yaw [rad] about z."""
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return pin.SE3(R, np.array([x, y, z], dtype=float))


def _yaw_rotation(yaw: float) -> FloatArray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _mean_yaw(a: float, b: float) -> float:
    return math.atan2(math.sin(a) + math.sin(b), math.cos(a) + math.cos(b))


class SampleVelocityLimit(Limit):
    """The joint velocity limits over one sample, as a pink limit.

    Bounds the actuated joints to ``|q + dq - q_prev| <= v_max dt`` where
    ``q_prev`` is the previous sample's configuration, so the bound holds for the
    sum of all the Gauss-Newton steps of a sample (pink's ``VelocityLimit``
    bounds each step on its own). No bound while ``q_prev`` is None. A joint
    already outside its box may stay where it is.

    Args:
        model: the pinocchio model (its ``velocityLimit`` [rad/s]).
    """

    def __init__(self, model: Any) -> None:
        self.v_max = np.array(model.velocityLimit[6:], dtype=float)
        self.q_prev: FloatArray | None = None
        P = np.eye(model.nv)[6:]
        self._G = np.vstack([P, -P])

    def compute_qp_inequalities(self, configuration: Any, dt: float) -> tuple[FloatArray, FloatArray] | None:
        """``G dq <= h`` for the step ``dq`` of this iteration; ``dt`` is the sample period [s]."""
        if self.q_prev is None:
            return None
        qa = configuration.q[7:]
        upper = np.maximum(self.q_prev[7:] + self.v_max * dt - qa, 0.0)
        lower = np.minimum(self.q_prev[7:] - self.v_max * dt - qa, 0.0)
        return self._G, np.concatenate([upper, -lower])


COST_EQ_SOFT = 100.0
"""Pink cost of the feet and CoM tasks when they cannot be met exactly (weight 1e4 per m², rad²)."""
COST_PELVIS = 1.0
"""Pink cost of the pelvis orientation task (weight 1 per rad²)."""
COST_POSTURE = math.sqrt(1e-3)
"""Pink cost of the half-sitting posture task (weight 1e-3 per rad²): a tie-breaker only."""
DAMPING = 1e-6
"""Tikhonov damping of every IK step (pink's ``damping``)."""


class _WholeBodyIK:
    """Pink tasks and limits of the walking IK on one configuration."""

    def __init__(self, hum: Humanoid, q: FloatArray, *, margin_rad: float, solver: str = "daqp") -> None:
        m = hum.model
        self.hum = hum
        self.solver = solver
        self.conf = Configuration(m, hum.data, np.asarray(q, dtype=float))
        names = [m.frames[f].name for f in (hum.left_sole, hum.right_sole)]
        self.feet = [FrameTask(n, position_cost=COST_EQ_SOFT, orientation_cost=COST_EQ_SOFT) for n in names]
        self.com = ComTask(cost=COST_EQ_SOFT)
        self.pelvis = FrameTask(m.frames[1].name, position_cost=0.0, orientation_cost=COST_PELVIS)
        self.posture = PostureTask(cost=COST_POSTURE)
        self.posture.set_target(hum.q_ref)
        shrunk = m.copy()
        lo = np.array(m.lowerPositionLimit, dtype=float)
        hi = np.array(m.upperPositionLimit, dtype=float)
        lo[7:] += margin_rad
        hi[7:] -= margin_rad
        shrunk.lowerPositionLimit = lo
        shrunk.upperPositionLimit = hi
        self.velocity = SampleVelocityLimit(m)
        self.limits = [ConfigurationLimit(shrunk, config_limit_gain=1.0), self.velocity]

    def set_targets(self, left: Any, right: Any, com: FloatArray) -> None:
        """Sole placements (``pin.SE3``) and the CoM [m]; the pelvis faces the feet's mean yaw."""
        self.targets = (left, right)
        self.feet[0].set_target(left)
        self.feet[1].set_target(right)
        self.com.set_target(np.asarray(com, dtype=float))
        yaw_l = math.atan2(left.rotation[1, 0], left.rotation[0, 0])
        yaw_r = math.atan2(right.rotation[1, 0], right.rotation[0, 0])
        self.base_yaw = _mean_yaw(yaw_l, yaw_r)
        self.pelvis.set_target(pin.SE3(_yaw_rotation(self.base_yaw), np.zeros(3)))

    def step(self, dt_s: float) -> bool:
        """One Gauss-Newton step; returns whether feet and CoM were met as equalities."""
        soft = [self.pelvis, self.posture]
        hard = [*self.feet, self.com]
        kw = {"solver": self.solver, "damping": DAMPING, "limits": self.limits, "safety_break": False}
        exact = True
        try:
            v = solve_ik(self.conf, soft, dt_s, constraints=hard, **kw)
        except NoSolutionFound:
            exact = False
            try:
                v = solve_ik(self.conf, soft + hard, dt_s, **kw)
            except NoSolutionFound as exc:
                raise PivotgaitError(f"IK QP failed ({self.solver}): {exc}") from None
        self.conf.integrate_inplace(v, dt_s)
        return exact

    @property
    def q(self) -> FloatArray:
        return np.array(self.conf.q)

    def errors(self) -> tuple[float, float, float]:
        """(largest sole position error [m], sole rotation error [rad], CoM error [m])."""
        d = self.conf.data
        pos = 0.0
        rot = 0.0
        for frame, target in zip((self.hum.left_sole, self.hum.right_sole), self.targets, strict=True):
            M = d.oMf[frame]
            pos = max(pos, float(np.linalg.norm(M.translation - target.translation)))
            rot = max(rot, float(np.linalg.norm(pin.log3(M.rotation.T @ target.rotation))))
        # the placements of conf.q are in d since the last update: no second forward pass
        c = np.array(pin.centerOfMass(self.hum.model, d, pin.KinematicLevel.POSITION, False))
        return pos, rot, float(np.linalg.norm(c - self.com.target_com))

    def pelvis_error(self) -> float:
        """Rotation of the pelvis away from level at the feet's mean yaw [rad]."""
        R = self.conf.data.oMi[1].rotation
        return float(np.linalg.norm(pin.log3(R.T @ _yaw_rotation(self.base_yaw))))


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
    if q0 is None:
        q = hum.q_ref.copy()
        q[0] = (left[0] + right[0]) / 2
        q[1] = (left[1] + right[1]) / 2
        q[3:7] = pin.Quaternion(_yaw_rotation(_mean_yaw(left[3], right[3]))).coeffs()
    else:
        q = np.array(q0, dtype=float)
    ik = _WholeBodyIK(hum, q, margin_rad=margin_rad)
    ik.set_targets(foot_placement(*left), foot_placement(*right), np.array(com, dtype=float))
    for _ in range(iterations):
        if max(ik.errors()) < tol:
            break
        ik.step(1.0)
    return ik.q, (*ik.errors(), ik.pelvis_error())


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
    ik = _WholeBodyIK(hum, q, margin_rad=margin_rad)
    qs = np.empty((n, hum.model.nq))
    foot_err = np.empty(n)
    rot_err = np.empty(n)
    com_err = np.empty(n)
    n_soft = 0
    for k in range(n):
        ik.set_targets(foot_placement(*L[k]), foot_placement(*R[k]), C[k])
        exact = True
        for _ in range(iterations):
            exact = ik.step(dt) and exact
            errs = ik.errors()
            if max(errs) < tol:
                break
        foot_err[k], rot_err[k], com_err[k] = errs
        n_soft += 0 if exact else 1
        qs[k] = ik.q
        ik.velocity.q_prev = qs[k]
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
