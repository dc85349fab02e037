"""table_methods' comparisons and the index paragraphs, on numbers written here."""

import numpy as np
import pandas as pd
import pytest

import mpadapt.experiments.methods_comparison as methods_comparison
from mpadapt.experiments import MissingRuns
from mpadapt.experiments.methods_comparison import LABELS, _compare, paragraphs, summary
from mpadapt.experiments.stats import paired_difference


def _frame():
    """Two scenes: on the obstacle, cpromp (one run) succeeds more than ours (3 repeats); REPS is paired."""
    rows = []
    for rep, (s, k) in enumerate(((80.0, 3.0), (84.0, 3.5), (82.0, 4.0))):
        rows.append(dict(scene="obstacle", method="ours", seed=0, repeat=rep, success=s, collision_free=s, kl_w=20.0,
                         kl_traj=k, kl_w_opt=20.0, kl_traj_opt=k, start_dev=0.0, end_dev=0.0, rollouts=1e4,
                         wall_s=1.0))
        rows.append(dict(scene="obstacle", method="reps", seed=0, repeat=rep, success=s - 1 + rep, collision_free=s,
                         kl_w=60.0, kl_traj=k + 8, kl_w_opt=60.0, kl_traj_opt=k + 8, start_dev=0.1, end_dev=0.1,
                         rollouts=1e4, wall_s=1.0))
    rows.append(dict(scene="obstacle", method="cpromp", seed=0, repeat=0, success=97.0, collision_free=97.0, kl_w=16.0,
                     kl_traj=2.0, kl_w_opt=16.0, kl_traj_opt=2.0, start_dev=0.01, end_dev=0.02, rollouts=0.0,
                     wall_s=30.0))
    return pd.DataFrame(rows)


def test_a_method_without_randomness_is_compared_with_each_repeat_of_ours():
    frame = _frame()
    ours = frame[frame["method"] == "ours"]
    row = _compare(frame[frame["method"] == "cpromp"], ours)
    ref = paired_difference(np.full(3, 97.0), ours["success"].to_numpy())
    assert row["d_success_%"] == pytest.approx(15.0)
    assert (row["d_success_%_lo"], row["d_success_%_hi"]) == pytest.approx((ref["lo"], ref["hi"]))
    paired = _compare(frame[frame["method"] == "reps"], ours)  # by seed and repeat: differences -1, 0, 1
    assert paired["d_success_%"] == pytest.approx(0.0) and paired["d_success_%_lo"] < 0 < paired["d_success_%_hi"]


def test_paragraphs_say_who_wins_from_the_numbers():
    tab = summary(_frame())
    assert list(tab["method"]) == [LABELS["cpromp"], LABELS["reps"], LABELS["ours"]]
    ((heading, text),) = paragraphs(tab)
    assert heading.startswith("hole reaching past the obstacle")
    assert "Highest success: Constrained ProMPs (97 %)" in text
    assert "closest to the demonstrations (kl_traj): Constrained ProMPs (2 nats per step" in text
    assert "Constrained ProMPs (no rollouts, 30 s): more successful than ours (+15" in text
    assert "closer to pi_d than ours" in text
    assert "REPS at gamma = 0 (10000 rollouts, 1 s): further from pi_d than ours (+8" in text  # success: no
    assert "more successful than ours (+15 [" in text and "REPS at gamma = 0 (10000 rollouts, 1 s): more" not in text
    assert "Not beaten in both by another method: Constrained ProMPs." in text


def test_runs_only_beyond_a_cases_repeats_are_missing_runs_not_a_crash(monkeypatch):
    """A store whose runs of every case's config all have repeat >= the case's repeats (a longer sweep of the
    same configs, or copies of its runs) holds none of the comparison's runs: ``case_runs`` says which command
    makes them (MissingRuns), where it gave an empty frame that table_methods and fig_methods failed on with
    ``KeyError: 'policy'`` (measured on a 10,000-run store of copies of the thesis's runs)."""
    sweep = methods_comparison.load_sweep(methods_comparison.NAME)
    beyond = max(case.repeats for case in sweep.cases)
    monkeypatch.setattr(methods_comparison, "select_sweep",
                        lambda store, case: pd.DataFrame({"run_id": ["r1", "r2"], "repeat": [beyond, beyond + 3]}))
    with pytest.raises(MissingRuns, match="methods"):
        methods_comparison.case_runs(store=None)
    kept = pd.DataFrame({"run_id": ["r0", "r9"], "repeat": [0, beyond]})
    monkeypatch.setattr(methods_comparison, "select_sweep", lambda store, case: kept)
    runs = methods_comparison.case_runs(store=None)
    assert set(runs["run_id"]) == {"r0"} and len(runs) == len(sweep.cases)
