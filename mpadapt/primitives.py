"""Movement primitives from radial basis functions (eq. 2.1) and their demonstration prior.

A trajectory of ``n_dofs`` joints over ``n_steps`` time steps is
``y_t = Phi_t w_j`` per joint ``j`` with the basis of eq. 2.1,
``phi_i(t) = exp(-k (t - c_i)^2)``, on the phase ``t`` in [0, 1].  Weights are
joint-major: ``w = [w_joint0 (n_basis), w_joint1 (n_basis), ...]``, so a weight
vector of length ``n_dofs * n_basis`` reshapes to ``(n_dofs, n_basis)``.
"""

from __future__ import annotations

import numpy as np

from .gaussian import Gaussian, repair_covariance

__all__ = ["RBFBasis", "fit_weights", "learn_demo_policy", "trajectory_moments"]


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

    def __init__(self, n_basis, n_steps, width=None, centers=None, normalized=False, duration=1.0):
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
    def n_params(self, n_dofs):
        """int: length of a joint-major weight vector for ``n_dofs`` joints."""
        return self.n_basis * int(n_dofs)

    def trajectories(self, w, n_dofs, derivative=0):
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

    def trajectory_distribution(self, policy, n_dofs, derivative=0):
        """Mean and marginal standard deviation of the trajectories of a weight Gaussian.

        Parameters
        ----------
        policy : Gaussian
            Over joint-major weights, dimension ``n_dofs * n_basis``.
        n_dofs : int

        Returns
        -------
        mean, std : array, shape (n_steps, n_dofs)
            The band ``mean +- 2 std`` holds about 95 % of the trajectories per step.
        """
        return trajectory_moments((self.phi, self.dphi, self.ddphi)[derivative], policy, n_dofs)


def trajectory_moments(phi, policy, n_dofs):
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


def fit_weights(basis, y, ridge=1e-6):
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


def learn_demo_policy(basis, demos, ridge=1e-6, cov_reg=1e-6):
    """Learn the demonstration prior ``pi_d`` as a Gaussian over basis weights.

    Each demonstration is fitted by ridge regression (:func:`fit_weights`);
    the Gaussian has the mean and the unbiased covariance of the fitted
    weights plus ``cov_reg * I`` (a regulariser that keeps it positive
    definite with fewer demonstrations than weights).

    Parameters
    ----------
    basis : RBFBasis
    demos : array, shape (n_demos, n_steps, n_dofs)
    ridge : float
        Ridge regulariser of the per-demonstration fit.
    cov_reg : float
        Added to the diagonal of the weight covariance.

    Returns
    -------
    Gaussian
        Of dimension ``n_dofs * n_basis``.
    """
    demos = np.asarray(demos, dtype=float)
    if demos.ndim != 3 or demos.shape[0] < 2:
        raise ValueError(f"demos must have shape (n_demos >= 2, n_steps, n_dofs), got {demos.shape}")
    w = fit_weights(basis, demos, ridge)
    cov = np.cov(w.T).reshape(w.shape[1], w.shape[1]) + cov_reg * np.eye(w.shape[1])
    cov, _ = repair_covariance(cov)
    return Gaussian(w.mean(0), cov)
