"""The iiwa 14 kinematics at their edges: the DH row with a length, shape refusals and their messages, the limit
helpers at their boundaries, the rotation logarithm at 0 and pi, the tool Jacobian against finite differences,
and one IK iteration against the damped least-squares step written out by hand."""

import numpy as np
import pytest

from mpadapt.kinematics import (
    JOINT_LIMITS,
    REST_POSTURE,
    clip_to_limits,
    dh_transform,
    iiwa14_flange,
    iiwa14_frames,
    iiwa14_ik,
    iiwa14_ik_path,
    iiwa14_jacobian,
    iiwa14_tool_jacobian,
    iiwa14_tool_positions,
    joint_limit_violation,
    random_configurations,
    rotation_angle,
    rotation_log,
    within_limits,
)


def _rot(axis, a):
    c, s = np.cos(a), np.sin(a)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _hom(R=None, p=(0.0, 0.0, 0.0)):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = np.eye(3) if R is None else R, p
    return T


@pytest.mark.parametrize("theta, d, a, alpha", [(0.7, 0.3, 0.25, 0.4), (-2.1, 0.0, -0.5, -1.2), (0.0, 1.0, 2.0, 0.0)])
def test_dh_transform_is_rz_tz_tx_rx_with_a_length(theta, d, a, alpha):
    """Rz(theta) Tz(d) Tx(a) Rx(alpha) as a product of four homogeneous matrices, with a != 0 (the iiwa's table
    has a = 0 everywhere, so only this test sees the a-terms).  Kills: ``a c`` / ``a s`` in the translation, the
    rotation entries' signs and products, the homogeneous row."""
    ref = _hom(_rot("z", theta)) @ _hom(p=(0, 0, d)) @ _hom(p=(a, 0, 0)) @ _hom(_rot("x", alpha))
    np.testing.assert_allclose(dh_transform(theta, d, a, alpha), ref, rtol=0, atol=1e-15)
    batch = dh_transform(np.array([[theta, 0.1]]), d, a, alpha)
    assert batch.shape == (1, 2, 4, 4)
    np.testing.assert_allclose(batch[0, 0], ref, rtol=0, atol=1e-15)


@pytest.mark.parametrize("call", [iiwa14_flange, iiwa14_frames, iiwa14_tool_positions, iiwa14_jacobian])
@pytest.mark.parametrize("q, shape", [(np.zeros(6), r"\(6,\)"), (np.zeros((2, 8)), r"\(2, 8\)"), (0.0, r"\(\)")])
def test_fk_refuses_another_number_of_joints_with_one_line(call, q, shape):
    """Kills: ``q.ndim < 1 or ...`` as ``and`` (a scalar then raises an IndexError), the joint count, the
    message."""
    with pytest.raises(ValueError, match=r"^q must have shape \(\.\.\., 7\), got " + shape + "$"):
        call(q)


def test_fk_of_a_list_and_of_integers():
    """Lists and integer arrays are converted to the working dtype (float64 unless asked)."""
    p, R = iiwa14_flange([0, 0, 0, 0, 0, 0, 0])
    assert p.dtype == np.float64
    np.testing.assert_allclose(p, [0.0, 0.0, 1.306], atol=1e-15)
    p32, _ = iiwa14_flange(np.zeros(7, dtype=int), dtype=np.float32)
    assert p32.dtype == np.float32


# ------------------------------------------------------------------ limits
def test_joint_limit_violation_per_joint_and_with_given_limits():
    """The excess per joint is max(|q_i| - l_i, 0); its sum over the last axis; integer q is compared in float64;
    any limits may be given.  Kills: abs dropped, the clamp at 0 (as 1), the summed axis, per_joint inverted,
    the integer dtype rule."""
    lim = np.array([1.0, 2.0, 0.5, 1.0, 1.0, 1.0, 3.0])
    q = np.array([[1.5, -2.5, 0.25, -1.0, 0.0, 0.9, -3.25], [0.0] * 7])
    excess = joint_limit_violation(q, lim, per_joint=True)
    np.testing.assert_allclose(excess, [[0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.25], [0.0] * 7], rtol=0, atol=1e-15)
    np.testing.assert_allclose(joint_limit_violation(q, lim), [1.25, 0.0], rtol=0, atol=1e-15)
    qi = np.array([2, 0, 0, 0, 0, 0, -5])
    out = joint_limit_violation(qi, lim)
    assert out.dtype == np.float64 and out == pytest.approx(1.0 + 2.0)
    assert joint_limit_violation(np.zeros(7)) == 0.0


def test_within_limits_includes_the_limit_itself():
    """|q_i| <= l_i (the limit itself is inside), over the last axis; given limits.  Kills: ``<=`` as ``<``, the
    axis, all as any."""
    at = JOINT_LIMITS.copy()
    assert within_limits(at) and within_limits(-at)
    beyond = at.copy()
    beyond[3] = np.nextafter(beyond[3], 10.0)
    assert not within_limits(beyond)
    lim = np.full(7, 0.5)
    q = np.array([[0.5] * 7, [0.0] * 6 + [0.6]])
    np.testing.assert_array_equal(within_limits(q, lim), [True, False])


def test_clip_to_limits_with_a_margin():
    """Projection into [-(l - margin), l - margin] (default margin 0, default limits the iiwa's).  Kills: the
    margin's sign, the lower bound's sign, the default margin."""
    q = np.array([[4.0, -4.0, 0.1, -3.0, 3.0, -0.2, 5.0]])
    np.testing.assert_allclose(clip_to_limits(q), np.clip(q, -JOINT_LIMITS, JOINT_LIMITS), rtol=0, atol=0)
    lim = np.full(7, 1.0)
    out = clip_to_limits(q, lim, margin=0.25)
    np.testing.assert_allclose(out, [[0.75, -0.75, 0.1, -0.75, 0.75, -0.2, 0.75]], rtol=0, atol=1e-15)
    assert clip_to_limits([1, 2, 3, 4, 5, 6, 7], lim).dtype == np.float64


