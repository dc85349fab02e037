"""The hole-reaching task (thesis 4.1): demonstrations, pi_d, obstacle, reward terms, broken joint."""

import inspect
from pathlib import Path

import numpy as np
import pytest

from mpadapt import fit_weights, tasks
from mpadapt.primitives import acceleration_gram, project_onto_basis
from mpadapt.tasks import hole_reach as hr
from mpadapt.tasks import hole_reach_demos as hrd
from mpadapt.tasks import planar

CONF = Path(__file__).resolve().parents[2] / "conf" / "task"


@pytest.fixture(scope="module")
def task():
    return tasks.make("hole_reach", n_steps=200)


@pytest.fixture(scope="module")
def free_task():
    return tasks.make("hole_reach", obstacle=None)


@pytest.fixture(scope="module")
def broken():
    return tasks.make("hole_reach_broken_joint")


# ------------------------------------------------------------ construction
def test_registry_and_dimensions(task):
    assert isinstance(task, hr.HoleReach) and task.name == "hole_reach"
    assert (task.dim_w, task.dim_a, task.n_dofs, task.basis.n_basis) == (50, 10, 5, 10)
    assert task.has_collisions and task.forced_zero is None
    assert task.obstacle == hr.DEFAULT_OBSTACLE
    assert task.demo_policy.dim == 50
    np.testing.assert_array_equal(task.goal, [2.0, -1.0])


def test_demos_are_built_once_and_depend_on_the_seed(task):
    again = tasks.make("hole_reach")
    assert again.demos is task.demos  # cached by arguments
    other = tasks.make("hole_reach", demo_seed=1)
    assert not np.allclose(other.demos, task.demos)
    assert not task.demos.flags.writeable


def test_fk_and_joint_trajectories_shapes(task):
    w = task.demo_policy.sample(3, np.random.default_rng(0))
    q = task.joint_trajectories(w)
    assert q.shape == (3, 200, 5)
    pts = task.forward_kinematics(q)
    assert pts.shape == (3, 200, 6, 2)
    np.testing.assert_allclose(task.forward_kinematics(hrd.UPRIGHT)[-1], [0.0, 5.0], atol=1e-12)


# ----------------------------------------------------------- demonstrations
def test_demonstrations_look_like_the_thesis(free_task):
    d = free_task.demos
    assert d.shape == (10, 200, 5)
    assert not free_task.step_collisions(d).any()  # collision free without the obstacle
    tip_end = free_task.forward_kinematics(d[:, -1])[:, -1]
    dist = np.hypot(*(tip_end - free_task.goal).T)
    assert np.all(dist < 0.05)  # at the bottom of the hole within 5 cm
    np.testing.assert_allclose(dist, 0.03, atol=1e-6)  # exactly demo_clearance above it
    start_dev = np.abs(d[:, 0] - hrd.UPRIGHT)
    assert start_dev.max() < 0.15 and start_dev.std() > 0.005  # roughly upright, with variation
    assert np.ptp(d[:, 100, 0]) > 0.2  # demonstrations differ in the middle (posture)


def test_demonstrations_are_smooth_primitives_that_rest_at_both_ends(free_task):
    d, basis = free_task.demos, free_task.basis
    w = fit_weights(basis, d, ridge=1e-12)
    np.testing.assert_allclose(basis.trajectories(w, 5), d, atol=1e-6)  # in the span of the primitive
    vel = basis.trajectories(w, 5, derivative=1)
    acc = basis.trajectories(w, 5, derivative=2)
    np.testing.assert_allclose(vel[:, [0, -1]], 0.0, atol=1e-5)  # starts and ends at rest (rad/s)
    assert np.abs(vel).max() < 8.0
    assert np.abs(acc).max() < 60.0  # no jumps: rad/s^2 over a 1 s movement


def test_raw_keyframe_demos_are_close_to_the_projected_ones(free_task):
    assert np.abs(free_task.raw_demos - free_task.demos).max() < 0.15
    assert not free_task.step_collisions(free_task.raw_demos).any()


