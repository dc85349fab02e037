"""Linear combination of primitives (eq. 2.10), activation parameterisations, ProMP blending (A.10-A.11).

Convention: activation 1 selects the adapted primitive ``pi*`` and 0 the
demonstrated ``pi_d``.  (The thesis prints the mean and the covariance of eq. 2.10
with the two swapped; its text and Figures 2.1 and 4.5 mean this reading.)
"""

from __future__ import annotations

import numpy as np

from .gaussian import Gaussian

__all__ = ["combine", "blend", "ActivationMap", "ACTIVATION_KINDS"]

ACTIVATION_KINDS = ("per_weight", "per_basis", "sigmoid_diff", "constant")


def combine(pi_star, pi_d, activation):
    """Combine the adapted and the demonstrated primitive in weight space, eq. 2.10.

    ``pi+ = A pi* + (1 - A) pi_d`` for independent Gaussians (eq. A.2, A.3):
    ``mu+ = A mu* + (1 - A) mu_d`` and
    ``Sigma+ = A Sigma* A + (1 - A) Sigma_d (1 - A)`` with ``A = diag(activation)``.

    Parameters
    ----------
    pi_star, pi_d : Gaussian, dimension d
    activation : float or array, shape (d,)
        Per-weight activations; 1 means ``pi_star``, 0 means ``pi_d``.

    Returns
    -------
    Gaussian
        ``pi_d`` exactly for activation 0, ``pi_star`` exactly for activation 1.
    """
    if pi_star.dim != pi_d.dim:
        raise ValueError(f"pi_star has dimension {pi_star.dim}, pi_d has {pi_d.dim}")
    a = np.broadcast_to(np.asarray(activation, dtype=float), (pi_star.dim,))
    if np.any((a < 0) | (a > 1)):
        raise ValueError("activations must lie in [0, 1]")
    b = 1.0 - a
    mean = a * pi_star.mean + b * pi_d.mean  # eq. 2.10, mean (activation 1 = pi*)
    cov = a[:, None] * pi_star.cov * a[None, :] + b[:, None] * pi_d.cov * b[None, :]  # eq. 2.10, covariance
    return Gaussian(mean, cov)


def blend(means, covs, activations):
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
    pin_ends : bool
        Force the first and last basis index to 0 (the demonstration).
    init_mean, init_std : float or sequence
        Mean and standard deviation of the initial ``lambda(a)``.

    Raises
    ------
    ValueError
        For an unknown ``kind`` (the message lists the known ones).
    """

    def __init__(self, kind, n_dofs, n_basis, centers=None, steepness=30.0, clip=True, binarize=False,
                 pin_ends=False, init_mean=0.5, init_std=0.25):
        if kind not in ACTIVATION_KINDS:
            raise ValueError(f"activation kind {kind!r} is unknown; known: {', '.join(ACTIVATION_KINDS)}")
        self.kind, self.n_dofs, self.n_basis = kind, int(n_dofs), int(n_basis)
        self.centers = np.linspace(0, 1, self.n_basis) if centers is None else np.asarray(centers, float)
        self.steepness, self.clip, self.binarize, self.pin_ends = float(steepness), clip, binarize, pin_ends
        self.dim = {"per_weight": self.n_dofs * self.n_basis, "per_basis": self.n_basis,
                    "sigmoid_diff": 2, "constant": 1}[kind]
        self.init_mean, self.init_std = init_mean, init_std

    def init_policy(self):
        """Gaussian: the initial ``lambda(a)`` (diagonal)."""
        mean = np.broadcast_to(np.asarray(self.init_mean, float), (self.dim,))
        std = np.broadcast_to(np.asarray(self.init_std, float), (self.dim,))
        return Gaussian(mean, np.diag(std ** 2))

    def per_basis(self, a):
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
            ends[:, :, 0] = 0.0
            ends[:, :, -1] = 0.0
        return act

    def __call__(self, a):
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


def _sigmoid(x):
    return 0.5 * (1.0 + np.tanh(0.5 * x))
