"""Kinematics of the KUKA LBR iiwa 14 R820: FK reference poses, fast path, Jacobian, IK and the MuJoCo check."""

import numpy as np
import pytest

from mpadapt.kinematics import (
    DH_ALPHA,
    DH_D,
    JOINT_LIMITS,
    JOINT_LIMITS_DEG,
    MJCF_PATH,
    dh_transform,
    iiwa14_flange,
    iiwa14_flange_fast,
    iiwa14_frames,
    iiwa14_ik,
    iiwa14_ik_path,
    iiwa14_jacobian,
    iiwa14_tool_positions,
    joint_limit_violation,
    random_configurations,
    rotation_angle,
    rotation_log,
    within_limits,
)

#: Stated tolerance of the float32 fast path against float64 (positions in m, rotation entries).
FAST_ATOL = 5e-6


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _q(**joints):
    """Configuration from degrees by joint number, e.g. ``_q(j2=90)``."""
    q = np.zeros(7)
    for name, deg in joints.items():
        q[int(name[1:]) - 1] = np.deg2rad(deg)
    return q


# Hand-derived poses.  At q = 0 the arm is upright: shoulder (A2) at 0.36 m, elbow (A4) at 0.78 m,
# wrist (A6) at 1.18 m, flange at 1.306 m.  A2's axis is +y, A4's is -y, A6's is +y (at q = 0).
REFERENCE_POSES = [
    ("upright", _q(), (0.0, 0.0, 1.306), np.eye(3)),
    # A2 = 90 deg lays the arm horizontal along +x at shoulder height: 0.42 + 0.40 + 0.126 = 0.946 m
    ("horizontal", _q(j2=90), (0.946, 0.0, 0.36), _ry(np.pi / 2)),
    # A1 = 90 deg turns the horizontal arm to +y
    ("horizontal_turned", _q(j1=90, j2=90), (0.0, 0.946, 0.36), _rz(np.pi / 2) @ _ry(np.pi / 2)),
    # A4 = 90 deg about -y folds forearm and flange (0.526 m) to -x at elbow height
    ("elbow_bent", _q(j4=90), (-0.526, 0.0, 0.78), _ry(-np.pi / 2)),
    # A6 = 90 deg about +y tips the 0.126 m flange to +x at wrist height
    ("wrist_bent", _q(j6=90), (0.126, 0.0, 1.18), _ry(np.pi / 2)),
    # A1 and A7 turn about the vertical: the flange stays at the top and only rolls
    ("base_and_flange_turned", _q(j1=30, j7=-45), (0.0, 0.0, 1.306), _rz(np.deg2rad(-15))),
    # A2 = -90 deg and A4 = -90 deg: upper arm to -x, forearm back up: a hook
    ("hook", _q(j2=-90, j4=-90), (-0.42, 0.0, 0.36 + 0.526), np.eye(3)),
]


@pytest.mark.parametrize("name, q, p_ref, R_ref", REFERENCE_POSES, ids=[r[0] for r in REFERENCE_POSES])
def test_reference_poses(name, q, p_ref, R_ref):
    """FK reproduces poses derived by hand from the DH table (to 1e-12), in float64 and float32."""
    p, R = iiwa14_flange(q)
    np.testing.assert_allclose(p, p_ref, atol=1e-12)
    np.testing.assert_allclose(R, R_ref, atol=1e-12)
    pf, Rf = iiwa14_flange_fast(q)
    np.testing.assert_allclose(pf, p_ref, atol=FAST_ATOL)
    np.testing.assert_allclose(Rf, R_ref, atol=FAST_ATOL)


def test_flange_equals_product_of_dh_transforms():
    """The closed-form kernel equals the plain product of the seven 4x4 DH transforms (1e-12)."""
    rng = np.random.default_rng(0)
    q = random_configurations(50, rng)
    p, R = iiwa14_flange(q)
    for k in range(len(q)):
        T = np.eye(4)
        for i in range(7):
            T = T @ dh_transform(q[k, i], DH_D[i], 0.0, DH_ALPHA[i])
        np.testing.assert_allclose(p[k], T[:3, 3], atol=1e-12)
        np.testing.assert_allclose(R[k], T[:3, :3], atol=1e-12)


