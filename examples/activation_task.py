"""activation_task.py: a task of your own with activations, so that the thesis's method (algorithm=adapter) runs on it.

The 2-DOF arm of custom_task.py, whose tip sweeps around a circle past a disc, now with joint-major weights
(``w.reshape(2, n_via)``: q1 at the via points, then q2) and activations: one per via point, shared by both
joints (``ActivationMap("per_basis", ...)``, thresholded at 0.5).  An activation of 1 takes the adapted
primitive's angles there, 0 the demonstrated ones (eq. 2.10); the first and the last via point are pinned to the
demonstration.
The Adapter learns pi(w) and lambda(a) together; the task scores the combined weights that
``Task.evaluate(w, a, rng)`` makes from them, so ``evaluate_weights`` is the same as without activations.

From this folder: `mpadapt run task=custom task.target=activation_task:CircleReachWithActivations
algorithm=adapter gamma=0.01`; as a script, `python activation_task.py` runs the same loop in Python.
"""
import numpy as np

from mpadapt import Adapter, Gaussian
from mpadapt.combination import ActivationMap
from mpadapt.tasks import Task


class CircleReachWithActivations(Task):
    """w = the joint angles at n_via via points, joint-major; a = one activation per via point."""

    name, has_collisions = "circle_reach_activations", True

    def __init__(self, n_via=6, disc=(0.8, 1.56, 0.2), demo_std=0.02, prior_std=0.2):
        self.n_via, self.n_dofs, self.disc = int(n_via), 2, np.asarray(disc, float)
        self.dim_w = 2 * self.n_via
        demo = np.linspace([0.0, 1.0], [1.2, 1.0], self.n_via).T  # (2 joints, n_via): the tip moves on a circle
        self.demo_policy = Gaussian(demo.ravel(), prior_std**2 * np.eye(self.dim_w))  # pi_d, the KL target
        self.demo_replay = Gaussian(demo.ravel(), demo_std**2 * np.eye(self.dim_w))  # the demonstrations replayed
        # activations: one per via point, for both joints; the two ends keep the demonstration
        self.activation = ActivationMap("per_basis", n_dofs=2, n_basis=self.n_via, binarize=True, pin_ends=True,
                                        init_mean=0.5, init_std=0.25)
        self.goal = self.tip(demo.T[None, -1:])[0, -1]
        t = np.linspace(0, self.n_via - 1, 10 * self.n_via)
        self.interp = np.stack([np.interp(t, np.arange(self.n_via), e) for e in np.eye(self.n_via)], 1)

    @staticmethod
    def tip(q):  # q (n, steps, 2) -> tip positions (n, steps, 2)
        a, b = q[..., 0], q[..., 0] + q[..., 1]
        return np.stack([np.cos(a) + np.cos(b), np.sin(a) + np.sin(b)], -1)

    def evaluate_weights(self, w):
        q = np.einsum("sk,ndk->nsd", self.interp, w.reshape(len(w), 2, self.n_via))  # (n, steps, 2)
        path = self.tip(q)
        inside = np.linalg.norm(path - self.disc[:2], axis=-1) < self.disc[2]
        miss = np.linalg.norm(path[:, -1] - self.goal, axis=-1)
        collision = inside.any(axis=1)
        return {"reward": -10 * miss**2 - 5 * inside.mean(axis=1), "collision": collision,
                "success": ~collision & (miss < 0.1), "miss": miss}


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
