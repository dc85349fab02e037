"""A one-dimensional trajectory past a restricted area: the toy task of thesis Figures 2.1 and 3.4.

One degree of freedom ``y`` (m) over a movement of 1 s (``n_steps`` steps on
the phase grid ``t`` in [0, 1]), driven by a radial-basis primitive (eq. 2.1)
with ``n_basis`` functions, so ``dim_w = n_basis``.

Demonstrations (seeded by ``demo_seed``): smooth arcs

    y_i(t) = offset_i + height_i sin(pi t) + wiggle_i sin(2 pi t),

with ``offset_i ~ N(0, demo_offset_std^2)``, ``height_i ~ N(demo_height,
demo_height_std^2)`` and ``wiggle_i ~ N(0, demo_wiggle_std^2)``, fitted by
ridge regression (:func:`mpadapt.primitives.learn_demo_policy`).  ``pi_d``
(the KL target) has the shrinkage prior; the demonstrations' own Gaussian is
``demo_replay`` (what replaying them samples, the pi_d side of eq. 2.10).

The obstacle is an axis-aligned rectangle in (time, y) space,
``[t_min, y_min, t_max, y_max]`` (s, m) -- the thesis's grey rectangle, the
"restricted area with undesirable parameters" (Figure 3.4).  By default it
covers the top of the demonstrated band around the middle of the movement, so
the replayed ``pi_d`` runs into it and a trajectory must pass below it.

Reward (maximised, per sample)::

    R(w) = - collision_penalty * [any step inside the rectangle]
           - collision_step_cost * (fraction of the n_steps steps inside it)
           - acc_weight * acc_cost(w)

with ``acc_cost = 1/T sum_t ydd(t)^2`` (m^2/s^4), exact from the basis
(:func:`mpadapt.primitives.acceleration_gram`).  The constant penalty separates
colliding from collision-free trajectories; the graded term gives the
optimizer a slope to follow.

Activations (Figure 2.1): a difference of two sigmoids over the phase,
``a = (t_on, t_off)`` (:class:`mpadapt.combination.ActivationMap`, kind
``sigmoid_diff``, evaluated at the basis centres), with ``pin_ends`` so that
``pi+`` has exactly ``pi_d``'s positions and velocities at the first and the
last step (:class:`mpadapt.combination.EndStatePin`).  ``use_activation=False``
leaves them out (Figure 3.4: "Sub-Policy lambda(a) is independent of the reward
function and neglected here"; run that with ``algorithm=reps``).
"""

from __future__ import annotations

import functools

import numpy as np

from ..combination import ActivationMap
from ..gaussian import scale_variances
from ..primitives import PRIORS, RBFBasis, acceleration_gram, learn_demo_policy
from .base import Task
from .checks import check_float, check_int, check_name, check_obstacle, check_pin_ends, check_prior, check_vector

__all__ = ["ToyTraj1D", "DEFAULT_OBSTACLE", "synthesize_demos"]

#: The restricted area (t_min, y_min, t_max, y_max) in (s, m): the top of the demonstrated band mid-movement.
DEFAULT_OBSTACLE = (0.35, 0.7, 0.65, 2.0)


def synthesize_demos(t, n_demos, rng, height=1.0, height_std=0.08, offset_std=0.08, wiggle_std=0.04):
    """Smooth demonstrated arcs ``offset + height sin(pi t) + wiggle sin(2 pi t)`` (module docstring).

    Parameters
    ----------
    t : array, shape (n_steps,)
        Phase grid in [0, 1].
    n_demos : int
    rng : numpy.random.Generator
    height, height_std, offset_std, wiggle_std : float
        Mean height of the arc and the standard deviations of height, offset and wiggle (m).

    Returns
    -------
    demos : array, shape (n_demos, n_steps, 1)
    """
    h = height + height_std * rng.standard_normal(n_demos)
    off = offset_std * rng.standard_normal(n_demos)
    wig = wiggle_std * rng.standard_normal(n_demos)
    y = off[:, None] + h[:, None] * np.sin(np.pi * t)[None, :] + wig[:, None] * np.sin(2 * np.pi * t)[None, :]
    return y[:, :, None]


@functools.lru_cache(maxsize=16)
def _cached_demos(n_basis, n_steps, n_demos, demo_seed, height, height_std, offset_std, wiggle_std, ridge, cov_reg,
                  prior, prior_strength):
    """(basis, demos, pi_d, replay), cached by their (hashable) arguments."""
    basis = RBFBasis(n_basis, n_steps)
    demos = synthesize_demos(basis.t, n_demos, np.random.default_rng(demo_seed), height, height_std, offset_std,
                             wiggle_std)
    target = learn_demo_policy(basis, demos, ridge=ridge, prior=prior, prior_strength=prior_strength, cov_reg=cov_reg)
    replay = learn_demo_policy(basis, demos, ridge=ridge, prior="ridge", cov_reg=cov_reg)
    demos.flags.writeable = False
    return basis, demos, target, replay