def test_batch_equals_loop_and_shapes():
    """(n_samples, n_steps, 7) in one call equals one call per configuration; output shapes and dtypes."""
    rng = np.random.default_rng(1)
    q = random_configurations(3 * 5, rng).reshape(3, 5, 7)
    p, R = iiwa14_flange(q)
    assert p.shape == (3, 5, 3) and R.shape == (3, 5, 3, 3) and p.dtype == np.float64
    for i in range(3):
        for t in range(5):
            pi, Ri = iiwa14_flange(q[i, t])
            assert pi.shape == (3,) and Ri.shape == (3, 3)
            np.testing.assert_array_equal(p[i, t], pi)
            np.testing.assert_array_equal(R[i, t], Ri)
    pf, Rf = iiwa14_flange_fast(q)
    assert pf.dtype == np.float32 and Rf.dtype == np.float32 and pf.shape == (3, 5, 3)


def test_chunked_batch_equals_small_batches():
    """Batches larger than one kernel chunk give the same result as small batches."""
    rng = np.random.default_rng(2)
    q = random_configurations(20_000, rng)
    p, R = iiwa14_flange(q)
    p2 = np.concatenate([iiwa14_flange(q[i:i + 777])[0] for i in range(0, len(q), 777)])
    np.testing.assert_array_equal(p, p2)
    assert np.isfinite(R).all()


def test_fast_path_within_stated_tolerance_of_float64():
    """Float32 agrees with float64 to FAST_ATOL over the whole joint range, and R stays a rotation."""
    rng = np.random.default_rng(3)
    q = random_configurations(500 * 20, rng).reshape(500, 20, 7)
    p, R = iiwa14_flange(q)
    pf, Rf = iiwa14_flange_fast(q)
    assert np.abs(pf - p).max() < FAST_ATOL
    assert np.abs(Rf - R).max() < FAST_ATOL
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)


@pytest.mark.parametrize("offset", [(0.0, 0.0, 0.0), (0.0, 0.0, 0.05), (0.03, -0.02, 0.05)])
def test_tool_positions_equal_flange_pose_times_offset(offset):
    """iiwa14_tool_positions(q, o) = p(q) + R(q) o (1e-12 in float64, FAST_ATOL in float32), any batch shape."""
    rng = np.random.default_rng(11)
    q = random_configurations(40 * 30, rng).reshape(40, 30, 7)
    p, R = iiwa14_flange(q)
    ref = p + R @ np.asarray(offset)
    out = iiwa14_tool_positions(q, offset)
    assert out.shape == (40, 30, 3) and out.dtype == np.float64
    np.testing.assert_allclose(out, ref, atol=1e-12)
    out32 = iiwa14_tool_positions(q, offset, dtype=np.float32)
    assert out32.dtype == np.float32
    assert np.abs(out32 - ref).max() < FAST_ATOL
    np.testing.assert_allclose(iiwa14_tool_positions(np.zeros(7), offset), np.array([0, 0, 1.306]) + offset,
                               atol=1e-12)


def test_frames_end_at_flange_and_joint_origins():
    """iiwa14_frames: frame 7 is the flange; at q = 0 the frame origins sit at the data-sheet heights."""
    rng = np.random.default_rng(4)
    q = random_configurations(100, rng)
    pos, rot = iiwa14_frames(q)
    p, R = iiwa14_flange(q)
    np.testing.assert_allclose(pos[:, 7], p, atol=1e-12)
    np.testing.assert_allclose(rot[:, 7], R, atol=1e-12)
    pos0, _ = iiwa14_frames(np.zeros(7))
    np.testing.assert_allclose(pos0[:, 2], [0, 0.36, 0.36, 0.78, 0.78, 1.18, 1.18, 1.306], atol=1e-12)


def test_jacobian_matches_finite_differences():
    """Linear rows equal d p / d q, angular rows satisfy dR R^T = [w]x (central differences, 1e-7)."""
    rng = np.random.default_rng(5)
    q = random_configurations(20, rng)
    J, p, R = iiwa14_jacobian(q)
    assert J.shape == (20, 6, 7)
    h = 1e-6
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = h
        pp, Rp = iiwa14_flange(q + dq)
        pm, Rm = iiwa14_flange(q - dq)
        np.testing.assert_allclose(J[:, :3, i], (pp - pm) / (2 * h), atol=1e-7)
        W = (Rp - Rm) / (2 * h) @ np.swapaxes(R, -1, -2)
        w = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], -1)
        np.testing.assert_allclose(J[:, 3:, i], w, atol=1e-7)


