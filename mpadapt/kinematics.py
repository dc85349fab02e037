"""Forward and inverse kinematics of the KUKA LBR iiwa 14 R820 (7 revolute joints).

The arm is described by the standard (distal) Denavit-Hartenberg table below,
``T_{i-1,i} = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``, with the flange (frame 7)
0.126 m beyond the sixth joint axis.  At ``q = 0`` the arm stands upright and the
flange is at ``(0, 0, 1.306)`` m in the base frame, pointing up.

==========  =======  =========  ==========  ================
joint       a [m]    d [m]      alpha       limit
==========  =======  =========  ==========  ================
A1          0        0.360      -pi/2       +-170 deg
A2          0        0          +pi/2       +-120 deg
A3          0        0.420      +pi/2       +-170 deg
A4          0        0          -pi/2       +-120 deg
A5          0        0.400      -pi/2       +-170 deg
A6          0        0          +pi/2       +-120 deg
A7          0        0.126      0           +-175 deg
==========  =======  =========  ==========  ================

The lengths are KUKA's data-sheet dimensions of the LBR iiwa 14 R820 (base to
A2 0.36 m, A2 to A4 0.42 m, A4 to A6 0.40 m, A6 to flange 0.126 m).  The same
numbers place the bodies of the kinematics-only MuJoCo model
``mpadapt/models/iiwa14.xml`` (:data:`MJCF_PATH`), which the tests compare with
these functions.

An independent model checks the table: pybullet's ``kuka_iiwa/model.urdf``
(``pip install ".[references]"``), whose joint frames are placed differently.
The same ``q`` drives both (URDF joint ``j`` turns about DH axis ``z_{j-1}`` in
the same sense); its shoulder, elbow and wrist link frames sit at DH origins 1,
3 and 5; it ends at ``lbr_iiwa_link_7``, which has the flange's orientation and
lies 0.045 m before the flange on the tool axis.  pybullet's FK agrees there to
about 1e-7 m and 5e-7 rad (its single precision), the URDF read in float64 to
1e-11 (``tests/core/test_kinematics.py``).

Two forward-kinematics paths share one closed-form kernel:

- :func:`iiwa14_flange` in float64 (the reference, used by tests and IK);
- :func:`iiwa14_flange_fast` in float32, for the optimiser's hot loop.  It agrees
  with float64 to about 2e-7 m and 4e-7 in the rotation entries (tests allow 5e-6).

:func:`iiwa14_tool_positions` gives only the position of a point fixed on the
flange (e.g. a sponge), by a backward recursion on one vector: about half the
cost of the full pose.  Measured with ``experiments/benchmarks/bench_kinematics.py``
on 500 x 200 configurations (one thread, shared machine): the float32 kernel is
about 4-5x faster than float64 (numpy's float32 ``sin``/``cos`` are SIMD, half
the bytes move), about 10x faster than batched 4x4 products in float32 and
about 500x faster than a per-configuration loop.

The kernel composes the rotations column by column, using that every ``alpha``
is 0 or +-pi/2 (so ``Rz(q) Rx(alpha)`` has three zero entries), and works on
chunks of configurations small enough to stay in cache.  :func:`iiwa14_frames`
is the plain, general DH chain of 3x3 products (all eight frames), used for the
Jacobian and as an independent check.

Inverse kinematics (:func:`iiwa14_ik`, :func:`iiwa14_ik_path`) is damped least
squares (Levenberg-Marquardt style damping) on position and orientation with a
rest-posture term projected into the nullspace and the joint limits enforced
by projection, vectorised over a batch of targets and warm-started along a path.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, DTypeLike

__all__ = [
    "N_JOINTS", "DH_A", "DH_D", "DH_ALPHA", "JOINT_LIMITS_DEG", "JOINT_LIMITS", "REST_POSTURE", "MJCF_PATH",
    "dh_transform", "iiwa14_frames", "iiwa14_flange", "iiwa14_flange_fast", "iiwa14_tool_positions",
    "iiwa14_jacobian", "iiwa14_tool_jacobian",
    "joint_limit_violation", "within_limits", "clip_to_limits", "random_configurations",
    "rotation_log", "rotation_angle", "IKResult", "iiwa14_ik", "iiwa14_ik_path",
]

N_JOINTS = 7
#: DH link lengths ``a_i`` [m] (all zero for the iiwa).
DH_A = np.zeros(N_JOINTS)
#: DH offsets ``d_i`` [m] along the previous joint axis.
DH_D = np.array([0.36, 0.0, 0.42, 0.0, 0.40, 0.0, 0.126])
#: DH twists ``alpha_i`` [rad].
DH_ALPHA = np.array([-1.0, 1.0, 1.0, -1.0, -1.0, 1.0, 0.0]) * (np.pi / 2)
#: Symmetric joint limits [deg] (KUKA data sheet), ``|q_i| <= JOINT_LIMITS_DEG[i]``.
JOINT_LIMITS_DEG = np.array([170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0])
#: Symmetric joint limits [rad], shape (7,).
JOINT_LIMITS = np.deg2rad(JOINT_LIMITS_DEG)
#: A comfortable rest posture [rad] (elbow bent, flange pointing down), the default nullspace target of IK.
REST_POSTURE = np.array([0.0, 0.6, 0.0, -1.4, 0.0, 1.1, 0.0])
#: The kinematics-only MuJoCo model built from the same DH table.
MJCF_PATH = Path(__file__).resolve().parent / "models" / "iiwa14.xml"

# sin(alpha_i) of joints 1..6 (each +-1); joint 7 has alpha = 0.
_SIGMA = np.rint(np.sin(DH_ALPHA[:6])).astype(int)
_CHUNK = 16384  # configurations per kernel call: the working set (~30 rows of _CHUNK floats) stays in L2


def _check_q(q: ArrayLike, dtype: DTypeLike) -> np.ndarray:
    q = np.asarray(q, dtype=dtype)
    if q.ndim < 1 or q.shape[-1] != N_JOINTS:
        raise ValueError(f"q must have shape (..., {N_JOINTS}), got {q.shape}")
    return q


def dh_transform(theta: ArrayLike, d: float, a: float, alpha: float) -> np.ndarray:
    """Homogeneous transform of one standard DH row, ``Rz(theta) Tz(d) Tx(a) Rx(alpha)``.

    Parameters
    ----------
    theta : array, shape (...)
        Joint angle(s) [rad].
    d, a, alpha : float
        DH offset [m], length [m] and twist [rad].

    Returns
    -------
    T : array, shape (..., 4, 4)
    """
    theta = np.asarray(theta, dtype=float)
    c, s = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    T = np.zeros(theta.shape + (4, 4))
    T[..., 0, 0], T[..., 0, 1], T[..., 0, 2], T[..., 0, 3] = c, -s * ca, s * sa, a * c
    T[..., 1, 0], T[..., 1, 1], T[..., 1, 2], T[..., 1, 3] = s, c * ca, -c * sa, a * s
    T[..., 2, 1], T[..., 2, 2], T[..., 2, 3] = sa, ca, d
    T[..., 3, 3] = 1.0
    return T


def iiwa14_frames(q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """All DH frames 0..7 of the iiwa 14 by the general DH chain, in float64.

    Frame 0 is the base, frame ``i`` is attached to link ``i`` (its z axis is
    the axis of joint ``i + 1``), frame 7 is the flange.

    Parameters
    ----------
    q : array, shape (..., 7)
        Joint angles [rad].

    Returns
    -------
    positions : array, shape (..., 8, 3)
        Origins of frames 0..7 in the base frame [m].
    rotations : array, shape (..., 8, 3, 3)
        Orientations of frames 0..7 (columns are the frame's axes in the base frame).
    """
    q = _check_q(q, np.float64)
    batch = q.shape[:-1]
    pos = np.zeros(batch + (N_JOINTS + 1, 3))
    rot = np.zeros(batch + (N_JOINTS + 1, 3, 3))
    rot[..., 0, :, :] = np.eye(3)
    for i in range(N_JOINTS):
        T = dh_transform(q[..., i], DH_D[i], DH_A[i], DH_ALPHA[i])
        rot[..., i + 1, :, :] = rot[..., i, :, :] @ T[..., :3, :3]
        pos[..., i + 1, :] = pos[..., i, :] + np.einsum("...jk,...k->...j", rot[..., i, :, :], T[..., :3, 3])
    return pos, rot


def _flange_kernel(cs: np.ndarray, out: np.ndarray) -> None:
    """Closed-form flange pose of one chunk, written component-major into ``out`` (12, n).

    ``cs`` has shape (2, 7, n): ``cos`` and ``sin`` of the joint angles.  The
    columns ``x, y, z`` of ``R_{i-1}`` are (3, n) arrays.  For ``alpha_i = s_a pi/2``
    (``s_a = +-1``), ``R_i = R_{i-1} Rz(q_i) Rx(alpha_i)`` gives
    ``x_i = c x + s y``, ``y_i = s_a z``, ``z_i = s_a (s x - c y)``; for the last
    joint (``alpha = 0``) ``x_7 = c x + s y``, ``y_7 = c y - s x``, ``z_7 = z``.
    ``y`` and ``z`` are stored up to known signs (``y = sy * y_stored``,
    ``z = sz * z_stored``), so no step negates an array: a sign only decides
    between adding and subtracting.  Four products and two sums of (3, n)
    arrays per joint.  Positions: ``p_i = p_{i-1} + d_i z_{i-1}`` (the DH
    translation with ``a = 0``).  ``out`` rows: ``p`` (0-2), then ``R`` row-major (3-11).
    """
    c, s = cs[0], cs[1]
    n = c.shape[1]
    x = np.zeros((3, n), dtype=cs.dtype)
    y = np.zeros((3, n), dtype=cs.dtype)
    z = np.zeros((3, n), dtype=cs.dtype)
    # joint 1 from the identity, alpha_1 = -pi/2: x1 = (c, s, 0), y1 = -e3 (stored +e3), z1 = (-s, c, 0)
    x[0], x[1] = c[0], s[0]
    y[2], sy = 1.0, _SIGMA[0]
    np.negative(s[0], out=z[0])
    z[1], sz = c[0], 1
    p = out[0:3]
    p[...] = 0.0
    for i in range(1, N_JOINTS):
        ci, si = c[i], s[i]
        if DH_D[i] != 0.0:  # 0-based: d[i] is along the z axis of frame i
            p += (DH_D[i] * sz) * z
        xn = x * ci  # x_new = c x + sy s y_st
        t = y * si
        if sy > 0:
            xn += t
        else:
            xn -= t
        if i < N_JOINTS - 1:
            zn = x * si  # z_new = sa (s x - sy c y_st), stored without the sa
            t = y * ci
            if sy > 0:
                zn -= t
            else:
                zn += t
            x, y, z, sy, sz = xn, z, zn, _SIGMA[i] * sz, _SIGMA[i]  # y_new = sa z_old
        else:
            yn = y * ci  # y_7 = c y - s x = sy (c y_st - sy s x)
            t = x * si
            if sy > 0:
                yn -= t
            else:
                yn += t
            x, y = xn, yn
    p[2] += DH_D[0]
    R = out[3:12].reshape(3, 3, n)
    R[:, 0] = x
    np.multiply(y, sy, out=R[:, 1])
    np.multiply(z, sz, out=R[:, 2])


def _trig_chunks(qf):
    """Cosines and sines of joint angles, chunk by chunk so that the kernels' operands stay in cache.

    Parameters
    ----------
    qf : array, shape (n, 7)

    Yields
    ------
    buf : array, shape (2, 7, m)
        ``cos`` and ``sin`` of the chunk's angles, joint-major (one buffer, reused).
    sl : slice
        The chunk's samples, ``m = sl.stop - sl.start <= _CHUNK``.
    """
    n = qf.shape[0]
    cs = np.empty((2, N_JOINTS, min(n, _CHUNK)), dtype=qf.dtype)
    for a in range(0, n, _CHUNK):
        b = min(a + _CHUNK, n)
        buf = cs[:, :, : b - a]
        np.cos(qf[a:b].T, out=buf[0])
        np.sin(qf[a:b].T, out=buf[1])
        yield buf, slice(a, b)


def iiwa14_flange(q: ArrayLike, dtype: DTypeLike = np.float64) -> tuple[np.ndarray, np.ndarray]:
    """Flange pose of the iiwa 14 in its base frame (vectorised forward kinematics).

    Parameters
    ----------
    q : array, shape (..., 7)
        Joint angles [rad], any leading batch shape, e.g. (n_samples, n_steps, 7).
    dtype : numpy dtype
        Computation and output dtype: float64 (default, the reference) or
        float32 (the fast path, see :func:`iiwa14_flange_fast`).

    Returns
    -------
    positions : array, shape (..., 3)
        Flange origin [m].
    rotations : array, shape (..., 3, 3)
        Flange orientation; column 2 is the flange's normal (the tool axis).

    Examples
    --------
    >>> p, R = iiwa14_flange(np.zeros(7))
    >>> p.round(3).tolist()
    [0.0, 0.0, 1.306]
    """
    q = _check_q(q, dtype)
    batch = q.shape[:-1]
    qf = q.reshape(-1, N_JOINTS)
    out = np.empty((12, qf.shape[0]), dtype=q.dtype)
    for buf, sl in _trig_chunks(qf):
        _flange_kernel(buf, out[:, sl])
    flat = out.T  # (n, 12) view; one transposing copy per output
    return (np.ascontiguousarray(flat[:, :3]).reshape(batch + (3,)),
            np.ascontiguousarray(flat[:, 3:]).reshape(batch + (3, 3)))


def iiwa14_flange_fast(q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Float32 flange pose, the fast path for the optimiser.

    Same as ``iiwa14_flange(q, dtype=np.float32)``; agrees with the float64
    path to about 2e-7 m and 4e-7 in the rotation entries (the tests allow 5e-6).

    Parameters
    ----------
    q : array, shape (..., 7)
        Joint angles [rad].

    Returns
    -------
    positions : array, shape (..., 3), float32
    rotations : array, shape (..., 3, 3), float32
    """
    return iiwa14_flange(q, dtype=np.float32)


def _axpby(a, u, b, v):
    """``a u + b v`` where ``u`` or ``v`` may be the float 0.0 (a known zero: the term is skipped)."""
    if isinstance(u, float) and u == 0.0:
        return 0.0 if isinstance(v, float) and v == 0.0 else b * v
    if isinstance(v, float) and v == 0.0:
        return a * u
    return a * u + b * v


def _point_kernel(c: np.ndarray, s: np.ndarray, offset: tuple[float, float, float], out: np.ndarray) -> None:
    """Base-frame position of a point fixed in the flange frame, one chunk; writes ``out`` (3, n).

    Backward (Horner) recursion ``v <- Rz(q_i) Rx(alpha_i) v + d_i e3`` from the
    flange (``v = offset``) to the base.  ``Rx(+-pi/2)`` only permutes and negates
    components, so each joint costs 4 products; zeros known in advance (the
    on-axis point has no x, y before joint 6) are skipped.
    """
    tx, ty, tz = offset
    if tx != 0.0 or ty != 0.0:  # joint 7 (alpha = 0) only matters off the flange axis
        x, y = _axpby(c[6], tx, -s[6], ty), _axpby(s[6], tx, c[6], ty)
    else:
        x, y = 0.0, 0.0
    z = tz + DH_D[6]
    for i in range(N_JOINTS - 2, -1, -1):
        u0, u1, u2 = (x, -z, y) if _SIGMA[i] > 0 else (x, z, -y)  # Rx(+pi/2) or Rx(-pi/2)
        x, y = _axpby(c[i], u0, -s[i], u1), _axpby(s[i], u0, c[i], u1)  # Rz(q_i)
        z = u2 + DH_D[i] if DH_D[i] != 0.0 else u2
    out[0], out[1], out[2] = x, y, z


def iiwa14_tool_positions(q: ArrayLike, offset: ArrayLike = (0.0, 0.0, 0.0),
                          dtype: DTypeLike = np.float64) -> np.ndarray:
    """Positions of a point fixed in the flange frame (a tool point), without the rotations.

    About three times cheaper than :func:`iiwa14_flange` (a backward recursion
    on one vector instead of composing 3x3 rotations): the hot path for
    optimisers that only need where a tool point (e.g. a sponge on the flange)
    is.  With ``dtype=np.float32`` it is the fastest FK here.

    Parameters
    ----------
    q : array, shape (..., 7)
        Joint angles [rad].
    offset : array, shape (3,)
        The point in flange coordinates [m]; default the flange origin.  A point
        on the tool axis is ``(0, 0, length)``.
    dtype : numpy dtype
        float64 (default) or float32.

    Returns
    -------
    positions : array, shape (..., 3)
        ``p(q) + R(q) offset`` in the base frame [m].
    """
    q = _check_q(q, dtype)
    off = tuple(float(v) for v in np.asarray(offset, dtype=float).reshape(3))
    batch = q.shape[:-1]
    qf = q.reshape(-1, N_JOINTS)
    out = np.empty((3, qf.shape[0]), dtype=q.dtype)
    for buf, sl in _trig_chunks(qf):
        _point_kernel(buf[0], buf[1], off, out[:, sl])
    return np.ascontiguousarray(out.T).reshape(batch + (3,))


def iiwa14_jacobian(q: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Geometric Jacobian of the flange in the base frame, with the flange pose (float64).

    Parameters
    ----------
    q : array, shape (..., 7)
        Joint angles [rad].

    Returns
    -------
    jacobian : array, shape (..., 6, 7)
        Rows 0-2 map joint velocities to the flange's linear velocity
        (``z_{i-1} x (p_7 - p_{i-1})``), rows 3-5 to its angular velocity (``z_{i-1}``).
    positions : array, shape (..., 3)
    rotations : array, shape (..., 3, 3)
    """
    pos, rot = iiwa14_frames(q)
    z = rot[..., :N_JOINTS, :, 2]  # (..., 7, 3) joint axes
    r = pos[..., N_JOINTS:, :] - pos[..., :N_JOINTS, :]  # (..., 7, 3)
    J = np.concatenate([np.cross(z, r), z], axis=-1)  # (..., 7, 6)
    return np.swapaxes(J, -1, -2), pos[..., N_JOINTS, :], rot[..., N_JOINTS, :, :]


def iiwa14_tool_jacobian(q: ArrayLike, offset: ArrayLike = (0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """Position of a point fixed in the flange frame and its (linear) Jacobian, float64.

    ``p_tool = p_7 + R_7 o``, so ``J_tool = J_v + J_w x (R_7 o)`` column by column (the point moves with the
    flange's linear velocity plus the angular velocity crossed with its lever arm).

    Parameters
    ----------
    q : array, shape (..., 7)
    offset : array, shape (3,)
        The point in flange coordinates [m].

    Returns
    -------
    positions : array, shape (..., 3)
    jacobian : array, shape (..., 3, 7)
    """
    jac, pos, rot = iiwa14_jacobian(q)
    lever = rot @ np.asarray(offset, dtype=float).reshape(3)  # (..., 3) = R_7 o
    jw = np.swapaxes(jac[..., 3:, :], -1, -2)  # (..., 7, 3)
    tool = jac[..., :3, :] + np.swapaxes(np.cross(jw, lever[..., None, :]), -1, -2)
    return pos + lever, tool


def joint_limit_violation(q: ArrayLike, limits: ArrayLike = JOINT_LIMITS, per_joint: bool = False) -> np.ndarray:
    """How far joint angles lie outside the limits ``|q_i| <= limits_i`` [rad].

    Parameters
    ----------
    q : array, shape (..., 7)
        Joint angles [rad].
    limits : array, shape (7,)
        Symmetric limits [rad]; default :data:`JOINT_LIMITS`.
    per_joint : bool
        Return the excess per joint instead of its sum over joints.

    Returns
    -------
    violation : array, shape (...) or (..., 7)
        ``sum_i max(|q_i| - limits_i, 0)`` (0 inside the limits), or the terms.
    """
    q = np.asarray(q)
    lim = np.asarray(limits, dtype=q.dtype if q.dtype.kind == "f" else np.float64)
    excess = np.maximum(np.abs(q) - lim, 0.0)
    return excess if per_joint else excess.sum(axis=-1)


def within_limits(q: ArrayLike, limits: ArrayLike = JOINT_LIMITS) -> np.ndarray:
    """Whether every joint is within its limit, shape (...) of bools for ``q`` of shape (..., 7)."""
    return np.all(np.abs(np.asarray(q)) <= np.asarray(limits), axis=-1)


def clip_to_limits(q: ArrayLike, limits: ArrayLike = JOINT_LIMITS, margin: float = 0.0) -> np.ndarray:
    """Project joint angles (..., 7) into ``[-limits + margin, limits - margin]``."""
    lim = np.asarray(limits, dtype=float) - margin
    return np.clip(np.asarray(q, dtype=float), -lim, lim)


def random_configurations(n: int, rng: np.random.Generator, limits: ArrayLike = JOINT_LIMITS,
                          fraction: float = 1.0) -> np.ndarray:
    """Uniformly random joint configurations within ``fraction`` of the limits.

    Parameters
    ----------
    n : int
        Number of configurations.
    rng : numpy.random.Generator
        Source of randomness.
    limits : array, shape (7,)
    fraction : float
        Sample ``q_i`` uniformly in ``[-fraction * limits_i, fraction * limits_i]``.

    Returns
    -------
    q : array, shape (n, 7)
    """
    lim = fraction * np.asarray(limits, dtype=float)
    return rng.uniform(-lim, lim, size=(int(n), N_JOINTS))


def rotation_log(R: ArrayLike) -> np.ndarray:
    """Rotation vector (axis times angle, angle in [0, pi]) of rotation matrices.

    Stable for all angles: the angle is ``atan2(|v|, (tr R - 1) / 2)`` with ``v``
    the axial vector of ``(R - R^T) / 2``; above about 172 degrees, where ``v``
    is small, the axis ``k`` comes from the symmetric part instead,
    ``k k^T = ((R + R^T) / 2 - cos I) / (1 - cos)``, with the sign of ``v``.

    Parameters
    ----------
    R : array, shape (..., 3, 3)

    Returns
    -------
    rotvec : array, shape (..., 3)
    """
    R = np.asarray(R, dtype=float)
    v = 0.5 * np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1)
    sin = np.linalg.norm(v, axis=-1)
    cos = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    angle = np.arctan2(sin, cos)
    # small and moderate angles: axis * angle = v * angle / sin (-> v as angle -> 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(sin > 1e-12, angle / np.where(sin > 0, sin, 1.0), 1.0)
    out = v * scale[..., None]
    near_pi = cos < -0.99  # angle > ~172 deg: v is ill-conditioned, use the symmetric part
    if np.any(near_pi):
        Rn = R[near_pi]
        # R = cos I + sin [k]x + (1 - cos) k k^T  =>  k k^T = (sym(R) - cos I) / (1 - cos)
        cn = cos[near_pi]
        K = (0.5 * (Rn + np.swapaxes(Rn, -1, -2)) - cn[:, None, None] * np.eye(3)) / (1.0 - cn)[:, None, None]
        j = np.argmax(np.diagonal(K, axis1=-2, axis2=-1), axis=-1)
        k = K[np.arange(len(j)), :, j] / np.sqrt(K[np.arange(len(j)), j, j])[:, None]
        k *= np.where(np.sum(k * v[near_pi], axis=-1) < 0, -1.0, 1.0)[:, None]  # sign agrees with sin * k
        out[near_pi] = k * angle[near_pi][:, None]
    return out


def rotation_angle(R1: ArrayLike, R2: ArrayLike) -> np.ndarray:
    """Angle [rad] of the relative rotation ``R1^T R2``, shape (...) for (..., 3, 3) inputs.

    Uses ``2 arcsin(||R1 - R2||_F / (2 sqrt 2))``, exact also for tiny angles.
    """
    d = np.linalg.norm(np.asarray(R1, dtype=float) - np.asarray(R2, dtype=float), axis=(-2, -1))
    return 2.0 * np.arcsin(np.clip(d / (2.0 * np.sqrt(2.0)), 0.0, 1.0))


class IKResult(NamedTuple):
    """Result of :func:`iiwa14_ik` / :func:`iiwa14_ik_path`.

    Attributes
    ----------
    q : array, shape (..., 7)
        Joint angles [rad], within the joint limits.
    position_error : array, shape (...)
        ``|p(q) - p_target|`` [m].
    rotation_error : array, shape (...)
        Angle between ``R(q)`` and ``R_target`` [rad].
    success : array of bool, shape (...)
        Both errors below the tolerances.
    n_iter : int
        Iterations used (the maximum over the batch; summed over a path's steps).
    """

    q: np.ndarray
    position_error: np.ndarray
    rotation_error: np.ndarray
    success: np.ndarray
    n_iter: int


def _pose_error(pt, Rt, p, R):
    """Task-space error (n, 6): position difference and rotation vector of ``Rt R^T`` (base frame)."""
    return np.concatenate([pt - p, rotation_log(Rt @ np.swapaxes(R, -1, -2))], axis=-1)


def _solve_dls(qf, pt, Rt, rest, *, damping, nullspace_gain, max_step, max_iter, tol_pos, tol_rot, margin,
               rotation_weight):
    """Damped least squares on flat batches: ``qf`` (n, 7), ``pt`` (n, 3), ``Rt`` (n, 3, 3), ``rest`` (n, 7)."""
    lim = JOINT_LIMITS - margin
    q = np.clip(qf, -lim, lim)
    n = q.shape[0]
    W = np.array([1.0, 1.0, 1.0, rotation_weight, rotation_weight, rotation_weight])
    eye6, eye7 = np.eye(6), np.eye(7)
    active = np.ones(n, dtype=bool)
    n_iter = 0
    for _ in range(max_iter):
        n_iter += 1
        idx = np.flatnonzero(active)
        J, p, R = iiwa14_jacobian(q[idx])
        e = _pose_error(pt[idx], Rt[idx], p, R)
        ep, er = np.linalg.norm(e[:, :3], axis=-1), np.linalg.norm(e[:, 3:], axis=-1)
        done = (ep < tol_pos) & (er < tol_rot)
        active[idx[done]] = False
        keep = ~done
        if not keep.any():
            break
        idx, J, e, q_act = idx[keep], J[keep], e[keep], q[idx[keep]]
        ew = e * W
        lam2 = damping**2 + np.sum(ew * ew, axis=-1)  # Levenberg-Marquardt: large far away, small near the target
        free = np.ones(q_act.shape, dtype=bool)
        for _pass in range(3):  # clamping loop: joints at a limit that the step pushes outwards are frozen
            Jw = J * W[:, None] * free[:, None, :]
            JJt = Jw @ np.swapaxes(Jw, -1, -2)
            dq = np.einsum("nji,nj->ni", Jw, np.linalg.solve(JJt + lam2[:, None, None] * eye6, ew[..., None])[..., 0])
            # rest-posture term in the nullspace of the (weighted, masked) task Jacobian
            N = (eye7 - np.swapaxes(Jw, -1, -2) @ np.linalg.solve(JJt + 1e-9 * eye6, Jw)) * free[:, None, :]
            dq += nullspace_gain * np.einsum("nij,nj->ni", N, rest[idx] - q_act) * free
            blocked = free & (np.abs(q_act) >= lim - 1e-12) & (dq * q_act > 0)
            if not blocked.any():
                break
            free &= ~blocked
        step = np.max(np.abs(dq), axis=-1)
        dq *= np.minimum(1.0, max_step / np.maximum(step, 1e-300))[:, None]
        q[idx] = np.clip(q_act + dq, -lim, lim)
    return q, n_iter


def iiwa14_ik(positions: ArrayLike, rotations: ArrayLike, q0: ArrayLike | None = None, *,
              rest: ArrayLike = REST_POSTURE, rng: np.random.Generator | None = None, restarts: int = 0,
              damping: float = 1e-2, nullspace_gain: float = 0.1, max_step: float = 0.3, max_iter: int = 200,
              tol_pos: float = 1e-6, tol_rot: float = 1e-5, margin: float = 1e-6,
              rotation_weight: float = 0.5) -> IKResult:
    """Vectorised position + orientation IK of the iiwa 14 flange (damped least squares).

    Each iteration takes ``dq = J^T (J J^T + lambda^2 I)^{-1} e`` with the
    (weighted) 6-D error ``e`` (position difference and the rotation vector of
    ``R_target R^T``, base frame) and ``lambda^2 = damping^2 + |e|^2``, adds
    ``nullspace_gain * (I - J^+ J)(rest - q)``, limits the largest joint step to
    ``max_step`` and projects ``q`` into the joint limits.  Elements that reach
    both tolerances stop iterating.

    Parameters
    ----------
    positions : array, shape (..., 3)
        Target flange positions [m] in the base frame.
    rotations : array, shape (..., 3, 3)
        Target flange orientations.
    q0 : array, shape (..., 7) or (7,), optional
        Start configurations; default ``rest``.
    rest : array, shape (..., 7) or (7,)
        Rest posture pulled towards in the nullspace.
    rng : numpy.random.Generator, optional
        Needed only for ``restarts > 0``.
    restarts : int
        Targets that failed are retried this many times from random in-limit
        configurations (drawn from ``rng``).
    damping : float
        Minimum damping ``lambda`` (near the target and at singularities).
    nullspace_gain : float
        Gain of the rest-posture term, per iteration.
    max_step : float
        Largest joint change per iteration [rad].
    max_iter : int
        Iterations per attempt.
    tol_pos, tol_rot : float
        Convergence tolerances [m] and [rad].
    margin : float
        Solutions stay ``margin`` [rad] inside the joint limits.
    rotation_weight : float
        Weight of the orientation error [m/rad] relative to position.

    Returns
    -------
    IKResult
        ``q`` of shape (..., 7) and errors / success of shape (...).
    """
    pt = np.asarray(positions, dtype=float)
    Rt = np.asarray(rotations, dtype=float)
    if pt.shape[-1:] != (3,) or Rt.shape[-2:] != (3, 3) or pt.shape[:-1] != Rt.shape[:-2]:
        raise ValueError(f"positions must be (..., 3) and rotations (..., 3, 3) with one batch shape, "
                         f"got {pt.shape} and {Rt.shape}")
    if restarts > 0 and rng is None:
        raise ValueError("iiwa14_ik: restarts > 0 needs rng (a numpy.random.Generator)")
    batch = pt.shape[:-1]
    n = int(np.prod(batch, dtype=int))
    rest_f = np.broadcast_to(np.asarray(rest, dtype=float), batch + (N_JOINTS,)).reshape(n, N_JOINTS)
    q_start = rest_f if q0 is None else np.broadcast_to(np.asarray(q0, dtype=float), batch + (N_JOINTS,))
    opts = dict(damping=damping, nullspace_gain=nullspace_gain, max_step=max_step, max_iter=max_iter,
                tol_pos=tol_pos, tol_rot=tol_rot, margin=margin, rotation_weight=rotation_weight)
    ptf, Rtf = pt.reshape(n, 3), Rt.reshape(n, 3, 3)
    q, n_iter = _solve_dls(np.array(q_start, dtype=float).reshape(n, N_JOINTS), ptf, Rtf, rest_f, **opts)
    p, R = iiwa14_flange(q)
    ep, er = np.linalg.norm(p - ptf, axis=-1), rotation_angle(R, Rtf)
    ok = (ep < tol_pos * 1.0001) & (er < tol_rot * 1.0001)
    for _ in range(int(restarts)):
        bad = np.flatnonzero(~ok)
        if bad.size == 0:
            break
        q_try, it = _solve_dls(random_configurations(bad.size, rng, fraction=0.9), ptf[bad], Rtf[bad], rest_f[bad],
                               **opts)
        n_iter = max(n_iter, it)
        p, R = iiwa14_flange(q_try)
        ep_b, er_b = np.linalg.norm(p - ptf[bad], axis=-1), rotation_angle(R, Rtf[bad])
        better = ep_b + er_b < ep[bad] + er[bad]
        q[bad[better]], ep[bad[better]], er[bad[better]] = q_try[better], ep_b[better], er_b[better]
        ok = (ep < tol_pos * 1.0001) & (er < tol_rot * 1.0001)
    return IKResult(q.reshape(batch + (N_JOINTS,)), ep.reshape(batch), er.reshape(batch), ok.reshape(batch), n_iter)


def iiwa14_ik_path(positions: ArrayLike, rotations: ArrayLike, q0: ArrayLike | None = None, *,
                   rest: ArrayLike | None = None, nullspace_gain: float = 0.02, max_iter: int = 100,
                   **kwargs) -> IKResult:
    """IK along task-space paths, each step warm-started from the previous solution.

    Warm starting with a small step-to-step change and a weak rest-posture term
    in the nullspace maps a smooth task-space path to a smooth joint path (no
    jumps between IK branches), vectorised over a batch of paths.

    Parameters
    ----------
    positions : array, shape (..., n_steps, 3)
        Flange positions [m] along each path.
    rotations : array, shape (..., n_steps, 3, 3)
        Flange orientations along each path.
    q0 : array, shape (..., 7) or (7,), optional
        Configuration to start the first step from; default :data:`REST_POSTURE`.
    rest : array, shape (..., 7) or (7,), optional
        Nullspace target; default ``q0`` (the path stays close to its start posture).
    nullspace_gain, max_iter : float, int
        As in :func:`iiwa14_ik` (weaker rest term by default).
    **kwargs
        Further options of :func:`iiwa14_ik` (``damping``, ``max_step``, tolerances, ...).

    Returns
    -------
    IKResult
        ``q`` of shape (..., n_steps, 7), errors and success of shape (..., n_steps);
        ``n_iter`` summed over the steps.
    """
    pt = np.asarray(positions, dtype=float)
    Rt = np.asarray(rotations, dtype=float)
    if pt.ndim < 2 or pt.shape[-1] != 3 or Rt.shape != pt.shape[:-1] + (3, 3):
        raise ValueError(f"positions must be (..., n_steps, 3) and rotations (..., n_steps, 3, 3), "
                         f"got {pt.shape} and {Rt.shape}")
    batch, n_steps = pt.shape[:-2], pt.shape[-2]
    q_prev = np.broadcast_to(np.asarray(REST_POSTURE if q0 is None else q0, dtype=float), batch + (N_JOINTS,))
    rest = q_prev if rest is None else np.broadcast_to(np.asarray(rest, dtype=float), batch + (N_JOINTS,))
    qs, eps, ers, oks, total = [], [], [], [], 0
    for t in range(n_steps):
        res = iiwa14_ik(pt[..., t, :], Rt[..., t, :, :], q_prev, rest=rest, nullspace_gain=nullspace_gain,
                        max_iter=max_iter, **kwargs)
        qs.append(res.q)
        eps.append(res.position_error)
        ers.append(res.rotation_error)
        oks.append(res.success)
        total += res.n_iter
        q_prev = res.q
    return IKResult(np.stack(qs, axis=-2), np.stack(eps, -1), np.stack(ers, -1), np.stack(oks, -1), total)
