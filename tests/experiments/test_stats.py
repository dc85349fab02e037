"""experiments/stats.py against scipy: the paired t interval behind every interval in the report and the docs."""

import numpy as np
import pytest
from scipy import stats

from mpadapt.experiments.stats import counted, mean_std, paired_difference, repeats_label


@pytest.mark.parametrize("n", [2, 3, 5, 12, 100])
@pytest.mark.parametrize("level", [0.5, 0.9, 0.95, 0.99])
def test_paired_difference_is_scipys_paired_t_interval(n, level):
    """Mean and interval equal ``scipy.stats.ttest_rel(treated, control).confidence_interval(level)`` to 1e-12
    (relative to the spread).  Fails if the interval uses n instead of n - 1 degrees of freedom, the population
    std (ddof=0), a normal quantile, sqrt(n - 1), or the level as the one-sided quantile (0.95 -> t.ppf(0.95))."""
    rng = np.random.default_rng(n + int(100 * level))
    control = rng.normal(3.0, 2.0, n)
    treated = control + rng.normal(0.4, 0.7, n)  # correlated pairs, as the seeded runs are
    got = paired_difference(treated, control, level=level)
    ref = stats.ttest_rel(treated, control).confidence_interval(confidence_level=level)
    scale = np.std(treated - control)
    assert got["n"] == n
    assert got["mean"] == pytest.approx(np.mean(treated - control), abs=1e-14 * scale)
    assert got["lo"] == pytest.approx(ref.low, abs=1e-12 * scale)
    assert got["hi"] == pytest.approx(ref.high, abs=1e-12 * scale)


def test_paired_difference_drops_non_finite_pairs_as_scipy_omits_them():
    """A pair with a NaN or inf on either side is left out: the interval is scipy's on the finite pairs
    (``nan_policy="omit"`` for the NaNs), and ``n`` counts only those."""
    rng = np.random.default_rng(7)
    control, treated = rng.normal(size=9), rng.normal(1.0, 1.0, 9)
    treated[2], control[5], treated[7] = np.nan, np.inf, -np.inf
    keep = np.isfinite(treated - control)
    got = paired_difference(treated, control)
    ref = stats.ttest_rel(treated[keep], control[keep]).confidence_interval()
    assert got["n"] == 6
    assert (got["lo"], got["hi"]) == pytest.approx((ref.low, ref.high), rel=1e-12)
    t_nan, c_nan = treated.copy(), control.copy()
    t_nan[~keep] = np.nan
    ref_omit = stats.ttest_rel(t_nan, c_nan, nan_policy="omit").confidence_interval()
    assert (got["lo"], got["hi"]) == pytest.approx((ref_omit.low, ref_omit.high), rel=1e-12)


def test_paired_difference_with_fewer_than_two_pairs_and_bad_shapes():
    """One pair: its difference and no interval; none: all NaN; unequal lengths: ValueError naming both."""
    one = paired_difference([2.5], [1.0])
    assert one["mean"] == 1.5 and one["n"] == 1 and np.isnan(one["lo"]) and np.isnan(one["hi"])
    none = paired_difference([np.nan, 1.0], [0.0, np.nan])
    assert none["n"] == 0 and all(np.isnan(none[k]) for k in ("mean", "lo", "hi"))
    with pytest.raises(ValueError, match=r"equal shapes, got \(3,\) and \(2,\)"):
        paired_difference([1.0, 2.0, 3.0], [1.0, 2.0])


def test_paired_difference_is_not_the_unpaired_interval():
    """Pairs that share most of their variation give a much narrower interval than Welch's unpaired one
    (``ttest_ind``): the pairing is used, not ignored."""
    rng = np.random.default_rng(3)
    common = rng.normal(0.0, 5.0, 20)
    control, treated = common + rng.normal(0, 0.1, 20), common + 0.3 + rng.normal(0, 0.1, 20)
    got = paired_difference(treated, control)
    welch = stats.ttest_ind(treated, control, equal_var=False).confidence_interval()
    assert (got["hi"] - got["lo"]) < 0.05 * (welch.high - welch.low)
    assert got["lo"] > 0.0 > welch.low  # the pairing resolves a difference that the unpaired test cannot


def test_mean_std_is_numpys_sample_std_of_the_finite_values():
    """mean and std with ddof=1 over the finite entries; one value has std 0, none gives NaN twice."""
    x = np.array([1.0, np.nan, 4.0, 2.5, np.inf, 7.0])
    m, s = mean_std(x)
    finite = x[np.isfinite(x)]
    assert m == pytest.approx(np.mean(finite), rel=1e-15) and s == pytest.approx(np.std(finite, ddof=1), rel=1e-15)
    assert mean_std([3.0]) == (3.0, 0.0)
    assert all(np.isnan(v) for v in mean_std([np.nan]))


def test_counted_and_repeats_label():
    """Singular for one, plural otherwise; a range when the settings have different numbers of repeats."""
    assert (counted(1, "run"), counted(0, "run"), counted(3, "run")) == ("1 run", "0 runs", "3 runs")
    assert repeats_label([3, 3, 3]) == "3 repeats"
    assert repeats_label([5, 3, 4]) == "3-5 repeats"
    assert repeats_label([1]) == "1 repeat"
