"""Edges of mpadapt/adapter.py that the main tests leave open: exact messages, from_task, tell without ask,
the joint dual at small temperatures, the separate solution with the activation prior, the fallback of the
joint search, the quasi-Newton path's options and bounds, and the two solvers on functions written here.

Each test's docstring names the mutations (of the code under test) that it fails on.
"""

import warnings
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.special import logsumexp

import mpadapt.adapter as adapter_module
from mpadapt import Adapter, Gaussian
from mpadapt.adapter import _newton_polish, _projected_newton, _reward_scale, joint_dual
from mpadapt.dual import solve_dual

PD = Gaussian(np.zeros(2), np.eye(2))
ACT = Gaussian([0.5], [[0.1]])


def _reward(w, a):
    return -np.sum((w - 1) ** 2, 1) - np.sum((a - 1) ** 2, 1) - 0.3 * w[:, 0] * a[:, 0]


# --- construction, ask, tell -----------------------------------------------------------------------------------


def test_constructor_checks_every_hyperparameter_with_exact_messages():
    """epsilon_w and delta are checked, and the two refusals of the constructor are matched whole (fails on
    epsilon_w=None or dropped, delta=None or dropped in check_hyperparameters, the gamma_a message's second line
    wrapped in XX or upper-cased, and the dimension message replaced by None)."""
    with pytest.raises(ValueError, match=r"^epsilon_w=0 must be > 0$"):
        Adapter(PD, ACT, PD, 0.0, 0, 0.5)
    with pytest.raises(ValueError, match=r"^delta=1.0 must lie in \[0, 1\)$"):
        Adapter(PD, ACT, PD, 0.0, 0.5, 0.5, delta=1.0)
    with pytest.raises(ValueError, match=r"^algorithm.gamma_a=0.1 > 0 needs an activation prior lambda_0 "
                                         r"\(prior_a\); allowed: gamma_a=0, or a task with activations$"):
        Adapter(PD, ACT, PD, 0.0, 0.5, 0.5, gamma_a=0.1)
    with pytest.raises(ValueError, match=r"^target_w has dimension 3, init_w has 2$"):
        Adapter(PD, ACT, Gaussian(np.zeros(3), np.eye(3)), 0.0, 0.5, 0.5)


def test_ask_accepts_two_pairs_and_names_fewer():
    """n = 2 is the smallest sample count (fails on ``<= 2``, ``< 3`` and the message replaced by None)."""
    opt = Adapter(PD, ACT, PD, 0.0, 0.5, 0.5)
    w, a = opt.ask(2, np.random.default_rng(0))
    assert w.shape == (2, 2) and a.shape == (2, 1)
    with pytest.raises(ValueError, match=r"^n_samples=1 must be >= 2$"):
        opt.ask(1, np.random.default_rng(0))


def test_tell_without_ask_takes_the_rows_it_is_given_and_counts_iterations():
    """A fresh optimiser told rows it did not ask for (ints, too) updates as one told float rows, and the
    iteration counter starts at 0 and counts tells (fails on ``_n = ""``, the ``is not None`` test forced
    true, ``w.shape[1]`` for the row count, iteration 1 at the start, ``= 1``, ``-= 1`` and ``+= 2``)."""
    rng = np.random.default_rng(1)
    w = rng.integers(-3, 4, size=(30, 2))
    a = rng.integers(0, 3, size=(30, 1))
    r = _reward(w, a)
    runs = []
    for cast in (lambda x: x.astype(float), lambda x: x.tolist()):
        opt = Adapter(PD, ACT, PD, 0.2, 0.5, 0.5)
        assert opt.iteration == 0
        info = opt.tell(cast(w), cast(a), r)
        runs.append((opt.policy_w, opt.policy_a, info["eta_w"], info["eta_a"]))
        assert opt.iteration == 1
        opt.tell(w.astype(float), a.astype(float), r)
        assert opt.iteration == 2
    (pw, pa, ew, ea), (pw2, pa2, ew2, ea2) = runs
    assert pw == pw2 and pa == pa2 and ew == ew2 and ea == ea2


