"""The hole-reaching task of thesis section 4.1: a planar 5-link arm reaches into a hole.

Scene (fixed by the issue, see :mod:`mpadapt.tasks.planar` for the geometry):
five links of 1 m, the base at (0, 0) on the ground ``y = 0``, a hole centred
at ``hole_x = 2`` m, 1 m deep and 0.3-0.6 m wide, and optionally an axis-aligned
1 x 1 m obstacle.  The arm is driven in joint space by a radial-basis
primitive (eq. 2.1) with ``n_basis`` functions per joint, so ``dim_w = 5 n_basis``.

Reward (maximised, per sample)::

    R(w) = - collision_penalty * [any step collides]
           - collision_step_cost * (fraction of the n_steps steps that collide)
           - acc_weight * acc_cost(w)
           - goal_weight * ||tip(T) - (hole_x, -hole_depth)||^2

with ``acc_cost = 1/T sum_t sum_j qdd_j(t)^2`` the mean squared joint
acceleration in rad^2/s^4 over the movement (the basis has a duration of 1 s),
computed exactly from the analytic second derivative of the basis as the
quadratic form ``sum_j w_j^T (Phi''^T Phi'' / T) w_j``.  The constant collision
penalty separates colliding from collision-free rollouts; the per-step term
grades how badly a rollout collides, so the optimizer has a slope to follow.
Defaults: 1, 4, 1e-4 (``acc_cost`` of pi_d is about 1e3, so about 0.1 of
reward), and ``goal_weight = 0`` for the obstacle study (thesis 4.1.1: start and
goal are kept by the combination with the demonstrations), 50 for the broken
joint (4.1.2: the arm must still get into the hole).

Demonstrations (thesis: "the robot always starts from a roughly upright
position and reaches the bottom of the hole") are synthesised from keyframes:
upright plus noise; a swing pose part-way there (distal and proximal joints
progress at different, per-demo rates); a pre-insertion pose with the tip above
the hole; three insertion poses down the hole (the last link vertical, the
second-last tilted by a small angle, a three-link elbow-up IK with a chosen
first-link angle).  The keyframes are joined by shape-preserving cubic (PCHIP)
interpolation in joint space on a minimum-jerk time warp (zero velocity at
start and end, bell-shaped speed).  Every demo is then projected onto the span
of the primitive (weighted least squares that keeps start and end exact and
weighs the insertion phase 10x), so that ``pi_d`` reproduces start and goal: a
plain ridge fit with 10 basis functions misses the end pose by ~0.03 rad and
puts half of the ``pi_d`` samples through the bottom of the hole.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.interpolate import PchipInterpolator

from ..combination import ACTIVATION_KINDS, ActivationMap, pinned_ends
from ..gaussian import scale_variances
from ..primitives import PRIORS, RBFBasis, learn_demo_policy
from . import planar
from .base import Task, pin_dimensions
from .checks import check_choice, check_float, check_int, check_obstacle, check_vector

__all__ = [
    "HoleReach",
    "HoleReachBrokenJoint",
    "DEFAULT_OBSTACLE",
    "DEMO_VARIATION",
    "insertion_pose",
    "keyframe_trajectory",
    "demo_trajectory",
    "sample_demo_params",
    "project_onto_basis",
    "synthesize_demos",
    "acceleration_gram",
]

#: The obstacle of the obstacle study (x_min, y_min, x_max, y_max), see the class docstring.
DEFAULT_OBSTACLE = (2.5, 3.0, 3.5, 4.0)

N_LINKS = 5
UPRIGHT = np.array([np.pi / 2, 0.0, 0.0, 0.0, 0.0])

#: Ranges (uniform) of the per-demonstration variation; ``start_std`` is a normal std (rad).
DEMO_VARIATION = {
    "start_std": 0.03,  # rad, per joint, around UPRIGHT
    "s_pre": (0.55, 0.62),  # warped phase of the pre-insertion keyframe
    "s_swing": (0.45, 0.55),  # swing keyframe phase as a fraction of s_pre
    "h_pre": (0.12, 0.20),  # m, tip height above the ground at pre-insertion
    "alpha_pre": (25.0, 45.0),  # deg, tilt of link 4 from vertical at pre-insertion
    "alpha_end": (2.0, 6.0),  # deg, tilt of link 4 at the end
    "u_pre": (0.2, 0.8),  # posture: first-link angle within its feasible range
    "u_end": (0.45, 0.55),
    "rho_proximal": (0.30, 0.45),  # progress of joints 1-3 at the swing keyframe
    "rho_distal": (0.45, 0.70),  # progress of joints 4-5 at the swing keyframe
}
_PARAM_NAMES = ("s_pre", "s_swing", "h_pre", "alpha_pre", "alpha_end", "u_pre", "u_end",
                "rho_proximal", "rho_distal")

#: Weight of the insertion phase (after the pre-insertion keyframe) in the projection.
INSERTION_WEIGHT = 10.0


# ======================================================================= demos
def insertion_pose(tip_x, tip_y, alpha, u, link_lengths):
    """Joint angles with the tip at a point, last link vertical, link 4 tilted.

    Link 5 points straight down (``p4 = tip + (0, l5)``), link 4 is tilted by
    ``alpha`` from the downward vertical towards the base
    (``p3 = p4 + l4 (-sin alpha, cos alpha)``), and links 1-3 reach ``p3``:
    the first-link angle is ``theta1 = atan2(p3) + u * Delta`` where ``Delta``
    is the largest offset for which links 2-3 can still reach ``p3``, then a
    two-link elbow-up IK for links 2-3 (``alpha = 0`` gives the "last two
    links vertical" pose with ``p3 = tip + (0, l4 + l5)``).

    Parameters
    ----------
    tip_x, tip_y, alpha, u : float or array, broadcastable to shape (...)
        ``alpha`` in rad, ``u`` in [-1, 1].
    link_lengths : array, shape (5,)

    Returns
    -------
    q : array, shape (..., 5)
        Relative joint angles in (-pi, pi].

    Raises
    ------
    ValueError
        If ``p3`` is out of reach of links 1-3.
    """
    l1, l2, l3, l4, l5 = (float(v) for v in link_lengths)
    tip_x, tip_y, alpha, u = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (tip_x, tip_y, alpha, u)))
    p3x = tip_x - l4 * np.sin(alpha)
    p3y = tip_y + l5 + l4 * np.cos(alpha)
    r3 = np.hypot(p3x, p3y)
    cos_max = (r3 ** 2 + l1 ** 2 - (l2 + l3) ** 2) / (2.0 * l1 * r3)  # law of cosines, links 2-3 stretched
    if np.any(cos_max > 1.0) or np.any(r3 > l1 + l2 + l3):
        raise ValueError(f"insertion pose out of reach: |p3| = {r3.max():.3f} m > l1 + l2 + l3 = {l1 + l2 + l3:.3f} m")
    delta = np.arccos(np.clip(cos_max, -1.0, 1.0))
    th1 = np.arctan2(p3y, p3x) + u * delta
    p1x, p1y = l1 * np.cos(th1), l1 * np.sin(th1)
    dx, dy = p3x - p1x, p3y - p1y
    r = np.hypot(dx, dy)
    c = np.clip((l2 ** 2 + r ** 2 - l3 ** 2) / (2.0 * l2 * r), -1.0, 1.0)
    if np.any(r < abs(l2 - l3)):
        raise ValueError("insertion pose out of reach: p3 too close to joint 1")
    ph2 = np.arctan2(dy, dx) + np.arccos(c)  # elbow up
    p2x, p2y = p1x + l2 * np.cos(ph2), p1y + l2 * np.sin(ph2)
    ph3 = np.arctan2(p3y - p2y, p3x - p2x)
    ph4 = alpha - np.pi / 2
    ph5 = np.full_like(th1, -np.pi / 2)
    phi = np.stack((th1, ph2, ph3, ph4, ph5), axis=-1)
    q = np.diff(phi, axis=-1, prepend=0.0)  # relative angles q_k = phi_k - phi_{k-1}
    return (q + np.pi) % (2.0 * np.pi) - np.pi


def _min_jerk(t):
    """The minimum-jerk time warp ``10 t^3 - 15 t^4 + 6 t^5`` (zero velocity and acceleration at 0 and 1)."""
    return t ** 3 * (10.0 - 15.0 * t + 6.0 * t * t)


def keyframe_trajectory(knots, configs, n_steps):
    """Shape-preserving interpolation of joint keyframes on a minimum-jerk time warp.

    Parameters
    ----------
    knots : array, shape (n_keys,)
        Increasing warped phases from 0 to 1.
    configs : array, shape (n_keys, n_dofs)
    n_steps : int

    Returns
    -------
    q : array, shape (n_steps, n_dofs)
        Starts and ends at rest; no overshoot between keyframes (PCHIP).
    """
    configs = np.unwrap(np.asarray(configs, dtype=float), axis=0)
    t = np.linspace(0.0, 1.0, int(n_steps))
    return PchipInterpolator(np.asarray(knots, float), configs, axis=0)(_min_jerk(t))


def demo_trajectory(q_start, params, n_steps, link_lengths, hole_x, hole_depth, clearance):
    """One synthetic demonstration from its variation parameters.

    Parameters
    ----------
    q_start : array, shape (5,)
    params : mapping
        Keys of :data:`DEMO_VARIATION` except ``start_std`` (angles in degrees).
    n_steps : int
    link_lengths : array, shape (5,)
    hole_x, hole_depth : float
    clearance : float
        Final tip height above the hole bottom (m).

    Returns
    -------
    q : array, shape (n_steps, 5)
    t_pre : float
        Phase (unwarped, in [0, 1]) of the pre-insertion keyframe.
    """
    p = params
    y_end = -hole_depth + clearance
    ys = np.linspace(p["h_pre"], y_end, 4)  # tip straight down the hole centre line
    alphas = np.deg2rad(np.linspace(p["alpha_pre"], p["alpha_end"], 4))
    us = np.linspace(p["u_pre"], p["u_end"], 4)
    q_ins = insertion_pose(hole_x, ys, alphas, us, link_lengths)  # (4, 5)
    q_start = np.asarray(q_start, float)
    prog = np.array([p["rho_proximal"]] * 3 + [p["rho_distal"]] * 2)
    q_swing = q_start + (q_ins[0] - q_start) * prog
    s_pre = p["s_pre"]
    knots = np.r_[0.0, s_pre * p["s_swing"], s_pre, s_pre + (1.0 - s_pre) * np.array([1.0 / 3.0, 2.0 / 3.0]), 1.0]
    q = keyframe_trajectory(knots, np.vstack((q_start, q_swing, q_ins)), n_steps)
    t = np.linspace(0.0, 1.0, int(n_steps))
    t_pre = float(t[np.searchsorted(_min_jerk(t), s_pre)]) if n_steps > 1 else 0.0
    return q, t_pre


def sample_demo_params(n_demos, rng, variation=None):
    """Draw the variation of ``n_demos`` demonstrations.

    Parameters
    ----------
    n_demos : int
    rng : numpy.random.Generator
    variation : mapping, optional
        Ranges as in :data:`DEMO_VARIATION` (the default).

    Returns
    -------
    q_start : array, shape (n_demos, 5)
    params : list of dict
    """
    v = DEMO_VARIATION if variation is None else variation
    q_start = UPRIGHT + rng.normal(0.0, v["start_std"], size=(n_demos, N_LINKS))
    draws = {k: rng.uniform(*v[k], size=n_demos) for k in _PARAM_NAMES}
    return q_start, [{k: float(draws[k][i]) for k in _PARAM_NAMES} for i in range(n_demos)]


def project_onto_basis(basis, demos, t_heavy, heavy_weight=None):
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
    heavy_weight : float, optional
        Default :data:`INSERTION_WEIGHT`.

    Returns
    -------
    w : array, shape (n_demos, n_dofs * n_basis)
        Joint-major weights; ``basis.trajectories(w, n_dofs)`` is the projected demo.
    """
    heavy_weight = INSERTION_WEIGHT if heavy_weight is None else float(heavy_weight)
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


def synthesize_demos(n_demos, basis, rng, link_lengths, hole_x, hole_depth, clearance, variation=None):
    """Synthetic, human-looking demonstrations (see the module docstring).

    Parameters
    ----------
    n_demos : int
    basis : RBFBasis
    rng : numpy.random.Generator
    link_lengths : array, shape (5,)
    hole_x, hole_depth, clearance : float
    variation : mapping, optional
        See :func:`sample_demo_params`.

    Returns
    -------
    demos : array, shape (n_demos, n_steps, 5)
        Projected onto the primitive (what ``pi_d`` is learned from).
    raw : array, shape (n_demos, n_steps, 5)
        The keyframe motions before the projection.
    """
    q_start, params = sample_demo_params(n_demos, rng, variation)
    raw, t_pre = [], []
    for i in range(n_demos):  # a handful of demonstrations at construction, not samples
        q, tp = demo_trajectory(q_start[i], params[i], basis.n_steps, link_lengths, hole_x, hole_depth, clearance)
        raw.append(q)
        t_pre.append(tp)
    raw = np.stack(raw)
    w = project_onto_basis(basis, raw, np.asarray(t_pre) - 0.05)
    return basis.trajectories(w, N_LINKS), raw


def acceleration_gram(basis):
    """``G = Phi''^T Phi'' / n_steps``, so that ``acc_cost = sum_j w_j^T G w_j``.

    Parameters
    ----------
    basis : RBFBasis

    Returns
    -------
    G : array, shape (n_basis, n_basis)
    """
    return basis.ddphi.T @ basis.ddphi / basis.n_steps


@lru_cache(maxsize=32)
def _demos_cached(n_demos, n_basis, n_steps, demo_seed, link_lengths, hole_x, hole_depth, clearance, ridge, cov_reg,
                  prior, prior_strength):
    """Demonstrations, pi_d (the KL target) and the replay Gaussian, cached by their (hashable) arguments."""
    basis = RBFBasis(n_basis, n_steps)
    rng = np.random.default_rng(demo_seed)
    demos, raw = synthesize_demos(n_demos, basis, rng, np.asarray(link_lengths), hole_x, hole_depth, clearance)
    target = learn_demo_policy(basis, demos, ridge=ridge, prior=prior, prior_strength=prior_strength, cov_reg=cov_reg)
    replay = learn_demo_policy(basis, demos, ridge=ridge, prior="ridge", cov_reg=cov_reg)
    demos.flags.writeable = False
    raw.flags.writeable = False
    return basis, demos, raw, target, replay


# ======================================================================= tasks
class HoleReach(Task):
    """Planar 5-link arm reaching the bottom of a hole past an obstacle (thesis 4.1, 4.1.1).

    The defaults are the obstacle study: a 0.6 m hole and the 1 x 1 m box
    :data:`DEFAULT_OBSTACLE` = (2.5, 3.0, 3.5, 4.0), up and to the right of
    the base.  The demonstrations swing the nearly stretched arm over to the
    right and down, and their distal links sweep through the box (every
    demonstration hits it; with the default demo seed no sample of 500 from
    the replayed ``pi_d`` is collision free), while the start (upright) and the end (in the
    hole) are clear of it.  Folding the distal joints before lowering the arm
    keeps the tip left of the box, with the same start and goal (see
    ``tests/tasks/test_hole_reach.py``); about 1 % of the samples of the
    initial policy (``init_scale = 4``) already do that, so the optimizer has
    something to follow besides the graded collision cost.

    Parameters
    ----------
    n_steps : int, >= 10
    n_basis : int, >= 4
        Basis functions per joint; ``dim_w = 5 n_basis``.
    n_demos : int, >= 3
    demo_seed : int
        Seed of the demonstrations (their variation); pi_d is a function of it.
    link_lengths : sequence of 5 floats, > 0
    hole_x : float
    hole_width : float in [0.3, 0.6]
    hole_depth : float in [0.5, 1.5]
    obstacle : sequence of 4 floats or None
        ``[x_min, y_min, x_max, y_max]``, closed box.
    demo_clearance : float in [0, 0.05]
        The demonstrations stop this far above the bottom of the hole (m).
    ridge, cov_reg : float
        Regularisers of :func:`mpadapt.primitives.learn_demo_policy`: the
        ridge of the per-demo fit and the numerical ``cov_reg * I`` added to
        the weight covariance.
    prior : {"shrinkage", "floor", "ridge"}
    prior_strength : "auto" or float
        The demonstration prior of ``pi_d``, the target of ``KL(pi || pi_d)``
        (:func:`mpadapt.primitives.demo_covariance`).  10 demonstrations span
        only 9 of the 50 weight dimensions; the default shrinks the sample
        covariance towards its diagonal with the estimated intensity (about
        0.45 here), so the other 41 directions get the demonstrated per-weight
        variances instead of ``cov_reg``.
    goal_tolerance : float, > 0
        A sample succeeds when it is collision free and its tip ends within
        this distance (m) of the hole bottom (default 0.05).
    collision_penalty, collision_step_cost, acc_weight, goal_weight : float, >= 0
        Reward coefficients (module docstring).
    init_scale : float, >= 1
        Variance factor of the middle basis functions in the initial policy
        (:meth:`init_policy_w`, which widens the shrinkage prior ``pi_d``).
        Default 4 (standard deviations doubled): about 4 % of its samples
        pass the default obstacle (0 % of the replayed pi_d's).
    init_scale_basis : sequence of int, optional
        Basis indices that are scaled; default the middle ones,
        ``2 .. n_basis - 3`` (2..7 for 10).
    use_activation : bool
        Learn activations (eq. 2.10); False gives ``activation = None``.
    activation_kind, binarize, pin_ends, activation_init_mean, activation_init_std
        Passed to :class:`mpadapt.combination.ActivationMap` (with the basis
        centres, in phase units, as ``centers``); the thesis uses one
        activation per basis index shared by all joints (10 parameters),
        binarised, with the first and last one pinned to the demonstration
        (``pin_ends``: true/"both", "start", "end" or false; pinned ends are
        exact, see :class:`mpadapt.combination.EndStatePin`).
    name : str, optional
        Accepted so that a config's ``name`` key can be passed through; must
        be the registry name if given.

    Attributes
    ----------
    demos : array, shape (n_demos, n_steps, 5)
        The demonstrations pi_d is learned from (read-only).
    basis : RBFBasis
    demo_policy : Gaussian
        ``pi_d``, dimension ``dim_w``: the KL target, with the prior
        ``prior`` (shrinkage by default).
    demo_replay : Gaussian
        The demonstrations' own Gaussian (sample covariance + ``cov_reg``):
        what replaying them samples, and the pi_d side of the combination.
    goal : array, shape (2,)
        The bottom of the hole.
    """

    name = "hole_reach"
    has_collisions = True
    n_dofs = N_LINKS

    def __init__(self, n_steps=200, n_basis=10, n_demos=10, demo_seed=0, link_lengths=(1.0, 1.0, 1.0, 1.0, 1.0),
                 hole_x=2.0, hole_width=0.6, hole_depth=1.0, obstacle=DEFAULT_OBSTACLE, demo_clearance=0.03,
                 ridge=1e-6, cov_reg=1e-6, prior="shrinkage", prior_strength="auto", goal_tolerance=0.05,
                 collision_penalty=1.0, collision_step_cost=4.0, acc_weight=1e-4,
                 goal_weight=0.0, init_scale=4.0, init_scale_basis=None, use_activation=True,
                 activation_kind="per_basis", binarize=True, pin_ends=True, activation_init_mean=0.5,
                 activation_init_std=0.25, name=None):
        if name is not None and name != type(self).name:
            raise ValueError(f"task.name={name!r} does not match this task ({type(self).name!r})")
        self.n_steps = check_int("n_steps", n_steps, 10)
        self.n_basis = check_int("n_basis", n_basis, 4)
        self.n_demos = check_int("n_demos", n_demos, 3)
        self.demo_seed = check_int("demo_seed", demo_seed, 0)
        self.link_lengths = check_vector("link_lengths", link_lengths, N_LINKS, positive=True)
        lengths = tuple(float(v) for v in self.link_lengths)
        self.hole_x = check_float("hole_x", hole_x)
        self.hole_width = check_float("hole_width", hole_width, 0.3, 0.6)
        self.hole_depth = check_float("hole_depth", hole_depth, 0.5, 1.5)
        self.obstacle = check_obstacle(obstacle)
        self.demo_clearance = check_float("demo_clearance", demo_clearance, 0.0, 0.05)
        self.ridge = check_float("ridge", ridge, 0.0)
        self.cov_reg = check_float("cov_reg", cov_reg, 0.0, lo_open=True)
        self.goal_tolerance = check_float("goal_tolerance", goal_tolerance, 0.0, lo_open=True)
        check_choice("prior", prior, PRIORS)
        if not (isinstance(prior_strength, str) and prior_strength == "auto"):
            prior_strength = check_float("prior_strength", prior_strength, 0.0)
        self.collision_penalty = check_float("collision_penalty", collision_penalty, 0.0)
        self.collision_step_cost = check_float("collision_step_cost", collision_step_cost, 0.0)
        self.acc_weight = check_float("acc_weight", acc_weight, 0.0)
        self.goal_weight = check_float("goal_weight", goal_weight, 0.0)
        self.init_scale = check_float("init_scale", init_scale, 1.0)
        if init_scale_basis is None:
            init_scale_basis = tuple(range(2, self.n_basis - 2))
        try:
            idx = tuple(int(i) for i in init_scale_basis)
        except (TypeError, ValueError):
            raise ValueError(f"task.init_scale_basis={init_scale_basis!r} must be a list of basis indices") from None
        if any(i < 0 or i >= self.n_basis for i in idx):
            raise ValueError(f"task.init_scale_basis={init_scale_basis!r} must hold indices in [0, {self.n_basis - 1}]")
        self.init_scale_basis = idx
        try:
            pinned_ends(pin_ends)
        except ValueError as err:
            raise ValueError(f"task.{err}") from None
        check_choice("activation_kind", activation_kind, ACTIVATION_KINDS)
        std = np.asarray(activation_init_std, dtype=float) if np.ndim(activation_init_std) else None
        if std is None:
            check_float("activation_init_std", activation_init_std, 0.0, lo_open=True)
        elif not np.all(np.isfinite(std) & (std > 0)):
            raise ValueError(f"task.activation_init_std={activation_init_std!r} must be > 0")

        try:
            self.basis, demos, raw, self.demo_policy, self.demo_replay = _demos_cached(
                self.n_demos, self.n_basis, self.n_steps, self.demo_seed, lengths, self.hole_x, self.hole_depth,
                self.demo_clearance, self.ridge, self.cov_reg, prior, prior_strength)
        except ValueError as err:
            raise ValueError(f"task: demonstrations cannot be built for link_lengths={list(lengths)}, "
                             f"hole_x={self.hole_x}, hole_depth={self.hole_depth}: {err}") from None
        self.demos, self.raw_demos = demos, raw
        self.dim_w = self.basis.n_params(N_LINKS)
        self.goal = np.array([self.hole_x, -self.hole_depth])
        self._gram = acceleration_gram(self.basis)
        self._phi32 = np.ascontiguousarray(self.basis.phi.T, dtype=np.float32)  # (S, T)
        self._lengths32 = self.link_lengths.astype(np.float32)
        self.start_mean = self.basis.phi[0] @ self.demo_policy.mean.reshape(N_LINKS, self.n_basis).T  # (5,)
        self.forced_zero = None
        if use_activation:
            self.activation = ActivationMap(activation_kind, N_LINKS, self.n_basis, centers=self.basis.centers,
                                            binarize=bool(binarize), pin_ends=pin_ends,
                                            init_mean=activation_init_mean, init_std=activation_init_std)
        else:
            self.activation = None

    # ------------------------------------------------------------ geometry
    def forward_kinematics(self, q):
        """Base, joint and tip positions.

        Parameters
        ----------
        q : array, shape (..., 5)

        Returns
        -------
        points : array, shape (..., 6, 2)
        """
        return planar.forward_kinematics(q, self.link_lengths)

    def joint_trajectories(self, w, derivative=0):
        """Joint trajectories of weights.

        Parameters
        ----------
        w : array, shape (n, dim_w) or (dim_w,)
        derivative : {0, 1, 2}

        Returns
        -------
        q : array, shape (n, n_steps, 5) (or (n_steps, 5) for one w)
        """
        w = np.asarray(w, dtype=float)
        return self.basis.trajectories(self._physical(w), N_LINKS, derivative)

    def step_collisions(self, q):
        """Per-step collisions of joint trajectories (exact, float64).

        Parameters
        ----------
        q : array, shape (..., n_steps, 5)

        Returns
        -------
        hit : array of bool, shape (..., n_steps)
        """
        pts = self.forward_kinematics(np.asarray(q, dtype=float))
        return planar.segment_collisions(pts, self.hole_x, self.hole_width, self.hole_depth, self.obstacle).any(-1)

    # ---------------------------------------------------------- evaluation
    def _physical(self, w):
        """Weights as the arm executes them (a broken joint's weights do nothing)."""
        if self.forced_zero is None:
            return w
        w = np.array(w, dtype=float, copy=True)
        w[..., self.forced_zero] = 0.0
        return w

    def evaluate_weights(self, w):
        """Score plain weights.

        Parameters
        ----------
        w : array, shape (n, dim_w)

        Returns
        -------
        dict of arrays, shape (n,)
            ``reward``; ``collision`` (bool, any step collides);
            ``collision_fraction`` (fraction of steps that collide);
            ``acc_cost`` (mean squared joint acceleration, rad^2/s^4);
            ``goal_distance`` (m, tip at the last step to the hole bottom);
            ``start_deviation`` (rad, max abs joint deviation at t = 0 from
            the demonstrations' mean start); ``success`` (bool, collision
            free and ``goal_distance <= goal_tolerance``).
        """
        w = self._physical(np.atleast_2d(np.asarray(w, dtype=float)))
        if w.shape[1] != self.dim_w:
            raise ValueError(f"{self.name}: w must have {self.dim_w} columns, got {w.shape[1]}")
        n = w.shape[0]
        wj = w.reshape(n, N_LINKS, self.n_basis)
        cum = np.cumsum(wj, axis=1)  # absolute link angles are linear in the weights: phi_k = Phi sum_{j<=k} w_j
        # float32 hot path: (n * 5, S) @ (S, T) -> (n, 5, T), time contiguous
        phi_t = (cum.astype(np.float32).reshape(n * N_LINKS, self.n_basis) @ self._phi32).reshape(n, N_LINKS, -1)
        hits = planar.step_collisions(phi_t, self._lengths32, self.hole_x, self.hole_width, self.hole_depth,
                                      self.obstacle)
        frac = hits.mean(axis=1)
        collision = hits.any(axis=1)
        acc = np.sum((wj @ self._gram) * wj, axis=(1, 2))  # 1/T sum_t ||qdd_t||^2 = sum_j w_j^T G w_j, exact
        end = cum @ self.basis.phi[-1]  # (n, 5) absolute angles at the last step, float64
        tip = np.stack((np.cos(end) @ self.link_lengths, np.sin(end) @ self.link_lengths), axis=1)
        goal_dist = np.hypot(tip[:, 0] - self.goal[0], tip[:, 1] - self.goal[1])
        q0 = wj @ self.basis.phi[0]  # (n, 5) joint angles at t = 0
        start_dev = np.abs(q0 - self.start_mean).max(axis=1)
        reward = -(self.collision_penalty * collision + self.collision_step_cost * frac
                   + self.acc_weight * acc + self.goal_weight * goal_dist ** 2)
        return {"reward": reward, "collision": collision, "collision_fraction": frac, "acc_cost": acc,
                "goal_distance": goal_dist, "start_deviation": start_dev,
                "success": ~collision & (goal_dist <= self.goal_tolerance)}

    # ------------------------------------------------------------ policies
    def variance_factors(self):
        """array, shape (dim_w,): ``init_scale`` on the scaled basis indices of every joint, 1 elsewhere."""
        f = np.ones((N_LINKS, self.n_basis))
        f[:, list(self.init_scale_basis)] = self.init_scale
        return f.reshape(-1)

    def init_policy_w(self):
        """Initial ``pi(w)``: pi_d with the middle variances scaled by ``init_scale`` (thesis 4.1.1).

        Only the variances (with their rows and columns, ``D Sigma D``) of the
        middle basis functions grow, so start and end stay as demonstrated and
        the correlations between joints are kept.
        """
        return scale_variances(self.demo_policy, self.variance_factors())

    def describe(self):
        """dict: dimensions, scene and how the demonstrations fare (cheap)."""
        free = ~self.step_collisions(self.demos).any(-1)
        tip = self.forward_kinematics(self.demos[:, -1])[:, -1]
        out = super().describe()
        out.update({
            "n_steps": self.n_steps, "n_basis": self.n_basis, "n_demos": self.n_demos, "demo_seed": self.demo_seed,
            "hole": [self.hole_x, self.hole_width, self.hole_depth],
            "obstacle": None if self.obstacle is None else list(self.obstacle),
            "demo_collision_free": float(free.mean()),
            "demo_goal_distance_max": float(np.max(np.hypot(*(tip - self.goal).T))),
            "init_scale": self.init_scale,
        })
        return out


class HoleReachBrokenJoint(HoleReach):
    """The broken-joint scenario (thesis 4.1.2): joint ``broken_joint`` is stuck at 0.

    ``pi_d`` (the target) is still the prior learned with all joints working;
    the initial policy is pi_d with the scaled covariance and the broken
    joint's weights pinned at zero (:func:`mpadapt.tasks.base.pin_dimensions`).
    Those weights are zero in every sample and the combination keeps them at
    zero (``forced_zero``); :meth:`evaluate_weights` also ignores them, since
    the joint cannot move whatever the weights say.  No obstacle; the goal
    term is on (the arm must still reach the bottom of the hole).

    Parameters
    ----------
    broken_joint : int in [0, 4]
        Default 4, the last joint.
    **kwargs
        As :class:`HoleReach`; defaults differ: ``obstacle=None``,
        ``goal_weight=50``, ``binarize=False`` and ``pin_ends="start"``: the
        start stays the demonstrated one (thesis 4.1.2, Figure 4.3), the end
        cannot, since the demonstrated end pose needs the broken joint.
    """

    name = "hole_reach_broken_joint"

    def __init__(self, broken_joint=4, obstacle=None, goal_weight=50.0, binarize=False, pin_ends="start", **kwargs):
        super().__init__(obstacle=obstacle, goal_weight=goal_weight, binarize=binarize, pin_ends=pin_ends, **kwargs)
        self.broken_joint = check_int("broken_joint", broken_joint, 0, N_LINKS - 1)
        mask = np.zeros((N_LINKS, self.n_basis), dtype=bool)
        mask[self.broken_joint] = True
        self.forced_zero = mask.reshape(-1)

    def init_policy_w(self):
        """pi_d with the scaled covariance and the broken joint pinned at zero."""
        return pin_dimensions(super().init_policy_w(), self.forced_zero)

    def describe(self):
        """dict: as :meth:`HoleReach.describe`, plus how the demonstrations fare with the joint stuck."""
        out = super().describe()
        q = np.array(self.demos)
        q[..., self.broken_joint] = 0.0
        tip = self.forward_kinematics(q[:, -1])[:, -1]
        out.update({
            "broken_joint": self.broken_joint,
            "demo_collision_free_broken": float(np.mean(~self.step_collisions(q).any(-1))),
            "demo_goal_distance_broken_max": float(np.max(np.hypot(*(tip - self.goal).T))),
        })
        return out
