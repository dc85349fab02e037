"""The table-wiping task (thesis 4.2): demonstrations by IK, contact and collision geometry, reward, config errors."""

import numpy as np
import pytest

from mpadapt import fit_weights, runner, tasks
from mpadapt.kinematics import JOINT_LIMITS, iiwa14_ik, iiwa14_tool_positions
from mpadapt.tasks import table_wipe as tw
from mpadapt.tasks import table_wipe_demos as twd

SMALL = {"n_steps": 80, "n_basis": 20}  # the same scene on a coarser grid: cheap to build


@pytest.fixture(scope="module")
def task():
    return tasks.make("table_wipe", **SMALL)


def constant_weights(task, q):
    """Weights of a primitive that holds the configuration ``q`` (7,) at every step (ridge fit)."""
    y = np.broadcast_to(np.asarray(q, float), (1, task.n_steps, 7))
    return fit_weights(task.basis, y, 1e-9)[0]


def ik_at(sponge_xyz, task):
    """A configuration that puts the sponge centre at ``sponge_xyz`` with the flange pointing down."""
    p = np.asarray(sponge_xyz, float) + [0.0, 0.0, task.sponge_offset]
    yaw = np.pi + np.arctan2(p[1], p[0])
    res = iiwa14_ik(p[None], twd.down_rotation([yaw]), max_iter=400)
    assert res.success[0]
    return res.q[0]


# ------------------------------------------------------------ construction
def test_dimensions_registry_and_contact_steps(task):
    """350 weights and 50 activations by default (checked on the small grid: 7 x n_basis); contact steps exist."""
    assert isinstance(task, tw.TableWipe) and task.name == "table_wipe"
    assert (task.dim_w, task.dim_a, task.n_dofs) == (7 * 20, 20, 7)
    assert task.demos.shape == (3, 80, 7) and not task.demos.flags.writeable
    mean = task.sponge_positions(task.demo_policy.mean)
    np.testing.assert_array_less(np.abs(mean[task.contact_steps, 2] - task.contact_z), task.contact_tolerance + 1e-12)
    # the demonstrated mean is on the table during the pick-up and the wiping, in the air in between
    assert 0.3 < task.contact_steps.size / task.n_steps < 0.8
    assert mean[0, 2] > task.contact_z + 0.1 and mean[-1, 2] > task.contact_z + 0.1


def test_ik_reaches_the_demonstrations_task_space_targets(task):
    """The joint demonstrations put the sponge on their task-space paths (IK error < 1e-5 m), within the limits."""
    p = iiwa14_tool_positions(task.demos, (0.0, 0.0, task.sponge_offset))
    np.testing.assert_allclose(p, task.demo_sponge, atol=1e-5)
    assert np.all(np.abs(task.demos) <= JOINT_LIMITS)
    # human-like: no jumps between IK branches (peak joint speed about 22 rad per unit phase at any grid) and
    # the three demonstrations differ by centimetres
    assert np.abs(np.diff(task.demos, axis=1)).max() * (task.n_steps - 1) < 30.0
    spread = np.ptp(task.demo_sponge[:, task.contact_steps, :2], axis=0).max()
    assert 0.02 < spread < 0.2


def test_item_geometry_on_hand_made_points():
    """Sphere against box (with yaw) and cylinder: touching at distance r, free just beyond, inside counts."""
    r, table = 0.03, 0.0
    box = np.array([[0.5, 0.0, 90.0, 0.04, 0.10, 0.10]])  # yaw 90: 0.10 along x, 0.04 along y
    cyl = np.zeros((0, 4))
    pts = np.array([[0.5 + 0.05 + r - 1e-6, 0.0, 0.05],   # beside the long side, just touching
                    [0.5 + 0.05 + r + 1e-4, 0.0, 0.05],   # just free
                    [0.5, 0.02 + r + 1e-4, 0.05],         # beside the short side, free
                    [0.5, 0.02 + r - 1e-4, 0.05],         # touching
                    [0.5, 0.0, 0.10 + r - 1e-4],          # on top
                    [0.5, 0.0, 0.10 + r + 1e-4],          # above
                    [0.5, 0.0, 0.05]])                    # inside
    hit = tw.item_hits(pts, box, cyl, table, r)
    np.testing.assert_array_equal(hit, [True, False, False, True, True, False, True])
    assert tw.item_distance2(pts[-1:], box, cyl, table)[0] == 0.0
    cyl = np.array([[0.0, 0.5, 0.02, 0.08]])
    pts = np.array([[0.0, 0.5 + 0.05 - 1e-4, 0.03], [0.0, 0.5 + 0.05 + 1e-4, 0.03], [0.0, 0.5, 0.08 + r + 1e-4]])
    np.testing.assert_array_equal(tw.item_hits(pts, np.zeros((0, 6)), cyl, table, r), [True, False, False])
    assert not tw.item_hits(pts, np.zeros((0, 6)), np.zeros((0, 4)), table, r).any()  # no items
    # float32 (the optimiser's path) agrees away from the boundary
    np.testing.assert_array_equal(tw.item_hits(pts.astype(np.float32), np.zeros((0, 6)), cyl, table, r),
                                  [True, False, False])


