"""Movement primitives from radial basis functions (eq. 2.1) and their demonstration prior.

A trajectory of ``n_dofs`` joints over ``n_steps`` time steps is
``y_t = Phi_t w_j`` per joint ``j`` with the basis of eq. 2.1,
``phi_i(t) = exp(-k (t - c_i)^2)``, on the phase ``t`` in [0, 1].  Weights are
joint-major: ``w = [w_joint0 (n_basis), w_joint1 (n_basis), ...]``, so a weight
vector of length ``n_dofs * n_basis`` reshapes to ``(n_dofs, n_basis)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .gaussian import Gaussian, repair_covariance

__all__ = [
    "RBFBasis", "fit_weights", "learn_demo_policy", "demo_covariance", "shrinkage_intensity", "trajectory_kl",
    "trajectory_moments", "PRIORS", "project_onto_basis", "acceleration_gram",
]


class RBFBasis:
    """Radial basis functions on a phase grid, eq. 2.1.

    Parameters
    ----------
    n_basis : int
        Number of basis functions ``S`` per degree of freedom.
    n_steps : int
        Number of time steps ``T``; the phase is ``linspace(0, 1, n_steps)``.
    width : float, optional
        ``k`` in eq. 2.1.  Default ``1 / (2 h^2)`` with ``h`` the spacing of the
        centres, so that neighbouring basis functions cross at ``exp(-1/8)``.
    centers : array, shape (n_basis,), optional
        Default: evenly spaced on ``[-margin, 1 + margin]`` with
        ``margin = 0.5 h0`` (``h0 = 1 / (n_basis - 1)``), so that the first and
        last time steps are covered as well as the middle.
    normalized : bool
        Divide each time step's basis vector by its sum (as in ProMPs).
    duration : float
        Length of the movement in seconds; derivatives are per second.

    Attributes
    ----------
    phi : array, shape (n_steps, n_basis)
    dphi, ddphi : array, shape (n_steps, n_basis)
        First and second time derivatives of the basis (analytic).
    """

    def __init__(self, n_basis: int, n_steps: int, width: float | None = None, centers: ArrayLike | None = None,
                 normalized: bool = False, duration: float = 1.0) -> None:
        if int(n_basis) < 1:
            raise ValueError(f"n_basis must be >= 1, got {n_basis}")
        if int(n_steps) < 2:
            raise ValueError(f"n_steps must be >= 2, got {n_steps}")
        self.n_basis, self.n_steps = int(n_basis), int(n_steps)
        self.normalized, self.duration = bool(normalized), float(duration)
        if centers is None:
            h0 = 1.0 / max(self.n_basis - 1, 1)
            margin = 0.5 * h0 if self.n_basis > 1 else 0.0
            centers = np.linspace(-margin, 1.0 + margin, self.n_basis)
        self.centers = np.asarray(centers, dtype=float)
        if self.centers.shape != (self.n_basis,):
            raise ValueError(f"centers must have shape ({self.n_basis},), got {self.centers.shape}")
        h = np.diff(self.centers).mean() if self.n_basis > 1 else 1.0
        self.width = float(width) if width is not None else 1.0 / (2.0 * h * h)
        self.t = np.linspace(0.0, 1.0, self.n_steps)
        self.phi, self.dphi, self.ddphi = self._evaluate(self.t)

    def _evaluate(self, t):
        """Basis values and analytic time derivatives at phases ``t`` (n,) -> 3 x (n, S)."""
        k, c = self.width, self.centers
        d = t[:, None] - c[None, :]
        b = np.exp(-k * d * d)  # eq. 2.1
        db = -2.0 * k * d * b
        ddb = (4.0 * k * k * d * d - 2.0 * k) * b
        if self.normalized:
            s = b.sum(1, keepdims=True)
            ds = db.sum(1, keepdims=True)
            dds = ddb.sum(1, keepdims=True)
            n = b / s
            dn = (db - n * ds) / s
            ddn = (ddb - 2.0 * dn * ds - n * dds) / s
            b, db, ddb = n, dn, ddn
        scale = 1.0 / self.duration
        return b, db * scale, ddb * scale * scale

    # -------------------------------------------------------------- mappings
    def n_params(self, n_dofs: int) -> int:
        """int: length of a joint-major weight vector for ``n_dofs`` joints."""
        return self.n_basis * int(n_dofs)

    def trajectories(self, w: ArrayLike, n_dofs: int, derivative: int = 0) -> np.ndarray:
        """Map weights to joint trajectories.

        Parameters
        ----------
        w : array, shape (n_samples, n_dofs * n_basis) or (n_dofs * n_basis,)
        n_dofs : int
        derivative : {0, 1, 2}
            Positions, velocities or accelerations.

        Returns
        -------
        y : array, shape (n_samples, n_steps, n_dofs) (or (n_steps, n_dofs) for a single w)
        """
        w = np.asarray(w)
        if w.dtype.kind not in "f":
            w = w.astype(float)
        single = w.ndim == 1
        wm = w.reshape(-1, int(n_dofs), self.n_basis)
        basis = (self.phi, self.dphi, self.ddphi)[derivative].astype(w.dtype, copy=False)
        y = np.matmul(basis, wm.transpose(0, 2, 1))  # eq. 2.1 for every joint
        return y[0] if single else y

    def trajectory_distribution(self, policy: Gaussian, n_dofs: int,
                                derivative: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Mean and marginal standard deviation of the trajectories of a weight Gaussian.

        Parameters
        ----------
        policy : Gaussian
            Over joint-major weights, dimension ``n_dofs * n_basis``.
        n_dofs : int
        derivative : {0, 1, 2}
            Positions, velocities or accelerations.

        Returns
        -------
        mean, std : array, shape (n_steps, n_dofs)
            The band ``mean +- 2 std`` holds about 95 % of the trajectories per step.
        """
        return trajectory_moments((self.phi, self.dphi, self.ddphi)[derivative], policy, n_dofs)


