"""The localisation measures (mpadapt.localisation): the region that needs adapting, activation shares, match."""

import numpy as np
import pytest

from mpadapt import Gaussian, tasks
from mpadapt.localisation import (
    activation_shares,
    adaptation_region,
    basis_width,
    evaluation_columns,
    localisation,
    match_share,
    region_from_failing,
)
from mpadapt.primitives import RBFBasis


@pytest.fixture(scope="module")
def hole():
    return tasks.make("hole_reach")


@pytest.fixture(scope="module")
def broken():
    return tasks.make("hole_reach_broken_joint")


def test_region_is_the_failing_steps_widened_by_one_basis_width():
    """One failing step at phase 0.5 on 11 centres 0.1 apart: the region is |t - 0.5| <= 0.1, the basis functions
    inside are those centred at 0.4, 0.5, 0.6."""
    basis = RBFBasis(11, 101, centers=np.linspace(0, 1, 11))
    failing = np.zeros(101, bool)
    failing[50] = True
    region = region_from_failing(basis, failing)
    assert basis_width(basis) == pytest.approx(0.1)
    np.testing.assert_array_equal(np.flatnonzero(region.steps), np.arange(40, 61))
    np.testing.assert_array_equal(np.flatnonzero(region.basis), [4, 5, 6])
    empty = region_from_failing(basis, np.zeros(101, bool))
    assert not empty.steps.any() and not empty.basis.any()


def test_hole_reaching_region_is_where_pi_d_hits_the_obstacle(hole):
    """pi_d's replayed samples hit the box between phases 0.31 and 0.43 (and reach the hole), so the region is
    about [0.18, 0.56]: basis functions 2-4 of 10."""
    region = adaptation_region(hole)
    t = hole.basis.t
    assert t[region.failing].min() == pytest.approx(0.307, abs=0.01)
    assert t[region.failing].max() == pytest.approx(0.432, abs=0.01)
    np.testing.assert_array_equal(np.flatnonzero(region.basis), [2, 3, 4])
    assert region.steps.mean() == pytest.approx(0.36, abs=0.02)
    assert not region.failing[-1]  # pi_d's samples end in the hole


def test_broken_joint_region_includes_the_missed_goal(broken):
    """On the broken arm pi_d misses the hole bottom (0.095 m): the last step fails, and the end is in the region."""
    region = adaptation_region(broken)
    assert region.failing[-1] and region.steps[-1] and region.basis[-1]
    assert broken.step_failures(broken.demo_replay.mean[None])[0, -1]
    assert not tasks.make("hole_reach", obstacle=None).step_failures(broken.demo_replay.mean[None])[0, -1]


def test_activation_shares_of_all_off_all_on_and_random(hole):
    region = adaptation_region(hole)
    free = 8  # 10 basis functions, both ends pinned
    inside = int(region.basis[1:-1].sum())
    off = activation_shares(hole, np.zeros(10), region)
    assert np.isnan(off[0]) and off[1] == 0.0
    on = activation_shares(hole, np.ones(10), region)
    assert on == pytest.approx((inside / free, 1.0))
    only_inside = activation_shares(hole, np.where(region.basis, 1.0, 0.0), region)
    assert only_inside == (1.0, 0.0)
    rng = np.random.default_rng(0)
    shares = np.array([activation_shares(hole, rng.uniform(0, 1, 10), region) for _ in range(400)])
    assert shares[:, 1].mean() == pytest.approx(0.5, abs=0.03)  # binarised coin flips: half of those outside on


def test_continuous_activations_count_their_values(broken):
    """The broken joint's activations are not binarised: 0.25 everywhere is 0.25 outside; start pinned."""
    region = adaptation_region(broken)
    inside, outside = activation_shares(broken, np.full(10, 0.25), region)
    assert outside == pytest.approx(0.25)
    assert inside == pytest.approx(region.basis[1:].sum() / 9)


def test_match_is_one_for_pi_d_and_falls_where_the_mean_moves_outside_the_region(hole):
    """Hole reaching matches in joint space (every joint within 0.01 rad): moving basis function 7 (phase 0.81,
    outside the region) by 0.05 rad breaks the match around it; moving basis function 3 (inside) by as much
    breaks it only where its tail reaches past the region."""
    region = adaptation_region(hole)
    mean = hole.demo_replay.mean
    assert hole.match_tolerance == 0.01 and match_share(hole, mean, region) == 1.0
    inside = mean.reshape(5, 10).copy()
    inside[:, 3] += 0.05
    moved = mean.reshape(5, 10).copy()
    moved[:, 7] += 0.05
    m_in, m_out = match_share(hole, inside.ravel(), region), match_share(hole, moved.ravel(), region)
    assert m_out < 0.7 and m_in > m_out
    dev = np.abs(hole.joint_trajectories(moved.ravel()) - hole.joint_trajectories(mean)).max(-1)
    assert np.mean(dev[~region.steps] <= 0.01) == pytest.approx(m_out)


def test_table_wiping_matches_the_sponge_path_within_5_mm():
    wipe = tasks.make("table_wipe", n_basis=20, n_steps=100)
    region = adaptation_region(wipe)
    mean = wipe.demo_replay.mean
    assert wipe.match_tolerance == 0.005 and match_share(wipe, mean, region) == 1.0
    far = mean.reshape(7, 20).copy()
    far[0, 3] += 0.05  # the base joint early in the motion, well before the item
    dev = np.linalg.norm(wipe.sponge_positions(far.ravel()) - wipe.sponge_positions(mean), axis=-1)
    assert match_share(wipe, far.ravel(), region) == pytest.approx(np.mean(dev[~region.steps] <= 0.005))
    assert match_share(wipe, far.ravel(), region) < 1.0


def test_localisation_of_a_task_without_geometry_is_nan():
    toy = tasks.make("toy_gamma")
    out = localisation(toy, toy.demo_policy)
    assert set(out) == {"activation_inside", "activation_outside", "match", "region_share"}
    assert all(np.isnan(v) for v in out.values())
    assert evaluation_columns(toy, {"combined": toy.demo_policy}, ["combined"]) == {}


def test_evaluation_columns_give_activation_shares_to_pi_plus_only(hole):
    act = Gaussian(np.ones(10), np.eye(10))
    pols = {"demo_replay": hole.demo_replay, "combined": hole.demo_replay, "activation": act}
    cols = evaluation_columns(hole, pols, ["demo_replay", "combined"])
    assert np.isnan(cols["demo_replay"]["activation_outside"]) and cols["combined"]["activation_outside"] == 1.0
    assert cols["demo_replay"]["match"] == cols["combined"]["match"] == 1.0
