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
position and reaches the bottom of the hole") are synthesised from keyframes
and projected onto the primitive, see :mod:`mpadapt.tasks.hole_reach_demos`
(whose names are re-exported here).
"""

from __future__ import annotations

import functools

import numpy as np

from ..combination import ACTIVATION_KINDS, ActivationMap
from ..gaussian import scale_variances
from ..primitives import PRIORS, acceleration_gram, project_onto_basis
from . import planar
from .base import Task, pin_dimensions
from .checks import (
    check_choice,
    check_float,
    check_int,
    check_name,
    check_obstacle,
    check_pin_ends,
    check_prior,
    check_vector,
)
from .hole_reach_demos import (
    DEMO_VARIATION,
    INSERTION_WEIGHT,
    N_LINKS,
    UPRIGHT,
    cached_demos,
    demo_trajectory,
    insertion_pose,
    keyframe_trajectory,
    sample_demo_params,
    synthesize_demos,
)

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
    "INSERTION_WEIGHT",
    "UPRIGHT",
    "N_LINKS",
]

#: The obstacle of the obstacle study (x_min, y_min, x_max, y_max), see the class docstring.
DEFAULT_OBSTACLE = (2.5, 3.0, 3.5, 4.0)


def _row_counts(hits):
    """``hits.sum(axis=1)`` of a C-contiguous bool array (n, T), exact: by popcount of 8-byte words when T % 8 == 0
    (each bool is one byte, 0 or 1), else by a uint8 sum (both 2-4x faster than summing bools)."""
    if hits.shape[1] % 8 == 0 and hits.flags.c_contiguous:
        return np.bitwise_count(hits.view(np.uint64)).sum(axis=1, dtype=np.int64)
    return hits.view(np.uint8).sum(axis=1, dtype=np.int64)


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
    activation_cost, switch_cost : float, >= 0
        Reward charged per unit of the share of basis functions pi+ takes from pi* and per switch
        between pi* and pi_d along the basis index (:meth:`mpadapt.tasks.Task._charge_activations`);
        0 (default) charges nothing, as in the thesis.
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
    #: rad, per joint (:meth:`match_points`)
    match_tolerance = 0.01
    #: keys added after runs were stored, at the value that reproduces the task from before them: left out of a
    #: run's identity at that value (:func:`mpadapt.experiment.neutral_defaults`)
    identity_defaults = {"activation_cost": 0.0, "switch_cost": 0.0}
    n_dofs = N_LINKS

    def __init__(self, n_steps=200, n_basis=10, n_demos=10, demo_seed=0, link_lengths=(1.0, 1.0, 1.0, 1.0, 1.0),
                 hole_x=2.0, hole_width=0.6, hole_depth=1.0, obstacle=DEFAULT_OBSTACLE, demo_clearance=0.03,
                 ridge=1e-6, cov_reg=1e-6, prior="shrinkage", prior_strength="auto", goal_tolerance=0.05,
                 collision_penalty=1.0, collision_step_cost=4.0, acc_weight=1e-4,
                 goal_weight=0.0, init_scale=4.0, init_scale_basis=None, use_activation=True,
                 activation_kind="per_basis", binarize=True, pin_ends=True, activation_init_mean=0.5,
                 activation_init_std=0.25, activation_cost=0.0, switch_cost=0.0, name=None):
        check_name(type(self), name)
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
        prior_strength = check_prior(prior, prior_strength, PRIORS)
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
        check_pin_ends(pin_ends)
        self.activation_cost = check_float("activation_cost", activation_cost, 0.0)
        self.switch_cost = check_float("switch_cost", switch_cost, 0.0)
        check_choice("activation_kind", activation_kind, ACTIVATION_KINDS)
        std = np.asarray(activation_init_std, dtype=float) if np.ndim(activation_init_std) else None
        if std is None:
            check_float("activation_init_std", activation_init_std, 0.0, lo_open=True)
        elif not np.all(np.isfinite(std) & (std > 0)):
            raise ValueError(f"task.activation_init_std={activation_init_std!r} must be > 0")

        try:
            self.basis, demos, raw, self.demo_policy, self.demo_replay = cached_demos(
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

    def step_failures(self, w):
        """bool, shape (n, n_steps): where the arm of weights ``w`` (n, dim_w) fails (the failures
        :mod:`mpadapt.localisation` reads): a link touches the ground or the obstacle, and, at the last step,
        the tip ends farther than ``goal_tolerance`` from the hole bottom."""
        q = self.joint_trajectories(self.as_weights(w))
        fail = self.step_collisions(q)
        tip = self.forward_kinematics(q[:, -1])[:, -1]
        fail[:, -1] |= np.hypot(*(tip - self.goal).T) > self.goal_tolerance
        return fail

    def match_points(self, w):
        """The joint angles per step as the arm executes the weights, shape (n, n_steps, 5, 1) [rad] (a broken
        joint does not move): pi+ matches pi_d at a step when every joint is within :attr:`match_tolerance`.

        Joint space, not the 5 mm in task space of table wiping: on this 5 m arm 5 mm at the tip is 1 mrad at
        the base joint, and with 10 basis functions the tails of those inside the region that needs adapting
        move the arm by more than that far outside it (a 0.005 rad change of the weights inside the region of
        the obstacle study moves 39 % of the steps outside it by more than 5 mm).  0.01 rad is what 5 mm at the
        iiwa's sponge is at its shoulder and elbow (levers of 0.5-0.8 m)."""
        return self.joint_trajectories(self.as_weights(w))[..., None]

    # ---------------------------------------------------------- evaluation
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
        w = self._physical(self.as_weights(w))
        n, s = w.shape[0], self.n_basis
        wj = w.reshape(n, N_LINKS, s)
        # absolute link angles are linear in the weights: phi_k = Phi sum_{j<=k} w_j.  The sums over the
        # joints, links first, by the sequential additions of np.cumsum(wj, axis=1) (the same bits)
        cum = np.empty((N_LINKS, n, s))
        cum[0] = wj[:, 0]
        for k in range(1, N_LINKS):
            np.add(cum[k - 1], wj[:, k], out=cum[k])
        # float32 hot path: the rollout (S, T) basis product is fused into the collision chunks
        hits = planar.step_collisions_from_weights(cum.astype(np.float32).transpose(1, 0, 2), self._phi32,
                                                   self._lengths32, self.hole_x, self.hole_width, self.hole_depth,
                                                   self.obstacle)
        count = _row_counts(hits)
        frac = count / hits.shape[1]  # the bits of hits.mean(axis=1)
        collision = count > 0
        rows = w.reshape(n * N_LINKS, s)  # one row per sample and joint
        acc = rows @ self._gram
        acc *= rows
        acc = acc.reshape(n, N_LINKS * s).sum(axis=1)  # 1/T sum_t ||qdd_t||^2 = sum_j w_j^T G w_j, exact
        end = (cum.reshape(N_LINKS * n, s) @ self.basis.phi[-1]).reshape(N_LINKS, n).T  # (n, 5) at the last step
        tip = np.stack((np.cos(end) @ self.link_lengths, np.sin(end) @ self.link_lengths), axis=1)
        goal_dist = np.hypot(tip[:, 0] - self.goal[0], tip[:, 1] - self.goal[1])
        q0 = (rows @ self.basis.phi[0]).reshape(n, N_LINKS)  # joint angles at t = 0
        dev = np.abs(q0 - self.start_mean)
        start_dev = functools.reduce(np.maximum, dev.T)  # max over the joints (10x faster than .max(axis=1))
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

    # ------------------------------------------------- what the rival methods use
    def conditioning_spec(self, joint_std=1e-3, point_std=1e-3, clearance=0.1, tolerance=5e-3):
        """The via-points of ProMP conditioning (``algorithm=conditioning``) on this scene.

        Hand-chosen rules (:mod:`mpadapt.tasks.hole_reach_rivals`): with the obstacle, the joints at the phase
        where pi_d's mean penetrates the block deepest, moved to the nearest configuration clearing it by
        ``clearance``; with a broken joint, its weights equal to zero; always the tip just above the hole
        bottom at the end.

        Returns
        -------
        mpadapt.conditioning.ConditioningSpec
        """
        from .hole_reach_rivals import conditioning_spec

        return conditioning_spec(self, joint_std, point_std, clearance, tolerance)

    def chance_constraints(self, alpha=0.05, margin=0.0):
        """The chance constraints of Constrained ProMPs (``algorithm=cpromp``) on this scene.

        Per step: repellers for the block (if any) and the ground with its hole walls, and at the last step a
        waypoint for the tip within ``goal_tolerance`` of the hole bottom (:mod:`mpadapt.tasks.hole_reach_rivals`).

        Returns
        -------
        list of mpadapt.cpromp.ChanceConstraint
        """
        from .hole_reach_rivals import chance_constraints

        return chance_constraints(self, alpha, margin)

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