class ToyTraj1D(Task):
    """A 1-D trajectory distribution that must avoid a rectangle in (time, y) space (Figures 2.1, 3.4).

    Parameters
    ----------
    n_steps : int, >= 10
    n_basis : int, >= 5
        Basis functions; ``dim_w = n_basis``.
    n_demos : int, >= 3
    demo_seed : int, >= 0
        Seed of the demonstrations; pi_d is a function of it.
    demo_height, demo_height_std, demo_offset_std, demo_wiggle_std : float
        The demonstrations (module docstring), m.
    obstacle : sequence of 4 floats or None
        ``[t_min, y_min, t_max, y_max]`` (s, m), closed rectangle.
    ridge, cov_reg : float
        Regularisers of :func:`mpadapt.primitives.learn_demo_policy`.
    prior : {"shrinkage", "floor", "ridge"}
    prior_strength : "auto" or float
        The demonstration prior of ``pi_d`` (:func:`mpadapt.primitives.demo_covariance`).
    collision_penalty, collision_step_cost, acc_weight : float, >= 0
        Reward coefficients (module docstring).
    init_scale : float, >= 1
        Variance factor of the initial ``pi(w)`` (``pi_d``'s covariance times
        ``init_scale``, so its standard deviations grow by ``sqrt(init_scale)``).
    use_activation : bool
        Learn the activations (eq. 2.10); False gives ``activation = None``.
    pin_ends : bool or {"both", "start", "end", "none"}
        Pinned ends of the combination (exact, :class:`mpadapt.combination.EndStatePin`).
    activation_steepness : float, > 0
        ``s`` of the difference of sigmoids, per unit phase.
    activation_init_mean, activation_init_std : sequence of 2 floats
        Mean and standard deviation of the initial ``lambda(a)`` over ``(t_on, t_off)``.
    name : str, optional
        Accepted so that a config's ``name`` key can be passed through; must be the registry name.

    Attributes
    ----------
    basis : RBFBasis
    demos : array, shape (n_demos, n_steps, 1)
    demo_policy, demo_replay : Gaussian
    """

    name = "toy_traj1d"
    has_collisions = True
    n_dofs = 1

    def __init__(self, n_steps=100, n_basis=15, n_demos=8, demo_seed=0, demo_height=1.0, demo_height_std=0.08,
                 demo_offset_std=0.08, demo_wiggle_std=0.04, obstacle=DEFAULT_OBSTACLE, ridge=1e-6, cov_reg=1e-6,
                 prior="shrinkage", prior_strength="auto", collision_penalty=1.0, collision_step_cost=4.0,
                 acc_weight=1e-4, init_scale=4.0, use_activation=True, pin_ends=True, activation_steepness=30.0,
                 activation_init_mean=(0.25, 0.75), activation_init_std=(0.1, 0.1), name=None):
        check_name(type(self), name)
        self.n_steps = check_int("n_steps", n_steps, 10)
        self.n_basis = check_int("n_basis", n_basis, 5)
        self.n_demos = check_int("n_demos", n_demos, 3)
        self.demo_seed = check_int("demo_seed", demo_seed, 0)
        height = check_float("demo_height", demo_height)
        spreads = tuple(check_float(k, v, 0.0) for k, v in (("demo_height_std", demo_height_std),
                                                             ("demo_offset_std", demo_offset_std),
                                                             ("demo_wiggle_std", demo_wiggle_std)))
        self.obstacle = check_obstacle(obstacle)
        ridge = check_float("ridge", ridge, 0.0)
        cov_reg = check_float("cov_reg", cov_reg, 0.0, lo_open=True)
        prior_strength = check_prior(prior, prior_strength, PRIORS)
        self.collision_penalty = check_float("collision_penalty", collision_penalty, 0.0)
        self.collision_step_cost = check_float("collision_step_cost", collision_step_cost, 0.0)
        self.acc_weight = check_float("acc_weight", acc_weight, 0.0)
        self.init_scale = check_float("init_scale", init_scale, 1.0)
        check_pin_ends(pin_ends)
        steep = check_float("activation_steepness", activation_steepness, 0.0, lo_open=True)
        init_mean = check_vector("activation_init_mean", activation_init_mean, 2)
        init_std = check_vector("activation_init_std", activation_init_std, 2, positive=True)

        self.basis, self.demos, self.demo_policy, self.demo_replay = _cached_demos(
            self.n_basis, self.n_steps, self.n_demos, self.demo_seed, height, *spreads, ridge, cov_reg, prior,
            prior_strength)
        self.dim_w = self.n_basis
        self._gram = acceleration_gram(self.basis)
        self._phi_t = np.ascontiguousarray(self.basis.phi.T)  # (S, T)
        if self.obstacle is None:
            self._in_window = np.zeros(self.n_steps, bool)
        else:
            t_min, _, t_max, _ = self.obstacle
            self._in_window = (self.basis.t >= t_min) & (self.basis.t <= t_max)
        if use_activation:
            self.activation = ActivationMap("sigmoid_diff", 1, self.n_basis, centers=self.basis.centers,
                                            steepness=steep, pin_ends=pin_ends, init_mean=init_mean,
                                            init_std=init_std)
        else:
            self.activation = None

    # ---------------------------------------------------------- evaluation
    def trajectories(self, w):
        """Positions of weights.

        Parameters
        ----------
        w : array, shape (n, dim_w)

        Returns
        -------
        y : array, shape (n, n_steps), m
        """
        return np.atleast_2d(np.asarray(w, dtype=float)) @ self._phi_t

    def step_collisions(self, y):
        """Steps inside the rectangle.

        Parameters
        ----------
        y : array, shape (..., n_steps)

        Returns
        -------
        hit : array of bool, shape (..., n_steps)
        """
        y = np.asarray(y, dtype=float)
        if self.obstacle is None:
            return np.zeros(y.shape, bool)
        _, y_min, _, y_max = self.obstacle
        return self._in_window & (y >= y_min) & (y <= y_max)

    def evaluate_weights(self, w):
        """Score plain weights.

        Parameters
        ----------
        w : array, shape (n, dim_w)

        Returns
        -------
        dict of arrays, shape (n,)
            ``reward``; ``collision`` (bool, any step inside the rectangle);
            ``collision_fraction`` (fraction of steps inside it); ``acc_cost``
            (mean squared acceleration, m^2/s^4); ``start_deviation`` and
            ``end_deviation`` (m, ``|y|`` at the first and last step minus the
            demonstrations' mean there).
        """
        w = self.as_weights(w)
        y = w @ self._phi_t
        hits = self.step_collisions(y)
        frac = hits.mean(axis=1)
        collision = hits.any(axis=1)
        acc = np.sum((w @ self._gram) * w, axis=1)  # 1/T sum_t ydd_t^2 = w^T G w, exact
        mean_y = self.basis.phi @ self.demo_policy.mean
        reward = -(self.collision_penalty * collision + self.collision_step_cost * frac + self.acc_weight * acc)
        return {"reward": reward, "collision": collision, "collision_fraction": frac, "acc_cost": acc,
                "start_deviation": np.abs(y[:, 0] - mean_y[0]), "end_deviation": np.abs(y[:, -1] - mean_y[-1])}

    # ------------------------------------------------------------ policies
    def init_policy_w(self):
        """Initial ``pi(w)``: ``pi_d`` with its covariance scaled by ``init_scale`` (correlations kept)."""
        return scale_variances(self.demo_policy, np.full(self.dim_w, self.init_scale))

    def activation_curve(self, a, t=None):
        """The activation over time of parameters ``a``, before pinning (Figure 2.1's second panel).

        ``sigmoid(s (t - t_on)) - sigmoid(s (t - t_off))`` on the phases ``t``, as
        :class:`~mpadapt.combination.ActivationMap` evaluates it at the basis centres.

        Parameters
        ----------
        a : array, shape (n, 2) or (2,)
        t : array, shape (n_t,), optional
            Phases; default the task's time grid.

        Returns
        -------
        array, shape (n, n_t) (or (n_t,) for one ``a``), clipped to [0, 1]
        """
        if self.activation is None:
            raise ValueError(f"{self.name}: use_activation=false, there is no activation")
        a = np.asarray(a, dtype=float)
        single = a.ndim == 1
        t = self.basis.t if t is None else np.asarray(t, dtype=float)
        grid = ActivationMap("sigmoid_diff", 1, t.size, centers=t, steepness=self.activation.steepness)
        out = grid.per_basis(np.atleast_2d(a))
        return out[0] if single else out

    def describe(self):
        """dict: dimensions, the obstacle and how the demonstrations fare."""
        out = super().describe()
        free = ~self.step_collisions(self.demos[:, :, 0]).any(-1)
        out.update({"n_steps": self.n_steps, "n_basis": self.n_basis, "n_demos": self.n_demos,
                    "demo_seed": self.demo_seed, "obstacle": None if self.obstacle is None else list(self.obstacle),
                    "demo_collision_free": float(free.mean()), "init_scale": self.init_scale})
        return out