def test_joint_limits_constant_and_violation():
    """Limits are the data-sheet degrees; the violation is the summed excess beyond them, zero inside."""
    np.testing.assert_allclose(np.rad2deg(JOINT_LIMITS), [170, 120, 170, 120, 170, 120, 175], rtol=1e-15)
    q = np.zeros((2, 3, 7))
    q[0, 1, 1] = np.deg2rad(125)  # 5 deg beyond A2
    q[1, 2, 6] = -np.deg2rad(180)  # 5 deg beyond A7
    q[1, 2, 0] = np.deg2rad(169)  # inside
    v = joint_limit_violation(q)
    assert v.shape == (2, 3)
    expected = np.zeros((2, 3))
    expected[0, 1] = expected[1, 2] = np.deg2rad(5)
    np.testing.assert_allclose(v, expected, atol=1e-12)
    assert joint_limit_violation(q, per_joint=True).shape == (2, 3, 7)
    np.testing.assert_array_equal(within_limits(q), v == 0)
    assert joint_limit_violation(q.astype(np.float32)).dtype == np.float32


def test_rotation_log_matches_scipy_including_near_pi():
    """rotation_log equals scipy's rotation vector for random, tiny and nearly-180-degree rotations."""
    Rotation = pytest.importorskip("scipy.spatial.transform").Rotation
    rng = np.random.default_rng(6)
    axes = rng.normal(size=(300, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate([rng.uniform(0, np.pi, 100), rng.uniform(0, 1e-6, 100), np.pi - rng.uniform(0, 0.1, 100)])
    rv = axes * angles[:, None]
    R = Rotation.from_rotvec(rv).as_matrix()
    np.testing.assert_allclose(rotation_log(R), rv, atol=1e-9)
    np.testing.assert_allclose(rotation_angle(R, np.eye(3)), angles, atol=1e-12)


def test_ik_reaches_random_reachable_targets():
    """IK hits FK targets of random in-limit configurations: < 1e-4 m and < 1e-3 rad, within the limits."""
    rng = np.random.default_rng(7)
    q_true = random_configurations(120, rng)
    p, R = iiwa14_flange(q_true)
    res = iiwa14_ik(p, R, rng=rng, restarts=8)
    assert res.q.shape == (120, 7) and res.success.all()
    p_ik, R_ik = iiwa14_flange(res.q)
    assert np.linalg.norm(p_ik - p, axis=-1).max() < 1e-4
    assert rotation_angle(R_ik, R).max() < 1e-3
    assert within_limits(res.q).all()


def test_ik_without_restarts_and_errors():
    """From the rest posture most targets converge without restarts; restarts need an explicit rng."""
    rng = np.random.default_rng(8)
    q_true = random_configurations(100, rng, fraction=0.6)
    p, R = iiwa14_flange(q_true)
    res = iiwa14_ik(p, R)
    assert res.success.mean() >= 0.9
    assert np.all(res.position_error[res.success] < 1e-6)
    with pytest.raises(ValueError, match="rng"):
        iiwa14_ik(p, R, restarts=2)
    with pytest.raises(ValueError, match="positions"):
        iiwa14_ik(p[:, :2], R)


def _wipe_line(n_steps=100):
    s = np.linspace(0.0, 1.0, n_steps)
    p = np.stack([np.full_like(s, 0.55), -0.3 + 0.6 * s, np.full_like(s, 0.25)], -1)  # 0.6 m along y
    R = np.broadcast_to(np.diag([-1.0, 1.0, -1.0]), (n_steps, 3, 3))  # flange pointing down
    return p, R


def test_ik_path_maps_smooth_line_to_smooth_joint_path():
    """A straight 0.6 m line (6 mm steps) maps to a joint path with steps < 0.03 rad and no kinks."""
    p, R = _wipe_line()
    start = iiwa14_ik(p[0], R[0])
    assert start.success
    res = iiwa14_ik_path(p, R, start.q)
    assert res.q.shape == (100, 7) and res.success.all()
    assert res.position_error.max() < 1e-4 and res.rotation_error.max() < 1e-3
    dq = np.diff(res.q, axis=0)
    assert np.abs(dq).max() < 0.03  # bounded joint step
    assert np.abs(np.diff(res.q, 2, axis=0)).max() < 2e-3  # bounded change of the step: no branch switches
    assert within_limits(res.q).all()


def test_ik_path_batch_equals_single_paths():
    """A batch of paths (3, n_steps, 3) gives the same joint paths as one path at a time."""
    p, R = _wipe_line(40)
    pb = np.stack([p, p + [0.05, 0.0, 0.0], p + [-0.05, 0.0, 0.05]])
    Rb = np.broadcast_to(R, (3,) + R.shape)
    q0 = iiwa14_ik(p[0], R[0]).q
    res = iiwa14_ik_path(pb, Rb, q0)
    assert res.q.shape == (3, 40, 7) and res.success.shape == (3, 40)
    for k in range(3):
        single = iiwa14_ik_path(pb[k], Rb[k], q0)
        np.testing.assert_allclose(res.q[k], single.q, atol=1e-9)


# --- MuJoCo -------------------------------------------------------------------------------------------------------


def _mujoco_model():
    mujoco = pytest.importorskip("mujoco", reason="pip install -e '.[mujoco]'")
    return mujoco, mujoco.MjModel.from_xml_path(str(MJCF_PATH))


def test_mujoco_flange_site_matches_fk():
    """mj_kinematics of mpadapt/models/iiwa14.xml puts the flange site where iiwa14_flange does (1e-9)."""
    mujoco, model = _mujoco_model()
    data = mujoco.MjData(model)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "flange")
    assert site >= 0 and model.nq == 7
    rng = np.random.default_rng(9)
    q = np.concatenate([random_configurations(200, rng), [np.zeros(7)], [JOINT_LIMITS], [-JOINT_LIMITS]])
    p_mj, R_mj = np.empty((len(q), 3)), np.empty((len(q), 3, 3))
    for k, qk in enumerate(q):
        data.qpos[:] = qk
        mujoco.mj_kinematics(model, data)
        p_mj[k] = data.site_xpos[site]
        R_mj[k] = data.site_xmat[site].reshape(3, 3)
    p, R = iiwa14_flange(q)
    assert np.abs(p_mj - p).max() < 1e-9
    assert np.abs(R_mj - R).max() < 1e-9


def test_mujoco_joint_origins_match_dh_frames():
    """Each link body's origin in MuJoCo is the DH frame origin of its joint (1e-9)."""
    mujoco, model = _mujoco_model()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(10)
    for qk in random_configurations(20, rng):
        data.qpos[:] = qk
        mujoco.mj_kinematics(model, data)
        pos, rot = iiwa14_frames(qk)
        for i in range(7):
            body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"link{i + 1}")
            np.testing.assert_allclose(data.xpos[body], pos[i], atol=1e-9)
            np.testing.assert_allclose(data.xmat[body].reshape(3, 3)[:, 2], rot[i, :, 2], atol=1e-9)  # joint axis