def test_random_configurations_fill_the_fraction_of_the_limits():
    """Uniform in [-f l, f l]: every sample inside, the extremes near the bounds, the draws those of
    rng.uniform(-f l, f l, (n, 7)).  Kills: the fraction ignored or its sign, the lower bound's sign, the
    shape."""
    lim = np.arange(1.0, 8.0)
    q = random_configurations(4000, np.random.default_rng(3), lim, fraction=0.5)
    assert q.shape == (4000, 7)
    np.testing.assert_array_equal(q, np.random.default_rng(3).uniform(-0.5 * lim, 0.5 * lim, size=(4000, 7)))
    assert np.all(np.abs(q) <= 0.5 * lim)
    np.testing.assert_allclose(q.max(0), 0.5 * lim, rtol=0.01)
    np.testing.assert_allclose(q.min(0), -0.5 * lim, rtol=0.01)
    assert random_configurations(3.0, np.random.default_rng(0)).shape == (3, 7)


# ------------------------------------------------------------------ rotations
def test_rotation_log_at_zero_and_at_exactly_pi():
    """The identity gives 0 (sin = 0: no division); half turns about x, y, z and a skew axis give +-pi times the
    axis (the symmetric-part branch), a 179.9-degree turn its exact rotation vector.  Kills: the small-angle
    guard's threshold and fallback, the near-pi threshold, the symmetric part's terms, the pivot choice."""
    np.testing.assert_array_equal(rotation_log(np.eye(3)), np.zeros(3))
    for axis in (np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.array([0, 0, 1.0]), np.array([1.0, -2.0, 2.0]) / 3):
        K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        R = np.eye(3) + 2.0 * K @ K  # Rodrigues at pi: I + 2 [k]x^2
        rv = rotation_log(R)
        assert np.linalg.norm(rv) == pytest.approx(np.pi, rel=1e-14)
        np.testing.assert_allclose(np.abs(rv @ axis), np.pi, rtol=1e-14)
        angle = np.deg2rad(179.9)
        Ra = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
        np.testing.assert_allclose(rotation_log(Ra), angle * axis, rtol=0, atol=1e-13)
    tiny = np.eye(3) + np.array([[0, -1e-13, 0], [1e-13, 0, 0], [0, 0, 0]])
    np.testing.assert_allclose(rotation_log(tiny), [0, 0, 1e-13], rtol=1e-6, atol=0)


def test_rotation_log_near_pi_batch_keeps_the_other_rotations():
    """In a batch, only the near-pi entries take the symmetric branch; the others keep v angle / sin.  Kills: the
    mask written to every entry, the sign rule of the axis."""
    z = np.deg2rad(179.0)
    Rs = np.stack([_rot("z", 0.3), _rot("z", z), _rot("x", -z), _rot("x", 1.0)])
    np.testing.assert_allclose(rotation_log(Rs), [[0, 0, 0.3], [0, 0, z], [-z, 0, 0], [1.0, 0, 0]], rtol=0,
                               atol=1e-12)


def test_rotation_angle_at_zero_and_at_a_half_turn():
    """2 arcsin(||R1 - R2||_F / (2 sqrt 2)): 0 for equal rotations, pi for a half turn (the clip keeps rounding
    above 1 away from arcsin), the angle of R1^T R2 otherwise.  Kills: the clip's bounds, the 2 sqrt 2, the
    factor 2."""
    R = _rot("x", 0.4) @ _rot("z", -1.1)
    assert rotation_angle(R, R) == 0.0
    half = R @ np.diag([1.0, -1.0, -1.0])
    assert rotation_angle(R, half) == pytest.approx(np.pi, abs=1e-7)
    assert np.isfinite(rotation_angle(np.eye(3), -np.eye(3)))  # not a rotation, ||.|| = 2 sqrt 3 > 2 sqrt 2: clipped
    assert rotation_angle(np.eye(3), -np.eye(3)) == np.pi
    assert rotation_angle(R, R @ _rot("x", 0.7)) == pytest.approx(0.7, rel=1e-13)


# ------------------------------------------------------------------ tool Jacobian
def test_tool_jacobian_matches_finite_differences_of_the_tool_point():
    """J_tool = d p_tool / d q (central differences of iiwa14_tool_positions, 1e-7) and its position is the tool
    point.  Kills: the lever R o, the cross product's order, the swapped axes, the default offset."""
    q = random_configurations(10, np.random.default_rng(12))
    off = np.array([0.03, -0.02, 0.11])
    pos, jac = iiwa14_tool_jacobian(q, off)
    assert jac.shape == (10, 3, 7)
    np.testing.assert_allclose(pos, iiwa14_tool_positions(q, off), rtol=0, atol=1e-12)
    h = 1e-6
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = h
        fd = (iiwa14_tool_positions(q + dq, off) - iiwa14_tool_positions(q - dq, off)) / (2 * h)
        np.testing.assert_allclose(jac[:, :, i], fd, rtol=0, atol=1e-7)
    p0, j0 = iiwa14_tool_jacobian(q)
    J, p, _ = iiwa14_jacobian(q)
    np.testing.assert_allclose(p0, p, rtol=0, atol=1e-15)
    np.testing.assert_allclose(j0, J[:, :3], rtol=0, atol=1e-15)


