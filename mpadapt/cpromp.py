"""Constrained ProMPs (Frank, Paraschos, van der Smagt, Cseke, IEEE T-RO 2021): the closest Gaussian under chance
constraints.

The adapted primitive is ``q(w) = N(mu, L L^T)``; it minimises ``KL(q || pi_d)``
subject to per-time-step chance constraints on the marginal of the joints,
``q_t ~ N(Psi_t mu, Psi_t L L^T Psi_t^T)``::

    min_q  KL(q || pi_d)
    s.t.   c_t(q) = P_q(u(q_t) <= r) - alpha <= 0          (repeller: near the obstacle at most alpha)
           c_t(q) = 1 - alpha - P_q(u(q_t) <= r) <= 0      (waypoint: within r of the goal at least 1 - alpha)

``u`` is a non-negative distance of a robot point to an obstacle or a goal
(:class:`ChanceConstraint`); each probability is that of the Gamma matched to
the mean and variance of ``u^2`` under the unscented transform of the step's
marginal (:mod:`mpadapt.chance`).  The parameters are the mean and the Cholesky
factor with a log diagonal (``L = tril(off) + diag(exp(l))``).  The solver is
the paper's: L-BFGS on the Lagrangian ``KL + sum_t lambda_t c_t`` for fixed
multipliers, then the multiplicative update ``lambda_t <- lambda_t exp(lr c_t)``,
until L-BFGS converged, the Lagrangian hardly moves with the update, and every
constraint holds (:func:`solve`).

Gradients are exact (hand derived, :meth:`Problem.lagrangian`): the KL's in
closed form, the constraints' through the Gamma mass (:func:`mpadapt.chance.gamma_mass`),
the unscented moments, the kinematics' Jacobians, the sigma points, the
Cholesky factor of each marginal (its reverse-mode rule, Murray 2016) and the
linear map ``Psi_t``; tests compare them with finite differences.

Pinned weights (a broken joint) are not parameters: they stay at their value,
and the KL is that of the free weights to ``pi_d`` conditioned on the pinned
ones, as :meth:`mpadapt.gaussian.Gaussian.kl` measures it.

References
----------
F. Frank, A. Paraschos, P. van der Smagt, B. Cseke (2021). Constrained
Probabilistic Movement Primitives for Robot Trajectory Adaptation. IEEE
Transactions on Robotics; arXiv:2101.12561.
I. Murray (2016). Differentiation of the Cholesky decomposition. arXiv:1602.07527.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import cho_factor, cho_solve

from .chance import gamma_mass, sigma_points, ut_weights
from .gaussian import Gaussian
from .methods import Method

__all__ = ["ConstrainedProMP", "ChanceConstraint", "Problem", "Solution", "solve", "violation_rates",
           "sampled_violation_rates", "binomial_margin", "KINDS"]

KINDS = ("repeller", "waypoint")


@dataclass(frozen=True)
class ChanceConstraint:
    """A chance constraint on the marginals of chosen time steps.

    Attributes
    ----------
    name : str
    kind : {"repeller", "waypoint"}
        Repeller: ``P(u <= threshold) <= alpha``.  Waypoint: ``P(u <= threshold) >= 1 - alpha``.
    steps : array of int, shape (n_c,)
        The time steps it applies to (each its own constraint and multiplier).
    quantity : callable
        ``quantity(q) -> (u, du_dq)`` for joint configurations ``q`` (..., n_dofs): ``u`` (...) >= 0 and its
        gradient (..., n_dofs).  The Gamma is matched to ``u^2``, as the paper matches the squared distance.
    threshold : float
        ``r`` >= 0; the event is ``u <= r``.
    alpha : float in (0, 1)
    event : callable, optional
        ``event(q) -> bool (...)``: whether ``u(q) <= threshold``, by a faster exact test (e.g. the task's
        collision check for a repeller with margin 0); :func:`violation_rates` uses it.
    """

    name: str
    kind: str
    steps: ArrayLike
    quantity: Callable
    threshold: float
    alpha: float
    event: Callable | None = None

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"constraint kind={self.kind!r} is unknown; known: {', '.join(KINDS)}")
        if not 0.0 < float(self.alpha) < 1.0:
            raise ValueError(f"constraint {self.name}: alpha={self.alpha!r} must be in (0, 1)")
        if float(self.threshold) < 0:
            raise ValueError(f"constraint {self.name}: threshold={self.threshold!r} must be >= 0")


def cholesky_adjoint(chol: np.ndarray, chol_bar: np.ndarray) -> np.ndarray:
    """Reverse-mode rule of the Cholesky factor (Murray 2016): the gradient with respect to a symmetric ``S``.

    For ``S = R R^T`` (R lower) and a scalar ``f(R)`` with ``chol_bar = df/dR`` (lower part used), returns the
    symmetric ``S_bar`` with ``df = <S_bar, dS>`` for symmetric perturbations ``dS``:
    ``S_bar = 1/2 R^-T Phi(R^T R_bar) R^-1`` symmetrised, with ``Phi`` taking the lower triangle and halving the
    diagonal.

    Parameters
    ----------
    chol, chol_bar : arrays, shape (..., n, n)

    Returns
    -------
    array, shape (..., n, n)
    """
    rb = np.tril(chol_bar)
    p = np.swapaxes(chol, -1, -2) @ rb
    p = np.tril(p)
    idx = np.arange(p.shape[-1])
    p[..., idx, idx] *= 0.5
    # R^-T P R^-1 by two triangular solves per matrix (batched through numpy's solve on the small n x n)
    rinv = np.linalg.inv(chol)
    s = np.swapaxes(rinv, -1, -2) @ p @ rinv
    return 0.5 * (s + np.swapaxes(s, -1, -2))


@dataclass
class _Layout:
    """Which weights are parameters and which joints vary, and the basis restricted to them."""

    free: np.ndarray  # bool (D,)
    varying: np.ndarray  # bool (J,)
    fixed_mean: np.ndarray  # (D,) values of the pinned weights (0 elsewhere)
    block_of: np.ndarray  # int (m,): joint of each free weight
    basis_of: np.ndarray  # int (m,): basis index of each free weight


class Problem:
    """The Lagrangian of Constrained ProMPs for one task, its exact gradient, and the constraint values.

    Parameters
    ----------
    target : Gaussian, dimension n_dofs * n_basis
        ``pi_d``.
    phi : array, shape (n_steps, n_basis)
        The basis (``RBFBasis.phi``).
    n_dofs : int
    constraints : sequence of ChanceConstraint
    pinned : array of bool, shape (n_dofs * n_basis,), optional
        Weights fixed at ``pinned_values`` (e.g. a broken joint's, at 0).
    pinned_values : array, shape (n_dofs * n_basis,), optional
        Default zeros.
    ut : tuple (alpha, beta, kappa), optional
        Parameters of the unscented transform (:func:`mpadapt.chance.ut_weights`).
    """

    def __init__(self, target: Gaussian, phi: ArrayLike, n_dofs: int, constraints: Sequence[ChanceConstraint],
                 pinned: ArrayLike | None = None, pinned_values: ArrayLike | None = None, ut: tuple | None = None):
        self.phi = np.asarray(phi, dtype=float)
        self.n_steps, self.n_basis = self.phi.shape
        self.n_dofs = int(n_dofs)
        dim = self.n_dofs * self.n_basis
        if target.dim != dim:
            raise ValueError(f"target has dimension {target.dim}, the basis {self.n_dofs} x {self.n_basis} = {dim}")
        self.constraints = list(constraints)
        for c in self.constraints:
            steps = np.asarray(c.steps)
            if steps.size == 0 or steps.min() < 0 or steps.max() >= self.n_steps:
                raise ValueError(f"constraint {c.name}: steps must be in [0, {self.n_steps - 1}]")
        pinned = np.zeros(dim, bool) if pinned is None else np.asarray(pinned, dtype=bool).copy()
        values = np.zeros(dim) if pinned_values is None else np.asarray(pinned_values, dtype=float)
        free = ~pinned
        joint = np.repeat(np.arange(self.n_dofs), self.n_basis)
        varying = np.zeros(self.n_dofs, bool)
        varying[np.unique(joint[free])] = True
        self.layout = _Layout(free, varying, np.where(pinned, values, 0.0), joint[free],
                              np.tile(np.arange(self.n_basis), self.n_dofs)[free])
        self.m = int(free.sum())
        # the KL target: pi_d's free block conditioned on the pinned weights
        if np.any(pinned):
            cond = target.condition(np.flatnonzero(pinned), values[pinned])
            self.target = cond
        else:
            self.target = target
        self.target_full = target
        t_cov = self.target.cov
        self._t_factor = cho_factor(t_cov, lower=True)
        self._t_prec = cho_solve(self._t_factor, np.eye(self.m))
        self._t_logdet = 2.0 * float(np.sum(np.log(np.diag(self._t_factor[0]))))
        self.wm, self.wc, self.spread = ut_weights(int(varying.sum()), *(ut or ()))
        self._tril = np.tril_indices(self.m, -1)
        self.n_constraint_values = sum(int(np.size(c.steps)) for c in self.constraints)
        steps = [np.asarray(c.steps, dtype=int).reshape(-1) for c in self.constraints]
        self._union = np.unique(np.concatenate(steps)) if steps else np.zeros(0, int)
        self._where = [np.searchsorted(self._union, s) for s in steps]  # each constraint's steps in the union
        self.evaluations = 0

    # ---------------------------------------------------------------- parameters
    @property
    def n_params(self) -> int:
        """int: ``m`` means, ``m`` log diagonal entries and ``m (m - 1) / 2`` below the diagonal."""
        return self.m * (self.m + 3) // 2

    def pack(self, mean: ArrayLike, chol: ArrayLike) -> np.ndarray:
        """Parameter vector of the free weights' mean and Cholesky factor (lower, positive diagonal)."""
        chol = np.asarray(chol, dtype=float)
        return np.concatenate([np.asarray(mean, float), np.log(np.diag(chol)), chol[self._tril]])

    def unpack(self, x: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(mean (m,), L (m, m)) of a parameter vector."""
        x = np.asarray(x, dtype=float)
        m = self.m
        mean = x[:m]
        chol = np.zeros((m, m))
        chol[self._tril] = x[2 * m:]
        chol[np.diag_indices(m)] = np.exp(x[m:2 * m])
        return mean, chol

    def initial(self) -> np.ndarray:
        """The paper's start: the target itself (its mean and Cholesky factor)."""
        return self.pack(self.target.mean, np.linalg.cholesky(self.target.cov))

    def gaussian(self, x: ArrayLike) -> Gaussian:
        """q over all weights: the free ones from ``x``, the pinned ones as point masses."""
        mean, chol = self.unpack(x)
        lay = self.layout
        full_mean = lay.fixed_mean.copy()
        full_mean[lay.free] = mean
        cov = np.zeros((lay.free.size, lay.free.size))
        cov[np.ix_(lay.free, lay.free)] = chol @ chol.T
        return Gaussian(full_mean, cov)

    # ---------------------------------------------------------------- pieces
    def kl(self, mean: np.ndarray, chol: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """KL(q || target) (eq. A.5) and its gradients in the mean and in L."""
        from scipy.linalg.blas import dtrmm

        dm = mean - self.target.mean
        pl = dtrmm(1.0, np.asfortranarray(chol), self._t_prec, side=1, lower=1)  # P L, L triangular: half a GEMM
        tr = float(np.sum(pl * chol))  # tr(P L L^T)
        quad = float(dm @ self._t_prec @ dm)
        logdet_q = 2.0 * float(np.sum(np.log(np.diag(chol))))
        value = 0.5 * (tr + quad - self.m + self._t_logdet - logdet_q)  # eq. A.5
        return value, self._t_prec @ dm, pl  # d/dL of the trace term; the log-det term is added on the log diagonal

    def _marginals(self, mean, chol):
        """Per-step joint means (T, J), the factors A_t = Psi_t L over the varying joints (T, Jv, m), S_t, R_t."""
        lay = self.layout
        full = lay.fixed_mean.copy()
        full[lay.free] = mean
        q_mean = self.phi @ full.reshape(self.n_dofs, self.n_basis).T  # (T, J)
        vj = np.flatnonzero(lay.varying)
        # A_t[j, :] = sum_s phi_t[s] L[row (j, s), :]  (joint-major rows of the free weights)
        rows = np.zeros((self.n_dofs, self.n_basis, self.m))
        rows[lay.block_of, lay.basis_of] = chol
        a = np.einsum("ts,jsd->tjd", self.phi, rows[vj], optimize=True)  # (T, Jv, m)
        s = a @ np.swapaxes(a, 1, 2)  # (T, Jv, Jv)
        return q_mean, a, s, vj

    def _constraint_terms(self, q_mean, root, vj, lambdas, want_grad):
        """Constraint values (n_values,), the Lagrangian term, and its gradients in the means and the roots."""
        wm, wc, spread = self.wm, self.wc, self.spread
        values, total = [], 0.0
        m_bar = np.zeros_like(q_mean)
        r_bar = np.zeros_like(root)
        offset = 0
        # the sigma points of every constrained step, once: each constraint's quantity sees the same array (so a
        # task's kinematics can be computed once for all of them) and keeps its own steps
        union = self._union
        pts_v = sigma_points(q_mean[union][:, vj], root[union], spread)  # (n_u, P, Jv)
        pts_all = np.broadcast_to(q_mean[union][:, None, :], pts_v.shape[:2] + (self.n_dofs,)).copy()
        pts_all[..., vj] = pts_v
        for con, where in zip(self.constraints, self._where, strict=True):
            steps = np.asarray(con.steps, dtype=int)
            lam = lambdas[offset:offset + steps.size]
            offset += steps.size
            u, du = con.quantity(pts_all)
            u, du = u[where], du[where]
            g = u * u
            mean_g = g @ wm
            dev = g - mean_g[:, None]
            var_g = (dev * dev) @ wc
            mass, dm_mean, dm_var = gamma_mass(mean_g, var_g, float(con.threshold) ** 2)
            if con.kind == "repeller":
                sign, c = 1.0, mass - con.alpha  # P(u <= r) <= alpha
            else:
                sign, c = -1.0, 1.0 - con.alpha - mass  # P(u <= r) >= 1 - alpha
            values.append(c)
            total += float(lam @ c)
            if not want_grad:
                continue
            # d(lam c)/dg_i: through the mean (weights wm) and the variance (2 wc_i dev_i, and its mean's shift)
            dvar_dg = 2.0 * wc * dev - 2.0 * wm * (dev @ wc)[:, None]
            dg = (sign * lam)[:, None] * (dm_mean[:, None] * wm + dm_var[:, None] * dvar_dg)  # (n_c, P)
            dx = (dg * 2.0 * u)[..., None] * du[..., vj]  # (n_c, P, Jv): through g = u^2 and the kinematics
            np.add.at(m_bar, (steps[:, None], vj[None, :]), dx.sum(axis=1))
            nv = vj.size
            cols = spread * (dx[:, 1:1 + nv, :] - dx[:, 1 + nv:, :])  # (n_c, Jv points, Jv): d/d(R e_j)
            np.add.at(r_bar, steps, np.swapaxes(cols, 1, 2))  # R_bar[:, j] = spread (dx_{+j} - dx_{-j})
        return np.concatenate(values) if values else np.zeros(0), total, m_bar, r_bar

    # ---------------------------------------------------------------- public
    def lagrangian(self, x: ArrayLike, lambdas: ArrayLike, want_grad: bool = True):
        """``KL(q || target) + sum lambda c`` at ``x``, its gradient, and the pieces.

        Parameters
        ----------
        x : array, shape (n_params,)
        lambdas : array, shape (n_constraint_values,)
        want_grad : bool

        Returns
        -------
        value : float
        grad : array, shape (n_params,) (None without ``want_grad``)
        info : dict
            ``kl`` and ``c`` (the constraint values, in the order of the constraints and their steps).
        """
        self.evaluations += 1
        lambdas = np.asarray(lambdas, dtype=float)
        mean, chol = self.unpack(x)
        kl, kl_dmean, kl_dchol = self.kl(mean, chol)
        q_mean, a, s, vj = self._marginals(mean, chol)
        try:
            root = np.linalg.cholesky(s)
        except np.linalg.LinAlgError:
            return np.inf, (np.zeros(self.n_params) if want_grad else None), {"kl": kl, "c": None}
        c, term, m_bar, r_bar = self._constraint_terms(q_mean, root, vj, lambdas, want_grad)
        value = kl + term
        if not want_grad:
            return value, None, {"kl": kl, "c": c}
        lay = self.layout
        s_bar = cholesky_adjoint(root, r_bar)  # (T, Jv, Jv)
        # S_t = A_t A_t^T: A_bar = 2 S_bar A; L_bar[row (j, s)] = sum_t phi_t[s] A_bar_t[j]
        a_bar = 2.0 * (s_bar @ a)  # (T, Jv, m)
        rows_bar = np.einsum("ts,tjd->jsd", self.phi, a_bar, optimize=True)  # (Jv, S, m)
        full_rows = np.zeros((self.n_dofs, self.n_basis, self.m))
        full_rows[vj] = rows_bar
        chol_bar = kl_dchol + full_rows[lay.block_of, lay.basis_of]  # (m, m)
        mean_bar_full = (self.phi.T @ m_bar).T  # (J, S): sum_t phi_t[s] m_bar_t[j]
        mean_bar = kl_dmean + mean_bar_full[lay.block_of, lay.basis_of]
        grad = np.concatenate([mean_bar, np.diag(chol_bar) * np.diag(chol) - 1.0, chol_bar[self._tril]])
        return value, grad, {"kl": kl, "c": c}

    def initial_multipliers(self, lambda0: float) -> np.ndarray:
        """Multipliers that give every constraint the same total weight ``lambda0 * n_steps`` at the start.

        A constraint on every step starts at ``lambda0`` per step, one on a single step (a goal) at
        ``lambda0 * n_steps``: with one multiplier per step and the same start, 200 repeller steps outweigh a
        one-step waypoint 200 to 1, and the first L-BFGS solve gives the goal up (the Gamma's tail leaves it no
        slope to come back: seen on hole reaching, the tip 1.3 m from the goal after the first solve).

        Returns
        -------
        array, shape (n_constraint_values,)
        """
        return np.concatenate([np.full(np.size(c.steps), lambda0 * self.n_steps / np.size(c.steps))
                               for c in self.constraints]) if self.constraints else np.zeros(0)

    def constraint_values(self, x: ArrayLike) -> np.ndarray:
        """array, shape (n_constraint_values,): ``c_t`` of every constraint and step (<= 0 where satisfied)."""
        return self.lagrangian(x, np.zeros(self.n_constraint_values), want_grad=False)[2]["c"]


@dataclass
class Solution:
    """What :func:`solve` found.

    Attributes
    ----------
    policy : Gaussian
        ``q`` over all weights.
    x : array
        Its parameters.
    kl : float
        KL(q || pi_d) (of the free weights to pi_d conditioned on the pinned ones).
    c : array
        Constraint values at the solution (<= 0 where satisfied).
    lambdas : array
    converged : bool
        L-BFGS converged, the last multiplier update changed the Lagrangian by less than ``f_tol`` and every
        constraint holds within ``c_tol``.
    outer_iterations, lbfgs_iterations, evaluations : int
    history : list of dict
        Per outer iteration: kl, max constraint value, Lagrangian, L-BFGS iterations, seconds.
    """

    policy: Gaussian
    x: np.ndarray
    kl: float
    c: np.ndarray
    lambdas: np.ndarray
    converged: bool
    outer_iterations: int
    lbfgs_iterations: int
    evaluations: int
    history: list = field(default_factory=list)


def solve(problem: Problem, lr: float = 1.0, lambda0: float = 20.0, max_outer: int = 10, sub_iters: int = 100,
          gtol: float = 1e-5, f_tol: float = 1e-2, c_tol: float = 1e-3, x0: ArrayLike | None = None,
          callback: Callable | None = None) -> Solution:
    """The paper's solver: L-BFGS on the Lagrangian, multiplicative multiplier updates, until done.

    Each outer iteration minimises ``KL + sum lambda_t c_t`` over the parameters with L-BFGS (scipy's L-BFGS-B,
    unbounded, at most ``sub_iters`` iterations, exact gradients), then updates every multiplier
    ``lambda_t <- lambda_t exp(lr c_t)``.  It stops when L-BFGS converged, the update changed the Lagrangian at
    the solution by less than ``f_tol``, and ``max_t c_t <= c_tol``; or after ``max_outer`` outer iterations.
    The defaults are those of the paper's experiments (``lr = 1``, ``lambda0 = 20``, 10 outer iterations) with the
    inner budget of its code (100 L-BFGS iterations).

    Parameters
    ----------
    problem : Problem
    lr : float, > 0
        Learning rate of the multipliers.
    lambda0 : float, > 0
        Initial multiplier per step of a constraint on every step (:meth:`Problem.initial_multipliers`).
    max_outer, sub_iters : int
    gtol, f_tol, c_tol : float
    x0 : array, optional
        Start (default :meth:`Problem.initial`, the target).
    callback : callable, optional
        Called with each outer iteration's history row.

    Returns
    -------
    Solution
    """
    from scipy.optimize import minimize

    x = problem.initial() if x0 is None else np.asarray(x0, dtype=float)
    lambdas = problem.initial_multipliers(float(lambda0))
    history, lbfgs_iters, converged = [], 0, False
    outer = 0
    for outer in range(1, int(max_outer) + 1):
        start = time.perf_counter()
        res = minimize(problem.lagrangian, x, args=(lambdas,), jac=True, method="L-BFGS-B",
                       options={"maxiter": int(sub_iters), "gtol": gtol, "maxcor": 10})
        x = res.x
        lbfgs_iters += int(res.nit)
        value, _, info = problem.lagrangian(x, lambdas, want_grad=False)
        c = info["c"]
        new = lambdas * np.exp(lr * c)  # the multiplicative update
        change = float((new - lambdas) @ c)  # L(x; lambda_new) - L(x; lambda_old)
        lambdas = np.minimum(new, 1e12)
        history.append({"outer": outer, "kl": float(info["kl"]), "c_max": float(c.max()), "lagrangian": float(value),
                        "lbfgs_iterations": int(res.nit), "lbfgs_converged": bool(res.success),
                        "seconds": time.perf_counter() - start})
        if callback is not None:
            callback(history[-1])
        if res.success and abs(change) < f_tol and float(c.max()) <= c_tol:
            converged = True
            break
    mean, chol = problem.unpack(x)
    kl = problem.kl(mean, chol)[0]
    return Solution(problem.gaussian(x), x, kl, problem.constraint_values(x), lambdas, converged, outer, lbfgs_iters,
                    problem.evaluations, history)


def violation_rates(constraint: ChanceConstraint, q: ArrayLike, chunk: int = 2000) -> np.ndarray:
    """Empirical per-step violation rates of a constraint on sampled joint trajectories.

    A repeller is violated at a step when ``u <= threshold`` (near the obstacle), a waypoint when
    ``u > threshold`` (away from the goal).

    Parameters
    ----------
    constraint : ChanceConstraint
    q : array, shape (n_samples, n_steps, n_dofs)
        Joint trajectories of samples of q (e.g. ``basis.trajectories(policy.sample(n, rng), n_dofs)``).
    chunk : int
        Samples per evaluation of the constraint's quantity.

    Returns
    -------
    array, shape (n_c,)
        The share of samples that violate it, per constrained step.
    """
    q = np.asarray(q, dtype=float)
    steps = np.asarray(constraint.steps, dtype=int)
    count = np.zeros(steps.size)
    for lo in range(0, q.shape[0], int(chunk)):
        block = q[lo:lo + int(chunk)][:, steps]
        if constraint.event is not None:
            near = np.asarray(constraint.event(block), dtype=bool)
        else:
            near = constraint.quantity(block)[0] <= float(constraint.threshold)
        count += (near if constraint.kind == "repeller" else ~near).sum(axis=0)
    return count / q.shape[0]


def binomial_margin(alpha: float, n: int, level: float = 0.99) -> float:
    """The one-sided normal margin of a binomial rate at ``alpha`` over ``n`` samples: ``z sqrt(alpha (1 - alpha) / n)``
    with ``z`` the ``level`` quantile (2.326 for 99 %)."""
    from scipy.stats import norm

    return float(norm.ppf(level) * np.sqrt(alpha * (1.0 - alpha) / n))


def sampled_violation_rates(constraints: Sequence[ChanceConstraint], policy: Gaussian, phi: ArrayLike, n_dofs: int,
                            n_samples: int, rng: np.random.Generator, chunk: int = 5000) -> list[np.ndarray]:
    """:func:`violation_rates` of every constraint on ``n_samples`` samples of ``policy``, drawn chunk by chunk.

    Parameters
    ----------
    constraints : sequence of ChanceConstraint
    policy : Gaussian
        Over joint-major weights.
    phi : array, shape (n_steps, n_basis)
    n_dofs : int
    n_samples : int
    rng : numpy.random.Generator
    chunk : int
        Samples per chunk (a chunk's trajectories are ``chunk x n_steps x n_dofs`` floats).

    Returns
    -------
    list of arrays, shape (n_c,) each
    """
    phi = np.asarray(phi, dtype=float)
    counts = [np.zeros(np.size(c.steps)) for c in constraints]
    done = 0
    while done < n_samples:
        m = min(int(chunk), n_samples - done)
        w = policy.sample(m, rng).reshape(m, int(n_dofs), phi.shape[1])
        q = np.matmul(phi, w.transpose(0, 2, 1))  # (m, n_steps, n_dofs), eq. 2.1
        for count, con in zip(counts, constraints, strict=True):
            count += violation_rates(con, q) * m
        done += m
    return [count / n_samples for count in counts]


# ---------------------------------------------------------------------- the method (algorithm=cpromp)
def _positive(key, value, integer=False):
    ok = isinstance(value, int) if integer else isinstance(value, (int, float))
    if isinstance(value, bool) or not ok or value <= 0:
        raise ValueError(f"algorithm.{key}={value!r} is not allowed; allowed: {'an integer' if integer else 'a number'}"
                         " > 0")
    return value


class ConstrainedProMP(Method):
    """``algorithm=cpromp``: Constrained ProMPs on the task's chance constraints, solved once, without rollouts.

    The task names its constraints (``task.chance_constraints``: repellers for its obstacles, waypoints for its
    goals, hand-chosen: see docs/methods.md); :func:`solve` finds ``q``.  Pinned weights (``task.forced_zero``,
    a broken joint) stay at zero.  The policy is evaluated like every method's, by sampling it.

    Parameters
    ----------
    task : Task
        With a ``chance_constraints`` method and a primitive basis.
    alpha : float in (0, 1)
    margin : float >= 0
    lr, lambda0 : float > 0
        Multiplier learning rate and initial multiplier (:func:`solve`).
    max_outer, sub_iters : int > 0
    step_stride : int > 0
        Constrain every ``step_stride``-th step of the every-step constraints (1: all).
    """

    rollouts = False

    def __init__(self, task, alpha=0.05, margin=0.0, lr=1.0, lambda0=20.0, max_outer=10, sub_iters=100,
                 step_stride=1):
        if not hasattr(task, "chance_constraints") or task.basis is None:
            raise ValueError(f"algorithm=cpromp needs the task's chance constraints and task={task.name!r} names none; "
                             "allowed: task=hole_reach, hole_reach_broken_joint, table_wipe (a task of your own: "
                             "give it a basis and a chance_constraints method)")
        if isinstance(alpha, bool) or not isinstance(alpha, (int, float)) or not 0 < alpha < 1:
            raise ValueError(f"algorithm.alpha={alpha!r} is not allowed; allowed: a number in (0, 1)")
        if isinstance(margin, bool) or not isinstance(margin, (int, float)) or margin < 0:
            raise ValueError(f"algorithm.margin={margin!r} is not allowed; allowed: a number >= 0")
        self.task = task
        self.alpha, self.margin = float(alpha), float(margin)
        self.options = {"lr": float(_positive("lr", lr)), "lambda0": float(_positive("lambda0", lambda0)),
                        "max_outer": _positive("max_outer", max_outer, True),
                        "sub_iters": _positive("sub_iters", sub_iters, True)}
        self.step_stride = _positive("step_stride", step_stride, True)
        self.policy = task.demo_policy
        self.solution = None

    def problem(self) -> Problem:
        """The :class:`Problem` of the task's constraints (every ``step_stride``-th step)."""
        cons = self.task.chance_constraints(self.alpha, self.margin)
        if self.step_stride > 1:
            cons = [ChanceConstraint(c.name, c.kind, np.asarray(c.steps)[::self.step_stride], c.quantity, c.threshold,
                                     c.alpha, c.event) if np.size(c.steps) > 1 else c for c in cons]
        task = self.task
        return Problem(task.demo_policy, task.basis.phi, task.n_dofs, cons, pinned=task.forced_zero)

    def solve(self, rng):
        """Solve Constrained ProMPs; ``info`` has ``kl_target`` and ``update`` (``ok``, or ``unconverged`` when
        the outer iterations ran out before the stopping rule of :func:`solve` held)."""
        self.solution = solve(self.problem(), **self.options)
        self.policy = self.solution.policy
        return {"kl_target": self.solution.kl, "update": "ok" if self.solution.converged else "unconverged"}
