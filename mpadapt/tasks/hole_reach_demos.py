"""Synthetic demonstrations of the hole-reaching task (thesis 4.1), and pi_d learned from them.

The thesis says "the robot always starts from a roughly upright position and
reaches the bottom of the hole".  The demonstrations are synthesised from
keyframes: upright plus noise; a swing pose part-way there (distal and proximal
joints progress at different, per-demo rates); a pre-insertion pose with the
tip above the hole; three insertion poses down the hole (the last link
vertical, the second-last tilted by a small angle, a three-link elbow-up IK
with a chosen first-link angle).  The keyframes are joined by shape-preserving
cubic (PCHIP) interpolation in joint space on a minimum-jerk time warp (zero
velocity at start and end, bell-shaped speed).  Every demo is then projected
onto the span of the primitive (:func:`mpadapt.primitives.project_onto_basis`:
weighted least squares that keeps start and end exact and weighs the insertion
phase :data:`INSERTION_WEIGHT` = 10x), so that ``pi_d`` reproduces start and
goal: a plain ridge fit with 10 basis functions misses the end pose by ~0.03 rad
and puts half of the ``pi_d`` samples through the bottom of the hole.

The task itself is :class:`mpadapt.tasks.hole_reach.HoleReach`.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.interpolate import PchipInterpolator

from ..primitives import RBFBasis, learn_demo_policy, min_jerk, project_onto_basis

__all__ = [
    "N_LINKS",
    "UPRIGHT",
    "DEMO_VARIATION",
    "INSERTION_WEIGHT",
    "insertion_pose",
    "keyframe_trajectory",
    "demo_trajectory",
    "sample_demo_params",
    "synthesize_demos",
    "cached_demos",
]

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
    return PchipInterpolator(np.asarray(knots, float), configs, axis=0)(min_jerk(t))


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
    t_pre = float(t[np.searchsorted(min_jerk(t), s_pre)]) if n_steps > 1 else 0.0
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
    w = project_onto_basis(basis, raw, np.asarray(t_pre) - 0.05, INSERTION_WEIGHT)
    return basis.trajectories(w, N_LINKS), raw


@lru_cache(maxsize=32)
def cached_demos(n_demos, n_basis, n_steps, demo_seed, link_lengths, hole_x, hole_depth, clearance, ridge, cov_reg,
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