def test_without_gamma_tell_evaluates_no_density_ratio():
    """gamma = 0: f_w is R(w) alone, so a sample whose densities underflow (1e155 from the mean: log pi_d = log q =
    -inf) still enters the update (fails on ``gamma >= 0``, which computes -inf - (-inf) = NaN and 0 * NaN)."""
    opt = Adapter(PD, ACT, PD, 0.0, 0.5, 0.5)
    rng = np.random.default_rng(14)
    w, a = rng.normal(size=(20, 2)), rng.normal(size=(20, 1))
    w[0] = 1e155
    with np.errstate(all="ignore"):
        info = opt.tell(w, a, rng.normal(size=20))
    assert info["update"] in ("ok", "jitter") and np.all(np.isfinite(opt.policy_w.mean))
    assert opt.policy_w.mean[0] > 1e150  # the far sample carries weight


def test_tell_row_count_message_names_both_counts():
    """The rows of w and of a in the message are row counts, not dimensions (fails on ``w.shape[1]`` or
    ``a.shape[1]`` in the message)."""
    opt = Adapter(Gaussian(np.zeros(5), np.eye(5)), Gaussian(np.zeros(3), np.eye(3)), Gaussian(np.zeros(5),
                  np.eye(5)), 0.0, 0.5, 0.5)
    w, a = opt.ask(10, np.random.default_rng(2))
    with pytest.raises(ValueError, match=r"^tell expects the 10 rows returned by ask, got w 10 and a 9$"):
        opt.tell(w, a[:9], np.zeros(10))


def test_tell_reuses_the_normals_for_the_activation_prior_ratio(monkeypatch):
    """With gamma_a > 0 and the samples that ask returned, log q_a comes from the remembered normals: lambda's
    logpdf is not called, and f_a equals the ratio computed with scipy-free logpdfs to 1e-12 (fails on the
    squared norms passed as None or left out)."""
    prior = Gaussian([0.0], [[0.0625]])
    opt = Adapter(PD, ACT, PD, 0.0, 0.5, 0.5, gamma_a=0.3, prior_a=prior)
    w, a = opt.ask(50, np.random.default_rng(3))
    policy_a = opt.policy_a
    want = 0.3 * (prior.logpdf(a) - policy_a.logpdf(a))
    seen = {}
    real = adapter_module.Adapter._solve

    def solve(self, f_w, f_a, r_joint):
        seen["f_a"] = f_a - r_joint
        return real(self, f_w, f_a, r_joint)

    logpdf_of = []
    real_logpdf = Gaussian.logpdf

    def logpdf_spy(g, x):
        logpdf_of.append(g)
        return real_logpdf(g, x)

    monkeypatch.setattr(adapter_module.Adapter, "_solve", solve)
    monkeypatch.setattr(Gaussian, "logpdf", logpdf_spy)
    opt.tell(w, a, _reward(w, a))
    assert not any(g is policy_a for g in logpdf_of)  # log q_a from the normals
    np.testing.assert_allclose(seen["f_a"], want, rtol=1e-12, atol=1e-12)


# --- from_task ---------------------------------------------------------------------------------------------------


def _task(prior=True, forced_zero=None):
    fields = dict(name="fake", activation=object(), init_policy_w=lambda: Gaussian(np.zeros(3), np.eye(3)),
                  init_policy_a=lambda: Gaussian(np.full(2, 0.5), 0.1 * np.eye(2)),
                  demo_policy=Gaussian(np.ones(3), 0.5 * np.eye(3)), forced_zero=forced_zero)
    if prior:
        fields["activation_prior"] = lambda: Gaussian(np.zeros(2), 0.0625 * np.eye(2))
    return SimpleNamespace(**fields)


def test_from_task_passes_its_keys_and_the_tasks_prior():
    """from_task's defaults (expectation term on, gamma_a 0), its gamma_a, the task's forced zeros and the
    task's activation prior reach the optimiser (fails on default expectation_term False or gamma_a 1.0, on
    forced_zero None or dropped, on gamma_a dropped, on prior_a None, dropped or read from None, and on the
    prior looked up as None, on None, without its default, under another name, or never called)."""
    task = _task(forced_zero=[False, True, False])
    opt = Adapter.from_task(task, 0.1, 0.5, 0.4, 0.0)
    assert opt.expectation_term is True and opt.gamma_a == 0.0
    np.testing.assert_array_equal(opt.policy_w.support, [True, False, True])
    assert opt.prior_a == Gaussian(np.zeros(2), 0.0625 * np.eye(2))
    opt = Adapter.from_task(task, 0.1, 0.5, 0.4, 0.0, gamma_a=0.2)
    assert opt.gamma_a == 0.2 and opt.prior_a == Gaussian(np.zeros(2), 0.0625 * np.eye(2))
    rng = np.random.default_rng(4)
    w, a = opt.ask(40, rng)
    assert np.all(w[:, 1] == 0.0)
    opt.tell(w, a, _reward(w, a))
    assert np.all(opt.policy_w.mean[[1]] == 0.0)


