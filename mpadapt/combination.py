"""Linear combination of primitives (eq. 2.10), activation parameterisations, ProMP blending (A.10-A.11).

Convention: activation 1 selects the adapted primitive ``pi*`` and 0 the
demonstrated ``pi_d``.  (The thesis prints the mean and the covariance of eq. 2.10
with the two swapped; its text and Figures 2.1 and 4.5 mean this reading.)

Pinned ends: the thesis clips the activation "at the first and last value"
(4.1.1), which :class:`ActivationMap` does with ``pin_ends``.  Because the
radial basis functions overlap, that alone does not pin the trajectory's ends:
index 2 still carries about a third of the first step.  :class:`EndStatePin`
makes the ends exact: after ``w+ = A w* + (1 - A) w_d`` it moves every joint's
``w+`` by the smallest amount (Euclidean norm in weight space) that gives it the
positions and velocities of ``w_d`` at the first and the last step.  The
result is still linear, ``w+ = M w* + (I - M) w_d`` with the matrix
``M = (I - P) diag(A)``, so :func:`combine` accepts such a matrix for the
Gaussian ``pi+`` (eq. A.2-A.3).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .gaussian import Gaussian

__all__ = ["combine", "blend", "ActivationMap", "EndStatePin", "ACTIVATION_KINDS"]

ACTIVATION_KINDS = ("per_weight", "per_basis", "sigmoid_diff", "constant")


def combine(pi_star: Gaussian, pi_d: Gaussian, activation: ArrayLike) -> Gaussian:
    """Combine the adapted and the demonstrated primitive in weight space, eq. 2.10.

    ``w+ = A w* + (1 - A) w_d`` for independent ``w* ~ pi*`` and ``w_d ~ pi_d``
    is Gaussian (eq. A.2, A.3): ``mu+ = A mu* + (1 - A) mu_d`` and
    ``Sigma+ = A Sigma* A^T + (1 - A) Sigma_d (1 - A)^T``.  ``A`` is
    ``diag(activation)`` for a scalar or a vector, or the matrix itself (e.g.
    :meth:`EndStatePin.matrix`, which adds the end-state constraint).

    Parameters
    ----------
    pi_star, pi_d : Gaussian, dimension d
    activation : float, array of shape (d,) or array of shape (d, d)
        Per-weight activations in [0, 1] (1 means ``pi_star``, 0 means
        ``pi_d``), or a combination matrix ``M`` (any real entries).

    Returns
    -------
    Gaussian
        ``pi_d`` exactly for activation 0, ``pi_star`` exactly for activation 1
        (scalar or vector form).  Dimensions pinned (zero variance) in both
        ``pi_star`` and ``pi_d`` stay pinned when ``M`` maps them onto themselves.

    Raises
    ------
    ValueError
        If the dimensions disagree, a vector activation lies outside [0, 1],
        or the activation is neither a scalar, nor (d,), nor (d, d).
    """
    if pi_star.dim != pi_d.dim:
        raise ValueError(f"pi_star has dimension {pi_star.dim}, pi_d has {pi_d.dim}")
    d = pi_star.dim
    act = np.asarray(activation, dtype=float)
    if act.ndim == 2:
        if act.shape != (d, d):
            raise ValueError(f"a combination matrix must have shape ({d}, {d}) for primitives of dimension {d}, "
                             f"got {act.shape}")
        if not np.all(np.isfinite(act)):
            raise ValueError("the combination matrix must be finite")
        m = act
        b = np.eye(d) - m  # I - M
        mean = m @ pi_star.mean + b @ pi_d.mean  # eq. 2.10 / A.3, mean: M mu* + (I - M) mu_d
        cov = m @ pi_star.cov @ m.T + b @ pi_d.cov @ b.T  # eq. A.3: M Sigma* M^T + (I - M) Sigma_d (I - M)^T
        return Gaussian(mean, 0.5 * (cov + cov.T))
    if act.ndim > 2 or (act.ndim == 1 and act.shape != (d,)):
        raise ValueError(f"activation must be a scalar, shape ({d},) or shape ({d}, {d}) for primitives of "
                         f"dimension {d}, got shape {act.shape}")
    a = np.broadcast_to(act, (d,))
    if np.any((a < 0) | (a > 1)):
        raise ValueError("activations must lie in [0, 1]")
    b = 1.0 - a
    mean = a * pi_star.mean + b * pi_d.mean  # eq. 2.10, mean (activation 1 = pi*)
    cov = a[:, None] * pi_star.cov * a[None, :] + b[:, None] * pi_d.cov * b[None, :]  # eq. 2.10, covariance
    return Gaussian(mean, cov)


class EndStatePin:
    """Exact start and end states for the combined primitive: a minimum-norm correction in weight space.

    For one joint let ``C`` (4, n_basis) hold the basis rows ``phi(t_0)``,
    ``phi'(t_0)``, ``phi(t_T)``, ``phi'(t_T)`` (position and velocity at the
    first and the last step; only the first two or the last two with
    ``ends=("start",)`` or ``("end",)``) and ``P = C^+ C = C^T (C C^T)^{-1} C`` the
    orthogonal projector onto its row space.  After the combination of
    eq. 2.10, ``w+ = A w* + (1 - A) w_d``, each joint is corrected by

        ``w+ <- w+ + P (w_d - w+)``,

    the smallest change (Euclidean norm) with ``C w+ = C w_d``: every sample of
    ``pi+`` starts and ends (positions and velocities) where its sample of
    ``pi_d`` does.  Weights marked ``frozen`` (a broken joint's) are never
    moved: for joint ``j`` with free weights ``f`` the correction is
    ``K_j = E_f C_f^+ C`` (``E_f`` puts the free entries back in place), which
    is ``P`` when nothing is frozen, zero when the whole joint is frozen, and a
    least-squares fit of the end states otherwise.

    The corrected sample is ``w+ = M w* + (I - M) w_d`` with
    ``M = (I - K) diag(A)`` (``K`` block-diagonal over joints), i.e. eq. 2.10
    with the diagonal ``A`` replaced by ``M``; pass :meth:`matrix` to
    :func:`combine` for the Gaussian ``pi+``.

    Parameters
    ----------
    basis : mpadapt.primitives.RBFBasis
        With ``n_basis >= 4`` (``C`` must have full row rank).
    n_dofs : int
        Number of joints; weights are joint-major, ``w.reshape(n_dofs, n_basis)``.
    frozen : array of bool, shape (n_dofs * n_basis,), optional
        Weights the correction leaves untouched.
    ends : tuple of {"start", "end"}
        Which ends to pin (default both).

    Attributes
    ----------
    constraints : array, shape (2 or 4, n_basis)
        ``C``.
    projector : array, shape (n_basis, n_basis)
        ``P = C^+ C`` (symmetric, idempotent).
    corrections : array, shape (n_dofs, n_basis, n_basis)
        ``K_j`` per joint (``P`` for joints without frozen weights).
    dim : int
        ``n_dofs * n_basis``.

    Raises
    ------
    ValueError
        For ``n_basis < 4``, a rank-deficient ``C`` or a ``frozen`` mask of the wrong shape.
    """

    def __init__(self, basis, n_dofs, frozen=None, ends=("start", "end")):
        self.n_dofs, self.n_basis = int(n_dofs), int(basis.n_basis)
        self.dim = self.n_dofs * self.n_basis
        self.ends = pinned_ends(tuple(ends) if not isinstance(ends, (str, bool)) else ends)
        if not self.ends:
            raise ValueError("EndStatePin needs at least one end to pin ('start', 'end')")
        n_rows = 2 * len(self.ends)
        if self.n_basis < n_rows:
            raise ValueError(f"pinning {' and '.join(self.ends)} states ({n_rows} constraints per joint) needs "
                             f"n_basis >= {n_rows}, got {self.n_basis}")
        rows = {"start": (basis.phi[0], basis.dphi[0]), "end": (basis.phi[-1], basis.dphi[-1])}
        c = np.stack([r for end in self.ends for r in rows[end]])  # (2 or 4, S)
        if np.linalg.matrix_rank(c) < n_rows:
            raise ValueError("the end-state constraints (phi, phi' at the pinned steps) are rank deficient")
        self.constraints = c
        q, _ = np.linalg.qr(c.T)  # orthonormal basis of the row space of C, (S, 4)
        self.projector = q @ q.T  # P = C^+ C = C^T (C C^T)^{-1} C, without forming (C C^T)^{-1}
        if frozen is None:
            frozen = np.zeros(self.dim, dtype=bool)
        frozen = np.asarray(frozen, dtype=bool)
        if frozen.shape != (self.dim,):
            raise ValueError(f"frozen must have shape ({self.dim},) (n_dofs * n_basis), got {frozen.shape}")
        self.frozen = frozen
        k = np.empty((self.n_dofs, self.n_basis, self.n_basis))
        for j, fz in enumerate(frozen.reshape(self.n_dofs, self.n_basis)):
            if not fz.any():
                k[j] = self.projector
                continue
            k[j] = 0.0
            free = ~fz
            if free.any():
                k[j][free] = np.linalg.lstsq(c[:, free], c, rcond=None)[0]  # K_j = E_f C_f^+ C
        self.corrections = k
        # one K for every joint (nothing frozen): apply() corrects all joints of all samples by one product
        self._shared_kt = np.ascontiguousarray(k[0].T) if np.all(k == k[0]) else None

    def apply(self, w_plus: ArrayLike, w_d: ArrayLike) -> np.ndarray:
        """Correct combined weights so that their end states are those of ``w_d``.

        Parameters
        ----------
        w_plus : array, shape (n, d) or (d,)
            Combined weights ``A w* + (1 - A) w_d`` (eq. 2.10), joint-major.
        w_d : array, shape (n, d) or (d,)
            The samples of ``pi_d`` they were combined with (broadcast against ``w_plus``).

        Returns
        -------
        array, shape of ``w_plus``
            ``w+ + K (w_d - w+)`` per joint.
        """
        w_plus = np.asarray(w_plus, dtype=float)
        w_d = np.asarray(w_d, dtype=float)
        if w_plus.shape[-1] != self.dim or w_d.shape[-1] != self.dim:
            raise ValueError(f"weights must have {self.dim} columns, got {w_plus.shape} and {w_d.shape}")
        diff = np.broadcast_to(w_d, np.broadcast_shapes(w_plus.shape, w_d.shape)) - w_plus
        if self._shared_kt is not None:
            # the same K for every joint: (w_d - w+)_j K^T for all samples and joints in one matrix product
            corr = (diff.reshape(-1, self.n_basis) @ self._shared_kt).reshape(diff.shape)
            corr += w_plus
            return corr
        diff = diff.reshape(-1, self.n_dofs, self.n_basis)
        # K_j (w_d - w+)_j for every sample: one batched matmul over the joints (10x numpy's einsum loop)
        corr = np.matmul(diff.transpose(1, 0, 2), self.corrections.transpose(0, 2, 1)).transpose(1, 0, 2)
        return w_plus + corr.reshape(w_plus.shape)

    def matrix(self, activation: ArrayLike) -> np.ndarray:
        """The combination matrix ``M = (I - K) diag(A)`` of the corrected eq. 2.10.

        Parameters
        ----------
        activation : float or array, shape (d,)
            Per-weight activations ``A`` (1 means ``pi*``).

        Returns
        -------
        M : array, shape (d, d)
            ``w+ = M w* + (I - M) w_d`` equals :meth:`apply` of ``A w* + (1 - A) w_d``.
        """
        a = np.broadcast_to(np.asarray(activation, dtype=float), (self.dim,))
        m = np.zeros((self.dim, self.dim))
        s = self.n_basis
        for j in range(self.n_dofs):
            blk = slice(j * s, (j + 1) * s)
            m[blk, blk] = (np.eye(s) - self.corrections[j]) * a[None, blk]  # (I - K_j) diag(A_j)
        return m


def blend(means: ArrayLike, covs: ArrayLike, activations: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """ProMP blending of per-time-step Gaussians, eq. A.10-A.11.

    ``Sigma*_t = (sum_i a_t^i Sigma_t^i^-1)^-1`` and
    ``mu*_t = Sigma*_t sum_i a_t^i Sigma_t^i^-1 mu_t^i``.

    Parameters
    ----------
    means : array, shape (n_primitives, n_steps, d)
    covs : array, shape (n_primitives, n_steps, d, d)
    activations : array, shape (n_primitives, n_steps)
        Non-negative; at every step at least one must be positive.

    Returns
    -------
    mean : array, shape (n_steps, d)
    cov : array, shape (n_steps, d, d)
    """
    means = np.asarray(means, dtype=float)
    covs = np.asarray(covs, dtype=float)
    act = np.asarray(activations, dtype=float)
    k, t, d = means.shape
    if covs.shape != (k, t, d, d) or act.shape != (k, t):
        raise ValueError(
            f"shapes disagree: means {means.shape}, covs {covs.shape} (want {(k, t, d, d)}), "
            f"activations {act.shape} (want {(k, t)})"
        )
    if np.any(act < 0):
        raise ValueError("activations must be non-negative")
    if np.any(act.sum(0) <= 0):
        raise ValueError("at every time step at least one activation must be positive")
    prec = np.linalg.inv(covs)  # Sigma_t^i^-1
    lam = np.einsum("kt,ktij->tij", act, prec)  # sum_i a_t^i Sigma_t^i^-1, eq. A.10
    eta = np.einsum("kt,ktij,ktj->ti", act, prec, means)  # sum_i a_t^i Sigma_t^i^-1 mu_t^i
    cov = np.linalg.inv(lam)  # eq. A.10
    mean = np.einsum("tij,tj->ti", cov, eta)  # eq. A.11
    return mean, 0.5 * (cov + np.swapaxes(cov, 1, 2))


class ActivationMap:
    """Maps activation parameters ``a`` to per-weight activations in [0, 1].

    Parameters
    ----------
    kind : {"per_weight", "per_basis", "sigmoid_diff", "constant"}
        ``per_weight``: one activation per basis weight (``dim_a = n_dofs * n_basis``);
        ``per_basis``: one per basis index, shared by all joints (``dim_a = n_basis``);
        ``sigmoid_diff``: a difference of two sigmoids over the phase, evaluated at
        the basis centres (Fig. 2.1): ``a = (t_on, t_off)``,
        ``act(c) = sigmoid(s (c - t_on)) - sigmoid(s (c - t_off))`` (``dim_a = 2``);
        ``constant``: one activation for everything (``dim_a = 1``).
    n_dofs, n_basis : int
    centers : array, shape (n_basis,), optional
        Phases of the basis centres (for ``sigmoid_diff``); default evenly spaced on [0, 1].
    steepness : float
        ``s`` of ``sigmoid_diff``.
    clip : bool
        Clip to [0, 1] (always true in effect when ``binarize``).
    binarize : bool
        Threshold at 0.5 to {0, 1}.
    pin_ends : bool or {"both", "start", "end", "none"}
        Force the first and last basis index to 0 (the demonstration, thesis
        4.1.1); ``"start"`` or ``"end"`` pins one end only (the broken joint
        keeps the demonstrated start, thesis 4.1.2, but must end elsewhere).
        With overlapping basis functions this does not make the
        trajectory's ends those of the demonstration; a task with a basis adds
        the exact end-state constraint of :class:`EndStatePin`.
    init_mean, init_std : float or sequence
        Mean and standard deviation of the initial ``lambda(a)``.

    Raises
    ------
    ValueError
        For an unknown ``kind``: ``task.activation_kind=<kind> is unknown; allowed: ...`` (``kind``
        is the ``activation_kind`` of the task configs).
    """

    def __init__(self, kind: str, n_dofs: int, n_basis: int, centers: ArrayLike | None = None,
                 steepness: float = 30.0, clip: bool = True, binarize: bool = False,
                 pin_ends: bool | str | tuple[str, ...] | None = False, init_mean: ArrayLike = 0.5,
                 init_std: ArrayLike = 0.25) -> None:
        if not isinstance(kind, str) or kind not in ACTIVATION_KINDS:
            raise ValueError(f"task.activation_kind={kind!r} is unknown; allowed: {', '.join(ACTIVATION_KINDS)}")
        self.kind, self.n_dofs, self.n_basis = kind, int(n_dofs), int(n_basis)
        self.centers = np.linspace(0, 1, self.n_basis) if centers is None else np.asarray(centers, float)
        self.steepness, self.clip, self.binarize = float(steepness), clip, binarize
        self.pinned_ends = pinned_ends(pin_ends)  # () , ("start",), ("end",) or ("start", "end")
        self.pin_ends = bool(self.pinned_ends)
        self.dim = {"per_weight": self.n_dofs * self.n_basis, "per_basis": self.n_basis,
                    "sigmoid_diff": 2, "constant": 1}[kind]
        self.init_mean, self.init_std = init_mean, init_std

    def init_policy(self) -> Gaussian:
        """Gaussian: the initial ``lambda(a)`` (diagonal)."""
        mean = np.broadcast_to(np.asarray(self.init_mean, float), (self.dim,))
        std = np.broadcast_to(np.asarray(self.init_std, float), (self.dim,))
        return Gaussian(mean, np.diag(std ** 2))

    def off_policy(self) -> Gaussian:
        """Gaussian: ``lambda_0``, a prior on the activation parameters centred on "off" (pi_d everywhere).

        The target of ``KL(lambda || lambda_0)`` that ``algorithm.gamma_a`` weighs
        (:class:`mpadapt.adapter.Adapter`).  Per-weight, per-basis and constant activations: mean 0 (the
        demonstration), standard deviations those of the initial ``lambda(a)`` (``init_std``), so that a
        binarised activation is on (``a >= 0.5``) with probability 2 % for the default 0.25.
        ``sigmoid_diff`` (``a = (t_on, t_off)``): the window's width ``t_off - t_on`` centred on 0 with the
        standard deviation ``sqrt(2) init_std`` of the initial policy's width, its centre
        ``(t_on + t_off) / 2`` at the initial centre and uninformative (standard deviation 1, the whole
        phase), so that the prior says "switch nothing on" without saying where.
        """
        std = np.broadcast_to(np.asarray(self.init_std, float), (self.dim,))
        if self.kind != "sigmoid_diff":
            return Gaussian(np.zeros(self.dim), np.diag(std ** 2))
        mean = np.broadcast_to(np.asarray(self.init_mean, float), (2,))
        centre = 0.5 * (mean[0] + mean[1])
        width_var = float(std[0] ** 2 + std[1] ** 2)
        jac = np.array([[1.0, -0.5], [1.0, 0.5]])  # (centre, width) -> (t_on, t_off)
        cov = jac @ np.diag([1.0, width_var]) @ jac.T
        return Gaussian(np.full(2, centre), cov)

    def per_basis(self, a: ArrayLike) -> np.ndarray:
        """Activations per basis index before sharing across joints.

        Parameters
        ----------
        a : array, shape (n, dim)

        Returns
        -------
        array, shape (n, n_basis) (or (n, n_dofs * n_basis) for ``per_weight``)
        """
        a = np.atleast_2d(np.asarray(a, dtype=float))
        if a.shape[1] != self.dim:
            raise ValueError(f"activation parameters must have {self.dim} columns, got {a.shape[1]}")
        if self.kind == "sigmoid_diff":
            s, c = self.steepness, self.centers[None, :]
            act = _sigmoid(s * (c - a[:, :1])) - _sigmoid(s * (c - a[:, 1:2]))
        elif self.kind == "constant":
            act = np.repeat(a, self.n_basis, axis=1)
        else:
            act = a.copy()
        if self.clip or self.binarize:
            act = np.clip(act, 0.0, 1.0)
        if self.binarize:
            act = (act >= 0.5).astype(float)
        if self.pin_ends:
            ends = act.reshape(act.shape[0], -1, self.n_basis)
            if "start" in self.pinned_ends:
                ends[:, :, 0] = 0.0
            if "end" in self.pinned_ends:
                ends[:, :, -1] = 0.0
        return act

    def __call__(self, a: ArrayLike) -> np.ndarray:
        """Per-weight activations, joint-major.

        Parameters
        ----------
        a : array, shape (n, dim)

        Returns
        -------
        A : array, shape (n, n_dofs * n_basis)
        """
        act = self.per_basis(a)
        if self.kind == "per_weight":
            return act
        return np.tile(act, (1, self.n_dofs))


#: Values of ``pin_ends`` and the ends they pin.
PIN_ENDS = {True: ("start", "end"), "both": ("start", "end"), "start": ("start",), "end": ("end",),
            False: (), "none": (), None: ()}


def pinned_ends(value: bool | str) -> tuple[str, ...]:
    """The ends pinned by a ``pin_ends`` value: a tuple drawn from ("start", "end").

    Raises
    ------
    ValueError
        For a value not in :data:`PIN_ENDS` (or a tuple of "start"/"end").
    """
    if isinstance(value, tuple) and set(value) <= {"start", "end"}:
        return tuple(e for e in ("start", "end") if e in value)
    try:
        return PIN_ENDS[value]
    except (KeyError, TypeError):
        raise ValueError(f"pin_ends={value!r} is not allowed; allowed: true (both), false (none), "
                         "'both', 'start', 'end', 'none'") from None


def _sigmoid(x):
    return 0.5 * (1.0 + np.tanh(0.5 * x))