def test_tool_positions_off_the_axis_with_zero_components():
    """Offsets with one or two zero components (the kernel skips known zeros) equal p + R o."""
    q = random_configurations(30, np.random.default_rng(13))
    p, R = iiwa14_flange(q)
    for off in ((0.1, 0.0, 0.0), (0.0, -0.07, 0.0), (0.0, 0.05, 0.2), (0.04, 0.0, -0.1)):
        np.testing.assert_allclose(iiwa14_tool_positions(q, off), p + R @ np.asarray(off), rtol=0, atol=1e-12)


# ------------------------------------------------------------------ IK
def _dls_step(q, pt, Rt, rest, damping, gain, max_step, rotation_weight, frozen=()):
    """One damped least-squares step as the docstring of iiwa14_ik states it, with scipy's rotation vector:
    dq = Jw^T (Jw Jw^T + lambda^2 I)^-1 e_w, lambda^2 = damping^2 + |e_w|^2, plus gain (I - Jw^+ Jw)(rest - q);
    frozen joints' columns are zero and their step is 0; the largest step is limited to max_step."""
    from scipy.spatial.transform import Rotation

    J, p, R = iiwa14_jacobian(q)
    w = np.array([1.0, 1.0, 1.0] + [rotation_weight] * 3)
    e = np.concatenate([pt - p, Rotation.from_matrix(Rt @ R.T).as_rotvec()]) * w
    free = np.ones(7)
    free[list(frozen)] = 0.0
    Jw = J * w[:, None] * free[None, :]
    dq = Jw.T @ np.linalg.solve(Jw @ Jw.T + (damping ** 2 + e @ e) * np.eye(6), e)
    null = (np.eye(7) - Jw.T @ np.linalg.solve(Jw @ Jw.T + 1e-9 * np.eye(6), Jw)) * free[None, :]
    dq = dq + gain * (null @ (rest - q)) * free
    return q + dq * min(1.0, max_step / np.abs(dq).max())


@pytest.mark.parametrize("kwargs", [{}, {"damping": 0.3, "nullspace_gain": 0.5, "max_step": 0.05,
                                         "rotation_weight": 2.0}])
def test_one_ik_iteration_is_the_damped_least_squares_step(kwargs):
    """max_iter=1 from a start away from the limits: q equals the step written out by hand (the default options:
    damping 1e-2, gain 0.1, max step 0.3, rotation weight 0.5, rest REST_POSTURE, and given ones); the errors are
    those of the returned q; n_iter is 1.  Kills: each option's default or pass-through, the weights, the
    Levenberg-Marquardt damping, the nullspace projector and its gain, the step limit."""
    rng = np.random.default_rng(21)
    q_true = random_configurations(3, rng, fraction=0.5)
    pt, Rt = iiwa14_flange(q_true)
    q0 = REST_POSTURE + np.array([0.1, -0.1, 0.2, 0.1, -0.2, 0.1, 0.3])
    res = iiwa14_ik(pt, Rt, q0, max_iter=1, **kwargs)
    opts = {"damping": 1e-2, "nullspace_gain": 0.1, "max_step": 0.3, "rotation_weight": 0.5} | kwargs
    for k in range(3):
        ref = _dls_step(q0, pt[k], Rt[k], REST_POSTURE, opts["damping"], opts["nullspace_gain"], opts["max_step"],
                        opts["rotation_weight"])
        np.testing.assert_allclose(res.q[k], ref, rtol=0, atol=1e-10)
    assert res.n_iter == 1
    p, R = iiwa14_flange(res.q)
    np.testing.assert_allclose(res.position_error, np.linalg.norm(p - pt, axis=-1), rtol=1e-12)
    np.testing.assert_allclose(res.rotation_error, rotation_angle(R, Rt), rtol=1e-12)
    assert not res.success.any()


def test_a_joint_at_its_limit_pushed_outwards_is_frozen():
    """A start with A2 at its limit (minus the margin) and a target beyond it: the step is the damped least-squares
    step without A2 (its column removed) and A2 stays exactly where it was.  Kills: the blocked test (its
    ``>=``, the ``1e-12``, the outward product), the freezing, the margin."""
    q0 = REST_POSTURE.copy()
    q0[1] = JOINT_LIMITS[1] - 1e-6
    q_t = q0.copy()
    q_t[1] = JOINT_LIMITS[1] - 1e-6  # the target: A2 beyond the limit, plus a move of the others
    q_t[[0, 3, 5]] += [0.2, -0.3, 0.25]
    J = iiwa14_jacobian(q0)[0]
    pt, Rt = iiwa14_flange(q_t)
    pt = pt + 0.05 * J[:3, 1] / np.linalg.norm(J[:3, 1])  # pull along A2's outward direction
    unblocked = _dls_step(q0, pt, Rt, REST_POSTURE, 1e-2, 0.1, 0.3, 0.5)
    assert unblocked[1] > q0[1]  # without the freeze A2 would leave its range
    res = iiwa14_ik(pt, Rt, q0, max_iter=1)
    assert res.q[1] == q0[1]
    ref = _dls_step(q0, pt, Rt, REST_POSTURE, 1e-2, 0.1, 0.3, 0.5, frozen=[1])
    np.testing.assert_allclose(res.q, ref, rtol=0, atol=1e-10)


def test_ik_stops_at_once_on_a_reached_target_and_keeps_the_margin():
    """A start that already meets both tolerances is returned unchanged after one iteration, success; a start
    beyond the limits is clipped to ``limit - margin``.  Kills: the done test, the early break, the clip's margin,
    the success's 1.0001 slack."""
    q = random_configurations(4, np.random.default_rng(22), fraction=0.7)
    p, R = iiwa14_flange(q)
    res = iiwa14_ik(p, R, q)
    np.testing.assert_array_equal(res.q, q)
    assert res.n_iter == 1 and res.success.all() and np.all(res.position_error < 1e-12)
    far = np.full(7, 4.0)
    out = iiwa14_ik(p[0], R[0], far, max_iter=1, margin=0.01)
    assert np.all(np.abs(out.q) <= JOINT_LIMITS - 0.01 + 1e-15)


