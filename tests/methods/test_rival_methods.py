"""algorithm=conditioning and algorithm=cpromp through the runner: rollout-free, evaluated by sampling."""

import numpy as np
import pytest

from mpadapt import methods, tasks
from mpadapt.conditioning import Conditioning
from mpadapt.cpromp import ConstrainedProMP
from mpadapt.runner import execute

TINY_CPROMP = {"name": "cpromp", "max_outer": 1, "sub_iters": 3, "step_stride": 25}


def test_the_methods_are_registered_rollout_free():
    for name, cls in (("conditioning", Conditioning), ("cpromp", ConstrainedProMP)):
        spec = methods.find(name)
        assert spec.cls is cls and not spec.rollouts
        assert spec.reads == ()  # neither gamma, epsilon, delta nor the rollout keys: its runs hold none of them


@pytest.mark.parametrize("algorithm", [{"name": "conditioning"}, TINY_CPROMP])
def test_a_run_has_one_metrics_row_and_sampled_evaluations(algorithm):
    """One solve, one metrics row with NaN in the sample columns; eval.parquet's rows come from sampling the
    policy with the task's evaluate (500 samples), the combined policy being the method's own."""
    res = execute({"name": "hole_reach_broken_joint"}, algorithm, 0.0, 0.25, 0.25, 0.9, 100, 5, 0, 0, eval_samples=300)
    assert len(res.metrics) == 1 and np.isnan(res.metrics[0]["reward_mean"])
    combined = {r["policy"]: r for r in res.evaluation}["combined"]
    assert combined["n_samples"] == 300 and 0.0 <= combined["success_rate"] <= 1.0
    np.testing.assert_array_equal(res.policies["combined"].mean, res.policies["optimized"].mean)
    task = tasks.make("hole_reach_broken_joint")
    pinned = ~res.policies["optimized"].support
    assert np.array_equal(pinned, task.forced_zero)  # the broken joint's weights stay exactly zero
    assert combined["kl_target"] == pytest.approx(res.policies["optimized"].kl(task.demo_policy))


def test_conditioning_meets_its_via_points_on_the_obstacle_scene():
    """The obstacle scene's via-points: the clearing configuration at the deepest phase (1 mrad) and the tip 3 cm
    above the hole bottom (1 mm): the conditioned mean passes them, and its arm clears the block there."""
    task = tasks.make("hole_reach")
    method = Conditioning(task)
    info = method.solve(np.random.default_rng(0))
    assert info["update"] == "ok" and info["kl_target"] > 0
    spec = task.conditioning_spec()
    q = task.joint_trajectories(method.policy.mean)
    (joint,), (tip,) = spec.joint, spec.task
    k = int(round(joint.phase * (task.n_steps - 1)))
    np.testing.assert_allclose(q[k], joint.position, atol=2e-3)
    assert not task.step_collisions(q[k][None, None, :]).any()
    np.testing.assert_allclose(task.forward_kinematics(q[-1])[-1], tip.target, atol=5e-3)


def test_bad_keys_name_the_key():
    task = tasks.make("hole_reach")
    with pytest.raises(ValueError, match=r"algorithm.alpha=1.5 is not allowed; allowed: a number in \(0, 1\)"):
        ConstrainedProMP(task, alpha=1.5)
    with pytest.raises(ValueError, match="algorithm.point_std=0 is not allowed; allowed: a number > 0"):
        Conditioning(task, point_std=0)
    with pytest.raises(ValueError, match="algorithm=cpromp needs the task's chance constraints"):
        ConstrainedProMP(tasks.make("toy_gamma"))