def test_from_task_without_an_activation_prior():
    """A task without activation_prior gives prior_a None (fails on the prior looked up without getattr's
    default, and on the prior called whether or not it is callable)."""
    opt = Adapter.from_task(_task(prior=False), 0.1, 0.5, 0.4, 0.0)
    assert opt.prior_a is None
    task = _task(prior=False)
    task.activation_prior = None
    assert Adapter.from_task(task, 0.1, 0.5, 0.4, 0.0).prior_a is None
    task = _task()
    task.activation = None
    with pytest.raises(ValueError, match=r"^algorithm=adapter needs activations and task='fake' has none; "
                                         r"allowed: algorithm=reps, or enable the task's activations$"):
        Adapter.from_task(task, 0.1, 0.5, 0.4, 0.0)


# --- _reward_scale and the joint dual ---------------------------------------------------------------------------


def test_reward_scale_is_the_largest_spread_of_the_three():
    """s = max(ptp(f_w), ptp(f_a), ptp(r_joint)), 1 for constants, and a non-finite input is refused with the
    exact message (fails on each of the three spreads dropped, on the message replaced, wrapped or
    upper-cased, and on the constant test as ``and False``, ``or True``, ``>= 0``, ``> 1`` and the 2.0
    default)."""
    one, wide = np.array([0.0, 1.0]), np.array([0.0, 4.0])
    assert _reward_scale(wide, one, one) == 4.0
    assert _reward_scale(one, wide, one) == 4.0
    assert _reward_scale(one, one, wide) == 4.0
    assert _reward_scale(np.array([0.0, 0.25]), np.zeros(2), np.zeros(2)) == 0.25
    assert _reward_scale(np.full(3, 7.0), np.zeros(3), np.ones(3)) == 1.0
    with pytest.raises(ValueError, match=r"^rewards \(and log densities\) must be finite$"):
        _reward_scale(np.array([0.0, np.inf]), one, one)
    # the same refusal from tell when the rewards' spread overflows
    opt = Adapter(PD, ACT, PD, 0.0, 0.5, 0.5)
    w, a = opt.ask(4, np.random.default_rng(5))
    with np.errstate(over="ignore"), pytest.raises(ValueError, match=r"^rewards \(and log densities\) must be "
                                                                      r"finite$"):
        opt.tell(w, a, np.array([1.5e308, -1.5e308, 0.0, 0.0]))


def test_joint_dual_at_small_temperatures_against_log_sum_exp():
    """At tau = 0.01 with the maxima of f_w and f_a at different samples log psi lies near -500; the value still
    equals eq. 2.6 written with scipy's logsumexp (fails on psi = exp(log psi + max), which underflows)."""
    f_w = np.array([0.0, -5.0, -3.0, -4.0])
    f_a = np.array([-5.0, 0.0, -3.0, -6.0])
    r = np.array([1.0, 2.0, 0.5, -1.0])
    tau = np.array([0.01, 0.01])
    g = joint_dual(np.log(tau), f_w, f_a, r, 0.5, 0.4)[0]
    log_psi = f_w / tau[0] + f_a / tau[1]
    e_r = np.exp(log_psi - logsumexp(log_psi)) @ r
    want = (tau[0] * 0.5 + tau[1] * 0.4 + tau[0] * (logsumexp(f_w / tau[0]) - np.log(4))
            + tau[1] * (logsumexp(f_a / tau[1]) - np.log(4)) - e_r)
    assert np.isfinite(g) and g == pytest.approx(want, rel=1e-12)


# --- _solve --------------------------------------------------------------------------------------------------


def test_separate_solution_with_the_activation_prior_meets_epsilon_a():
    """Without the expectation term eta_a is the REPS root with gamma_a, so the sample KL of lambda's weights is
    epsilon_a (fails on the separate solution for lambda solved without gamma_a)."""
    prior = Gaussian([0.0], [[0.0625]])
    opt = Adapter(PD, ACT, PD, 0.0, 0.5, 0.3, gamma_a=0.5, prior_a=prior, expectation_term=False)
    w, a = opt.ask(300, np.random.default_rng(6))
    info = opt.tell(w, a, _reward(w, a))
    assert info["dual_status"] == "separate"
    assert info["kl_step_a_sample"] == pytest.approx(0.3, rel=1e-6)


