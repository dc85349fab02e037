"""The fast paths of hole-reaching evaluation against their references.

The planar kernel (buffered chunks, box candidates by bounding box, in-place dense ground test), the
shared-K end-state correction, the np.where combination of binarised activations and the 2-D products
of ``HoleReach.evaluate_weights`` are checked against straightforward formulas and the bench's
per-sample loop (``experiments/benchmarks/baselines.py``).  Float64 results must be identical to the
float64 segment tests; float32 ones may differ on a few steps that lie within rounding of a boundary.
"""

import numpy as np
import pytest

from mpadapt import tasks
from mpadapt.combination import EndStatePin
from mpadapt.experiments.benchmarks.baselines import loop_hole_reach_collisions
from mpadapt.tasks import planar

HX, HW, HD = 2.0, 0.6, 1.0  # the hole of the task (centre, width, depth)


@pytest.fixture(scope="module")
def task():
    return tasks.make("hole_reach", n_steps=200)


def _reference_collisions(phi, lengths, obstacle):
    """float64 per-link segment tests of absolute angles ``phi`` (n, n_dofs, T): (n, T) bool."""
    q = np.diff(phi, axis=1, prepend=0.0).transpose(0, 2, 1)  # relative joint angles, (n, T, n_dofs)
    pts = planar.forward_kinematics(q, lengths)
    return planar.segment_collisions(pts, HX, HW, HD, obstacle).any(-1)


def _arms(rng, n, n_steps, n_dofs=5):
    """Absolute link angles of smooth random arm motions (n, n_dofs, n_steps), many near the ground."""
    t = np.linspace(0.0, 1.0, n_steps)
    q0 = rng.uniform(-0.3, np.pi + 0.3, (n, 1, 1)) * np.eye(n_dofs)[0][None, :, None]
    q0 = q0 + rng.normal(0.0, 0.8, (n, n_dofs, 1)) * (np.arange(n_dofs) > 0)[None, :, None]
    dq = rng.normal(0.0, 1.5, (n, n_dofs, 1))
    return np.cumsum(q0 + dq * t[None, None, :], axis=1)


# ------------------------------------------------------------ planar kernel
@pytest.mark.parametrize("obstacle, lengths", [
    ((2.5, 3.0, 3.5, 4.0), (1.0,) * 5),  # the task's box: only links 3 and 4 can reach it
    ((0.3, 0.2, 0.9, 0.8), (1.0,) * 5),  # near the base: every link is tested, the base's sides too
    (None, (1.0,) * 5),
    ((1.0, 1.0, 2.0, 2.0), (0.7, 1.3, 0.9, 1.1, 0.5)),  # link lengths != 1 (the scaled link vectors)
])
def test_kernel_float64_equals_segment_tests_and_float32_within_rounding(obstacle, lengths):
    rng = np.random.default_rng(11)
    phi = _arms(rng, 203, 47)  # 203 = 3 chunks of 64 and one of 11
    ref = _reference_collisions(phi, np.asarray(lengths), obstacle)
    assert 0.05 < ref.mean() < 0.95
    hot64 = planar.step_collisions(phi, lengths, HX, HW, HD, obstacle, chunk=64)
    np.testing.assert_array_equal(hot64, ref)
    hot32 = planar.step_collisions(phi.astype(np.float32), lengths, HX, HW, HD, obstacle, chunk=64)
    assert np.sum(hot32 != ref) <= 3  # of 9541 steps: float32 rounding on boundaries only


def test_kernel_from_weights_equals_kernel_from_angles(task):
    rng = np.random.default_rng(3)
    w = task.init_policy_w().sample(150, rng)
    cum = np.cumsum(w.reshape(150, 5, task.n_basis), axis=1)
    phi = cum @ task.basis.phi.T  # (n, 5, T)
    args = (task.link_lengths, task.hole_x, task.hole_width, task.hole_depth, task.obstacle)
    fused = planar.step_collisions_from_weights(cum, task.basis.phi.T, *args, chunk=41)
    np.testing.assert_array_equal(fused, planar.step_collisions(phi, *args, chunk=41))
    np.testing.assert_array_equal(fused, task.step_collisions(task.joint_trajectories(w)))


