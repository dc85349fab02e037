"""The localisation claims of Figures 4.1, 4.2 and 4.5 fail on scattered activations and hold on localised ones.

The tables are built from real measurements (mpadapt.localisation on the real tasks): a pi* that differs from
pi_d everywhere, combined with random binarised activations (scattered) or with activations on exactly inside
the region that needs adapting (localised).  The thresholds are those of the experiment files.
"""

import numpy as np
import pandas as pd
import pytest

from mpadapt import tasks
from mpadapt.experiments.thesis_numbers import claims, thresholds
from mpadapt.localisation import activation_shares, adaptation_region, match_share


def _pi_plus_mean(task, act_params, rng, size):
    """pi+'s mean for a pi* whose mean is pi_d's moved by ``size`` rad in every weight (eq. 2.10 with the task's
    map).  The tails of the basis functions inside the region reach past its edge, so even a localised pi+
    matches less as the detour grows: table wiping 0.02 rad (a centimetre or two at the sponge) 100 %, 0.05 rad
    83 %; the 10 wide basis functions of hole reaching 0.005 rad 100 %, 0.02 rad 85 % (obstacle) and 67 %
    (broken joint)."""
    mu_d = task.demo_replay.mean
    mu_star = mu_d + size * rng.choice([-1.0, 1.0], mu_d.size)
    act = task.activation_matrix(act_params[None])[0]
    mean = act * mu_star + (1 - act) * mu_d
    pin = task.end_state_pin
    return mean if pin is None else pin.apply(mean, mu_d)


def _measure(task, kind, rng, size):
    region = adaptation_region(task)
    if kind == "scattered":
        a = rng.uniform(0, 1, task.dim_a)  # binarised at 0.5: coin flips
    else:
        a = np.where(region.basis, 1.0, 0.0)
    inside, outside = activation_shares(task, a, region)
    return {"activation_inside_mean": 100 * inside, "activation_outside_mean": 100 * outside,
            "match_mean": 100 * match_share(task, _pi_plus_mean(task, a, rng, size), region)}


def _wipe_table(loc):
    ours = {"policy": "adapter pi+", "gamma": 1e-3, "ours": True, "runs": 5, "collision_free_mean": 95.0,
            "collision_free_std": 1.0, "contact_mean": 98.0, "kl_w_mean": 900.0, **loc}
    demo = {"policy": "pi_d (replayed)", "gamma": np.nan, "ours": False, "runs": 5, "collision_free_mean": 0.0,
            "collision_free_std": 0.0, "contact_mean": 99.0, "kl_w_mean": 650.0}
    reps = {"policy": "reps pi*", "gamma": 0.0, "ours": False, "runs": 5, "collision_free_mean": 99.0,
            "collision_free_std": 0.5, "contact_mean": 100.0, "kl_w_mean": 3000.0}
    return pd.DataFrame([ours, demo, reps])


def _claims_of(tables):
    return {(c["figure"], c["claim"]): c["holds"] for c in claims(tables)}


@pytest.mark.parametrize("kind, expected", [("scattered", False), ("localised", True)])
def test_figure_4_5_claims_against_random_and_localised_activations(kind, expected):
    task = tasks.make("table_wipe")
    loc = _measure(task, kind, np.random.default_rng(3), 0.02)
    measured = _claims_of({"table4_5": _wipe_table(loc)})
    b = measured[("4.5", "b) pi* is only activated in regions where obstacle avoidance is necessary")]
    a = measured[("4.5", "a) pi+ exactly matches pi_d when possible (outside the region that needs adapting)")]
    assert b is expected and a is expected, loc
    if kind == "scattered":
        assert loc["activation_outside_mean"] > 30 and loc["match_mean"] < 60  # far from the limits, not near them
    lim = thresholds("fig4_5")
    assert lim["activation_outside_max"] == 10 and lim["match_min"] == 85


@pytest.mark.parametrize("kind, expected", [("scattered", False), ("localised", True)])
def test_hole_reaching_claims_against_random_and_localised_activations(kind, expected):
    """Scattered activations fail both claims of 4.1 and 4.2 (pi* 0.02 rad off in every weight); localised ones
    pass the activation claim, and the match claim with a detour of 0.005 rad (the basis tails, docstring above)."""
    measured = {}
    for size in (0.02, 0.005):
        rng = np.random.default_rng(4)
        obstacle = _measure(tasks.make("hole_reach"), kind, rng, size)
        t41 = pd.DataFrame([{"policy": "ours", "gamma": 0.01, **{k.replace("_mean", "_%_mean"): v
                                                                  for k, v in obstacle.items()}}])
        broken = _measure(tasks.make("hole_reach_broken_joint"), kind, rng, size)
        t42 = pd.DataFrame([{"algorithm": "adapter", "gamma": 0.03, "ours": True, **broken}])
        measured[size] = _claims_of({"table4_1": t41, "table4_2": t42})
    for fig, what in (("4.1", "obstacle"), ("4.2", "broken joint")):
        for size in (0.02, 0.005):
            assert measured[size][(fig, f"{what}: pi* is switched on only where the context needs it")] is expected
        match = (fig, f"{what}: pi+ matches pi_d where no adapting is needed")
        assert measured[0.02 if kind == "scattered" else 0.005][match] is expected
