"""The shared task value checks (mpadapt.tasks.checks) and the toy task's use of them."""

import numpy as np
import pytest

from mpadapt import tasks
from mpadapt.tasks import checks


@pytest.mark.parametrize("call, match", [
    (lambda: checks.check_int("n", True, 0), r"task\.n=True must be an integer$"),
    (lambda: checks.check_int("n", 7, 0, 4), r"task\.n=7 must be an integer in \[0, 4\]"),
    (lambda: checks.check_int("n", -1, 0), r"task\.n=-1 must be an integer >= 0"),
    (lambda: checks.check_float("x", "a"), r"task\.x='a' must be a number"),
    (lambda: checks.check_float("x", 0.0, 0.0, lo_open=True), r"task\.x=0\.0 must be a finite number > 0\.0$"),
    (lambda: checks.check_float("x", float("nan")), r"task\.x=nan must be a finite number$"),
    (lambda: checks.check_vector("v", [1, 2, 3], 2), r"task\.v=\[1, 2, 3\] must be a list of 2 numbers"),
    (lambda: checks.check_vector("v", [1, -2], 2, positive=True), r"task\.v=\[1, -2\] must be a list of 2 positive"),
    (lambda: checks.check_choice("k", "c", ("a", "b")), r"task\.k='c' is unknown; allowed: a, b"),
    (lambda: checks.check_obstacle([0, 0, 1]), r"task\.obstacle=\[0, 0, 1\] must be null or 4 finite numbers"),
])
def test_checks_name_key_value_and_allowed(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_checks_return_converted_values():
    assert checks.check_int("n", np.int64(3), 0) == 3 and type(checks.check_int("n", np.int64(3), 0)) is int
    assert checks.check_float("x", "0.5", 0.0, 1.0) == 0.5
    v = [1.0, 2.0]
    out = checks.check_vector("v", v, 2, positive=True)
    assert out.dtype == float and out.tolist() == v
    a = np.ones(2)
    assert checks.check_vector("v", a, 2) is not a  # a copy
    assert checks.check_obstacle(None) is None and checks.check_obstacle([0, 0, 1, 1]) == (0.0, 0.0, 1.0, 1.0)


@pytest.mark.parametrize("kwargs, match", [
    ({"target_std": 0.0}, r"task\.target_std=0\.0 must be a finite number > 0\.0"),
    ({"disc_radius": -1}, r"task\.disc_radius=-1 must be"),
    ({"init_std": "wide"}, r"task\.init_std='wide' must be a number"),
    ({"disc_penalty": float("inf")}, r"task\.disc_penalty=inf must be a finite number"),
    ({"optimum": [1.0]}, r"task\.optimum=\[1\.0\] must be a list of 2 numbers"),
    ({"target_mean": [0, 0, 0]}, r"task\.target_mean=\[0, 0, 0\] must be a list of 2 numbers"),
    ({"disc_center": "x"}, r"task\.disc_center='x' must be a list of 2 numbers"),
])
def test_toy_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        tasks.make("toy_gamma", **kwargs)


def test_toy_defaults_unchanged():
    t = tasks.make("toy_gamma")
    np.testing.assert_array_equal(t.optimum, [2.0, 2.0])
    np.testing.assert_array_equal(t.demo_policy.mean, [-1.0, -1.0])
    np.testing.assert_allclose(t.demo_policy.cov, 0.09 * np.eye(2))
    np.testing.assert_allclose(t.init_policy_w().cov, 4.0 * np.eye(2))
    assert t.disc_radius == 0.8 and t.disc_penalty == 4.0
