"""What every task provides: dimensions, the demonstration prior, a vectorised reward.

A task evaluates whole batches.  When activations are given, the weights that
are scored are those of the combined primitive (eq. 2.10 applied per sample):
``w+ = A(a) w + (1 - A(a)) w_d`` with ``w_d`` a sample of ``pi_d`` (or its mean
when no generator is passed).  Subclasses implement :meth:`Task.evaluate_weights`.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from ..gaussian import Gaussian, pin_dimensions

__all__ = ["Task"]


class Task:
    """Base class of a context to adapt to.

    Subclasses set, in their constructor:

    - ``name`` (str), ``dim_w`` (int);
    - ``demo_policy`` (:class:`~mpadapt.gaussian.Gaussian`), the target ``pi_d``;
    - ``activation`` (:class:`~mpadapt.combination.ActivationMap` or None);
    - optionally ``forced_zero`` (bool array, shape (dim_w,)): weights that are
      always zero (a broken joint); ``basis`` and ``n_dofs`` for primitive tasks;
    - ``has_collisions`` (bool): whether ``collision`` is meaningful.
    """

    name = "task"
    dim_w = 0
    activation = None
    forced_zero = None
    basis = None
    n_dofs = None
    has_collisions = False
    demo_policy: Gaussian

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

    def combined_weights(self, w, a, rng=None):
        """Weights of the combined primitive per sample, eq. 2.10 applied to samples.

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
        w_d = self.demo_policy.mean if rng is None else self.demo_policy.sample(w.shape[0], rng)
        return act * w + (1.0 - act) * w_d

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
        w = np.atleast_2d(np.asarray(w, dtype=float))
        if w.shape[1] != self.dim_w:
            raise ValueError(f"{self.name}: w must have {self.dim_w} columns, got {w.shape[1]}")
        if a is not None and self.activation is not None:
            w = self.combined_weights(w, np.atleast_2d(a), rng)
        return self.evaluate_weights(w)

    def evaluate_weights(self, w) -> Mapping[str, np.ndarray]:
        """Score plain weights (no combination); implemented by each task."""
        raise NotImplementedError

    def describe(self):
        """dict: a few facts for logs and manifests."""
        return {"name": self.name, "dim_w": self.dim_w, "dim_a": self.dim_a}