def test_insertion_pose_puts_the_tip_where_asked():
    q = hrd.insertion_pose(2.0, np.array([0.2, -0.5, -0.97]), 0.0, 0.5, np.ones(5))
    pts = planar.forward_kinematics(q, np.ones(5))
    np.testing.assert_allclose(pts[:, -1], [[2.0, 0.2], [2.0, -0.5], [2.0, -0.97]], atol=1e-12)
    np.testing.assert_allclose(pts[:, -2, 0], 2.0, atol=1e-12)  # last two links vertical
    np.testing.assert_allclose(pts[:, -3, 0], 2.0, atol=1e-12)
    assert not planar.segment_collisions(pts, 2.0, 0.6, 1.0).any()  # straight down in the hole = free
    with pytest.raises(ValueError, match="out of reach"):
        hrd.insertion_pose(4.0, 0.0, 0.0, 0.5, np.ones(5))


# ------------------------------------------------------------------- pi_d
def test_replayed_demonstrations_succeed_without_the_obstacle(free_task):
    """Samples of the demonstrations' own Gaussian (the replay) reach the hole bottom without collisions."""
    w = free_task.demo_replay.sample(500, np.random.default_rng(0))
    out = free_task.evaluate_weights(w)
    assert 1.0 - out["collision"].mean() >= 0.95
    assert np.median(out["goal_distance"]) < 0.05
    assert out["success"].mean() >= 0.95
    np.testing.assert_array_equal(out["success"], ~out["collision"] & (out["goal_distance"] <= 0.05))


def test_pi_d_is_the_shrinkage_prior_of_the_replay(task):
    """pi_d (the KL target) and the replay share mean and per-weight variances; pi_d shrinks the correlations."""
    from mpadapt.primitives import fit_weights, shrinkage_intensity
    pd, rp = task.demo_policy, task.demo_replay
    np.testing.assert_array_equal(pd.mean, rp.mean)
    np.testing.assert_allclose(np.diag(pd.cov), np.diag(rp.cov), rtol=1e-9)
    rho = shrinkage_intensity(fit_weights(task.basis, task.demos, task.ridge))
    assert 0.3 < rho < 0.6  # measured 0.450 for demo_seed 0
    off = ~np.eye(task.dim_w, dtype=bool)
    np.testing.assert_allclose(pd.cov[off], (1 - rho) * (rp.cov[off]), atol=1e-12)
    assert np.linalg.matrix_rank(rp.cov - 1e-6 * np.eye(task.dim_w), tol=1e-5) == task.n_demos - 1


def test_kl_of_the_initial_policy_is_the_widening_not_the_regulariser(task):
    """KL(init || pi_d) is tens of nats (30 widened variances: about 24 of it), not 1.2e4 as with a 1e-6 ridge."""
    kl = task.init_policy_w().kl(task.demo_policy)
    assert 20 < kl < 60
    ridge = hr.HoleReach(prior="ridge")
    assert ridge.init_policy_w().kl(ridge.demo_policy) > 1e4


def test_obstacle_blocks_pi_d(task):
    w = task.demo_replay.sample(500, np.random.default_rng(0))
    out = task.evaluate_weights(w)
    assert 1.0 - out["collision"].mean() <= 0.01
    assert task.describe()["demo_collision_free"] == 0.0  # every demonstration hits it
    assert np.all(out["collision_fraction"][out["collision"]] > 0)


def test_obstacle_leaves_the_start_and_end_poses_free(task):
    assert not task.step_collisions(task.demos[:, [0, -1]]).any()


def test_a_collision_free_way_past_the_obstacle_exists(task):
    """Fold the distal joints before lowering the arm: same start and goal, tip passes left of the box."""
    params = dict(s_pre=0.58, s_swing=0.5, h_pre=0.16, alpha_pre=35.0, alpha_end=4.0, u_pre=0.5, u_end=0.5,
                  rho_proximal=0.0, rho_distal=0.8)
    q, t_pre = hrd.demo_trajectory(hrd.UPRIGHT, params, task.n_steps, task.link_lengths, task.hole_x,
                                  task.hole_depth, task.demo_clearance)
    assert not task.step_collisions(q).any()
    # ... and it is a primitive: weights whose rollout is collision free and reaches the goal
    w = project_onto_basis(task.basis, q[None], np.array([t_pre - 0.05]))
    out = task.evaluate_weights(w)
    assert not out["collision"][0]
    assert out["goal_distance"][0] < 0.05 and out["start_deviation"][0] < 0.1
    # the same path with the default (demonstrated) swing hits the box
    params.update(rho_proximal=0.4, rho_distal=0.55)
    q2, _ = hrd.demo_trajectory(hrd.UPRIGHT, params, task.n_steps, task.link_lengths, task.hole_x,
                               task.hole_depth, task.demo_clearance)
    assert task.step_collisions(q2).any()