def _newton_outcomes(monkeypatch):
    """Spy on _projected_newton: the list of what it returned (a point, or None where it gave up)."""
    calls, real = [], adapter_module._projected_newton
    monkeypatch.setattr(adapter_module, "_projected_newton",
                        lambda *args, **kwargs: calls.append(real(*args, **kwargs)) or calls[-1])
    return calls


@pytest.mark.parametrize("ignores", ["nothing", "w"])
def test_newton_steps_solve_the_convex_joint_dual(ignores, monkeypatch):
    """On a convex instance the Newton steps converge from the separate solutions, both temperatures searched
    or only eta_a (a reward that ignores w); the gradient in the searched coordinate vanishes (fails on
    ``full(None)``, ``np.ix_(idx)`` (row 1 of the Hessian is its off-diagonal entry) and the start passed as
    None: each sends the search to L-BFGS-B)."""
    calls = _newton_outcomes(monkeypatch)
    opt = Adapter(PD, Gaussian([0.5], [[1.0]]), PD, gamma=0.0, epsilon_w=0.5, epsilon_a=0.5,
                  reward_estimator="mean")
    w, a = opt.ask(200, np.random.default_rng(13))
    r = -(a[:, 0] - 1) ** 2 if ignores == "w" else _reward(w, a)
    info = opt.tell(w, a, r)
    assert info["dual_status"] == "joint" and [y is not None for y in calls] == [True]


def _forced_search(monkeypatch, newton):
    """One tell of a small toy with _projected_newton replaced by ``newton(terms, start, lo, hi)``."""
    monkeypatch.setattr(adapter_module, "_projected_newton", newton)
    opt = Adapter(Gaussian(np.zeros(3), np.eye(3)), Gaussian(np.zeros(2), np.eye(2)), Gaussian(np.zeros(3),
                  0.5 * np.eye(3)), gamma=0.4, epsilon_w=0.5, epsilon_a=0.3)
    w, a = opt.ask(150, np.random.default_rng(7))
    r = 10.0 * _reward(w, a) + 3.0
    f_w = r + 0.4 * (opt.target_w.logpdf(w) - opt.policy_w.logpdf(w))
    return opt.tell(w, a, r), f_w, r


def test_a_joint_search_that_does_not_improve_falls_back_to_the_separate_solutions(monkeypatch):
    """Where the search ends above the dual at the separate solutions (here: forced to the upper bounds) the
    update uses those: eta_w and eta_a are the two REPS roots of eq. A.25 in reward units, the dual is eq. 2.6
    there, the status "fallback" (fails on ``or`` for ``and`` in the test, on s / eta, eta0[1] or eta0[2] for
    either temperature, ``- offset``, ``s / g0`` and the status wrapped or upper-cased)."""
    info, f_w, r = _forced_search(monkeypatch, lambda terms, y, lo, hi: hi.copy())
    assert info["dual_status"] == "fallback"
    eta_w = solve_dual(f_w, 0.5, 0.4)[0]
    eta_a = solve_dual(r, 0.3, 0.0)[0]
    assert info["eta_w"] == pytest.approx(eta_w, rel=1e-9) and info["eta_a"] == pytest.approx(eta_a, rel=1e-9)
    g = joint_dual(np.log([0.4 + info["eta_w"], info["eta_a"]]), f_w, r, r, 0.5, 0.3, 0.4, 0.0)[0]
    assert info["dual"] == pytest.approx(g, rel=1e-10)


def test_a_search_that_ends_at_its_start_is_joint(monkeypatch):
    """A search that returns the start unchanged has g == g0: not worse, so the status is "joint" (fails on
    ``g < g0``)."""
    info, _, _ = _forced_search(monkeypatch, lambda terms, y, lo, hi: np.array(y, dtype=float))
    assert info["dual_status"] == "joint"


def test_quasi_newton_path_passes_its_options_and_bounds(monkeypatch):
    """With the Newton steps giving up, L-BFGS-B runs with its ftol/gtol options (scipy warns about unknown
    ones: here an error) and the result equals that of the Newton steps (fails on the option names wrapped in
    XX or upper-cased)."""
    ref, _, _ = _forced_search(monkeypatch, adapter_module._projected_newton)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        info, _, _ = _forced_search(monkeypatch, lambda *args: None)
    assert info["dual_status"] == "joint"
    assert info["eta_w"] == pytest.approx(ref["eta_w"], rel=1e-7)
    assert info["eta_a"] == pytest.approx(ref["eta_a"], rel=1e-7)