def test_mujoco_joint_ranges_equal_limits():
    """The XML's hinge ranges are exactly +-JOINT_LIMITS, joint by joint in order joint1..joint7."""
    mujoco, model = _mujoco_model()
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)]
    assert names == [f"joint{i}" for i in range(1, 8)]
    assert model.jnt_limited.all()
    np.testing.assert_allclose(model.jnt_range, np.stack([-JOINT_LIMITS, JOINT_LIMITS], axis=1), atol=1e-12)
    np.testing.assert_allclose(np.rad2deg(model.jnt_range[:, 1]), JOINT_LIMITS_DEG, atol=1e-9)


# --- an independent model: pybullet's kuka_iiwa/model.urdf -----------------------------------------------------
#
# pybullet_data ships a URDF of the LBR iiwa 14 R820 that we did not write (its joint origins add up to the data
# sheet's 0.36, 0.42 and 0.40 m, but it places its joint frames differently from our DH table).  Frame
# conventions, both models in one base frame (the URDF's lbr_iiwa_link_0 = our frame 0, same axes):
#
# - URDF joint j (lbr_iiwa_joint_j, j = 1..7, axis +z of its child link) turns about our DH axis z_{j-1} in the
#   same sense: the same q drives both models, no sign flips or offsets;
# - the URDF's link frames 2, 4, 6 (children of joints 2, 4, 6) sit at our DH origins p_1, p_3, p_5 (shoulder,
#   elbow, wrist); its link frames 1, 3, 5 lie on the axes of joints 1, 3, 5 (0.1575, 0.2045 and 0.1845 m past
#   the previous centre), where a DH table has no origin;
# - the URDF ends at lbr_iiwa_link_7 (the child of joint 7), 0.081 m past the wrist on the tool axis; our flange is
#   0.126 m past it, so link 7's frame is our flange frame moved 0.045 m back along the tool axis (column 2 of R),
#   with the same orientation (R_link7 = R_flange).  That is the frame where both models end and which is compared.
#
# pybullet computes in single precision (its quaternions have norms 1 +- 2e-7); the float64 URDF reader below
# (the URDF specification's joint transform, origin then rotation about the axis) shows that the residual is
# Bullet's rounding, not a difference of the models.