# ------------------------------------------------------------------ reward
def _reward_task():
    return tasks.make("hole_reach", obstacle=None, collision_penalty=1.0, collision_step_cost=4.0,
                      acc_weight=1e-3, goal_weight=2.0)


def test_reward_of_the_arm_lying_on_the_ground():
    t = _reward_task()
    out = t.evaluate_weights(np.zeros((1, 50)))  # all joints 0: straight along y = 0, over the hole
    assert not out["collision"][0] and out["collision_fraction"][0] == 0.0
    assert out["acc_cost"][0] == 0.0
    np.testing.assert_allclose(out["goal_distance"], np.sqrt(10.0), rtol=1e-12)  # (5, 0) to (2, -1)
    np.testing.assert_allclose(out["reward"], -2.0 * 10.0, rtol=1e-12)
    np.testing.assert_allclose(out["start_deviation"], np.abs(t.start_mean).max(), rtol=1e-12)


def test_reward_terms_of_a_straight_arm_that_dips_into_the_ground():
    t = _reward_task()
    w = np.zeros((2, 50))
    w[0, :10] = np.linspace(1.0, -1.0, 10)  # first joint sweeps from above to below the ground
    w[1, :10] = 0.3  # stays above
    out = t.evaluate_weights(w)
    q1 = t.basis.phi @ w[:, :10].T  # (T, 2); the other joints are 0: a straight arm at angle q1
    frac = np.mean(q1 < 0, axis=0)  # below the ground (x <= 1, far from the hole) exactly when q1 < 0
    np.testing.assert_allclose(out["collision_fraction"], frac)
    assert 0.3 < frac[0] < 0.7 and frac[1] == 0.0
    np.testing.assert_array_equal(out["collision"], [True, False])
    acc = np.mean((t.basis.ddphi @ w[:, :10].T) ** 2, axis=0)
    np.testing.assert_allclose(out["acc_cost"], acc, rtol=1e-10)
    tip = 5.0 * np.stack((np.cos(q1[-1]), np.sin(q1[-1])), axis=1)
    dist = np.hypot(tip[:, 0] - 2.0, tip[:, 1] + 1.0)
    np.testing.assert_allclose(out["goal_distance"], dist, rtol=1e-10)
    q0 = np.zeros((2, 5))
    q0[:, 0] = q1[0]
    np.testing.assert_allclose(out["start_deviation"], np.abs(q0 - t.start_mean).max(axis=1), rtol=1e-12)
    expected = -(1.0 * np.array([1.0, 0.0]) + 4.0 * frac + 1e-3 * acc + 2.0 * dist ** 2)
    np.testing.assert_allclose(out["reward"], expected, rtol=1e-10)


def test_acc_cost_is_the_mean_squared_acceleration(task):
    w = task.demo_policy.sample(20, np.random.default_rng(3))
    qdd = task.joint_trajectories(w, derivative=2)
    np.testing.assert_allclose(task.evaluate_weights(w)["acc_cost"], np.mean(np.sum(qdd ** 2, -1), -1), rtol=1e-10)


def test_reward_scale_of_pi_d(task):
    out = task.evaluate_weights(task.demo_replay.sample(500, np.random.default_rng(1)))
    # with the obstacle: about -1 (any collision) - 4 x 3 % of the steps - 1e-4 x ~900 (acceleration)
    assert -1.5 < np.median(out["reward"]) < -1.1
    assert 300 < np.median(out["acc_cost"]) < 3000


def test_evaluate_matches_float64_reference(task):
    w = task.demo_policy.sample(64, np.random.default_rng(4))
    w[:32] = task.init_policy_w().sample(32, np.random.default_rng(5))
    out = task.evaluate_weights(w)
    ref = task.step_collisions(task.joint_trajectories(w))  # float64, per link, exact
    assert np.sum(out["collision"] != ref.any(1)) == 0
    np.testing.assert_allclose(out["collision_fraction"], ref.mean(1), atol=1.0 / 200 + 1e-12)


