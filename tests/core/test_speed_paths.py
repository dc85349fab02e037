"""The fast paths give the numbers of the straightforward float64 computations they replace.

Each test names the fast path and its reference: Newton on log eta against Brent's method, the
Cholesky-first covariance checks against eigenvalues, the cached-precision KL against triangular
solves and the textbook formula, syrk moments against per-sample sums, trmm sampling against
``mean + z L^T``, the float32 candidate-gathering collision kernel against the float64 exact
segment tests, and the bench's loop baselines against the vectorised code (so the bench compares
equal computations).
"""

import numpy as np
import pytest
from scipy.optimize import brentq

from mpadapt import REPS, Gaussian, dual, reps, tasks
from mpadapt.experiments.benchmarks.baselines import (
    _loop_kl,
    loop_hole_reach_collisions,
    loop_reps_tell,
    loop_sample,
)
from mpadapt.gaussian import (
    _eigen_jitter,
    _factor_check,
    factor_or_repair,
    repair_covariance,
    weighted_moments,
)
from mpadapt.tasks import planar

from .references import dual_value, independent_eta, kl_dense, kl_exact, logpdf, logpdf_exact, softmax_weights


def brent_reference(f, epsilon, gamma):
    """The solver before the Newton path: Brent's method on the slope of eq. A.26 in log eta."""
    f = np.asarray(f, float)
    lo, hi = reps.log_eta_bounds(f)

    def slope(x):
        return reps.dual(np.exp(x), f, epsilon, gamma)[1]

    if slope(lo) >= 0:
        return np.exp(lo), False
    if slope(hi) <= 0:
        return np.exp(hi), False
    return np.exp(brentq(slope, lo, hi, xtol=1e-13, rtol=1e-15, maxiter=500)), True


@pytest.mark.parametrize("scale", [1e-6, 1.0, 1e4])
@pytest.mark.parametrize("gamma", [0.0, 0.3, 50.0])
@pytest.mark.parametrize("epsilon", [0.01, 0.5, 3.0, 10.0])
def test_newton_dual_matches_brent(scale, gamma, epsilon):
    """Newton on log eta finds Brent's root to 1e-9 (relative) and the same activity, over scales and gammas."""
    rng = np.random.default_rng(int(1e3 * epsilon + gamma))
    for f in (scale * rng.standard_normal(250), scale * -rng.exponential(size=80),
              scale * np.r_[np.zeros(99), 5.0]):  # Gaussian, skewed, one outlier
        eta, active = reps.solve_dual(f, epsilon, gamma * scale)
        ref, ref_active = brent_reference(f, epsilon, gamma * scale)
        assert active == ref_active
        assert eta == pytest.approx(ref, rel=1e-9)
        if active:
            _, dg = reps.dual(eta, f, epsilon, gamma * scale)
            assert abs(dg) < 1e-9 * max(1.0, epsilon)


def test_dual_slope_and_curvature_are_the_derivatives():
    """The one-pass slope equals eq. A.26 and the curvature the central difference of the slope."""
    rng = np.random.default_rng(3)
    f = rng.standard_normal(300) * 2.0
    fs = f - f.max()
    for gamma in (0.0, 0.7):
        x, h = np.log(0.8), 1e-5
        s, c = dual.dual_slope_and_curvature(x, dual.dual_moments(fs), np.log(f.size), 0.5, gamma)
        assert s == pytest.approx(reps.dual(np.exp(x), f, 0.5, gamma)[1], rel=1e-12)
        num = (reps.dual(np.exp(x + h), f, 0.5, gamma)[1] - reps.dual(np.exp(x - h), f, 0.5, gamma)[1]) / (2 * h)
        assert np.exp(x) * c == pytest.approx(num, rel=1e-6)


def test_solver_falls_back_to_brent(monkeypatch):
    """If the Newton steps report failure, the Brent path gives the same root."""
    f = np.random.default_rng(4).standard_normal(200)
    fast = reps.solve_dual(f, 0.4)
    monkeypatch.setattr(dual, "newton_log_eta", lambda *a, **k: None)
    slow = reps.solve_dual(f, 0.4)
    assert slow[1] == fast[1] and slow[0] == pytest.approx(fast[0], rel=1e-9)