#: Distance [m] from the URDF's last frame (lbr_iiwa_link_7) to our flange, along the tool axis.
URDF_LINK7_TO_FLANGE = 0.045
#: Agreement required with the independent model: positions [m] and rotation angles [rad].
PEER_TOL = 1e-6


def _urdf_path():
    pybullet_data = pytest.importorskip("pybullet_data", reason="pip install '.[references]' (pybullet)")
    import os

    return os.path.join(pybullet_data.getDataPath(), "kuka_iiwa", "model.urdf")


def _rpy_matrix(rpy):
    """URDF ``rpy``: fixed-axis roll about x, then pitch about y, then yaw about z: ``Rz(y) Ry(p) Rx(r)``."""
    r, p, y = rpy
    return _rz(y) @ _ry(p) @ _rx(r)


def _axis_angle(axis, q):
    """Rotation matrices (n, 3, 3) by the angles ``q`` (n,) [rad] about the unit ``axis`` (Rodrigues)."""
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    q = np.asarray(q, dtype=float)[:, None, None]
    return np.eye(3) + np.sin(q) * K + (1 - np.cos(q)) * (K @ K)


def _urdf_chain(path):
    """The revolute chain of a URDF in joint order: ``(name, xyz, rpy, axis, lower, upper)`` per joint."""
    import xml.etree.ElementTree as ET

    joints = [j for j in ET.parse(path).getroot().iter("joint") if j.get("type") == "revolute"]
    out = []
    for j in joints:
        origin, axis, limit = j.find("origin"), j.find("axis"), j.find("limit")
        out.append((j.get("name"), np.array(origin.get("xyz").split(), float),
                    np.array(origin.get("rpy").split(), float), np.array(axis.get("xyz").split(), float),
                    float(limit.get("lower")), float(limit.get("upper"))))
    return out


def _urdf_link_frames(chain, q):
    """Float64 FK by the URDF specification: child = parent * Trans(xyz) Rot(rpy) * Rot(axis, q_j).

    ``q`` (n, n_joints); returns positions (n, n_joints, 3) and rotations (n, n_joints, 3, 3) of the child
    link of each joint.
    """
    n = q.shape[0]
    p, R = np.zeros((n, 3)), np.broadcast_to(np.eye(3), (n, 3, 3))
    ps, Rs = [], []
    for j, (_, xyz, rpy, axis, _, _) in enumerate(chain):
        p = p + R @ xyz
        R = R @ _rpy_matrix(rpy) @ _axis_angle(axis, q[:, j])
        ps.append(p)
        Rs.append(R)
    return np.stack(ps, axis=1), np.stack(Rs, axis=1)


def _angle_between(R1, R2):
    """Angle [rad] of ``R1^T R2`` by scipy (not our rotation_angle), shape (n,)."""
    Rotation = pytest.importorskip("scipy.spatial.transform").Rotation
    return Rotation.from_matrix(np.swapaxes(R1, -1, -2) @ R2).magnitude()


@pytest.fixture(scope="module")
def pybullet_fk():
    """FK of pybullet's kuka_iiwa/model.urdf computed by pybullet itself (DIRECT mode, no GUI), a function of q."""
    path = _urdf_path()
    pb = pytest.importorskip("pybullet", reason="pip install '.[references]' (pybullet)")
    client = pb.connect(pb.DIRECT)
    robot = pb.loadURDF(path, useFixedBase=True, physicsClientId=client)
    assert pb.getNumJoints(robot, physicsClientId=client) == 7

    def fk(q):
        q = np.atleast_2d(q)
        pos, quat = np.empty(q.shape[:1] + (7, 3)), np.empty(q.shape[:1] + (7, 4))
        for k, qk in enumerate(q):
            for j in range(7):
                pb.resetJointState(robot, j, float(qk[j]), physicsClientId=client)
            states = pb.getLinkStates(robot, list(range(7)), computeForwardKinematics=True, physicsClientId=client)
            pos[k] = [s[4] for s in states]  # the URDF link frame (s[0] would be the centre of mass)
            quat[k] = [s[5] for s in states]  # (x, y, z, w)
        from scipy.spatial.transform import Rotation

        return pos, Rotation.from_quat(quat.reshape(-1, 4)).as_matrix().reshape(q.shape[:1] + (7, 3, 3))

    fk.joint_names = [pb.getJointInfo(robot, j, physicsClientId=client)[1].decode() for j in range(7)]
    yield fk
    pb.disconnect(client)


