"""custom_task.py: a task of your own, a 2-DOF arm (links of 1 m) whose tip sweeps around a circle past a disc.

Run it as a script (`python custom_task.py`: REPS without and with the KL penalty, in Python), or from this
folder through the CLI: `mpadapt run task=custom task.target=custom_task:CircleReach algorithm=reps gamma=0.01`.
"""
import numpy as np

from mpadapt import REPS, Gaussian
from mpadapt.tasks import Task


class CircleReach(Task):
    """w = the joint angles (q1, q2) at n_via via points, 10 steps apart; reach the goal posture's tip
    without the tip entering the disc (x, y, radius) that sits on the demonstrated arc."""

    name, has_collisions = "circle_reach", True

    def __init__(self, n_via=5, disc=(0.8, 1.56, 0.2), demo_std=0.2):
        self.n_via, self.disc, self.dim_w = int(n_via), np.asarray(disc, float), 2 * int(n_via)
        demo = np.linspace([0.0, 1.0], [1.2, 1.0], self.n_via)  # q2 fixed: the tip moves on a circle
        self.demo_policy = Gaussian(demo.ravel(), demo_std**2 * np.eye(self.dim_w))
        self.goal = self.tip(demo[None, -1:])[0, -1]
        t = np.linspace(0, self.n_via - 1, 10 * self.n_via)
        self.interp = np.stack([np.interp(t, np.arange(self.n_via), e) for e in np.eye(self.n_via)], 1)

    @staticmethod
    def tip(q):  # q (n, steps, 2) -> tip positions (n, steps, 2)
        a, b = q[..., 0], q[..., 0] + q[..., 1]
        return np.stack([np.cos(a) + np.cos(b), np.sin(a) + np.sin(b)], -1)

    def evaluate_weights(self, w):
        path = self.tip(np.einsum("sk,nkd->nsd", self.interp, w.reshape(len(w), self.n_via, 2)))
        inside = np.linalg.norm(path - self.disc[:2], axis=-1) < self.disc[2]
        miss = np.linalg.norm(path[:, -1] - self.goal, axis=-1)
        collision = inside.any(axis=1)
        return {"reward": -10 * miss**2 - inside.mean(axis=1), "collision": collision,
                "success": ~collision & (miss < 0.1), "miss": miss}


if __name__ == "__main__":
    task = CircleReach()
    for gamma in (0.0, 0.01):
        success, kl = [], []
        for seed in range(5):
            rng = np.random.default_rng(seed)
            opt = REPS(task.demo_policy, epsilon=0.5, target=task.demo_policy, gamma=gamma)
            for _ in range(20):  # ask, evaluate the batch, tell
                w = opt.ask(100, rng)
                opt.tell(w, task.evaluate(w)["reward"])
            success.append(task.evaluate(opt.policy.sample(500, rng))["success"].mean())
            kl.append(opt.policy.kl(task.demo_policy))
        print(f"gamma={gamma}: {np.mean(success):.0%} of the samples succeed, KL(pi || pi_d) = {np.mean(kl):.1f} "
              f"(means over seeds 0-4)")
