"""table_methods' comparisons and the index paragraphs, on numbers written here."""

import numpy as np
import pandas as pd
import pytest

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