def _peer_configurations():
    rng = np.random.default_rng(2026)
    return np.concatenate([random_configurations(1000, rng), [np.zeros(7), JOINT_LIMITS, -JOINT_LIMITS]])


def test_fk_agrees_with_pybullet_at_1000_configurations(pybullet_fk):
    """pybullet's FK of its own iiwa URDF, at 1,000 random in-limit configurations (and zero and both limits),
    puts lbr_iiwa_link_7 where our flange frame moved 0.045 m back along the tool axis is, to 1e-6 m, with the
    flange's orientation to 1e-6 rad (measured: 1.1e-7 m and 5.1e-7 rad, Bullet's single precision).  A wrong
    DH offset, twist sign or joint order moves the flange by centimetres."""
    q = _peer_configurations()
    pos, rot = pybullet_fk(q)
    p, R = iiwa14_flange(q)
    p_link7 = p - URDF_LINK7_TO_FLANGE * R[..., :, 2]
    assert np.linalg.norm(pos[:, 6] - p_link7, axis=-1).max() < PEER_TOL
    assert _angle_between(rot[:, 6], R).max() < PEER_TOL
    # the tool-point path and the float32 path name the same point (their own stated tolerance)
    np.testing.assert_allclose(iiwa14_tool_positions(q, (0.0, 0.0, -URDF_LINK7_TO_FLANGE)), pos[:, 6], atol=PEER_TOL)


def test_joint_axes_and_centres_agree_with_pybullet(pybullet_fk):
    """Every joint turns about the same world axis in both models (URDF link j's z = our z_{j-1}, same sign,
    1e-6), and the shoulder, elbow and wrist centres (URDF links 2, 4, 6) are our DH origins p_1, p_3, p_5
    (1e-6 m); the URDF's link frames 1, 3, 5 lie on our joint axes 1, 3, 5."""
    q = _peer_configurations()[:300]
    pos, rot = pybullet_fk(q)
    p_dh, R_dh = iiwa14_frames(q)
    assert pybullet_fk.joint_names == [f"lbr_iiwa_joint_{j}" for j in range(1, 8)]
    np.testing.assert_allclose(rot[:, :, :, 2], R_dh[:, :7, :, 2], atol=PEER_TOL)  # joint axes
    np.testing.assert_allclose(pos[:, [1, 3, 5]], p_dh[:, [1, 3, 5]], atol=PEER_TOL)  # centres
    for j in (0, 2, 4):  # distance of URDF link j+1's origin from our joint axis j+1 (through p_j along z_j)
        r = pos[:, j] - p_dh[:, j]
        off_axis = r - np.sum(r * R_dh[:, j, :, 2], axis=-1, keepdims=True) * R_dh[:, j, :, 2]
        assert np.linalg.norm(off_axis, axis=-1).max() < PEER_TOL


def test_fk_agrees_with_the_urdf_in_float64():
    """The same URDF read by its specification in float64 (no Bullet): link 7 is our flange moved back by
    0.045 m, to 1e-10 m and 1e-10 rad (measured 9.5e-12 m and 2.6e-11 rad: the URDF writes pi/2 with 12 digits), and its
    joint limits are our JOINT_LIMITS (to the URDF's 1e-11 rad digits)."""
    chain = _urdf_chain(_urdf_path())
    assert [c[0] for c in chain] == [f"lbr_iiwa_joint_{j}" for j in range(1, 8)]
    np.testing.assert_allclose([c[5] for c in chain], JOINT_LIMITS, atol=1e-10)
    np.testing.assert_allclose([c[4] for c in chain], -JOINT_LIMITS, atol=1e-10)
    q = _peer_configurations()
    pos, rot = _urdf_link_frames(chain, q)
    p, R = iiwa14_flange(q)
    assert np.linalg.norm(pos[:, 6] - (p - URDF_LINK7_TO_FLANGE * R[..., :, 2]), axis=-1).max() < 1e-10
    assert _angle_between(rot[:, 6], R).max() < 1e-10
