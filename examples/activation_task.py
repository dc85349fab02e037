"""activation_task.py: a task of your own with activations, so that the thesis's method (algorithm=adapter) runs on it.

The 2-DOF arm of custom_task.py (imported from there), whose tip sweeps around a circle past a disc, now with
joint-major weights (``w.reshape(2, n_via)``: q1 at the via points, then q2) and activations: one per via
point, shared by both joints (``ActivationMap("per_basis", ...)``, thresholded at 0.5).  An activation of 1
takes the adapted primitive's angles there, 0 the demonstrated ones (eq. 2.10); the first and the last via
point are pinned to the demonstration.  The Adapter learns pi(w) and lambda(a) together; the task scores the
combined weights that ``Task.evaluate(w, a, rng)`` makes from them with ``evaluate_weights``.

From this folder: `mpadapt run task=custom task.target=activation_task:CircleReachWithActivations
algorithm=adapter gamma=0.01`; as a script, `python activation_task.py` runs the same loop in Python.
"""
import numpy as np
from custom_task import CircleReach

from mpadapt import Adapter, Gaussian
from mpadapt.combination import ActivationMap


class CircleReachWithActivations(CircleReach):
    """w = the joint angles at n_via via points, joint-major; a = one activation per via point."""

    name = "circle_reach_activations"

    def __init__(self, n_via=6, disc=(0.8, 1.56, 0.2), demo_std=0.02, prior_std=0.2):
        super().__init__(n_via, disc, prior_std)
        self.n_dofs = 2  # joint-major: q1 at the via points, then q2
        demo = self.demo_policy.mean.reshape(self.n_via, 2).T.ravel()
        self.demo_policy = Gaussian(demo, prior_std**2 * np.eye(self.dim_w))  # pi_d, the KL target
        self.demo_replay = Gaussian(demo, demo_std**2 * np.eye(self.dim_w))  # the demonstrations replayed
        # activations: one per via point, for both joints; the two ends keep the demonstration
        self.activation = ActivationMap("per_basis", n_dofs=2, n_basis=self.n_via, binarize=True, pin_ends=True,
                                        init_mean=0.5, init_std=0.25)

    def evaluate_weights(self, w):  # the combined weights of eq. 2.10, shape (n, dim_w)
        via_major = w.reshape(len(w), 2, self.n_via).transpose(0, 2, 1).reshape(len(w), -1)
        out = dict(super().evaluate_weights(via_major))
        path = self.tip(np.einsum("sk,nkd->nsd", self.interp, via_major.reshape(len(w), self.n_via, 2)))
        inside = (np.linalg.norm(path - self.disc[:2], axis=-1) < self.disc[2]).mean(axis=1)
        out["reward"] = -10 * out["miss"] ** 2 - 5 * inside  # the disc 5 times dearer than in CircleReach
        return out


if __name__ == "__main__":
    task = CircleReachWithActivations()
    rng = np.random.default_rng(0)
    opt = Adapter(task.init_policy_w(), task.init_policy_a(), task.demo_policy, gamma=0.01, epsilon_w=0.5,
                  epsilon_a=0.5)
    for _ in range(30):  # ask (w, a) pairs, score the combined weights, tell
        w, a = opt.ask(100, rng)
        opt.tell(w, a, task.evaluate(w, a, rng)["reward"])
    pi_plus = task.combined_policy(opt.policy_w, opt.policy_a.mean)
    replay = task.evaluate(task.demo_replay.sample(500, rng))["success"].mean()
    print(f"pi+ succeeds in {task.evaluate(pi_plus.sample(500, rng))['success'].mean():.0%} of 500 samples "
          f"(the demonstrations replayed: {replay:.0%}); activations per via point "
          f"{np.round(task.activation.per_basis(opt.policy_a.mean[None])[0], 2)}")