@pytest.mark.parametrize("p, R, match", [
    (np.zeros((2, 3)), np.zeros((3, 3, 3)), r"^positions must be \(\.\.\., 3\) and rotations \(\.\.\., 3, 3\) with one "
                                            r"batch shape, got \(2, 3\) and \(3, 3, 3\)$"),
    (np.zeros((2, 2)), np.zeros((2, 3, 3)), r"got \(2, 2\) and \(2, 3, 3\)$"),
    (np.zeros((2, 3)), np.zeros((2, 3, 2)), r"got \(2, 3\) and \(2, 3, 2\)$"),
])
def test_ik_refuses_mismatched_targets_with_one_line(p, R, match):
    """Kills: each of the three shape conditions (``or`` as ``and``) and the message."""
    with pytest.raises(ValueError, match=match):
        iiwa14_ik(p, R)


def test_ik_restarts_need_an_rng_and_the_path_refuses_bad_shapes():
    with pytest.raises(ValueError, match=r"^iiwa14_ik: restarts > 0 needs rng \(a numpy.random.Generator\)$"):
        iiwa14_ik(np.zeros(3), np.eye(3), restarts=1)
    iiwa14_ik(np.array([0.5, 0.0, 0.5]), np.diag([-1.0, 1.0, -1.0]), restarts=0, max_iter=2)  # 0 needs none
    msg = r"^positions must be \(\.\.\., n_steps, 3\) and rotations \(\.\.\., n_steps, 3, 3\), got "
    with pytest.raises(ValueError, match=msg + r"\(3,\) and \(3, 3\)$"):
        iiwa14_ik_path(np.zeros(3), np.eye(3))
    with pytest.raises(ValueError, match=msg + r"\(4, 2\) and \(4, 3, 3\)$"):
        iiwa14_ik_path(np.zeros((4, 2)), np.zeros((4, 3, 3)))
    with pytest.raises(ValueError, match=msg + r"\(4, 3\) and \(5, 3, 3\)$"):
        iiwa14_ik_path(np.zeros((4, 3)), np.zeros((5, 3, 3)))


def test_ik_path_warm_starts_each_step_and_sums_the_iterations():
    """Each step starts from the previous solution with the start posture as the rest (default), the weak gain
    0.02 and 100 iterations: a path of two steps equals two iiwa14_ik calls chained by hand; n_iter is their sum.
    Kills: the warm start, the rest default, the path's defaults, the summation."""
    q_true = random_configurations(2, np.random.default_rng(23), fraction=0.4)
    p, R = iiwa14_flange(q_true)
    q0 = REST_POSTURE
    res = iiwa14_ik_path(p, R, q0)
    first = iiwa14_ik(p[0], R[0], q0, rest=q0, nullspace_gain=0.02, max_iter=100)
    second = iiwa14_ik(p[1], R[1], first.q, rest=q0, nullspace_gain=0.02, max_iter=100)
    np.testing.assert_array_equal(res.q, np.stack([first.q, second.q]))
    assert res.n_iter == first.n_iter + second.n_iter
    np.testing.assert_array_equal(res.success, [first.success, second.success])
    np.testing.assert_array_equal(res.position_error, [first.position_error, second.position_error])
    short = iiwa14_ik_path(p, R, q0, max_iter=1)
    assert short.n_iter == 2
    default = iiwa14_ik_path(p, R)
    np.testing.assert_array_equal(default.q, res.q)  # q0 defaults to REST_POSTURE