def test_weighted_moments_equal_per_sample_sums():
    """The syrk covariance equals sum_i p_i (x_i - m)(x_i - m)^T / (1 - sum p^2), exactly symmetric."""
    rng = np.random.default_rng(5)
    x = rng.standard_normal((120, 7)) * [1, 2, 3, 4, 5, 6, 1e-3]
    w = rng.exponential(size=120)
    mean, cov = weighted_moments(x, w)
    p = w / w.sum()
    m_ref = sum(p[i] * x[i] for i in range(len(p)))
    c_ref = sum(p[i] * np.outer(x[i] - m_ref, x[i] - m_ref) for i in range(len(p))) / (1 - p @ p)
    np.testing.assert_allclose(mean, m_ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(cov, c_ref, rtol=1e-11, atol=1e-17)
    assert np.array_equal(cov, cov.T)


def _spd(rng, d, cond):
    q, _ = np.linalg.qr(rng.standard_normal((d, d)))
    lam = np.geomspace(1.0, 1.0 / cond, d)
    a = (q * lam) @ q.T
    return 0.5 * (a + a.T)


def _meets_floor(cov, min_rcond=1e-12):
    eig = np.linalg.eigvalsh(cov)
    return eig[0] >= min_rcond * eig[-1]


@pytest.mark.parametrize("cond", [1e2, 1e8, 1e11, 1e13, 1e18])
def test_cholesky_first_checks_agree_with_eigenvalues(cond):
    """factor_or_repair: no jitter where the eigenvalues need none and the estimate can show it; otherwise a
    jitter between the eigenvalue answer and 1.1 sqrt(d) times the floor, and the result meets the floor."""
    rng = np.random.default_rng(int(np.log10(cond)))
    d = 30
    a = _spd(rng, d, cond)
    eig = np.linalg.eigvalsh(a)
    eig_jitter = _eigen_jitter(a, 1e-12)
    fixed, rep = repair_covariance(a)  # the exact path: the smallest jitter
    assert (rep.action == "jitter") == (eig_jitter > 0) == (cond > 1e12)
    assert rep.jitter == pytest.approx(eig_jitter, rel=1e-9, abs=0)
    cov, chol, rep2 = factor_or_repair(a.copy())
    np.testing.assert_allclose(chol @ chol.T, cov, rtol=0, atol=1e-12)
    assert chol.flags.f_contiguous and np.array_equal(chol, np.tril(chol))
    if cond <= 1e8:  # clearly fine: exactly the input, no jitter
        assert rep2.action == "none" and np.array_equal(cov, a)
    if cond > 1e12:  # certainly needs one
        assert rep2.action == "jitter"
    if rep2.action == "jitter":
        assert eig_jitter <= rep2.jitter <= 1.1 * np.sqrt(d) * 1e-12 * eig[-1] * (1 + 1e-9)
        np.testing.assert_array_equal(cov, a + rep2.jitter * np.eye(d))
    assert _meets_floor(cov)
    if _factor_check(a.copy(), 1e-12)[1] == "fine":  # the estimate cleared the threshold by 1000
        assert cond <= 1e9


@pytest.mark.parametrize("n, d, spread", [(500, 400, 8.0), (30, 40, 3.0), (200, 60, 30.0)])
def test_rank_deficient_weighted_covariances_are_jittered_without_eigenvalues(n, d, spread, monkeypatch):
    """Weighted covariances with fewer effective samples than dimensions (REPS at 400 x 500) get the bounded
    jitter, meet the floor, and never reach the eigendecomposition."""
    import mpadapt.gaussian as gaussian

    rng = np.random.default_rng(d)
    x = rng.standard_normal((n, d)) @ np.diag(np.geomspace(1.0, 1e-3, d))
    p = np.exp(spread * rng.standard_normal(n))  # effective sample size far below d
    mean, cov = weighted_moments(x, p)
    monkeypatch.setattr(gaussian._covariance, "_eigen_jitter",
                        lambda *a: pytest.fail("eigendecomposition on the fast path"))
    fixed, chol, rep = factor_or_repair(cov)
    assert rep.action == "jitter"
    eig_max = np.linalg.eigvalsh(cov)[-1]
    assert 1.1e-12 * eig_max <= rep.jitter <= 1.1e-12 * min(np.sqrt(d), 2.0) * eig_max  # ||cov||_F <= 2 eig_max here
    assert _meets_floor(fixed)
    np.testing.assert_allclose(chol @ chol.T, fixed, rtol=0, atol=1e-13 * np.abs(fixed).max())


def test_eigenvalue_bounds_bracket_the_spectrum():
    """The inverse-iteration bound is >= eig_min, within 2x of it after three steps on a dense geometric
    spectrum and within 1e-3 when eig_min is separated; the power-iteration bound is <= eig_max; the pair
    proves a repair that max(diag) alone would miss."""
    from mpadapt.gaussian import _eig_max_lower, _eig_min_upper

    rng = np.random.default_rng(9)
    for cond in (1e3, 1e9, 1e14):
        for separated in (False, True):
            q, _ = np.linalg.qr(rng.standard_normal((50, 50)))
            lam = np.geomspace(1.0, 1.0 / cond, 50)
            if separated:
                lam[-1] = lam[-2] / 10.0
            a = (q * lam) @ q.T
            a = 0.5 * (a + a.T)
            eig = np.linalg.eigvalsh(a)
            small = _eig_min_upper(np.linalg.cholesky(a))
            rounding = 50 * 2.2e-16 * eig[-1]  # eigvalsh's own absolute accuracy
            assert eig[0] - rounding <= small <= (1.001 if separated else 2.0) * eig[0] + rounding
            assert np.max(np.diag(a)) <= _eig_max_lower(a) <= eig[-1] * (1 + 1e-12)
    # a spectrum whose largest eigenvalue is spread over all coordinates: max(diag) is 50 x too small
    v = np.ones(50) / np.sqrt(50)
    a = 1e-13 * np.eye(50) + np.outer(v, v)
    assert np.max(np.diag(a)) == pytest.approx(0.02, rel=1e-9)
    assert _eig_max_lower(a) == pytest.approx(1.0, rel=1e-9)


def test_sum_of_squares_in_any_memory_order_and_the_inverse_trace():
    """``_sum_of_squares`` and ``_frobenius_inner`` read C, Fortran and strided arrays alike (relative 1e-13);
    ``tr(Sigma^-1)`` from the (Fortran-ordered) inverse factor equals ``trace(inv(Sigma))``."""
    from mpadapt.gaussian import _frobenius_inner, _sum_of_squares

    rng = np.random.default_rng(7)
    a = rng.standard_normal((37, 23))
    ref = float(np.sum(a * a))
    for view in (a, np.asfortranarray(a), a[::2, 1::3], a.T, np.zeros((0, 4))):
        assert _sum_of_squares(view) == pytest.approx(float(np.sum(view * view)), rel=1e-14, abs=0.0)
    assert _sum_of_squares(a) == pytest.approx(ref, rel=1e-14)
    b = rng.standard_normal((37, 23))
    for x, y in ((a, b), (np.asfortranarray(a), np.asfortranarray(b)), (a, np.asfortranarray(b)), (a[::2], b[::2])):
        assert _frobenius_inner(x, y) == pytest.approx(float(np.sum(x * y)), rel=1e-13)
    cov = _spd(rng, 60, 1e6)
    g = Gaussian(np.zeros(60), cov)
    assert g._inverse_factor().flags.f_contiguous
    assert g.inverse_trace() == pytest.approx(float(np.trace(np.linalg.inv(cov))), rel=1e-9)


def test_inverse_iteration_stopping_early_answers_the_same_question():
    """``_eig_min_upper(..., below=b) < b`` equals the full run's answer, and the early bound is one
    of the full run's (the bound only falls), on 200 random spectra around the threshold."""
    from mpadapt.gaussian import _eig_min_upper

    rng = np.random.default_rng(11)
    agree = 0
    for _ in range(200):
        d = int(rng.integers(2, 40))
        a = _spd(rng, d, 10 ** rng.uniform(0, 14))
        chol = np.linalg.cholesky(a)
        full = _eig_min_upper(chol, iterations=6)
        below = full * 10 ** rng.uniform(-0.3, 0.3)
        early = _eig_min_upper(chol, iterations=6, below=below)
        assert (early < below) == (full < below)
        assert early >= full
        agree += early == full
    assert 0 < agree < 200  # both outcomes occur: some runs stopped early


@pytest.mark.parametrize("d", [0, 1, 5, 64, 65, 130, 257])
def test_lower_triangular_inverse_equals_numpys(d):
    """The blocked trmm inverse equals numpy's inverse (relative 1e-12), lower triangular, Fortran order."""
    from mpadapt.gaussian import lower_triangular_inverse

    rng = np.random.default_rng(d)
    chol = np.linalg.cholesky(_spd(rng, d, 1e4)) if d > 1 else np.full((d, d), 1.7)
    inv = lower_triangular_inverse(chol)
    assert inv.shape == (d, d) and inv.flags.f_contiguous
    if d:
        ref = np.linalg.inv(chol)
        np.testing.assert_allclose(inv, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
        assert np.array_equal(inv, np.tril(inv))


def test_whitening_by_the_inverse_factor_equals_triangular_solves():
    """logpdf through L^-1 (trmm, n >= d or cached) equals the triangular-solve path and the textbook density."""
    from scipy.stats import multivariate_normal

    rng = np.random.default_rng(4)
    d = 12
    g = Gaussian(rng.standard_normal(d), _spd(rng, d, 1e6))
    x_many, x_few = rng.standard_normal((40, d)), rng.standard_normal((3, d))
    ref = multivariate_normal(g.mean, g.cov)
    assert g._inv_chol is None
    few_solve = g.logpdf(x_few)  # n < d: triangular solves, no inverse computed
    assert g._inv_chol is None
    np.testing.assert_allclose(g.logpdf(x_many), ref.logpdf(x_many), rtol=1e-10)  # computes L^-1
    assert g._inv_chol is not None
    np.testing.assert_allclose(g.logpdf(x_few), few_solve, rtol=1e-11)  # now through the cached inverse
    assert g.inverse_trace() == pytest.approx(np.trace(np.linalg.inv(g.cov)), rel=1e-9)


@pytest.mark.parametrize("d", [1, 5, 60])
def test_kl_with_cached_precision_equals_triangular_and_textbook(d):
    """KL via the cached precision equals the triangular-solve formula and the explicit-inverse formula."""
    rng = np.random.default_rng(d)
    p = Gaussian(rng.standard_normal(d), _spd(rng, d, 1e3) if d > 1 else [[0.3]])
    q = Gaussian(rng.standard_normal(d), _spd(rng, d, 1e4) if d > 1 else [[2.0]])
    fast = p.kl(q)
    from scipy.linalg import solve_triangular

    a = solve_triangular(q.chol, p.chol, lower=True)
    dm = solve_triangular(q.chol, q.mean - p.mean, lower=True)
    tri = 0.5 * (q.logdet - p.logdet + np.sum(a * a) + dm @ dm - d)
    assert fast == pytest.approx(tri, rel=1e-10)
    assert fast == pytest.approx(_loop_kl(p, q), rel=1e-9)
    assert p.kl(p) == pytest.approx(0.0, abs=1e-10)


def test_trmm_sampling_equals_mean_plus_z_lt():
    """Full-support sampling (BLAS trmm) gives mean + z L^T for the same normals, and loop_sample too."""
    rng = np.random.default_rng(7)
    g = Gaussian(rng.standard_normal(9), _spd(rng, 9, 50.0))
    x = g.sample(33, np.random.default_rng(1))
    z = np.random.default_rng(1).standard_normal((33, 9))
    np.testing.assert_allclose(x, g.mean + z @ g.chol.T, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(loop_sample(g, 33, np.random.default_rng(1)), x, rtol=1e-13, atol=1e-14)
    assert x.flags.c_contiguous and x.shape == (33, 9)


@pytest.mark.parametrize("n", [30, 400])
def test_weighted_update_fast_path_equals_repair_path(n):
    """weighted_update's one-factorisation path equals weighted_moments + its jitter + Gaussian (ok and jitter
    cases); its jitter is at least the eigenvalue answer and at most 1.1 sqrt(d) times the floor."""
    rng = np.random.default_rng(n)
    d = 40
    old = Gaussian(np.zeros(d), np.eye(d))
    x = old.sample(n, rng)
    p = np.exp(rng.standard_normal(n) * 3)
    p /= p.sum()
    new, status, jitter = reps._weighted_update(old, x, p)
    mean, cov = weighted_moments(x, p)
    _, rep = repair_covariance(cov)  # the exact (smallest) jitter
    assert status == rep.action.replace("none", "ok") == ("jitter" if n == 30 else "ok")  # 30 samples, 40 dims
    assert rep.jitter <= jitter <= 1.1 * np.sqrt(d) * 1e-12 * np.linalg.eigvalsh(cov)[-1]
    ref = Gaussian(mean, cov + jitter * np.eye(d))
    np.testing.assert_array_equal(new.mean, ref.mean)
    np.testing.assert_array_equal(new.cov, ref.cov)
    # log det of a jittered covariance (condition 1e12) is only defined to about 1e-8 relative: two
    # Cholesky implementations (LAPACK potrf here, numpy's in Gaussian) differ by that much
    assert new.kl(old) == pytest.approx(ref.kl(old), rel=1e-12 if n == 400 else 1e-7)


def test_loop_baseline_does_what_reps_tell_does():
    """The bench's per-sample baseline step equals REPS.tell (eta, mean, covariance, info KLs)."""
    rng = np.random.default_rng(11)
    d = 6
    pd = Gaussian(np.zeros(d), np.eye(d))
    for gamma in (0.0, 1.0):
        opt = REPS(Gaussian(np.full(d, 0.2), 2 * np.eye(d)), 0.5, target=pd, gamma=gamma)
        x = opt.ask(80, rng)
        r = -np.sum((x - 1) ** 2, axis=1)
        old = opt.policy
        info = opt.tell(x, r)
        ref, ref_info = loop_reps_tell(old, x, r, 0.5, gamma, pd)
        assert info["eta_w"] == pytest.approx(ref_info["eta_w"], rel=1e-8)
        np.testing.assert_allclose(opt.policy.mean, ref.mean, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(opt.policy.cov, ref.cov, rtol=1e-7, atol=1e-10)
        assert info["kl_step"] == pytest.approx(ref_info["kl_step"], rel=1e-7)
        assert info["kl_target"] == pytest.approx(ref_info["kl_target"], rel=1e-7)


def test_fused_float32_collisions_equal_float64_exact_tests():
    """The float32 kernel with gathered candidates agrees with float64 segment tests (all but a few steps)."""
    task = tasks.make("hole_reach", n_steps=60)
    rng = np.random.default_rng(2)
    w = task.init_policy_w().sample(300, rng)
    a = task.init_policy_a().sample(300, rng)
    wp = task.combined_weights(w, a, np.random.default_rng(1))
    exact = task.step_collisions(task.joint_trajectories(wp))  # float64, planar.segment_collisions
    cum = np.cumsum(wp.reshape(300, 5, task.n_basis), axis=1)
    fast32 = planar.step_collisions_from_weights(cum.astype(np.float32), task._phi32, task._lengths32, task.hole_x,
                                                 task.hole_width, task.hole_depth, task.obstacle, chunk=37)
    fast64 = planar.step_collisions_from_weights(cum, task.basis.phi.T, task.link_lengths, task.hole_x,
                                                 task.hole_width, task.hole_depth, task.obstacle, chunk=37)
    assert 0.05 < exact.mean() < 0.95
    np.testing.assert_array_equal(fast64, exact)
    assert np.sum(fast32 != exact) <= 3
    np.testing.assert_array_equal(task.evaluate_weights(wp)["collision"], fast32.any(1))
    # the per-sample loop baseline of the bench computes the same collisions
    np.testing.assert_array_equal(loop_hole_reach_collisions(task, wp[:5]), exact[:5])


def test_box_reach_prune_keeps_a_box_in_reach_of_the_first_link():
    """A box within the first link's reach is still tested for that link (the prune is exact)."""
    phi = np.zeros((1, 5, 3))  # all links along +x
    hit = planar.step_collisions(phi, np.ones(5), 20.0, 0.5, 1.0, obstacle=(0.4, -0.1, 0.6, 0.1))
    assert hit.all()
    hit = planar.step_collisions(phi, np.ones(5), 20.0, 0.5, 1.0, obstacle=(5.5, -0.1, 6.0, 0.1))
    assert not hit.any()  # out of reach of every link


def _step_kl_reference(new, old, status):
    """KL(new || old) without the package: explicit inverse (float64) for a well-conditioned step, 40 digits
    (mpmath) after a jitter, where float64 routes agree only to ~1e-7 (condition ~1e12)."""
    ref = kl_exact if status == "jitter" else kl_dense
    return ref(new.mean, new.cov, old.mean, old.cov)


class _PathSpy:
    """Records which fast paths a tell took: the O(n d) KL from ask's normals, and the Gaussians whose logpdf
    was evaluated (the fast log q never evaluates the sampling policy's)."""

    def __init__(self, monkeypatch):
        self.normals_kl, self.logpdf_of = 0, []
        real_kl, real_logpdf = reps._kl_step_from_normals, Gaussian.logpdf

        def kl_spy(*args, **kwargs):
            self.normals_kl += 1
            return real_kl(*args, **kwargs)

        def logpdf_spy(g, x):
            self.logpdf_of.append(g)
            return real_logpdf(g, x)

        monkeypatch.setattr(reps, "_kl_step_from_normals", kl_spy)
        monkeypatch.setattr(Gaussian, "logpdf", logpdf_spy)

    def reset(self):
        self.normals_kl, self.logpdf_of = 0, []

    def evaluated(self, g):
        return any(h is g for h in self.logpdf_of)


@pytest.mark.parametrize("n, delta, gamma", [(300, 0.0, 0.0), (300, 0.3, 1.0), (25, 0.0, 0.0), (25, 0.5, 1.0)])
def test_kl_step_from_the_normals_of_ask_equals_the_gaussian_kl(n, delta, gamma, monkeypatch):
    """tell's O(n d) kl_step from ask's normals fires on every unchanged batch (asserted, not assumed) and equals
    KL(new || old) computed without the package (explicit inverse; 40-digit arithmetic after a jitter) to 1e-12
    (1e-6 after a jitter); log q from the normals equals scipy's logpdf (40 digits for a jittered policy, which
    scipy refuses) to 1e-10, and tell never evaluates the policy's own logpdf.  Fails if tell ignores the
    normals (the spy sees no fast KL), if the normals' KL drops the jitter term tr(Sigma_old^-1) jitter / 2, the
    limiter's delta d, or the unbiased normaliser."""
    d = 30
    rng = np.random.default_rng(n)
    pd = Gaussian(np.zeros(d), np.eye(d))
    opt = REPS(Gaussian(np.full(d, 0.1), _spd(rng, d, 10.0)), 0.5, target=pd, gamma=gamma, delta=delta)
    spy = _PathSpy(monkeypatch)
    for _ in range(3):
        x = opt.ask(n, rng)
        z = opt._asked.of(x, opt.policy)
        assert z is not None
        log_q = (logpdf_exact if opt.policy.jitter else logpdf)(opt.policy.mean, opt.policy.cov, x)
        np.testing.assert_allclose(opt.log_ratio(x, z), logpdf(pd.mean, pd.cov, x) - log_q if gamma else 0.0,
                                   rtol=1e-10, atol=1e-9)
        old = opt.policy
        spy.reset()
        info = opt.tell(x, -np.sum((x - 1) ** 2, axis=1))
        assert info["update"] == ("jitter" if n < d and delta == 0 else "ok")
        assert spy.normals_kl == 1 and not spy.evaluated(old)  # both fast paths fired
        ref = _step_kl_reference(opt.policy, old, info["update"])
        assert info["kl_step"] == pytest.approx(ref, rel=1e-6 if info["update"] == "jitter" else 1e-12)


def test_samples_changed_after_ask_use_the_general_kl(monkeypatch):
    """Samples edited in place after ask are noticed: tell takes the general path (no normals' KL, log q from the
    policy's logpdf), and kl_step equals the explicit-inverse KL (1e-12).  Fails if the edit goes unnoticed (the
    normals' KL of the unedited samples is off by 0.2 here)."""
    d = 8
    rng = np.random.default_rng(1)
    pd = Gaussian(np.zeros(d), 2.0 * np.eye(d))
    opt = REPS(Gaussian(np.zeros(d), np.eye(d)), 0.5, target=pd, gamma=0.5)
    spy = _PathSpy(monkeypatch)
    x = opt.ask(50, rng)
    x[:, 0] += 1.0
    assert opt._asked.of(x, opt.policy) is None
    old = opt.policy
    info = opt.tell(x, -np.sum(x ** 2, axis=1))
    assert spy.normals_kl == 0 and spy.evaluated(old)
    assert info["kl_step"] == pytest.approx(kl_dense(opt.policy.mean, opt.policy.cov, old.mean, old.cov), rel=1e-12)
    y = opt.ask(50, rng)
    assert opt._asked.of(y.copy(), opt.policy) is not None  # an unchanged copy: its normals still hold
    assert opt._asked.of(y[:10], opt.policy) is None  # a subset: general path


@pytest.mark.parametrize("expectation_term", [False, True])
@pytest.mark.parametrize("estimator", ["joint", "mean"])
def test_adapter_kl_steps_from_the_normals_equal_the_gaussian_kls(estimator, expectation_term, monkeypatch):
    """The Adapter's log q and KL steps, from ask's normals and (after an edit) from the general path, against
    references written without the package.  log q: the joint dual reported in info equals eq. 2.6 evaluated
    here at the reported temperatures with ``f = R + gamma (log pi_d - log q)`` from scipy's logpdf (1e-10; a
    log q off by a constant shifts it by gamma times that constant), and without the expectation term the
    temperatures are the independent roots of the two REPS duals (1e-9).  KL steps: KL(new || old) of both
    sub-policies by explicit inverses (1e-11).  The fast paths fire on the unchanged rounds and not on the
    edited one (asserted).  Fails if log q from the normals drops log det Sigma (the dual moves by gamma times
    that) or weighs ||z||^2 by 1.01 (both passed the earlier version of this test, which compared kl_step with
    the policy's own kl and never looked at log q), if tell ignores the normals, or if the normals' KL drops
    its mean term."""
    from mpadapt import Adapter

    d, d_a = 12, 3
    rng = np.random.default_rng(5)
    pd = Gaussian(np.zeros(d), _spd(rng, d, 10.0))
    opt = Adapter(Gaussian(np.full(d, 0.1), np.eye(d)), Gaussian(np.full(d_a, 0.5), 0.1 * np.eye(d_a)), pd,
                  gamma=0.3, epsilon_w=0.5, epsilon_a=0.4, reward_estimator=estimator,
                  expectation_term=expectation_term)
    spy = _PathSpy(monkeypatch)
    for edit in (False, False, True):
        w, a = opt.ask(80, rng)
        n = opt._n
        assert (opt._asked_w.of(w[:n], opt.policy_w) is not None) and (opt._asked_a.of(a[:n], opt.policy_a)
                                                                       is not None)
        if edit:
            w[:n, 0] += 1e-3  # the caller changed the samples: the normals must not be used
            assert opt._asked_w.of(w[:n], opt.policy_w) is None
        old_w, old_a = opt.policy_w, opt.policy_a
        r = -np.sum((w - 1) ** 2, 1) - np.sum(a ** 2, 1)
        spy.reset()
        info = opt.tell(w, a, r)
        # the fast paths: pi(w)'s KL from the normals only when unedited, lambda(a)'s always; log q likewise
        assert spy.normals_kl == (1 if edit else 2) and spy.evaluated(old_w) == edit
        r_joint, r_w, r_a = (r, r, r) if estimator == "joint" else (r[:n], r[n:2 * n], r[2 * n:])
        f_w = r_w + 0.3 * (logpdf(pd.mean, pd.cov, w[:n]) - logpdf(old_w.mean, old_w.cov, w[:n]))
        eta_w, eta_a = info["eta_w"], info["eta_a"]
        g = dual_value(eta_w, f_w, 0.5, 0.3) + dual_value(eta_a, r_a, 0.4, 0.0)  # eq. 2.6, the two log terms
        if expectation_term:  # - E[R] by self-normalised importance weights psi ~ phi_w phi_a (eq. 2.8, A.41)
            g -= softmax_weights(f_w / (0.3 + eta_w) + r_a / eta_a, 1.0) @ r_joint
        else:
            assert eta_w == pytest.approx(independent_eta(f_w, 0.5, 0.3), rel=1e-9)
            assert eta_a == pytest.approx(independent_eta(r_a, 0.4, 0.0), rel=1e-9)
        assert info["dual"] == pytest.approx(g, rel=1e-10)
        for new, old, key in ((opt.policy_w, old_w, "kl_step"), (opt.policy_a, old_a, "kl_step_a")):
            assert info[key] == pytest.approx(kl_dense(new.mean, new.cov, old.mean, old.cov), rel=1e-11), key


def test_suspected_repair_is_proven_from_the_jittered_factor_and_changes_nothing(monkeypatch):
    """factor_or_repair(suspect=True) gives exactly the result of the usual path; on a rank-deficient weighted
    covariance it proves the repair from the jittered factor without factorising the matrix itself, and on
    a well-conditioned one it falls back to the usual path (no jitter)."""
    import mpadapt.gaussian as gaussian

    rng = np.random.default_rng(8)
    d, n = 60, 250
    x = rng.standard_normal((n, d)) @ np.diag(np.geomspace(1.0, 1e-5, d))
    _, deficient = weighted_moments(x, np.exp(12.0 * rng.standard_normal(n)))  # ESS far below d
    _, fine = weighted_moments(rng.standard_normal((n, d)))
    for cov in (deficient, fine):
        ref = factor_or_repair(cov.copy())
        got = factor_or_repair(cov.copy(), suspect=True)
        assert got[2] == ref[2]
        np.testing.assert_array_equal(got[0], ref[0])
        np.testing.assert_array_equal(got[1], ref[1])
    assert factor_or_repair(deficient)[2].action == "jitter" and factor_or_repair(fine)[2].action == "none"
    monkeypatch.setattr(gaussian._covariance, "_factor_check",
                        lambda *a, **k: pytest.fail("factorised the matrix itself"))
    assert factor_or_repair(deficient.copy(), suspect=True)[2].action == "jitter"


def test_reps_tries_the_repair_first_only_after_a_repair(monkeypatch):
    """REPS passes suspect=True exactly when the previous update was jittered (Gaussian.jitter)."""
    d = 40
    opt = REPS(Gaussian(np.zeros(d), np.eye(d)), 0.5)
    rng = np.random.default_rng(3)
    seen = []
    real = reps.factor_or_repair

    def spy(cov, **kwargs):
        seen.append(kwargs.get("suspect"))
        return real(cov, **kwargs)

    monkeypatch.setattr(reps, "factor_or_repair", spy)
    statuses = []
    for _ in range(4):
        x = opt.ask(30, rng)  # 30 samples in 40 dimensions: every update is repaired
        statuses.append(opt.tell(x, -np.sum((x - 1) ** 2, axis=1))["update"])
    assert statuses == ["jitter"] * 4
    assert seen == [False, True, True, True]
    assert opt.policy.jitter > 0