def test_quasi_newton_path_keeps_the_temperature_bounds(monkeypatch):
    """epsilon_w = 20 > log n puts eta_w on its lower bound; L-BFGS-B searches inside the bounds and ends where the
    Newton steps do (fails on the bounds dropped from minimize, which lets y_w leave the box: another eta_a and
    a dual lower by half)."""
    def tell(newton):
        monkeypatch.setattr(adapter_module, "_projected_newton", newton)
        opt = Adapter(Gaussian(np.zeros(3), np.eye(3)), Gaussian(np.zeros(2), np.eye(2)),
                      Gaussian(np.zeros(3), 0.5 * np.eye(3)), gamma=0.4, epsilon_w=20.0, epsilon_a=0.3)
        w, a = opt.ask(30, np.random.default_rng(7))
        return opt.tell(w, a, _reward(w, a))

    ref = tell(adapter_module._projected_newton)
    with np.errstate(all="ignore"):
        info = tell(lambda *args: None)
    assert ref["dual_status"] == info["dual_status"] == "joint"
    for key in ("eta_w", "eta_a", "dual"):
        assert info[key] == pytest.approx(ref[key], rel=1e-9)


# --- _projected_newton and _newton_polish on functions written here ---------------------------------------------


def _quadratic(a, b, calls=None):
    """``y -> (0.5 y A y - b y, A y - b, A)``; appends each y to ``calls``."""
    a, b = np.asarray(a, float), np.asarray(b, float)

    def terms(y):
        if calls is not None:
            calls.append(np.array(y))
        return float(0.5 * y @ a @ y - b @ y), a @ y - b, a

    return terms


LO, HI = np.full(1, -10.0), np.full(1, 10.0)


def _quartic(centre):
    """``(y - centre)^4``: Newton steps shrink the distance by 2/3 each (linear convergence)."""
    def terms(y):
        d = y - centre
        return float(np.sum(d ** 4)), 4.0 * d ** 3, np.diag(12.0 * d ** 2)
    return terms


def test_projected_newton_gives_up_after_fifty_iterations():
    """The default max_iter is 50 and the convergence test is ``|step| <= 1e-10 (1 + max|y|)``: on y^4 a start
    whose 51st Newton step would first meet it gives None, one iteration closer converges (fails on max_iter 51
    and on the tolerance's 2.0 + max|y|)."""
    c = 2.7e-10 / (2.0 / 3.0) ** 50  # distance after 50 steps: 2.7e-10, so step 51 (d / 3 = 0.9e-10) converges
    assert _projected_newton(_quartic(0.0), [c], LO, HI) is None
    y = _projected_newton(_quartic(0.0), [c * 2.0 / 3.0], LO, HI)
    assert y is not None and abs(y[0]) < 3e-10


def test_projected_newton_tolerance_is_relative_to_one_plus_max_abs_y():
    """Far from 0 the tolerance is 1e-10 (1 + |y|): on (y - 1000)^4 the step after d / 3 = 1.0015e-7 (just above
    1e-10 * 1001) is the one that converges, and the result is centre + (4 / 9) d (fails on 1e-10 / (1 + |y|),
    1e-10 (1 - |y|) and 1e-10 (2 + |y|))."""
    d = 3 * 1.0015e-7
    y = _projected_newton(_quartic(1000.0), [1000.0 + d / (2.0 / 3.0) ** 30], LO + 1000.0, HI + 1000.0)
    assert y is not None
    assert y[0] - 1000.0 == pytest.approx(4.0 / 9.0 * d, rel=1e-4)


def test_projected_newton_final_step_lands_inside_the_box():
    """The last (below-tolerance) step is added, not subtracted, and clipped to the box on either side (fails
    on ``y - step`` and on the final clip without its lower or upper bound)."""
    y = _projected_newton(_quadratic([[1.0]], [1.0 + 0.9e-10]), [1.0], LO, HI)
    assert y[0] == 1.0 + 0.9e-10
    assert _projected_newton(_quadratic([[1.0]], [HI[0] + 5e-11]), [HI[0] - 1e-11], LO, HI)[0] == HI[0]
    assert _projected_newton(_quadratic([[1.0]], [LO[0] - 5e-11]), [LO[0] + 1e-11], LO, HI)[0] == LO[0]