def test_tool_points_whose_coordinates_are_one_or_the_wrist_centre():
    """Offsets with a coordinate of exactly +-1 m and the wrist centre (0, 0, -0.126), where the kernel's running
    coordinates become the Python floats 1.0, -1.0 or 0.0; an offset given as a (1, 3) row.  Kills: the known-zero
    tests of _axpby and _point_kernel compared with 1.0 instead of 0.0, _axpby's 0.0 for two known zeros, the
    offset's ``reshape(3)``."""
    q = random_configurations(20, np.random.default_rng(15))
    p, R = iiwa14_flange(q)
    for off in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (1.0, 1.0, 0.0), (0.0, 0.0, -1.126), (0.0, 0.0, 0.874),
                (0.0, 0.0, -0.126), (0.2, 0.0, -0.126)):
        np.testing.assert_allclose(iiwa14_tool_positions(q, off), p + R @ np.asarray(off), rtol=0, atol=1e-12)
    wrist = iiwa14_frames(q)[0][:, 6]  # the wrist centre is DH origin 6
    np.testing.assert_allclose(iiwa14_tool_positions(q, (0.0, 0.0, -0.126)), wrist, rtol=0, atol=1e-12)
    row = np.array([[0.03, -0.02, 0.05]])
    np.testing.assert_allclose(iiwa14_tool_positions(q, row), p + R @ row[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(iiwa14_tool_jacobian(q, row)[0], p + R @ row[0], rtol=0, atol=1e-12)


def test_integer_angles_are_compared_with_the_float_limits():
    """3 rad on A1 (limit 170 deg = 2.967 rad) exceeds it by 0.033, not by 1 (the limits cast to integers).  Kills:
    the integer-q rule of joint_limit_violation forced to q's dtype."""
    q = np.array([3, 0, 0, 0, 0, 0, 0])
    assert joint_limit_violation(q) == pytest.approx(3.0 - JOINT_LIMITS[0], rel=1e-12)


def test_ik_path_passes_its_start_rest_and_options_on():
    """A start away from REST_POSTURE, a given rest and a given damping: each step is iiwa14_ik from the previous
    solution with that rest and option (chained by hand); without rest the start is the rest.  Kills: q0 ignored,
    a given rest ignored or dropped, **kwargs dropped."""
    q_true = random_configurations(2, np.random.default_rng(24), fraction=0.4)
    p, R = iiwa14_flange(q_true)
    q0 = REST_POSTURE + np.array([0.2, -0.1, 0.1, 0.2, -0.1, 0.1, 0.2])
    rest = REST_POSTURE - 0.1
    res = iiwa14_ik_path(p, R, q0, rest=rest, damping=0.05, max_iter=3)
    first = iiwa14_ik(p[0], R[0], q0, rest=rest, nullspace_gain=0.02, max_iter=3, damping=0.05)
    second = iiwa14_ik(p[1], R[1], first.q, rest=rest, nullspace_gain=0.02, max_iter=3, damping=0.05)
    np.testing.assert_array_equal(res.q, np.stack([first.q, second.q]))
    own = iiwa14_ik_path(p, R, q0, max_iter=3)
    first = iiwa14_ik(p[0], R[0], q0, rest=q0, nullspace_gain=0.02, max_iter=3)
    np.testing.assert_array_equal(own.q[0], first.q)
    assert not np.array_equal(own.q[0], res.q[0])


# ------------------------------------------------------------------ dtypes and shapes
def test_dh_transform_and_frames_work_in_float64_for_any_input_dtype():
    """A float32 angle is widened before its cosine is taken (dh_transform(float32 t) equals dh_transform of the same
    number as a float64, bitwise), and iiwa14_frames returns all eight frames, (..., 8, 3) and (..., 8, 3, 3).
    Kills: dh_transform's ``dtype=float`` dropped (cos and sin then run in float32), the frames' rotation array
    with nine frames."""
    t = np.float32(0.7)
    np.testing.assert_array_equal(dh_transform(t, 0.3, 0.1, 0.4), dh_transform(float(t), 0.3, 0.1, 0.4))
    np.testing.assert_array_equal(dh_transform(np.array([t, np.float32(-2.1)]), 0.3, 0.1, 0.4),
                                  dh_transform(np.array([float(t), float(np.float32(-2.1))]), 0.3, 0.1, 0.4))
    pos, rot = iiwa14_frames(np.zeros((2, 7)))
    assert pos.shape == (2, 8, 3) and rot.shape == (2, 8, 3, 3)
    np.testing.assert_array_equal(rot[:, 7], iiwa14_frames(np.zeros(7))[1][7][None].repeat(2, 0))


def test_random_configurations_take_float32_limits_as_float64():
    """The limits are widened to float64 before they are scaled: with float32 limits and fraction 0.3 the draws are
    rng.uniform(-0.3 l, 0.3 l) of the float64 limits (in float32, 0.3 l rounds differently).  Kills: the limits'
    ``dtype=float`` dropped."""
    lim32 = JOINT_LIMITS.astype(np.float32)
    q = random_configurations(50, np.random.default_rng(5), lim32, fraction=0.3)
    lim = 0.3 * lim32.astype(np.float64)
    np.testing.assert_array_equal(q, np.random.default_rng(5).uniform(-lim, lim, size=(50, 7)))


def test_rotation_log_and_angle_of_other_float_dtypes_are_float64():
    """float32 and long double rotation matrices are read as float64: rotation_log and rotation_angle return float64,
    equal to the results for the same matrices converted first.  Kills: ``dtype=float`` dropped in rotation_log
    (float32 in, float32 out) and in either argument of rotation_angle (a long double result)."""
    from scipy.spatial.transform import Rotation

    R = Rotation.from_rotvec([[0.3, -0.2, 0.5], [1.0, 2.0, -0.5], [0.0, 0.1, 3.1]]).as_matrix()
    for dt in (np.float32, np.longdouble):
        Rd = R.astype(dt)
        out = rotation_log(Rd)
        assert out.dtype == np.float64
        np.testing.assert_array_equal(out, rotation_log(Rd.astype(np.float64)))
        for a, b in ((Rd, R[::-1]), (R[::-1], Rd)):
            ang = rotation_angle(a, b)
            assert ang.dtype == np.float64
            np.testing.assert_array_equal(ang, rotation_angle(np.asarray(a, float), np.asarray(b, float)))


def test_rotation_log_of_exact_half_turns_about_the_axes_is_scipys():
    """At exactly pi about x, y or z the axial vector is 0 (k . v = 0): the axis keeps the sign of its largest
    diagonal pivot, +pi e_i, as scipy's as_rotvec.  Kills: the sign flip taken also for k . v = 0 (``<= 0``)."""
    from scipy.spatial.transform import Rotation

    for i in range(3):
        R = -np.eye(3)
        R[i, i] = 1.0
        np.testing.assert_allclose(rotation_log(R), Rotation.from_matrix(R).as_rotvec(), rtol=0, atol=1e-15)
        assert rotation_log(R)[i] == pytest.approx(np.pi, rel=1e-15)


def test_rotation_log_below_the_near_pi_branch_is_the_axial_formula():
    """Below about 172 degrees the result is v atan2(|v|, (tr R - 1) / 2) / |v| with v the axial vector of
    (R - R^T) / 2, as documented, also for a matrix that is a rotation only up to a symmetric error (a target read
    with noise): the symmetric part does not enter.  Kills: the near-pi threshold ``cos < -0.99`` as ``cos < 0.99``
    (the symmetric-part formula for all angles above 8 degrees)."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(31)
    for angle in (0.2, 1.0, 2.0, 2.9):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        S = rng.normal(size=(3, 3))
        R = Rotation.from_rotvec(angle * axis).as_matrix() + 1e-4 * (S + S.T)
        v = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
        ref = v * np.arctan2(np.linalg.norm(v), 0.5 * (np.trace(R) - 1.0)) / np.linalg.norm(v)
        np.testing.assert_allclose(rotation_log(R), ref, rtol=1e-13, atol=0)


# ------------------------------------------------------------------ IK: iterations, tolerances, limits
def _ik_case(seed, n=1, fraction=0.5, offset=0.1):
    """Targets of random configurations and starts ``offset`` rad away on every joint."""
    q_true = random_configurations(n, np.random.default_rng(seed), fraction=fraction)
    p, R = iiwa14_flange(q_true)
    return q_true, p, R, q_true + offset


def test_ik_start_beyond_either_limit_is_projected_first():
    """A start beyond the lower (or the upper) limit whose own pose is the target is first clipped into the limits, so
    it does not count as reached; the result stays inside ``limit - margin``.  Kills: the start's clip without its
    lower bound or without its upper bound."""
    for sign in (-1.0, 1.0):
        q0 = REST_POSTURE.copy()
        q0[0] = sign * 3.5  # A1's limit is 2.967 rad
        p, R = iiwa14_flange(q0)
        res = iiwa14_ik(p, R, q0, max_iter=1)
        assert np.all(np.abs(res.q) <= JOINT_LIMITS - 1e-6 + 1e-15)
        assert res.q[0] == pytest.approx(sign * (JOINT_LIMITS[0] - 1e-6), abs=1e-12)


def test_ik_counts_its_iterations():
    """n_iter is the number of iterations used: a converging solve that reports n stopped at the check of iteration
    n, so n - 1 iterations give the same q (and success), n - 2 do not succeed.  Kills: ``n_iter += 1`` as
    ``n_iter = 1``."""
    _, p, R, q0 = _ik_case(41)
    res = iiwa14_ik(p[0], R[0], q0[0])
    assert res.success and res.n_iter >= 4
    short = iiwa14_ik(p[0], R[0], q0[0], max_iter=res.n_iter - 1)
    np.testing.assert_array_equal(short.q, res.q)
    assert short.success and short.n_iter == res.n_iter - 1
    assert not iiwa14_ik(p[0], R[0], q0[0], max_iter=res.n_iter - 2).success


def test_ik_stop_test_reads_position_and_rotation_separately():
    """A start at the target's position whose orientation is off about the base x axis: by 5e-6 rad (below tol_rot
    1e-5, above tol_pos 1e-6) it stops at once, by 3e-5 rad it iterates, with the default tol_rot.  Kills: the
    position error's slice ``:3`` as ``:4`` (the x rotation counted as position), the rotation error's slice ``3:`` as
    ``4:``, the default tol_rot."""
    q0 = random_configurations(1, np.random.default_rng(42), fraction=0.5)[0]
    _, p, R = iiwa14_jacobian(q0)
    for angle, stops in ((5e-6, True), (3e-5, False)):
        Rt = _rot("x", angle) @ R
        res = iiwa14_ik(p, Rt, q0, max_iter=1)
        assert np.array_equal(res.q, q0) == stops
        assert res.success == stops


def test_ik_batch_equals_loop_when_one_target_is_reached_at_once():
    """A batch of a target reached at the start and one far away: each element is what it is alone; the reached one
    is returned unchanged.  Kills: the rotation error's norm over the whole batch (``axis=None`` or no axis), which
    keeps the reached element iterating in the nullspace."""
    q_true, p, R, q0 = _ik_case(43, n=2, offset=0.0)
    q0 = q0.copy()
    q0[1] += 0.3
    res = iiwa14_ik(p, R, q0)
    np.testing.assert_array_equal(res.q[0], q_true[0])
    for k in range(2):
        alone = iiwa14_ik(p[k], R[k], q0[k])
        np.testing.assert_array_equal(res.q[k], alone.q)
        assert res.success[k] == alone.success


def test_ik_tolerances_are_strict_inside_the_solver():
    """An element stops when its errors are strictly below the tolerances: with tol_pos (tol_rot) set to exactly the
    start's position (rotation) error it takes a step.  Kills: ``ep < tol_pos`` and ``er < tol_rot`` of the stop test
    as ``<=``."""
    _, p, R, q0 = _ik_case(44, offset=0.01)
    _, p0, R0 = iiwa14_jacobian(q0)
    ep = np.linalg.norm(p - p0, axis=-1)[0]
    er = np.linalg.norm(rotation_log(R @ np.swapaxes(R0, -1, -2)), axis=-1)[0]
    assert ep > 1e-4 and er > 1e-4
    for tol_pos, tol_rot in ((ep, 10.0), (10.0, er)):
        res = iiwa14_ik(p, R, q0, max_iter=1, tol_pos=tol_pos, tol_rot=tol_rot)
        assert not np.array_equal(res.q, q0)
        stop = iiwa14_ik(p, R, q0, max_iter=1, tol_pos=np.nextafter(tol_pos, 20.0), tol_rot=np.nextafter(tol_rot, 20.0))
        np.testing.assert_array_equal(stop.q, q0)


def _dq(q, pt, Rt, rest, free, damping=1e-2, gain=0.1, rotation_weight=0.5):
    """The unscaled damped least-squares step with the joints outside ``free`` frozen (see _dls_step)."""
    from scipy.spatial.transform import Rotation

    J, p, R = iiwa14_jacobian(q)
    w = np.array([1.0, 1.0, 1.0] + [rotation_weight] * 3)
    e = np.concatenate([pt - p, Rotation.from_matrix(Rt @ R.T).as_rotvec()]) * w
    f = free.astype(float)
    Jw = J * w[:, None] * f[None, :]
    dq = Jw.T @ np.linalg.solve(Jw @ Jw.T + (damping ** 2 + e @ e) * np.eye(6), e)
    null = (np.eye(7) - Jw.T @ np.linalg.solve(Jw @ Jw.T + 1e-9 * np.eye(6), Jw)) * f[None, :]
    return dq + gain * (null @ (rest - q)) * f


def test_ik_freezes_joints_in_at_most_three_passes():
    """Six joints at their limits: each pass freezes the joints at a limit that the step pushes outwards, keeping those
    frozen before, at most three passes, then the step is limited to 0.3 rad and projected.  Here the third pass
    still finds a blocked joint, so a fourth would change the step.  Kills: the clamping loop's ``range(3)`` as
    ``range(4)``, ``free &= ~blocked`` as ``free = ~blocked`` (unfreezing the joints of earlier passes)."""
    lim = JOINT_LIMITS - 1e-6
    q0 = np.array([1, -1, -1, -1, 1, -1, 0.0]) * lim
    q0[6] = 1.3996288700932693
    q_t = np.array([3.430756103511966, -2.667561118719242, -2.9779084357926244, -1.6900594962906799,
                    3.6640965483900723, -2.0802901971352514, 1.6747837447168425])
    pt, Rt = iiwa14_flange(q_t)
    free = np.ones(7, dtype=bool)
    passes = []
    for _ in range(3):
        dq = _dq(q0, pt, Rt, REST_POSTURE, free)
        blocked = free & (np.abs(q0) >= lim - 1e-12) & (dq * q0 > 0)
        passes.append(int(blocked.sum()))
        if not blocked.any():
            break
        free &= ~blocked
    assert passes[-1] > 0 and len(passes) == 3  # still blocked after the third pass
    ref = np.clip(q0 + dq * min(1.0, 0.3 / np.abs(dq).max()), -lim, lim)
    res = iiwa14_ik(pt, Rt, q0, max_iter=1)
    np.testing.assert_allclose(res.q, ref, rtol=0, atol=1e-10)


def test_a_joint_a_hair_inside_its_limit_counts_as_at_it():
    """|q| >= limit - 1e-12 is at the limit: A2 exactly 1e-12 inside ``limit - margin``, pushed outwards, stays.
    Kills: the ``>=`` as ``>``."""
    lim = JOINT_LIMITS - 1e-6
    q0 = REST_POSTURE.copy()
    q0[1] = lim[1] - 1e-12
    q_t = q0.copy()
    q_t[[0, 3, 5]] += [0.2, -0.3, 0.25]
    J = iiwa14_jacobian(q0)[0]
    pt, Rt = iiwa14_flange(q_t)
    pt = pt + 0.05 * J[:3, 1] / np.linalg.norm(J[:3, 1])
    res = iiwa14_ik(pt, Rt, q0, max_iter=1)
    assert res.q[1] == q0[1]


def test_ik_from_the_rest_posture_emits_no_warnings():
    """REST_POSTURE has joints at exactly 0; the freeze test multiplies the step by q (no division).  Kills: ``dq *
    q_act > 0`` as ``dq / q_act > 0`` (a divide-by-zero RuntimeWarning)."""
    import warnings

    _, p, R, _ = _ik_case(45)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = iiwa14_ik(p, R, max_iter=3)
    assert res.n_iter == 3


def test_ik_default_step_limit_and_iteration_limits():
    """From a far start the first step's largest joint change is exactly the default max_step 0.3 rad; an
    unreachable target (2 m away) uses all default iterations: 200 for iiwa14_ik, 100 per step for iiwa14_ik_path.
    Kills: the defaults max_step 0.3, max_iter 200 and the path's max_iter 100."""
    q_true, p, R, _ = _ik_case(35, fraction=0.6)
    q0 = q_true[0] + 0.3  # its unlimited first step is 0.457 rad
    res = iiwa14_ik(p[0], R[0], q0, max_iter=1)
    assert np.all(np.abs(res.q) < JOINT_LIMITS - 0.1)  # no projection involved
    assert np.max(np.abs(res.q - q0)) == pytest.approx(0.3, abs=1e-12)
    far = np.array([2.0, 0.0, 0.5])
    assert iiwa14_ik(far, np.eye(3)).n_iter == 200
    assert iiwa14_ik_path(far[None], np.eye(3)[None]).n_iter == 100


def test_ik_inputs_of_another_float_dtype_give_the_float64_result():
    """Long double targets, start and rest are read as float64: the result equals, bitwise, the one for the inputs
    converted first, and its errors are float64.  Kills: ``dtype=float`` dropped from the positions, the rotations
    or the rest posture of iiwa14_ik."""
    q_true, p, R, q0 = _ik_case(47, n=3, offset=0.2)
    rest = REST_POSTURE + 0.05
    ref = iiwa14_ik(p, R, q0, rest=rest, max_iter=20)
    ld = np.longdouble
    for args in ((p.astype(ld), R, rest), (p, R.astype(ld), rest), (p, R, rest.astype(ld))):
        res = iiwa14_ik(args[0], args[1], q0.astype(ld), rest=args[2], max_iter=20)
        assert res.position_error.dtype == np.float64 and res.q.dtype == np.float64
        np.testing.assert_array_equal(res.q, ref.q)
        np.testing.assert_array_equal(res.position_error, ref.position_error)
        np.testing.assert_array_equal(res.rotation_error, ref.rotation_error)


def _at(x, factor):
    """A tolerance t with ``t * factor == x`` exactly (t * 1.0001 is how success compares)."""
    t = x / factor
    for _ in range(8):
        if t * factor == x:
            return t
        t = np.nextafter(t, np.inf if t * factor < x else -np.inf)
    raise AssertionError("no exact tolerance")


@pytest.mark.parametrize("which", ["pos", "rot"])
@pytest.mark.parametrize("restarts", [0, 1])
def test_success_is_strictly_below_the_tolerance_with_its_slack(which, restarts):
    """success = (ep < tol_pos * 1.0001) & (er < tol_rot * 1.0001), before and after restarts: with max_iter=0 the
    result is the start, whose error is set at exactly tol * 1.0001 (fails), at tol * 1.00005 (succeeds) and at
    1.5 tol (fails); a second, far element makes the restart loop recompute success (its restart is worse).  Kills:
    either comparison as ``<=``, the slack 1.0001 as a division or as 2.0001, ``&`` as ``|``, in both successes."""
    q_true, p, R, q0 = _ik_case(48, n=2, offset=0.001)
    q0 = q0.copy()
    q0[1] = q_true[1] + 0.5  # far: never within the tolerances below
    pf, Rf = iiwa14_flange(q0)
    err = (np.linalg.norm(pf - p, axis=-1) if which == "pos" else rotation_angle(Rf, R))[0]
    other = 10.0  # the other tolerance: every error is below it
    for tol, ok in ((_at(err, 1.0001), False), (err / 1.00005, True), (err / 1.5, False)):
        kw = {"tol_pos": tol, "tol_rot": other} if which == "pos" else {"tol_pos": other, "tol_rot": tol}
        res = iiwa14_ik(p, R, q0, max_iter=0, restarts=restarts, rng=np.random.default_rng(0), **kw)
        np.testing.assert_array_equal(res.q[0], q0[0])
        assert res.success[0] == ok
        assert not res.success[1]


def test_restarts_draw_from_rng_and_keep_only_better_results():
    """A failed target is retried from rng's random_configurations(n, rng, fraction=0.9); the retry replaces the
    first result only if its summed error is smaller; n_iter is the maximum over the attempts.  With max_iter=0 the
    attempts are their starts, so the result is known.  Kills: the early break on one failed target instead of none,
    the retry's fraction (default 1 or 1.9), the retry kept always, the sum ``ep + er`` as a difference, n_iter
    dropped."""
    q_true, p, R, _ = _ik_case(49)
    turned = q_true[0].copy()
    turned[0] -= np.sign(turned[0]) * np.pi  # the arm turned half round about A1: far from the target
    seen = set()
    for seed in range(6):
        ref_rng = np.random.default_rng(seed)
        q_try = random_configurations(1, ref_rng, fraction=0.9)
        pt_, Rt_ = iiwa14_flange(q_try)
        e_try = np.linalg.norm(pt_ - p, axis=-1) + rotation_angle(Rt_, R)
        for q0 in (q_true[0] + 0.002, turned):
            pf, Rf = iiwa14_flange(q0)
            e0 = np.linalg.norm(pf - p[0]) + rotation_angle(Rf, R[0])
            better = bool(e_try[0] < e0)
            seen.add(better)
            rng = np.random.default_rng(seed)
            res = iiwa14_ik(p, R, q0, max_iter=0, restarts=1, rng=rng)
            np.testing.assert_array_equal(res.q[0], q_try[0] if better else q0)
            assert res.n_iter == 0 and not res.success[0]
            assert rng.random() == np.random.default_rng(seed).uniform(size=8)[7]  # 7 draws taken
    assert seen == {True, False}


def test_a_restart_with_an_equal_error_keeps_the_first_result():
    """An unreachable target 1e100 m away: every configuration's summed error rounds to the same 1e100, so the retry
    is not better (strictly) and the start stays.  Kills: ``better`` with ``<=``."""
    q0 = REST_POSTURE
    res = iiwa14_ik(np.array([1e100, 0.0, 0.0]), np.eye(3), q0, max_iter=0, restarts=1, rng=np.random.default_rng(1))
    np.testing.assert_array_equal(res.q, q0)
    assert not res.success


def test_ik_result_shapes_follow_the_batch():
    """One target gives q (7,) and errors and success of shape (); a (2, 3) batch (2, 3, 7) and (2, 3).  Kills: the
    rotation error's ``reshape(batch)`` dropped."""
    q_true, p, R, q0 = _ik_case(50, n=6, offset=0.0)
    one = iiwa14_ik(p[0], R[0], q0[0], max_iter=1)
    assert one.q.shape == (7,) and one.position_error.shape == () and one.rotation_error.shape == ()
    assert one.success.shape == ()
    many = iiwa14_ik(p.reshape(2, 3, 3), R.reshape(2, 3, 3, 3), q0.reshape(2, 3, 7), max_iter=1)
    assert many.q.shape == (2, 3, 7)
    assert many.position_error.shape == many.rotation_error.shape == many.success.shape == (2, 3)


def test_ik_path_batch_with_one_start_per_path():
    """Two paths of three steps with a start each, q0 of shape (2, 7): q (2, 3, 7), errors and success (2, 3), each
    path as if solved alone.  Kills: the batch shape ``pt.shape[:-2]`` as ``[:-3]`` (a (2, 7) start no longer
    broadcasts), the errors stacked on the first axis instead of the last."""
    q_true = random_configurations(6, np.random.default_rng(51), fraction=0.4).reshape(2, 3, 7)
    p, R = iiwa14_flange(q_true)
    q0 = q_true[:, 0] + 0.05
    res = iiwa14_ik_path(p, R, q0, max_iter=5)
    assert res.q.shape == (2, 3, 7)
    assert res.position_error.shape == res.rotation_error.shape == res.success.shape == (2, 3)
    for b in range(2):
        alone = iiwa14_ik_path(p[b], R[b], q0[b], max_iter=5)
        np.testing.assert_array_equal(res.q[b], alone.q)
        np.testing.assert_array_equal(res.position_error[b], alone.position_error)
        np.testing.assert_array_equal(res.rotation_error[b], alone.rotation_error)