# --------------------------------------------------- policies, activations
def test_init_policy_scales_the_middle_variances(task):
    init = task.init_policy_w()
    np.testing.assert_array_equal(init.mean, task.demo_policy.mean)
    ratio = (np.diag(init.cov) / np.diag(task.demo_policy.cov)).reshape(5, 10)
    expected = np.ones(10)
    expected[2:8] = 4.0
    np.testing.assert_allclose(ratio, np.broadcast_to(expected, (5, 10)), rtol=1e-12)

    def corr(c):
        s = np.sqrt(np.diag(c))
        return c / np.outer(s, s)

    np.testing.assert_allclose(corr(init.cov), corr(task.demo_policy.cov), atol=1e-12)


def test_activation_map_and_combination(task):
    assert task.activation.kind == "per_basis" and task.activation.binarize and task.activation.pin_ends
    w = task.demo_policy.sample(4, np.random.default_rng(6)) + 0.1
    a = np.ones((4, 10))
    act = task.activation_matrix(a).reshape(4, 5, 10)
    np.testing.assert_array_equal(act[:, :, 1:-1], 1.0)  # active in the middle
    np.testing.assert_array_equal(act[:, :, [0, -1]], 0.0)  # pinned ends (thesis 4.1.1)
    diag = (act * w.reshape(4, 5, 10) + (1 - act) * task.demo_policy.mean.reshape(5, 10)).reshape(4, 50)  # eq. 2.10
    comb = task.combined_weights(w, a).reshape(4, 5, 10)
    # plus the end-state correction: the start and end positions of the pi_d mean, exactly
    np.testing.assert_allclose(comb.reshape(4, 50), task.end_state_pin.apply(diag, task.demo_policy.mean), atol=1e-12)
    ends = task.basis.phi[[0, -1]].T
    np.testing.assert_allclose(comb @ ends, np.broadcast_to(task.demo_policy.mean.reshape(5, 10) @ ends, (4, 5, 2)),
                               atol=1e-9)
    out = task.evaluate(w, a)
    np.testing.assert_array_equal(out["reward"], task.evaluate_weights(comb.reshape(4, 50))["reward"])
    assert tasks.make("hole_reach", use_activation=False).activation is None


# ------------------------------------------------------------ broken joint
def test_broken_joint_keeps_the_intact_demo_policy(broken, task):
    assert broken.name == "hole_reach_broken_joint" and broken.obstacle is None and broken.goal_weight > 0
    np.testing.assert_array_equal(broken.demo_policy.mean, task.demo_policy.mean)
    np.testing.assert_array_equal(broken.demo_policy.cov, task.demo_policy.cov)
    mask = np.zeros((5, 10), bool)
    mask[4] = True
    np.testing.assert_array_equal(broken.forced_zero, mask.reshape(-1))


def test_broken_joint_weights_are_zero_in_init_samples_and_combination(broken):
    rng = np.random.default_rng(7)
    init = broken.init_policy_w()
    w = init.sample(200, rng)
    assert np.all(w[:, broken.forced_zero] == 0.0)
    assert np.all(w[:, ~broken.forced_zero].std(0) > 0)
    a = broken.init_policy_a().sample(200, rng)
    comb = broken.combined_weights(w, a, rng)  # with fresh samples of pi_d, whose joint 5 is not zero
    assert np.all(comb[:, broken.forced_zero] == 0.0)
    out = broken.evaluate(w, a, rng)
    assert out["reward"].shape == (200,) and np.all(np.isfinite(out["reward"]))


def test_broken_joint_does_not_move_whatever_the_weights(broken):
    w = broken.demo_policy.sample(50, np.random.default_rng(8))
    assert np.abs(w[:, broken.forced_zero]).max() > 0.01
    zeroed = w.copy()
    zeroed[:, broken.forced_zero] = 0.0
    a, b = broken.evaluate_weights(w), broken.evaluate_weights(zeroed)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    assert np.all(broken.joint_trajectories(w)[..., 4] == 0.0)
    # the demonstrated motion no longer reaches the bottom of the hole with the last joint stuck
    assert np.median(a["goal_distance"]) > 0.05


# ------------------------------------------------------------------ config
@pytest.mark.parametrize("fname, cls", [("hole_reach.yaml", hr.HoleReach),
                                        ("hole_reach_broken_joint.yaml", hr.HoleReachBrokenJoint)])