def test_projected_newton_holds_the_upper_bound_and_frees_an_inward_gradient():
    """A coupled quadratic whose minimiser lies above the upper bound of y_0 ends at the KKT point (y_0 on the
    bound, y_1 minimising the rest); a start on the upper bound with a small inward gradient moves to the interior
    minimiser (fails on the line search's clip without its upper bound, and on coordinates held at the upper
    bound for gradients below 1.0)."""
    lo, hi = np.array([-10.0, -10.0]), np.array([1.0, 10.0])
    y = _projected_newton(_quadratic([[2.0, 1.0], [1.0, 2.0]], [4.0, 0.0]), np.zeros(2), lo, hi)
    np.testing.assert_allclose(y, [1.0, -0.5], rtol=1e-12)
    y = _projected_newton(_quadratic([[1.0]], [9.5]), [10.0], LO, HI)  # gradient 0.5 at the bound
    assert y[0] == pytest.approx(9.5, rel=1e-14)


def test_projected_newton_needs_a_positive_definite_hessian():
    """A linear function (zero Hessian) gives None; a curvature of 0.5 is fine; an integer start is read as
    floats (fails on ``lam >= 0``, ``lam > 1`` and the start read without dtype=float: the integer step of
    np.zeros_like truncates (0.2, 0.4) to zero)."""
    def linear(y):
        return float(-y[0]), np.array([-1.0]), np.zeros((1, 1))

    assert _projected_newton(linear, [0.0], LO, HI) is None
    assert _projected_newton(_quadratic([[0.5]], [1.0]), [0.0], LO, HI)[0] == pytest.approx(2.0, rel=1e-14)
    np.testing.assert_allclose(_projected_newton(_quadratic([[3.0, 1.0], [1.0, 2.0]], [1.0, 1.0]), [0, 0],
                                                 np.full(2, -10.0), np.full(2, 10.0)), [0.2, 0.4], rtol=1e-12)


def test_projected_newton_halves_an_overshooting_step():
    """On sqrt(1 + y^2) from y = 2 the full Newton step (to -8) raises the objective; halving reaches the minimiser
    0 (fails on giving up at t < 1.000000000001 and on a rounding allowance of 8 / eps)."""
    def hyperbola(y):
        r = np.sqrt(1.0 + y ** 2)
        return float(r[0]), y / r, np.diag(1.0 / r ** 3)

    y = _projected_newton(hyperbola, [2.0], LO, HI)
    assert y is not None and abs(y[0]) < 1e-9


def _plateau(offset, rise, grad0=-1e-8):
    """``y -> (g, grad, hess)`` that is ``offset`` at the start y = 1 and ``offset + rise`` everywhere else, with
    the gradient of ``(y - 1 + grad0)^2 / 2``: the first Newton step (of -grad0) is accepted exactly when the line
    search allows a rise of ``rise``; otherwise halving ends where ``1 + t step`` rounds to 1."""
    target = 1.0 - grad0

    def terms(y):
        return (offset if y[0] == 1.0 else offset + rise), y - target, np.eye(1)

    return terms


EPS = np.finfo(float).eps


