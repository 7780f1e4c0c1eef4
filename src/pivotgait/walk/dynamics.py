"""Multibody ZMP of a whole-body motion (pinocchio's dynamics, not the LIPM).

The contact wrench needed by the motion is the rate of change of the robot's
momentum less gravity. With the centroidal momentum rate ``(m c'', dL)`` from
pinocchio (``computeCentroidalMomentumTimeVariation``), the total contact force
and its moment about the world origin are::

    f   = m (c'' + (0, 0, g))
    n_O = c x f + dL

and the ZMP on the floor ``z = 0`` is ``p = (-n_O,y / f_z, n_O,x / f_z)``. It
differs from the cart-table ZMP by the CoM height's variations (none here), the
angular momentum of the swinging legs, and the IK's small deviations. Needs the
``[sim]`` extra (pinocchio).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .humanoid import Humanoid, IKResult
from .pattern import WalkingPattern, polygon_signed_distance

__all__ = ["MultibodyZMP", "dynamics_filter", "finite_difference_motion", "multibody_zmp"]

FloatArray = NDArray[np.float64]


def finite_difference_motion(hum: Humanoid, q: FloatArray, *, dt_s: float) -> tuple[FloatArray, FloatArray]:
    """Velocities and accelerations of a configuration sequence by central differences.

    Args:
        hum: the humanoid.
        q: configurations, shape (n, nq).
        dt_s: sample time [s].

    Returns:
        ``(v, a)``, each shape (n, nv) [m/s, rad/s; m/s^2, rad/s^2]; zero at the ends'
        missing neighbours (one-sided there).
    """
    n = q.shape[0]
    nv = hum.model.nv
    dq = np.zeros((max(n - 1, 0), nv))
    for k in range(n - 1):
        dq[k] = pin.difference(hum.model, q[k], q[k + 1]) / dt_s
    v = np.zeros((n, nv))
    a = np.zeros((n, nv))
    if n >= 2:
        v[0] = dq[0]
        v[-1] = dq[-1]
        v[1:-1] = 0.5 * (dq[:-1] + dq[1:])
    if n >= 3:
        a[1:-1] = (dq[1:] - dq[:-1]) / dt_s
    return v, a


@dataclass(frozen=True)
class MultibodyZMP:
    """Multibody ZMP along a motion and its margin in the pattern's support polygons.

    Attributes:
        zmp: ZMP on the floor, shape (n, 2) [m].
        normal_force_n: total vertical contact force, shape (n,) [N].
        margin_m: signed distance to the support polygon, shape (n,) [m] (positive inside).
        margin_min_m: smallest margin [m].
        margin_min_time_s: when it occurs [s].
        deviation_from_lipm_max_m: largest distance to the pattern's cart-table ZMP [m].
    """

    zmp: FloatArray
    normal_force_n: FloatArray
    margin_m: FloatArray
    margin_min_m: float
    margin_min_time_s: float
    deviation_from_lipm_max_m: float


def multibody_zmp(
    hum: Humanoid, ik: IKResult, pattern: WalkingPattern, *, gravity_mps2: float = 9.81
) -> MultibodyZMP:
    """The ZMP of the whole-body motion and its margin in the support polygons.

    Args:
        hum: the humanoid.
        ik: joint trajectories of ``pattern``.
        pattern: the walking pattern (support polygons over time).
        gravity_mps2: gravity g [m/s^2].
    """
    m, d = hum.model, hum.data
    v, a = finite_difference_motion(hum, ik.q, dt_s=pattern.dt_s)
    mass = float(pin.computeTotalMass(m))
    n = ik.q.shape[0]
    zmp = np.empty((n, 2))
    fz = np.empty(n)
    for k in range(n):
        pin.computeCentroidalMomentumTimeVariation(m, d, ik.q[k], v[k], a[k])
        c = np.array(d.com[0])
        dh = d.dhg
        f = np.array(dh.linear) + mass * np.array([0.0, 0.0, gravity_mps2])
        n_o = np.cross(c, f) + np.array(dh.angular)
        zmp[k] = (-n_o[1] / f[2], n_o[0] / f[2])
        fz[k] = f[2]
    margins = np.array([polygon_signed_distance(zmp[k], pattern.support_polygon(k)) for k in range(n)])
    k_min = int(np.argmin(margins))
    dev = float(np.max(np.hypot(*(zmp - pattern.zmp).T)))
    return MultibodyZMP(
        zmp=zmp,
        normal_force_n=fz,
        margin_m=margins,
        margin_min_m=float(margins[k_min]),
        margin_min_time_s=float(pattern.t[k_min]),
        deviation_from_lipm_max_m=dev,
    )


def dynamics_filter(
    hum: Humanoid,
    pattern: WalkingPattern,
    ik: IKResult | None = None,
    *,
    iterations: int = 1,
    preview_s: float = 1.6,
) -> tuple[WalkingPattern, IKResult, MultibodyZMP]:
    """Correct the CoM so that the *multibody* ZMP follows the reference.

    Kajita et al. (2003), Sec. IV: the LIPM ignores the legs' momentum, so the
    whole-body motion's ZMP misses the reference by ``dp = p_ref - p_multibody``.
    A second preview control on ``dp`` gives a CoM correction ``dc`` (the CoM motion
    whose cart-table ZMP is ``dp``); the IK is solved again with ``c + dc``.

    Args:
        hum: the humanoid.
        pattern: the LIPM walking pattern.
        ik: its IK (solved here if None).
        iterations: correction passes.
        preview_s: preview horizon of the correction [s].

    Returns:
        ``(pattern, ik, zmp)``: the corrected pattern (its ``zmp`` is the cart-table
        ZMP of the corrected CoM), its IK, and the multibody ZMP of that IK.
    """
    from dataclasses import replace

    from .humanoid import solve_walk_ik
    from .pattern import PreviewController

    pat = pattern
    ik = solve_walk_ik(hum, pat) if ik is None else ik
    mz = multibody_zmp(hum, ik, pat, gravity_mps2=pat.robot.gravity_mps2)
    ctrl = PreviewController(
        dt_s=pat.dt_s,
        com_height_m=pat.robot.com_height_m,
        gravity_mps2=pat.robot.gravity_mps2,
        preview_s=preview_s,
    )
    for _ in range(iterations):
        dp = pat.zmp_ref - mz.zmp
        states, dzmp = ctrl.run(dp)
        n = pat.n
        pat = replace(
            pat,
            com=pat.com + np.column_stack([states[:, 0, :], np.zeros(n)]),
            com_vel=pat.com_vel + np.column_stack([states[:, 1, :], np.zeros(n)]),
            com_acc=pat.com_acc + np.column_stack([states[:, 2, :], np.zeros(n)]),
            zmp=pat.zmp + dzmp,
        )
        ik = solve_walk_ik(hum, pat)
        mz = multibody_zmp(hum, ik, pat, gravity_mps2=pat.robot.gravity_mps2)
    return pat, ik, mz
