"""What every task provides: dimensions, the demonstration prior, a vectorised reward.

A task evaluates whole batches.  When activations are given, the weights that
are scored are those of the combined primitive (eq. 2.10 applied per sample):
``w+ = A(a) w + (1 - A(a)) w_d`` with ``w_d`` a sample of ``pi_d`` (or its mean
when no generator is passed).  With pinned ends (``activation.pin_ends`` and a
basis) every joint of ``w+`` is then moved by the minimum-norm correction that
gives it ``w_d``'s positions and velocities at the first and the last step
(:class:`~mpadapt.combination.EndStatePin`); :meth:`Task.combined_policy` is
the Gaussian of those samples.  Subclasses implement :meth:`Task.evaluate_weights`.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike

from ..combination import EndStatePin, combine
from ..gaussian import Gaussian, pin_dimensions

__all__ = ["Task"]


class Task:
    """Base class of a context to adapt to.

    Subclasses set, in their constructor:

    - ``name`` (str), ``dim_w`` (int);
    - ``demo_policy`` (:class:`~mpadapt.gaussian.Gaussian`), the target ``pi_d``
      of ``KL(pi || pi_d)``, with a demonstration prior of stated scale;
    - optionally ``demo_replay`` (Gaussian, same mean): what replaying the
      demonstrations samples, when that must be tighter than the KL target
      (their own, nearly singular covariance); the pi_d side of the combination
      (eq. 2.10) draws from it.  Default: ``demo_policy``;
    - ``activation`` (:class:`~mpadapt.combination.ActivationMap` or None);
    - optionally ``forced_zero`` (bool array, shape (dim_w,)): weights that are
      always zero (a broken joint); ``basis`` and ``n_dofs`` for primitive tasks;
    - ``has_collisions`` (bool): whether ``collision`` is meaningful.

    A class may set ``operational_keys``: its config keys that change how it runs but not its results (e.g.
    processes per batch); they are left out of a run's identity (:func:`mpadapt.experiment.identity`).
    """

    operational_keys: tuple = ()
    name = "task"
    dim_w = 0
    activation = None
    forced_zero = None
    basis = None
    n_dofs = None
    has_collisions = False
    #: reward per unit of activation share and per switch (:meth:`_charge_activations`); tasks set them
    activation_cost = 0.0
    switch_cost = 0.0
    #: largest distance of :meth:`match_points` at which a step of a policy's mean "matches" pi_d's
    #: (:mod:`mpadapt.localisation`): 5 mm for task-space points, a subclass with joint-space points sets its own
    match_tolerance = 0.005
    demo_policy: Gaussian

    def _physical(self, w: np.ndarray) -> np.ndarray:
        """Weights as the robot executes them: ``forced_zero`` weights (a broken joint's) do nothing."""
        if self.forced_zero is None:
            return w
        w = np.array(w, dtype=float, copy=True)
        w[..., self.forced_zero] = 0.0
        return w

    def joint_trajectories(self, w: ArrayLike, derivative: int = 0) -> np.ndarray:
        """Joint trajectories of weights (primitive tasks: ``basis`` and ``n_dofs`` set).

        Parameters
        ----------
        w : array, shape (n, dim_w) or (dim_w,)
        derivative : {0, 1, 2}

        Returns
        -------
        q : array, shape (n, n_steps, n_dofs) (or (n_steps, n_dofs) for one w)
        """
        return self.basis.trajectories(self._physical(np.asarray(w, dtype=float)), self.n_dofs, derivative)

    def as_weights(self, w: ArrayLike) -> np.ndarray:
        """``w`` as a float array of shape (n, dim_w) (one row for a single vector); ValueError otherwise."""
        w = np.atleast_2d(np.asarray(w, dtype=float))
        if w.shape[1] != self.dim_w:
            raise ValueError(f"{self.name}: w must have {self.dim_w} columns, got {w.shape[1]}")
        return w

    @property
    def demo_replay(self):
        """Gaussian: the demonstrations as replayed (default: ``demo_policy``); see the class docstring."""
        return self.__dict__.get("_demo_replay", self.demo_policy)

    @demo_replay.setter
    def demo_replay(self, policy):
        self._demo_replay = policy

    @property
    def dim_a(self):
        """int: dimension of the activation parameters (0 without activations)."""
        return 0 if self.activation is None else self.activation.dim

    # ------------------------------------------------------------- policies
    def init_policy_w(self):
        """Initial ``pi(w)``; default: the demonstration prior with forced zeros applied."""
        return self.demo_policy if self.forced_zero is None else pin_dimensions(self.demo_policy, self.forced_zero)

    def init_policy_a(self):
        """Initial ``lambda(a)``; default from the activation map (None without activations)."""
        return None if self.activation is None else self.activation.init_policy()

    def activation_prior(self):
        """``lambda_0``, the prior of ``KL(lambda || lambda_0)`` centred on "off" (None without activations);
        see :meth:`mpadapt.combination.ActivationMap.off_policy`."""
        return None if self.activation is None else self.activation.off_policy()

    # ------------------------------------------------------------ evaluation
    def activation_matrix(self, a):
        """Per-weight activations of activation parameters.

        Parameters
        ----------
        a : array, shape (n, dim_a)

        Returns
        -------
        A : array, shape (n, dim_w), values in [0, 1]; forced-zero weights get 1,
            so that the combined primitive keeps them at zero too.
        """
        act = self.activation(a)
        if self.forced_zero is not None:
            act = act.copy()
            act[:, self.forced_zero] = 1.0
        return act

    @property
    def end_state_pin(self):
        """:class:`~mpadapt.combination.EndStatePin` or None: the exact end-state constraint of pinned ends.

        Present when ``activation.pin_ends`` is set and the task has a
        ``basis``; built on first use and cached (rebuilt if ``forced_zero``
        changes).  Forced-zero weights are frozen: a broken joint keeps the
        end state of the broken arm, its weights stay exactly zero.
        """
        if self.activation is None or not getattr(self.activation, "pin_ends", False) or self.basis is None:
            return None
        n_basis = self.basis.n_basis
        n_dofs = self.n_dofs if self.n_dofs is not None else self.dim_w // n_basis
        if n_dofs * n_basis != self.dim_w:
            raise ValueError(f"{self.name}: dim_w = {self.dim_w} is not n_dofs * n_basis = {n_dofs} * {n_basis}")
        frozen = np.zeros(self.dim_w, bool) if self.forced_zero is None else np.asarray(self.forced_zero, bool)
        ends = self.activation.pinned_ends
        key = (n_dofs, frozen.tobytes(), ends)
        cached = getattr(self, "_end_state_pin_cache", None)  # (basis, key, pin)
        if cached is None or cached[0] is not self.basis or cached[1] != key:
            cached = (self.basis, key, EndStatePin(self.basis, n_dofs, frozen=frozen, ends=ends))
            self._end_state_pin_cache = cached
        return cached[2]

    def combined_weights(self, w, a, rng=None):
        """Weights of the combined primitive per sample, eq. 2.10 applied to samples.

        ``w+ = A w + (1 - A) w_d`` (eq. 2.10), then, with pinned ends,
        ``w+ <- w+ + K (w_d - w+)`` per joint (:meth:`EndStatePin.apply`): every
        ``w+`` has the positions and velocities of its ``w_d`` at the first and
        the last step.

        Parameters
        ----------
        w : array, shape (n, dim_w)
        a : array, shape (n, dim_a)
        rng : numpy.random.Generator, optional
            If given, each sample is combined with a fresh sample of ``pi_d``
            (samples of the combined distribution ``pi+``); else with its mean.

        Returns
        -------
        w_plus : array, shape (n, dim_w)
        """
        act = self.activation_matrix(a)
        w_d = self.demo_replay.mean if rng is None else self.demo_replay.sample(w.shape[0], rng)
        if getattr(self.activation, "binarize", False):
            # activations in {0, 1}: eq. 2.10 picks w or w_d per weight (what A w + (1 - A) w_d computes,
            # but for the sign of an exact zero), one pass instead of four
            w_plus = np.where(act.astype(bool), w, w_d)
        else:
            w_plus = act * w + (1.0 - act) * w_d  # eq. 2.10 per sample
        pin = self.end_state_pin
        return w_plus if pin is None else pin.apply(w_plus, w_d)

    def combined_policy(self, policy_w, a_mean):
        """The combined primitive ``pi+`` (eq. 2.10, A.2-A.3) for fixed activation parameters.

        The Gaussian of :meth:`combined_weights` for ``w ~ policy_w``,
        ``w_d ~ pi_d`` and every ``a = a_mean``: ``combine(policy_w, pi_d, A)``
        with ``A`` the per-weight activations, or, with pinned ends, the matrix
        ``M = (I - K) diag(A)`` of :meth:`EndStatePin.matrix`
        (``mu+ = M mu* + (I - M) mu_d``, ``Sigma+ = M Sigma* M^T + (I - M) Sigma_d (I - M)^T``).

        Parameters
        ----------
        policy_w : Gaussian, dimension dim_w
            The adapted primitive ``pi*``.
        a_mean : array, shape (dim_a,)
            Activation parameters, e.g. the mean of ``lambda(a)``.

        Returns
        -------
        Gaussian
            ``pi+``; ``policy_w`` itself for a task without activations.
        """
        if self.activation is None:
            return policy_w
        a_mean = np.asarray(a_mean, dtype=float)
        if a_mean.shape != (self.dim_a,):
            raise ValueError(f"{self.name}: a_mean must have shape ({self.dim_a},), got {a_mean.shape}")
        act = self.activation_matrix(a_mean[None, :])[0]
        pin = self.end_state_pin
        return combine(policy_w, self.demo_replay, act if pin is None else pin.matrix(act))

    def evaluate(self, w, a=None, rng=None) -> Mapping[str, np.ndarray]:
        """Score a batch.

        Parameters
        ----------
        w : array, shape (n, dim_w)
        a : array, shape (n, dim_a), optional
            Activation parameters; if given, the combined weights are scored.
        rng : numpy.random.Generator, optional
            See :meth:`combined_weights`.

        Returns
        -------
        dict
            ``"reward"`` (n,) float (maximised), ``"collision"`` (n,) bool, and
            task-specific per-sample terms.
        """
        w = self.as_weights(w)
        if a is None or self.activation is None:
            return self.evaluate_weights(w)
        a = np.atleast_2d(a)
        out = self.evaluate_weights(self.combined_weights(w, a, rng))
        return self._charge_activations(out, a)

    def _charge_activations(self, out, a):
        """The reward less the activation costs (``activation_cost``, ``switch_cost``; both 0 by default).

        ``activation_cost * share`` with ``share`` the mean activation pi+ uses over the basis functions
        that are not pinned (:meth:`ActivationMap.per_basis`, averaged over the joints for per-weight
        activations), and ``switch_cost * switches`` with ``switches = sum_k |A_{k+1} - A_k|`` along the
        basis index (pinned ends included: one block of ones is 2 switches).  Both are per sample, so
        lambda(a) learns from them; they are returned as ``activation_share`` and ``activation_switches``.
        """
        cost_on, cost_switch = float(self.activation_cost), float(self.switch_cost)
        if cost_on == 0.0 and cost_switch == 0.0:
            return out
        act = self.activation.per_basis(a)
        act = act.reshape(act.shape[0], -1, self.activation.n_basis).mean(axis=1)  # (n, n_basis)
        free = np.ones(act.shape[1], dtype=bool)
        ends = self.activation.pinned_ends
        free[0] &= "start" not in ends
        free[-1] &= "end" not in ends
        share = act[:, free].mean(axis=1)
        switches = np.abs(np.diff(act, axis=1)).sum(axis=1)
        out = dict(out)
        out["reward"] = np.asarray(out["reward"], dtype=float) - cost_on * share - cost_switch * switches
        out["activation_share"], out["activation_switches"] = share, switches
        return out

    def evaluate_weights(self, w) -> Mapping[str, np.ndarray]:
        """Score plain weights (no combination); implemented by each task."""
        raise NotImplementedError

    # ------------------------------------------------------- localisation
    # Tasks that implement these two get the localisation measures of :mod:`mpadapt.localisation`
    # (where pi+ switches to pi* against where the context needs it); the others get NaN there.
    step_failures = None  #: ``w (n, dim_w) -> bool (n, n_steps)``: the steps at which each sample fails
    match_points = None  #: ``w (n, dim_w) -> (n, n_steps, n_points, dim)``: the executed points compared with pi_d's

    def describe(self):
        """dict: a few facts for logs and manifests."""
        return {"name": self.name, "dim_w": self.dim_w, "dim_a": self.dim_a}
