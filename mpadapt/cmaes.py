"""CMA-ES as a baseline, through pycma (the ``cma`` package), with the ask/tell API of :class:`~mpadapt.reps.REPS`.

CMA-ES maximises the reward and ignores ``pi_d`` while it optimises; the runner still
records ``KL(pi || pi_d)`` every iteration, so its runs sit in the same tables as ours.

The search distribution of CMA-ES is ``N(m, sigma^2 C)``.  It searches in whitened
coordinates ``z`` of the initial policy: ``x = mu_0 + L z`` with ``L L^T = Sigma_0``
(restricted to the dimensions that are not forced to zero), and starts at ``z = 0``
with ``sigma0`` (default 1) and ``C = I``, so its first samples are samples of the
same initial policy that REPS and the Adapter start from.  The current policy in
``x`` is ``N(mu_0 + L m, sigma^2 L C L^T)``.

With activations (``init_a`` given, ``search="joint"``) CMA-ES searches the stacked
vector ``(w, a)`` and :meth:`ask` returns ``(w, a)`` like the Adapter, so the task
scores the combined primitive; ``policy_w`` / ``policy_a`` are the marginals of the
joint Gaussian.  Samples are drawn from the run's generator (pycma's ``randn``
option), so a run depends on its seed only.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import block_diag

from .gaussian import Gaussian
from .methods.protocol import Method
from .reps import check_rewards

__all__ = ["CMAES", "SEARCH"]

#: what CMA-ES searches on a task with activations
SEARCH = ("joint", "weights")


class CMAES(Method):
    """pycma's CMA-ES behind :meth:`ask` / :meth:`tell` (rewards are maximised; ``algorithm=cmaes``).

    Parameters
    ----------
    init_w : Gaussian
        The initial weight policy (its mean is CMA-ES's ``x0``, its covariance the metric of ``sigma0``).
    init_a : Gaussian, optional
        The initial activation policy; searched jointly with ``w`` when ``search="joint"``.
    target_w : Gaussian, optional
        ``pi_d``: only reported (``kl_target``), never used by the search.
    forced_zero : array of bool, shape (dim_w,), optional
        Weights that stay exactly zero (not searched).
    sigma0 : float, > 0
        Initial step size in units of the initial policy's standard deviations.
    search : {"joint", "weights"}
        With activations: search ``(w, a)`` jointly, or only ``w`` (``a`` then stays at ``init_a``'s mean).

    The population size is the ``n`` of the first :meth:`ask` (``n_samples``) and stays fixed.

    Examples
    --------
    >>> import numpy as np
    >>> from mpadapt import Gaussian
    >>> opt = CMAES(Gaussian(np.zeros(2), np.eye(2)))
    >>> rng = np.random.default_rng(0)
    >>> for _ in range(30):
    ...     x = opt.ask(20, rng)
    ...     info = opt.tell(x, -np.sum((x - 1.0) ** 2, axis=1))
    >>> bool(np.allclose(opt.policy.mean, 1.0, atol=0.05))
    True
    """

    def __init__(self, init_w: Gaussian, init_a: Gaussian | None = None, target_w: Gaussian | None = None,
                 forced_zero: ArrayLike | None = None, sigma0: float = 1.0, search: str = "joint") -> None:
        if isinstance(sigma0, bool) or not np.isfinite(float(sigma0)) or float(sigma0) <= 0:
            raise ValueError(f"algorithm.sigma0={sigma0!r} is not allowed; allowed: a number > 0")
        if search not in SEARCH:
            raise ValueError(f"algorithm.search={search!r} is unknown; known: {', '.join(SEARCH)}")
        if target_w is not None and target_w.dim != init_w.dim:
            raise ValueError(f"target_w has dimension {target_w.dim}, init_w has {init_w.dim}")
        self.dim_w = init_w.dim
        self.target_w = target_w
        self.sigma0, self.search = float(sigma0), search
        self.joint = init_a is not None and search == "joint"
        self._fixed_a = None if init_a is None or self.joint else init_a
        mean, cov = init_w.mean.copy(), init_w.cov.copy()
        free = np.ones(self.dim_w, bool)
        if forced_zero is not None:
            free[np.asarray(forced_zero, bool)] = False
            mean[~free] = 0.0
        if self.joint:
            mean = np.concatenate([mean, init_a.mean])
            cov = block_diag(cov, init_a.cov)
            free = np.concatenate([free, np.ones(init_a.dim, bool)])
        self._mu0, self._free = mean, free
        sub = cov[np.ix_(free, free)]
        self._L = np.linalg.cholesky(sub + 1e-12 * np.trace(sub) / len(sub) * np.eye(len(sub)))
        self._popsize = None
        self._es = None
        self._rng = None
        self._z = None
        self.iteration = 0
        self._set_policy(Gaussian(mean, self._embed_cov(sub)))

    @classmethod
    def from_task(cls, task, gamma: float, sigma0: float = 1.0, search: str = "joint") -> CMAES:
        """``algorithm=cmaes`` on ``task``: from its initial policies (``(w, a)`` with activations).

        Reads the top-level key ``gamma`` only to refuse a KL penalty (and ``n_samples``, its population
        size, and ``n_iterations``); ``epsilon``, ``epsilon_w``, ``epsilon_a`` and ``delta`` are not part of its
        runs.  ``sigma0`` and ``search`` are its ``algorithm.*`` keys.

        Raises
        ------
        ValueError
            For ``gamma != 0``.
        """
        if gamma != 0:
            raise ValueError(f"gamma={gamma:g} is not allowed with algorithm=cmaes (CMA-ES has no KL penalty); "
                             "allowed: gamma=0")
        return cls(task.init_policy_w(), task.init_policy_a(), task.demo_policy, forced_zero=task.forced_zero,
                   sigma0=sigma0, search=search)

    # ----------------------------------------------------------- geometry
    def _embed_cov(self, sub):
        full = np.zeros((len(self._mu0),) * 2)
        full[np.ix_(self._free, self._free)] = sub
        return full

    def _to_x(self, z):
        x = np.broadcast_to(self._mu0, (z.shape[0], len(self._mu0))).copy()
        x[:, self._free] += z @ self._L.T
        return x

    def _policy_from_es(self):
        es = self._es
        sv = np.asarray(es.sigma_vec * np.ones(es.N), float)
        cov_z = es.sigma ** 2 * (sv[:, None] * np.asarray(es.sm.covariance_matrix) * sv[None, :])
        mean = self._to_x(np.asarray(es.mean, float)[None, :])[0]
        cov = self._L @ cov_z @ self._L.T
        return Gaussian(mean, self._embed_cov(0.5 * (cov + cov.T)))

    def _start(self, n):
        import cma

        self._popsize = n
        opts = {"popsize": self._popsize, "randn": self._randn, "verbose": -9, "verb_log": 0, "verb_disp": 0,
                "tolfun": 0, "tolx": 0, "tolfunhist": 0, "tolstagnation": 10 ** 9, "tolflatfitness": 10 ** 9,
                "maxiter": np.inf, "CMA_diagonal": False}
        self._es = cma.CMAEvolutionStrategy(np.zeros(int(self._free.sum())), self.sigma0, opts)

    def _randn(self, *shape):
        return self._rng.standard_normal(shape)

    # ------------------------------------------------------------- policies
    @property
    def policy(self) -> Gaussian:
        """Gaussian: the current weight policy ``pi(w)`` (the ``w`` marginal when searching jointly)."""
        return self.policy_w

    @property
    def policy_w(self) -> Gaussian:
        """Gaussian: the ``w`` marginal of the search distribution."""
        return self._policy_w

    @property
    def policy_a(self) -> Gaussian | None:
        """Gaussian or None: the ``a`` marginal (joint search), the fixed ``init_a`` (weights only), or None."""
        return self._policy_a

    def _set_policy(self, joint):
        """Take the search distribution ``joint`` and its marginals (built once per update, read many times)."""
        self._joint_policy = joint
        self._policy_w = joint.marginal(slice(0, self.dim_w))
        self._policy_a = joint.marginal(slice(self.dim_w, None)) if self.joint else self._fixed_a

    # ------------------------------------------------------------- ask/tell
    def ask(self, n: int, rng: np.random.Generator):
        """``n`` samples of the search distribution: ``w`` (n, dim_w), or ``(w, a)`` with activations.

        ``n`` must stay the same over a run (CMA-ES's population size).
        """
        if int(n) < 2:
            raise ValueError(f"n_samples={n!r} must be >= 2")
        n = int(n)
        self._rng = rng
        if self._es is None:
            self._start(n)
        if n != self._popsize:
            raise ValueError(f"CMA-ES has population size {self._popsize}; ask got n={n}")
        self._z = np.asarray(self._es.ask(), float)
        x = self._to_x(self._z)
        self._asked_w = x[:, : self.dim_w].copy()  # tell checks that these come back unchanged
        if self.joint:
            return x[:, : self.dim_w], x[:, self.dim_w:]
        if self._fixed_a is not None:
            return x, np.broadcast_to(self._fixed_a.mean, (n, self._fixed_a.dim)).copy()
        return x

    def tell(self, *args) -> dict[str, Any]:
        """Update from the rewards of the last :meth:`ask`: ``tell(w, rewards)`` or ``tell(w, a, rewards)``.

        Returns
        -------
        info : dict
            :data:`mpadapt.reps.INFO_KEYS`: ``kl_step`` (Gaussian KL new || old of pi(w)), ``kl_target``
            (KL(pi(w) || pi_d), NaN without a target), ``ess`` (CMA-ES's mu_eff), ``update`` ("ok");
            ``eta_w``, ``eta_a`` and ``kl_step_sample`` are NaN (CMA-ES has neither temperatures nor
            sample weights bound by a KL); plus ``sigma`` (the step size).
        """
        rewards = args[-1]
        if self._z is None:
            raise ValueError("tell before ask")
        w = np.asarray(args[0], dtype=float)
        if w.shape != self._asked_w.shape or not np.array_equal(w, self._asked_w):
            raise ValueError("CMA-ES: tell needs the samples of the last ask, unchanged and in the same order "
                             f"(got shape {w.shape}, asked {self._asked_w.shape})")
        r = check_rewards(rewards, self._z.shape[0])
        old = self.policy_w
        self._es.tell(list(self._z), list(-r))
        self._z = None
        self._set_policy(self._policy_from_es())
        self.iteration += 1
        new = self.policy_w
        return {
            "eta_w": float("nan"),
            "eta_a": float("nan"),
            "kl_step": new.kl(old),
            "kl_step_sample": float("nan"),
            "kl_target": new.kl(self.target_w) if self.target_w is not None else float("nan"),
            "ess": float(self._es.sp.weights.mueff),
            "update": "ok",
            "sigma": float(self._es.sigma),
        }
