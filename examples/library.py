import numpy as np

from mpadapt import REPS, RBFBasis, learn_demo_policy

t = np.linspace(0, 1, 100)
rng = np.random.default_rng(0)
demos = np.stack([(1 + 0.1 * rng.normal()) * np.sin(np.pi * t)[:, None] for _ in range(8)])  # (8, 100 steps, 1 dof)
basis = RBFBasis(n_basis=8, n_steps=100)
pi_d = learn_demo_policy(basis, demos)                       # Gaussian over the 8 weights
reward = lambda w: -100 * (basis.trajectories(w, 1)[:, 50, 0] - 1.3) ** 2  # new context: y(0.5) = 1.3
opt = REPS(pi_d, epsilon=0.5, target=pi_d, gamma=0.1)        # KL-regularised REPS (Appendix A.4)
for _ in range(30):
    w = opt.ask(100, rng)
    info = opt.tell(w, reward(w))
print(basis.trajectories(opt.policy.mean, 1)[50], info["kl_target"])  # about [1.27] and 9.4