def trajectory_moments(phi: np.ndarray, policy: Gaussian, n_dofs: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean and marginal standard deviation of ``y = Phi w`` per joint (eq. A.3 with M = Phi).

    Parameters
    ----------
    phi : array, shape (n_steps, n_basis)
        A basis matrix (or one of its derivatives), e.g. read back from the store.
    policy : Gaussian
        Over joint-major weights, dimension ``n_dofs * n_basis``.
    n_dofs : int

    Returns
    -------
    mean, std : array, shape (n_steps, n_dofs)
    """
    n_dofs, n_basis = int(n_dofs), phi.shape[1]
    mean = phi @ np.asarray(policy.mean).reshape(n_dofs, n_basis).T
    cov = np.asarray(policy.cov).reshape(n_dofs, n_basis, n_dofs, n_basis)
    var = np.einsum("ts,jsjr,tr->tj", phi, cov, phi)  # Var y_tj = phi_t^T Sigma_jj phi_t
    return mean, np.sqrt(np.maximum(var, 0.0))


def fit_weights(basis: RBFBasis, y: ArrayLike, ridge: float = 1e-6) -> np.ndarray:
    """Ridge-regression weights of one or many trajectories.

    Solves ``min_w ||Phi w_j - y_j||^2 + ridge ||w_j||^2`` per joint, i.e.
    ``w_j = (Phi^T Phi + ridge I)^{-1} Phi^T y_j``.

    Parameters
    ----------
    basis : RBFBasis
    y : array, shape (n_demos, n_steps, n_dofs) or (n_steps, n_dofs)
    ridge : float
        Tikhonov regulariser; small values keep the fit faithful, large ones smooth.

    Returns
    -------
    w : array, shape (n_demos, n_dofs * n_basis) or (n_dofs * n_basis,)
        Joint-major.
    """
    y = np.asarray(y, dtype=float)
    single = y.ndim == 2
    y3 = y[None] if single else y
    if y3.shape[1] != basis.n_steps:
        raise ValueError(f"trajectories have {y3.shape[1]} steps, the basis has {basis.n_steps}")
    phi = basis.phi
    gram = phi.T @ phi + ridge * np.eye(basis.n_basis)
    rhs = np.einsum("ts,ntj->nsj", phi, y3)  # Phi^T y, (n, S, n_dofs)
    w = np.linalg.solve(gram, rhs)  # (n, S, n_dofs)
    w = w.transpose(0, 2, 1).reshape(y3.shape[0], -1)  # joint-major
    return w[0] if single else w


#: Demonstration priors of :func:`learn_demo_policy` (the config key ``task.prior``).
PRIORS = ("shrinkage", "floor", "ridge")


def shrinkage_intensity(w: ArrayLike) -> float:
    """Analytic shrinkage intensity towards the diagonal (Schaefer & Strimmer 2005, target "D").

    The covariance estimate ``(1 - rho) S + rho diag(S)`` keeps every weight's
    demonstrated variance and shrinks the correlations by ``1 - rho``.  The
    intensity that minimises the expected squared error is estimated from the
    standardised samples ``x`` as
    ``rho = sum_{i != j} Var(r_ij) / sum_{i != j} r_ij^2`` with ``r`` the sample
    correlations and ``Var(r_ij) = n / (n - 1)^3 sum_k (x_ki x_kj - mean_k(x_ki x_kj))^2``.

    Parameters
    ----------
    w : array, shape (n_demos, n_params)
        Fitted weights of the demonstrations, ``n_demos >= 2``.

    Returns
    -------
    rho : float in [0, 1]
        1 when fewer than two weights vary (nothing to correlate).

    References
    ----------
    J. Schaefer, K. Strimmer, "A shrinkage approach to large-scale covariance
    matrix estimation", Stat. Appl. Genet. Mol. Biol. 4(1), 2005, Table 1 target D.
    """
    w = np.asarray(w, dtype=float)
    n = w.shape[0]
    sd = w.std(0, ddof=1)
    vary = sd > 0
    if n < 3 or np.count_nonzero(vary) < 2:
        return 1.0
    x = (w[:, vary] - w[:, vary].mean(0)) / sd[vary]
    prods = x[:, :, None] * x[:, None, :]  # (n, p, p): x_ki x_kj
    r = prods.sum(0) / (n - 1)  # sample correlations
    var_r = n / (n - 1) ** 3 * ((prods - prods.mean(0)) ** 2).sum(0)
    off = ~np.eye(r.shape[0], dtype=bool)
    denom = float(np.sum(r[off] ** 2))
    if denom <= 0.0:
        return 1.0
    return float(np.clip(np.sum(var_r[off]) / denom, 0.0, 1.0))


def demo_covariance(w: ArrayLike, n_dofs: int, prior: str = "shrinkage", strength: float | str = "auto",
                    cov_reg: float = 1e-6) -> np.ndarray:
    """Covariance of the demonstration prior from the demonstrations' fitted weights.

    With fewer demonstrations than weights the sample covariance ``S`` is
    singular: 10 demonstrations span 9 of the 50 hole-reaching weights.  A KL
    to a Gaussian with ``S + 1e-6 I`` then measures the regulariser, not the
    demonstrations.  The priors give the directions that the demonstrations do
    not span a variance on the scale of the demonstrated variation:

    ``"shrinkage"`` (default)
        ``(1 - rho) S + rho diag(S)``: every weight keeps its demonstrated
        variance, correlations shrink by ``1 - rho``.  ``strength="auto"``
        estimates ``rho`` (:func:`shrinkage_intensity`); a number in [0, 1]
        sets it.
    ``"floor"``
        ``S + strength * v_j I`` on the block of joint ``j``, with ``v_j`` the
        mean demonstrated weight variance of that joint (``strength > 0``).
    ``"ridge"``
        ``S`` alone (the numerical ``cov_reg`` only): the demonstrations'
        own, nearly singular distribution.

    ``cov_reg * I`` is added in every case, to keep the matrix numerically
    positive definite.

    Parameters
    ----------
    w : array, shape (n_demos, n_dofs * n_basis)
        Joint-major fitted weights.
    n_dofs : int
    prior : {"shrinkage", "floor", "ridge"}
    strength : "auto", float or None
        ``rho`` for shrinkage, the floor fraction for floor; ignored for ridge.
    cov_reg : float, >= 0

    Returns
    -------
    cov : array, shape (n_params, n_params)
    strength : float
        The strength used (the estimated ``rho`` for ``"auto"``; 0 for ridge).
    """
    w = np.asarray(w, dtype=float)
    d = w.shape[1]
    s = np.cov(w.T).reshape(d, d)
    if prior not in PRIORS:
        raise ValueError(f"task.prior={prior!r} is unknown; allowed: {', '.join(PRIORS)}")
    if prior == "ridge":
        used, cov = 0.0, s
    elif prior == "shrinkage":
        if strength is None or (isinstance(strength, str) and strength == "auto"):
            used = shrinkage_intensity(w)
        else:
            used = _check_strength(strength, 0.0, 1.0, "a number in [0, 1] or 'auto'")
        cov = (1.0 - used) * s + used * np.diag(np.diag(s))
    else:
        if isinstance(strength, str) or strength is None:
            raise ValueError(f"task.prior_strength={strength!r} must be a number > 0 for prior=floor")
        used = _check_strength(strength, 0.0, None, "a number > 0 for prior=floor")
        if used <= 0:
            raise ValueError(f"task.prior_strength={strength!r} must be a number > 0 for prior=floor")
        v = np.diag(s).reshape(int(n_dofs), -1).mean(1)  # mean weight variance per joint
        cov = s + used * np.diag(np.repeat(v, d // int(n_dofs)))
    return cov + cov_reg * np.eye(d), float(used)


def _check_strength(value, lo, hi, allowed):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"task.prior_strength={value!r} must be {allowed}") from None
    if not np.isfinite(v) or v < lo or (hi is not None and v > hi):
        raise ValueError(f"task.prior_strength={value!r} must be {allowed}")
    return v


def learn_demo_policy(basis: RBFBasis, demos: ArrayLike, ridge: float = 1e-6, prior: str = "shrinkage",
                      prior_strength: float | str = "auto", cov_reg: float = 1e-6) -> Gaussian:
    """Learn the demonstration prior ``pi_d`` as a Gaussian over basis weights.

    Each demonstration is fitted by ridge regression (:func:`fit_weights`);
    the Gaussian has the mean of the fitted weights and the covariance of
    :func:`demo_covariance`: by default the sample covariance shrunk towards
    its diagonal, so that ``KL(pi || pi_d)`` is measured in units of the
    demonstrated variation.  ``prior="ridge"`` gives the demonstrations' own,
    nearly singular distribution (what replaying them samples).

    Parameters
    ----------
    basis : RBFBasis
    demos : array, shape (n_demos, n_steps, n_dofs)
    ridge : float
        Ridge regulariser of the per-demonstration fit.
    prior, prior_strength, cov_reg
        See :func:`demo_covariance`.

    Returns
    -------
    Gaussian
        Of dimension ``n_dofs * n_basis``.
    """
    demos = np.asarray(demos, dtype=float)
    if demos.ndim != 3 or demos.shape[0] < 2:
        raise ValueError(f"demos must have shape (n_demos >= 2, n_steps, n_dofs), got {demos.shape}")
    w = fit_weights(basis, demos, ridge)
    cov, _ = demo_covariance(w, demos.shape[2], prior, prior_strength, cov_reg)
    cov, _ = repair_covariance(cov)
    return Gaussian(w.mean(0), cov)


def trajectory_kl(phi: np.ndarray, p: Gaussian, q: Gaussian, n_dofs: int) -> float:
    """KL between the per-step joint-position marginals of two weight Gaussians, averaged over steps.

    At step ``t`` the joint positions ``y_t = Phi_t W`` of ``w ~ N(mu, Sigma)``
    are Gaussian with mean ``Phi_t mu_j`` and covariance
    ``C_t[j, k] = phi_t^T Sigma_jk phi_t`` (eq. A.3 with M = Phi_t); the result is
    ``1/T sum_t KL(N_p,t || N_q,t)`` (eq. A.5 per step).  It is measured in joint
    space (nats per step, between distributions over joint positions), and does not
    grow with the number of basis functions as the weight-space KL does.

    A joint whose weights are all pinned in ``p`` (a broken joint) is a point
    mass in every step; as in :meth:`Gaussian.kl`, ``q`` is then conditioned on
    that joint taking ``p``'s values and the KL is over the other joints.

    Parameters
    ----------
    phi : array, shape (n_steps, n_basis)
    p, q : Gaussian
        Over joint-major weights, dimension ``n_dofs * n_basis``.
    n_dofs : int

    Returns
    -------
    float
        ``inf`` if ``q`` is pinned where ``p`` is not, or both are pinned on a joint at different values;
        a joint pinned in both at the same values drops out (0 if every joint is pinned).
    """
    n_steps, n_basis = phi.shape
    n_dofs = int(n_dofs)

    def moments(g):
        mean = phi @ np.asarray(g.mean).reshape(n_dofs, n_basis).T  # (T, J)
        cov = np.asarray(g.cov).reshape(n_dofs, n_basis, n_dofs, n_basis)
        # C_t[j, k] = phi_t^T Sigma_jk phi_t (eq. A.3): one GEMM (Phi Sigma_jk for every j, k), then per step a
        # matrix-vector product with phi_t; a three-operand einsum summed both indices in one naive loop (30x)
        left = np.tensordot(phi, cov, axes=([1], [1])).reshape(n_steps, n_dofs * n_dofs, n_basis)  # (T, J*J, S)
        return mean, (left @ phi[:, :, None]).reshape(n_steps, n_dofs, n_dofs)  # (T, J, J)

    mp, cp = moments(p)
    mq, cq = moments(q)
    pinned = ~np.asarray(p.support).reshape(n_dofs, n_basis).any(1)  # joints that are point masses in p
    pinned_q = ~np.asarray(q.support).reshape(n_dofs, n_basis).any(1)
    free = ~pinned
    if np.any(pinned_q & free):
        return float("inf")
    both = pinned & pinned_q  # point masses in both: equal (they drop out, as in Gaussian.kl) or the KL is inf
    if np.any(both) and not np.array_equal(np.asarray(p.mean).reshape(n_dofs, n_basis)[both],
                                           np.asarray(q.mean).reshape(n_dofs, n_basis)[both]):
        return float("inf")
    if not np.any(free):
        return 0.0
    f, c = np.flatnonzero(free), np.flatnonzero(pinned & ~pinned_q)
    if c.size:  # condition q on the joints pinned in p only: mean and Schur complement
        qff, qfc, qcc = cq[:, f][:, :, f], cq[:, f][:, :, c], cq[:, c][:, :, c]
        gain = np.linalg.solve(qcc, np.swapaxes(qfc, 1, 2)).swapaxes(1, 2)  # Sigma_fc Sigma_cc^-1
        mq = mq[:, f] + np.einsum("tfc,tc->tf", gain, mp[:, c] - mq[:, c])
        cq = qff - gain @ np.swapaxes(qfc, 1, 2)
    else:  # the free joints (all of them if nothing is pinned)
        mq, cq = mq[:, f], cq[:, f][:, :, f]
    mp, cp = mp[:, f], cp[:, f][:, :, f]
    k = mp.shape[1]
    lq = np.linalg.cholesky(cq)
    lp = np.linalg.cholesky(cp)
    a = np.linalg.solve(lq, lp)  # L_q^-1 L_p, so tr(Sigma_q^-1 Sigma_p) = ||a||^2
    b = np.linalg.solve(lq, (mq - mp)[:, :, None])[:, :, 0]
    logdet = 2.0 * (np.log(np.diagonal(lq, axis1=1, axis2=2)).sum(1) - np.log(np.diagonal(lp, axis1=1, axis2=2)).sum(1))
    kl = 0.5 * (logdet + np.sum(a * a, axis=(1, 2)) + np.sum(b * b, axis=1) - k)  # eq. A.5 per step
    return float(np.mean(kl))


def project_onto_basis(basis: RBFBasis, demos: ArrayLike, t_heavy: ArrayLike,
                       heavy_weight: float = 10.0) -> np.ndarray:
    """Weighted least-squares projection onto the primitive with exact start and end.

    Per demo and joint solves ``min_w sum_t omega_t (Phi_t w - y_t)^2`` subject
    to ``Phi_0 w = y_0``, ``Phi'_0 w = 0``, ``Phi_T w = y_T``, ``Phi'_T w = 0``
    (KKT system), with ``omega_t`` rising smoothly from 1 to ``heavy_weight``
    around ``t_heavy``.

    Parameters
    ----------
    basis : RBFBasis
    demos : array, shape (n_demos, n_steps, n_dofs)
    t_heavy : array, shape (n_demos,)
        Phase after which the fit is weighted ``heavy_weight``.
    heavy_weight : float
        Weight of the steps after ``t_heavy`` (the hole-reaching demonstrations
        use :data:`mpadapt.tasks.hole_reach_demos.INSERTION_WEIGHT`, 10).

    Returns
    -------
    w : array, shape (n_demos, n_dofs * n_basis)
        Joint-major weights; ``basis.trajectories(w, n_dofs)`` is the projected demo.
    """
    heavy_weight = float(heavy_weight)
    y = np.asarray(demos, float)
    n, _, n_dofs = y.shape
    phi, s = basis.phi, basis.n_basis
    omega = 1.0 + (heavy_weight - 1.0) / (1.0 + np.exp(-(basis.t[None, :] - np.asarray(t_heavy)[:, None]) / 0.03))
    cons = np.stack((basis.phi[0], basis.dphi[0], basis.phi[-1], basis.dphi[-1]))  # (4, S)
    gram = np.einsum("ts,nt,tr->nsr", phi, omega, phi) + 1e-10 * np.eye(s)
    kkt = np.zeros((n, s + 4, s + 4))
    kkt[:, :s, :s] = gram
    kkt[:, :s, s:] = cons.T
    kkt[:, s:, :s] = cons
    rhs = np.zeros((n, s + 4, n_dofs))
    rhs[:, :s] = np.einsum("ts,nt,ntj->nsj", phi, omega, y)
    rhs[:, s] = y[:, 0]
    rhs[:, s + 2] = y[:, -1]
    sol = np.linalg.solve(kkt, rhs)[:, :s]  # (n, S, n_dofs)
    return sol.transpose(0, 2, 1).reshape(n, n_dofs * s)


def acceleration_gram(basis: RBFBasis) -> np.ndarray:
    """``G = Phi''^T Phi'' / n_steps``, so that ``acc_cost = sum_j w_j^T G w_j``.

    Parameters
    ----------
    basis : RBFBasis

    Returns
    -------
    G : array, shape (n_basis, n_basis)
    """
    return basis.ddphi.T @ basis.ddphi / basis.n_steps


def min_jerk(t: ArrayLike) -> np.ndarray:
    """The minimum-jerk time warp ``10 t^3 - 15 t^4 + 6 t^5`` on [0, 1] (zero velocity and acceleration at
    0 and 1), in Horner form: array like ``t``."""
    t = np.asarray(t, dtype=float)
    return t ** 3 * (10.0 - 15.0 * t + 6.0 * t * t)