def test_one_scene_gives_the_same_answers_for_growing_and_shrinking_chunks():
    """The workspace of a _Scene is reused (and regrown) across chunks of any size."""
    rng = np.random.default_rng(5)
    phi = _arms(rng, 90, 30).astype(np.float32)
    obstacle = (0.3, 0.2, 0.9, 0.8)
    scene = planar._Scene(np.dtype(np.float32), np.ones(5), HX, HW, HD, obstacle)
    expected = planar.step_collisions(phi, np.ones(5), HX, HW, HD, obstacle)
    out = np.zeros((90, 30), bool)
    for lo, hi in ((0, 10), (10, 60), (60, 61), (61, 90)):  # small, larger (regrow), 1, smaller again
        ph = scene.angles((5, hi - lo, 30))
        ph[...] = phi[lo:hi].transpose(1, 0, 2)
        scene.chunk(ph, out[lo:hi])
    np.testing.assert_array_equal(out, expected)
    assert 0.05 < expected.mean() < 0.95


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_box_candidates_keep_every_touching_segment(dtype):
    """One link from the base: touching an edge or a corner of the closed box collides, 1 mm off does not."""
    box = (0.5, 0.5, 1.5, 1.5)
    # unit link from (0, 0) to (cos a, sin a): passes through the corner (0.5, 0.5) at 45 degrees, exactly
    # reaches the left edge x = 0.5 for a = acos(0.5), passes below the box at 25 degrees (tip y = 0.42)
    a = np.array([np.pi / 4, np.arccos(0.5), np.radians(25.0), np.pi / 2])
    lengths = np.array([1.0])
    hit = planar.step_collisions(a.reshape(1, 1, -1).astype(dtype), lengths, 20.0, 0.5, 1.0, obstacle=box)
    ref = planar.segment_collisions(planar.forward_kinematics(a[:, None], lengths), 20.0, 0.5, 1.0, box).any(-1)
    np.testing.assert_array_equal(ref, [True, True, False, False])
    np.testing.assert_array_equal(hit[0], ref)
    # two links along +x (exact in any dtype) ending 1 mm left of a box, or on its left edge
    phi = np.zeros((1, 2, 2))
    for l2, expected in ((0.499, False), (0.5, True)):
        hit = planar.step_collisions(phi.astype(dtype), [1.0, l2], 20.0, 0.5, 1.0, obstacle=(1.5, -0.5, 2.5, 0.5))
        np.testing.assert_array_equal(hit, [[expected, expected]])


def test_dense_ground_test_with_and_without_crossings():
    """Chunks where most tips are below ground, with crossings of the opening and of the solid, and none."""
    n, t = 40, 9
    phi = np.full((n, 2, t), np.pi / 2)
    phi[:, 1] = -np.pi / 2  # up 1, then straight down: tip at (0, 0) on the ground line, free
    hit = planar.step_collisions(phi, [1.0, 1.5], HX, HW, HD, chunk=16)
    assert hit.all()  # the second link goes 0.5 m into the solid (x = 0, no hole there)
    hit = planar.step_collisions(phi, [1.0, 1.0], HX, HW, HD, chunk=16)
    assert not hit.any()  # ends on the ground: touching y = 0 is free
    # over the hole: first link to (2, 1) exactly, then down by 1.5 into the hole (free) or 2.5 (its bottom)
    phi = np.empty((n, 2, t))
    phi[:, 0] = np.arctan2(1.0, 2.0)
    phi[:, 1] = -np.pi / 2
    lengths = np.array([np.hypot(2.0, 1.0), 1.5])
    ref = _reference_collisions(phi, lengths, None)
    np.testing.assert_array_equal(planar.step_collisions(phi, lengths, HX, HW, HD, chunk=16), ref)
    assert not ref.any()
    lengths[1] = 2.5
    np.testing.assert_array_equal(planar.step_collisions(phi, lengths, HX, HW, HD, chunk=16), True)


# ------------------------------------------------------ combination, pins
def test_end_state_pin_shared_path_equals_per_joint_correction(task):
    pin = task.end_state_pin
    assert pin._shared_kt is not None  # nothing frozen: one K for every joint
    rng = np.random.default_rng(7)
    w_plus, w_d = rng.normal(size=(33, 50)), rng.normal(size=(33, 50))
    diff = (w_d - w_plus).reshape(33, 5, task.n_basis)
    expected = w_plus + np.einsum("jab,njb->nja", pin.corrections, diff).reshape(33, 50)
    np.testing.assert_allclose(pin.apply(w_plus, w_d), expected, rtol=0, atol=1e-13)
    np.testing.assert_allclose(pin.apply(w_plus, w_d[0]), pin.apply(w_plus, np.broadcast_to(w_d[0], (33, 50))),
                               rtol=0, atol=0)
    # with joint 4 frozen, the per-joint path: joints 0-3 get the same correction, joint 4 none
    frozen = np.zeros(50, bool)
    frozen[40:] = True
    pin4 = EndStatePin(task.basis, 5, frozen=frozen)
    assert pin4._shared_kt is None
    out4 = pin4.apply(w_plus, w_d)
    np.testing.assert_allclose(out4[:, :40], expected[:, :40], rtol=0, atol=1e-13)
    np.testing.assert_array_equal(out4[:, 40:], w_plus[:, 40:])