def test_contact_and_collision_on_hand_made_configurations(task):
    """Holding the sponge on the table: full contact, no collision; 2 cm up: no contact; in the box: collision."""
    free = [0.66, 0.22, task.contact_z]
    box_x, box_y = task.boxes[0, :2]
    configs = {"on table": ik_at(free, task), "lifted": ik_at([free[0], free[1], task.contact_z + 0.02], task),
               "in box": ik_at([box_x, box_y, task.contact_z + 0.03], task)}
    w = np.stack([constant_weights(task, q) for q in configs.values()])
    out = task.evaluate_weights(w)
    np.testing.assert_array_equal(out["contact_fraction"], [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(out["collision"], [False, False, True])
    np.testing.assert_allclose(out["collision_fraction"], [0.0, 0.0, 1.0])
    np.testing.assert_array_equal(out["success"], [True, False, False])
    assert out["contact_error"][0] < 1e-3 and abs(out["contact_error"][1] - 0.02) < 1e-3
    assert out["collision_depth"][2] > 0.9  # the sponge centre is inside the box: depth = radius
    np.testing.assert_array_equal(out["joint_limit_violation"], False)
    # held configurations hardly accelerate (the fit of a constant by unnormalised RBFs ripples a little)
    acc_demo = task.evaluate_weights(task.demo_policy.mean[None])["acc_cost"][0]
    assert np.all(out["acc_cost"] < 0.05 * acc_demo)
    # the reward orders them: on the table > lifted > in the box
    assert out["reward"][0] > out["reward"][1] > out["reward"][2]


def test_joint_limit_term(task):
    """A configuration past the joint-4 limit is flagged, with its excess, and costs reward."""
    q = ik_at([0.66, 0.22, task.contact_z], task)
    q_bad = q.copy()
    q_bad[3] = np.sign(q[3]) * (JOINT_LIMITS[3] + 0.1)
    out = task.evaluate_weights(np.stack([constant_weights(task, q), constant_weights(task, q_bad)]))
    np.testing.assert_array_equal(out["joint_limit_violation"], [False, True])
    assert abs(out["joint_limit_excess"][1] - 0.1) < 0.02  # the fitted constant ripples by about 0.01 rad
    assert out["reward"][1] < out["reward"][0] - 0.5 * task.joint_limit_weight * 0.1 ** 2


def test_batch_equals_loop(task):
    """Every per-sample term of a batch equals the term of the same sample alone (float32 path, atol 1e-6)."""
    rng = np.random.default_rng(3)
    w = task.demo_policy.sample(12, rng)
    batch = task.evaluate_weights(w)
    for i in range(w.shape[0]):
        one = task.evaluate_weights(w[i:i + 1])
        for key, value in batch.items():
            np.testing.assert_allclose(one[key][0], value[i], rtol=1e-6, atol=1e-6, err_msg=key)


def test_float32_collisions_agree_with_float64(task):
    """The optimiser's float32 collision flags equal the float64 geometry on samples of pi_d."""
    w = task.demo_replay.sample(50, np.random.default_rng(4))
    hit64 = task.step_collisions(task.sponge_positions(w)).any(-1)
    np.testing.assert_array_equal(task.evaluate_weights(w)["collision"], hit64)


def test_replayed_demonstrations_hit_the_item_and_keep_contact(task):
    """The scene's premise: pi_d (demonstrated on an empty table) runs into the item, and is on the table."""
    out = task.evaluate_weights(task.demo_replay.sample(200, np.random.default_rng(5)))
    assert np.mean(~out["collision"]) <= 0.10
    assert np.mean(out["contact_fraction"]) >= 0.95


def test_eval_rows_have_the_task_rates(task):
    """runner.evaluate_policy stores contact_rate and joint_limit_violation_rate (task.eval_rates)."""
    row = runner.evaluate_policy(task, "demo_replay", task.demo_replay, 50, np.random.default_rng(6))
    out = task.evaluate_weights(task.demo_replay.sample(50, np.random.default_rng(6)))
    assert row["contact_rate"] == pytest.approx(np.mean(out["contact_fraction"]))
    assert row["joint_limit_violation_rate"] == pytest.approx(np.mean(out["joint_limit_violation"]))
    for key in ("collision_free_rate", "success_rate", "kl_traj", "collision_fraction_mean"):
        assert np.isfinite(row[key])


@pytest.mark.parametrize("kwargs, match", [
    ({"boxes": [[0.5, 0.0, 0.0, 0.04, -0.06, 0.1]]}, r"task\.boxes\[0\]=.* size_y > 0"),
    ({"boxes": [[0.5, 0.0, 0.0]]}, r"task\.boxes\[0\]=.*must be \[x, y, yaw_deg, size_x, size_y, height\]"),
    ({"boxes": [[2.0, 0.0, 0.0, 0.04, 0.06, 0.1]]}, r"task\.boxes\[0\]=.*within 1\.2 m"),
    ({"cylinders": "cup"}, r"task\.cylinders='cup' must be a list of items \[x, y, radius, height\]"),
    ({"cylinders": [[0.5, 0.0, "wide", 0.1]]}, r"task\.cylinders\[0\]=.*\(numbers\)"),
    ({"contact_tolerance": 0.0}, r"task\.contact_tolerance=0\.0 must be a number in \(0\.0, 0\.05\]"),
    ({"sponge_radius": 0.2}, r"task\.sponge_radius=0\.2 must be a number in \[0\.01, 0\.06\]"),
    ({"n_demos": 2}, r"task\.n_demos=2 must be an integer >= 3"),
    ({"prior": "magic"}, r"task\.prior='magic' is unknown; allowed: "),
    ({"activation_kind": "sometimes"}, r"task\.activation_kind='sometimes' is unknown"),
    ({"name": "hole_reach"}, r"task\.name='hole_reach' does not match"),
])
def test_config_errors_name_key_value_and_allowed(kwargs, match):
    """Bad task keys raise a ValueError naming the key, the value and what is allowed (before any IK)."""
    with pytest.raises(ValueError, match=match):
        tw.TableWipe(**SMALL, **kwargs)


@pytest.mark.slow
def test_reduced_run_adapter_matches_the_demonstration_where_plain_reps_does_not():
    """A reduced run (10 iterations x 300 samples, seeds 0 and 1): the Adapter's pi+ against plain REPS's pi*.

    Plain REPS (gamma = 0, no activations) moves all 350 weights; pi+ takes pi_d where the activations are
    off.  Measured: pi+ keeps contact (86 % and 93 % of the contact steps) and its mean sponge path stays
    within 5 mm of pi_d's on far more steps than REPS's.  The issue's "keeps contact better than plain REPS"
    did not reproduce: REPS, which has the same contact term in its reward, kept 93 % and 97 %.
    """
    task = tasks.make("table_wipe")
    ref = task.sponge_positions(task.demo_replay.mean)
    rows = {"adapter": [], "reps": []}
    for algo in rows:
        for seed in (0, 1):
            res = runner.execute({"name": "table_wipe"}, {"name": algo}, 0.0, 0.5, 0.5, 0.0, 300, 10, seed, 0,
                                 eval_samples=300)
            pol = "combined" if algo == "adapter" else "optimized"
            ev = next(e for e in res.evaluation if e["policy"] == pol)
            dev = np.linalg.norm(task.sponge_positions(res.policies[pol].mean) - ref, axis=1)
            rows[algo].append((ev["contact_rate"], np.mean(dev < 0.005)))
    contact = {a: np.mean([c for c, _ in r]) for a, r in rows.items()}
    match = {a: np.mean([m for _, m in r]) for a, r in rows.items()}
    assert contact["adapter"] >= 0.8, contact
    assert match["adapter"] > match["reps"] + 0.2, match


def test_collision_and_contact_equal_a_per_step_loop(task):
    """The vectorised float32 reward terms against a per-sample, per-step float64 DH loop
    (baselines.loop_table_wipe_terms): the same collision flags and contact fractions within one contact step,
    on samples of a widened pi_d, with the item on the path (they collide) and with a small item at the edge
    of the wiping area (some do), so that both kinds of sample are compared."""
    from mpadapt.experiments.benchmarks.baselines import loop_table_wipe_terms
    from mpadapt.gaussian import Gaussian

    edge = tasks.make("table_wipe", **SMALL, boxes=[[0.55, 0.22, 0.0, 0.03, 0.03, 0.05]])
    hits = []
    for t in (task, edge):
        wide = Gaussian(t.demo_replay.mean, t.demo_replay.cov + 1e-4 * np.eye(t.dim_w))
        w = wide.sample(8, np.random.default_rng(11))
        fast = t.evaluate_weights(w)
        ref = loop_table_wipe_terms(t, w)
        np.testing.assert_array_equal(fast["collision"], [h for h, _, _ in ref])
        np.testing.assert_allclose(fast["contact_fraction"], [c for _, c, _ in ref],
                                   atol=1.0 / len(t.contact_steps))
        assert np.ptp(fast["contact_fraction"]) > 0  # the comparison can tell samples apart
        hits.extend(fast["collision"])
    assert 0 < sum(hits) < len(hits), hits  # colliding and free samples were both compared