def test_config_keys_map_to_constructor_arguments(fname, cls):
    omegaconf = pytest.importorskip("omegaconf")
    cfg = omegaconf.OmegaConf.to_container(omegaconf.OmegaConf.load(CONF / fname))
    name = cfg.pop("name")
    params = set(inspect.signature(hr.HoleReach).parameters) - {"name"}
    params |= set(inspect.signature(cls).parameters) - {"kwargs", "name"}
    assert set(cfg) == params
    t = tasks.make(name, **cfg)
    default = cls()
    assert type(t) is cls and t.describe() == default.describe()
    assert t.demos is default.demos


# ----------------------------------------------------------------- errors
@pytest.mark.parametrize("kwargs, match", [
    ({"hole_width": 0.8}, r"hole_width=0\.8 .*\[0\.3, 0\.6\]"),
    ({"hole_depth": 0.1}, r"hole_depth"),
    ({"obstacle": [1.0, 2.0, 3.0]}, r"obstacle=.*4"),
    ({"obstacle": [3.0, 0.0, 2.0, 1.0]}, r"obstacle=.*x_min < x_max"),
    ({"obstacle": "box"}, r"obstacle"),
    ({"n_steps": 5}, r"n_steps=5"),
    ({"n_basis": 2.5}, r"n_basis=2\.5 must be an integer"),
    ({"link_lengths": [1, 1, 1]}, r"link_lengths=.*5 positive"),
    ({"link_lengths": [1, 1, 1, 1, -1]}, r"link_lengths"),
    ({"activation_kind": "per_joint"}, r"activation_kind='per_joint'.*per_basis"),
    ({"init_scale": 0.5}, r"init_scale=0\.5"),
    ({"init_scale_basis": [2, 12]}, r"init_scale_basis=.*\[0, 9\]"),
    ({"cov_reg": 0.0}, r"cov_reg"),
    ({"prior": "wishart"}, r"task\.prior='wishart' is unknown; allowed: shrinkage, floor, ridge"),
    ({"prior_strength": -0.1}, r"task\.prior_strength=-0\.1 must be a finite number"),
    ({"prior_strength": 2.0}, r"task\.prior_strength=2\.0 must be a number in \[0, 1\]"),
    ({"goal_tolerance": 0.0}, r"task\.goal_tolerance=0\.0"),
    ({"acc_weight": -1.0}, r"acc_weight=-1\.0"),
    ({"demo_clearance": 0.2}, r"demo_clearance"),
    ({"name": "toy_gamma"}, r"task\.name='toy_gamma'"),
    ({"link_lengths": [0.3, 0.3, 0.3, 1, 1]}, r"demonstrations cannot be built"),
])
def test_bad_input_raises_clear_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        hr.HoleReach(**kwargs)


def test_bad_broken_joint():
    with pytest.raises(ValueError, match=r"broken_joint=5 .*\[0, 4\]"):
        tasks.make("hole_reach_broken_joint", broken_joint=5)


# ------------------------------------------------------------- module layout
def test_demo_names_are_reexported_from_hole_reach():
    import mpadapt.primitives as prim

    for name in ("DEMO_VARIATION", "UPRIGHT", "INSERTION_WEIGHT", "insertion_pose", "keyframe_trajectory",
                 "demo_trajectory", "sample_demo_params", "synthesize_demos"):
        assert getattr(hr, name) is getattr(hrd, name)
    assert hr.project_onto_basis is prim.project_onto_basis is project_onto_basis
    assert hr.acceleration_gram is prim.acceleration_gram is acceleration_gram


def test_acceleration_gram_is_the_mean_squared_acceleration():
    task = tasks.make("hole_reach")
    w = task.demo_policy.sample(3, np.random.default_rng(0))
    qdd = task.joint_trajectories(w, derivative=2)  # (3, n_steps, 5)
    g = acceleration_gram(task.basis)
    wj = w.reshape(3, 5, task.n_basis)
    np.testing.assert_allclose(np.sum((wj @ g) * wj, axis=(1, 2)), np.mean(np.sum(qdd ** 2, -1), -1), rtol=1e-10)
    np.testing.assert_allclose(task.evaluate_weights(w)["acc_cost"], np.mean(np.sum(qdd ** 2, -1), -1), rtol=1e-10)