def test_binarised_combination_equals_eq_2_10(task):
    rng = np.random.default_rng(8)
    w = task.init_policy_w().sample(64, rng)
    a = task.init_policy_a().sample(64, rng)
    act = task.activation_matrix(a)
    assert set(np.unique(act)) == {0.0, 1.0}
    w_d = task.demo_replay.sample(64, np.random.default_rng(9))
    expected = task.end_state_pin.apply(act * w + (1.0 - act) * w_d, w_d)  # eq. 2.10, then the pin
    np.testing.assert_array_equal(task.combined_weights(w, a, np.random.default_rng(9)), expected)
    mean_expected = task.end_state_pin.apply(act * w + (1.0 - act) * task.demo_replay.mean, task.demo_replay.mean)
    np.testing.assert_array_equal(task.combined_weights(w, a), mean_expected)
    # not binarised (the broken joint): the formula itself
    broken = tasks.make("hole_reach_broken_joint")
    a = broken.init_policy_a().sample(64, rng)
    act = broken.activation_matrix(a)
    assert not set(np.unique(act)) <= {0.0, 1.0}
    w = broken.init_policy_w().sample(64, rng)
    w_d = broken.demo_replay.sample(64, np.random.default_rng(9))
    np.testing.assert_array_equal(broken.combined_weights(w, a, np.random.default_rng(9)),
                                  broken.end_state_pin.apply(act * w + (1.0 - act) * w_d, w_d))


# ------------------------------------------------------------- the task
def test_evaluate_weights_terms_equal_straightforward_formulas(task):
    rng = np.random.default_rng(4)
    w = task.init_policy_w().sample(80, rng)
    out = task.evaluate_weights(w)
    wj = w.reshape(80, 5, task.n_basis)
    cum = np.cumsum(wj, axis=1)
    hits = planar.step_collisions_from_weights(cum.astype(np.float32), task._phi32, task._lengths32, task.hole_x,
                                               task.hole_width, task.hole_depth, task.obstacle)
    np.testing.assert_array_equal(out["collision_fraction"], hits.mean(axis=1))
    np.testing.assert_array_equal(out["collision"], hits.any(axis=1))
    # a sum of 50 products: its last bit depends on the BLAS kernel and the CPU's SIMD width, so not bit-exact
    np.testing.assert_allclose(out["acc_cost"], np.sum((wj @ task._gram) * wj, axis=(1, 2)), rtol=1e-13)
    end = cum @ task.basis.phi[-1]
    tip = np.stack((np.cos(end) @ task.link_lengths, np.sin(end) @ task.link_lengths), axis=1)
    np.testing.assert_allclose(out["goal_distance"], np.hypot(*(tip - task.goal).T), rtol=1e-13, atol=1e-14)
    q0 = wj @ task.basis.phi[0]
    np.testing.assert_allclose(out["start_deviation"], np.abs(q0 - task.start_mean).max(axis=1), rtol=1e-13,
                               atol=1e-15)
    assert 0.2 < out["collision"].mean() < 1.0


def test_evaluate_equals_the_bench_loop_baseline(task):
    """task.evaluate (float32 kernel) against the per-sample, per-step float64 loop of the bench."""
    rng = np.random.default_rng(0)
    w = task.init_policy_w().sample(24, rng)
    a = task.init_policy_a().sample(24, rng)
    out = task.evaluate(w, a, np.random.default_rng(1))
    wp = task.combined_weights(w, a, np.random.default_rng(1))  # the same pi_d samples
    loop = loop_hole_reach_collisions(task, wp)
    np.testing.assert_array_equal(out["collision"], loop.any(axis=1))
    np.testing.assert_allclose(out["collision_fraction"], loop.mean(axis=1), rtol=0, atol=1.0 / 200 + 1e-12)
    assert np.sum(np.abs(out["collision_fraction"] - loop.mean(axis=1))) * 200 <= 2  # steps that differ
    assert 0.0 < loop.mean() < 0.5


def test_evaluate_is_reproducible_for_a_seed(task):
    rng = np.random.default_rng(0)
    w = task.init_policy_w().sample(300, rng)
    a = task.init_policy_a().sample(300, rng)
    one = task.evaluate(w, a, np.random.default_rng(1))
    two = task.evaluate(w, a, np.random.default_rng(1))
    other = task.evaluate(w, a, np.random.default_rng(2))
    for key in one:
        np.testing.assert_array_equal(one[key], two[key])
    assert not np.array_equal(one["reward"], other["reward"])


@pytest.mark.parametrize("n_steps", [200, 60, 13])
def test_row_counts_equal_bool_sums(n_steps):
    from mpadapt.tasks.hole_reach import _row_counts

    hits = np.random.default_rng(n_steps).random((37, n_steps)) < 0.3
    np.testing.assert_array_equal(_row_counts(hits), hits.sum(axis=1))
    np.testing.assert_array_equal(_row_counts(np.asfortranarray(hits)), hits.sum(axis=1))
    task = tasks.make("hole_reach", n_steps=n_steps) if n_steps >= 10 else None
    if task is not None:  # the task's fractions and flags from them
        w = task.init_policy_w().sample(40, np.random.default_rng(1))
        out = task.evaluate_weights(w)
        ref = task.step_collisions(task.joint_trajectories(w))
        np.testing.assert_allclose(out["collision_fraction"], ref.mean(axis=1), rtol=0, atol=1.0 / n_steps + 1e-12)
        np.testing.assert_array_equal(out["collision"], out["collision_fraction"] > 0)