@pytest.mark.parametrize("offset, rise, accepted", [
    (1.0, 8 * EPS, True),  # the allowance 8 eps max(1, |g|), equality included
    (1.0, 9 * EPS, False),
    (1e6, 4 * 2.0 ** -33, True),  # 4 ulps of 1e6, below 8 eps 1e6
    (-10.0, 1.0, False),  # a negative objective gets no allowance from its sign
])
def test_projected_newton_allows_a_rise_of_rounding_size_only(offset, rise, accepted):
    """The line search accepts a rise up to 8 eps max(1, |g|) and nothing more; a step halved to nothing returns
    the start (fails on ``< rounding``, 9 eps, 8 / eps, 8 eps / max(1, |g|), max(2, |g|), ``g_new + g``, and on
    ``array_equal(None, y)`` or ``array_equal(y_new, None)``, which run to max_iter and give None; and on
    ``np.finfo(None)``, deprecated since numpy 1.25: its warning is an error here)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        y = _projected_newton(_plateau(offset, rise), [1.0], LO, HI)
    assert y is not None
    assert y[0] == (1.0 + 1e-8 if accepted else 1.0)


def test_projected_newton_armijo_sign():
    """A rise of 5e-4 on a predicted drop of 1 is refused (fails on ``g - 1e-3 drop``, which accepts it)."""
    y = _projected_newton(_plateau(0.0, 5e-4, grad0=-1.0), [1.0], LO, HI)
    assert y is None or y[0] != 2.0


def test_projected_newton_predicted_change_is_along_the_step():
    """From y = 100 towards 99 the predicted change is grad (y_new - y) = -1, so a rise of 0.01 is refused (fails on
    grad (y_new + y) = +199, which allows a rise of 0.199)."""
    def terms(y):
        return (0.0 if y[0] == 100.0 else 0.01), y - 99.0, np.eye(1)

    assert _projected_newton(terms, [100.0], np.full(1, 0.0), np.full(1, 200.0)) is None


def test_projected_newton_tolerance_is_inclusive():
    """A step exactly equal to the tolerance converges at once (fails on ``<``, which takes one more step)."""
    def terms(y):
        return float(-y[0]), np.array([-1e-10 if y[0] == 0.0 else -5e-11]), np.eye(1)

    assert _projected_newton(terms, [0.0], LO, HI)[0] == 1e-10


def _objective(f, df):
    return lambda y: (float(f(y[0])), np.array([df(y[0])]))


def test_newton_polish_takes_at_most_ten_steps_with_a_small_difference_step():
    """On y^4 (linear convergence, 2/3 per step) ten polish steps from 1 reach (2/3)^10 (fails on max_steps 11, on a
    difference step of 1.00001 max(1, |y|))."""
    y = _newton_polish(_objective(lambda y: y ** 4, lambda y: 4 * y ** 3), np.array([1.0]), LO, HI)
    assert y[0] == pytest.approx((2.0 / 3.0) ** 10, rel=1e-5)


def test_newton_polish_converges_on_a_quadratic_and_stops():
    """A quadratic is solved in one step, in one and two dimensions, from integer starts too; a fourth-order term
    needs several (fails on the difference Hessian's 3.0 h or 1.5 (H + H^T), on ``inner.size == 1``, on the
    start read without dtype=float, and on a convergence test of 4 / eps)."""
    quad = _objective(lambda y: (y - 0.3) ** 2, lambda y: 2 * (y - 0.3))
    assert _newton_polish(quad, np.array([1.0]), LO, HI)[0] == pytest.approx(0.3, rel=1e-9)
    assert _newton_polish(quad, [2], LO, HI)[0] == pytest.approx(0.3, rel=1e-9)
    a = np.array([[3.0, 1.0], [1.0, 2.0]])
    y = _newton_polish(lambda y: (float(0.5 * y @ a @ y - y.sum()), a @ y - 1.0), np.array([1.0, 1.0]),
                       np.full(2, -10.0), np.full(2, 10.0))
    np.testing.assert_allclose(y, [0.2, 0.4], rtol=1e-9)
    y = _newton_polish(_objective(lambda y: 1.0 + y ** 2 + y ** 4, lambda y: 2 * y + 4 * y ** 3), np.array([0.5]),
                       LO, HI)
    assert abs(y[0]) < 1e-12


@pytest.mark.parametrize("y0, lo, hi, moves", [
    (100.0, 100.0 - 5e-4, 200.0, False),  # h = 1e-5 * 100 = 1e-3: within a difference step of lo
    (0.5, 0.5 - 1.5e-5, 10.0, True),  # h = 1e-5 for |y| < 1
    (0.5, 0.5 - 0.5e-5, 10.0, False),
    (0.5, -10.0, 0.5 + 0.5e-5, False),
    (0.5, 0.5 - 1e-5 * 1.0, 10.0, False),  # y - h == lo exactly
    (0.5, -10.0, 0.5 + 1e-5 * 1.0, False),  # y + h == hi exactly
])
def test_newton_polish_leaves_coordinates_within_a_difference_step_of_a_bound(y0, lo, hi, moves):
    """Only coordinates with ``lo < y - h`` and ``y + h < hi``, ``h = 1e-5 max(1, |y|)``, are polished; with none
    the start comes back (fails on h = 1e-5 / max(1, |y|), max(2, |y|), ``|`` for ``&``, ``y + h > lo``,
    ``y - h >= lo``, ``y - h < hi``, ``y + h <= hi``, and on ``break`` made ``return`` (None))."""
    target = y0 + 1e-6 if moves else y0 - 1e-3
    quad = _objective(lambda y: (y - target) ** 2, lambda y: 2 * (y - target))
    y = _newton_polish(quad, np.array([y0]), np.array([lo]), np.array([hi]))
    assert y is not None
    if moves:
        assert y[0] == pytest.approx(target, abs=1e-12)
    else:
        assert y[0] == y0


def test_newton_polish_refuses_singular_or_indefinite_hessians():
    """A linear function (zero difference Hessian) and a saddle are left where they are (fails on ``>= 0`` for the
    eigenvalues -- a singular solve --, on ``or`` for ``and`` in that test, and on its ``break`` made ``return``)."""
    y = _newton_polish(_objective(lambda y: -y, lambda y: -1.0), np.array([0.5]), LO, HI)
    assert y is not None and y[0] == 0.5

    def saddle(y):
        return float(y[0] ** 2 - y[1] ** 2), np.array([2 * y[0], -2 * y[1]])

    y = _newton_polish(saddle, np.array([1.0, 1e-3]), np.full(2, -10.0), np.full(2, 10.0))
    np.testing.assert_array_equal(y, [1.0, 1e-3])


def test_newton_polish_clips_its_step_to_the_box():
    """A minimiser beyond a bound ends on the bound (fails on the step's clip without its lower or upper bound)."""
    for target, y0 in ((11.0, 9.5), (-11.0, -9.5)):
        quad = _objective(lambda y, t=target: (y - t) ** 2, lambda y, t=target: 2 * (y - t))
        assert _newton_polish(quad, np.array([y0]), LO, HI)[0] == np.sign(target) * 10.0


def test_newton_polish_takes_a_step_only_if_the_objective_does_not_rise():
    """A narrow bump at the Newton point: the gradient there is smaller but the objective higher, so the step is
    refused (fails on ``or`` for ``and`` and on an allowance of 4 / eps)."""
    def f(y):
        return y ** 2 + 0.1 * np.exp(-y ** 2 / 1e-4)

    def df(y):
        return 2 * y - 0.1 * 2 * y / 1e-4 * np.exp(-y ** 2 / 1e-4)

    assert _newton_polish(_objective(f, df), np.array([0.2]), LO, HI)[0] == 0.2


def _polish_plateau(offset, rise):
    """``(y - 1)^2 / 2``'s gradient with the objective ``offset`` at the start and ``offset + rise`` near 1."""
    def objective(y):
        return (offset + rise if abs(y[0] - 1.0) < 1e-6 else offset), y - 1.0
    return objective


@pytest.mark.parametrize("offset, rise, accepted", [
    (1.0, 4 * EPS, True),
    (1.0, 5 * EPS, False),
    (1e6, 4 * 2.0 ** -33, True),
])
def test_newton_polish_allows_a_rise_of_rounding_size_only(offset, rise, accepted):
    """A polish step may raise the objective by 4 eps max(1, |g|), equality included, and no more (fails on
    ``<``, ``g - 4 eps``, 4 eps / max(1, |g|), 5 eps and max(2, |g|))."""
    y = _newton_polish(_polish_plateau(offset, rise), np.array([1.5]), LO, HI)
    assert y[0] == pytest.approx(1.0, abs=1e-9) if accepted else y[0] == 1.5


@pytest.mark.parametrize("rise, accepted", [(0.001, True), (0.01, False)])
def test_projected_newton_armijo_with_a_clipped_step_that_predicts_a_rise(rise, accepted):
    """With the coupled Hessian [[1, 0.9], [0.9, 1]] and gradient (1, 0.5) at y = (lo + 0.001, 0), the Newton step
    (-2.89, 2.11) is clipped at the lower bound of y_0 and the predicted change turns positive (drop = 1.05): the
    line search then accepts a rise up to 1e-3 drop (fails on 1e-3 / drop and 1.001 drop)."""
    hess = np.array([[1.0, 0.9], [0.9, 1.0]])
    start = np.array([0.001, 0.0])

    def terms(y):
        if np.array_equal(y, start):
            return 0.0, np.array([1.0, 0.5]), hess
        return rise, np.zeros(2), hess

    y = _projected_newton(terms, start, np.array([0.0, -10.0]), np.full(2, 10.0))
    if accepted:
        step1 = -np.linalg.solve(hess, [1.0, 0.5])[1]
        np.testing.assert_allclose(y, [0.0, step1], rtol=1e-12)
    else:
        assert y is None
