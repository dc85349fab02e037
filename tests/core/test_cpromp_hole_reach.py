"""Constrained ProMPs on hole reaching with the obstacle: the chance constraints hold on 100,000 samples."""

import numpy as np
import pytest

from mpadapt import tasks
from mpadapt.cpromp import binomial_margin, sampled_violation_rates, solve


@pytest.mark.slow
def test_each_constrained_step_holds_its_alpha_on_100000_samples():
    """algorithm=cpromp's defaults (alpha = 0.05 per step; the block and the ground at every step, the goal at the
    last): on 100,000 samples of the solution, each constrained step's empirical violation rate is at most alpha
    plus its 99 % binomial margin (2.326 sqrt(alpha (1 - alpha) / n) = 0.0016).  The Gamma matched to the
    unscented moments is an approximation, so this is the claim measured, not a property by construction."""
    task = tasks.make("hole_reach")
    cons = task.chance_constraints(alpha=0.05)
    from mpadapt.cpromp import Problem

    problem = Problem(task.demo_policy, task.basis.phi, task.n_dofs, cons, pinned=task.forced_zero)
    sol = solve(problem)
    n = 100_000
    rates = sampled_violation_rates(cons, sol.policy, task.basis.phi, task.n_dofs, n, np.random.default_rng(0))
    for con, rate in zip(cons, rates, strict=True):
        bound = con.alpha + binomial_margin(con.alpha, n)
        assert rate.max() <= bound, (con.name, int(np.asarray(con.steps)[np.argmax(rate)]), rate.max(), bound)
    assert sol.kl > 0
