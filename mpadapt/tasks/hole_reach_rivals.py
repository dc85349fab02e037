"""What ProMP conditioning and Constrained ProMPs use on the hole-reaching scenes (thesis 4.1).

Both rival methods need the scene in their own terms, and these choices are
ours, made by hand (a rule per scene, written out below), not learned: that
makes conditioning an oracle of its own kind, and the report says so.

Conditioning (:func:`conditioning_spec`):

- obstacle: a joint-space via-point at the phase where ``pi_d``'s mean
  penetrates the block deepest, at the configuration nearest to the mean's
  (Gauss-Newton on the arm's signed distance) that clears the block by
  ``clearance``; and the tip at the hole bottom at the end;
- broken joint: the broken joint's weights equal to zero (an exact equality)
  and the tip at the hole bottom at the end, in one update;
- "the hole bottom" is ``task.demo_clearance`` above it, where the
  demonstrations end (the bottom itself is solid ground).

Constrained ProMPs (:func:`chance_constraints`), per time step:

- a repeller for the block (obstacle scene) and one for the solid ground with
  its hole walls, at every step: the probability that a link comes within
  ``margin`` of it (``margin = 0``: touches it, the task's collision) at most
  ``alpha``;
- a waypoint at the last step: the tip within ``goal_tolerance`` of the hole
  bottom (the task's success radius) with probability at least ``1 - alpha``;
- the broken joint's weights are pinned at zero (not parameters).

The repellers' distance is the arm's signed distance to the obstacle
(:func:`mpadapt.geometry.segment_box_sd`, minimised over the links) shifted by
``offset`` so that it is non-negative: ``u = max(sd + offset, 0)`` with
``offset`` the block's inradius (for the ground, 1 m), and the event is
``u <= offset + margin``.  For a point obstacle (offset 0) ``u`` is the
distance of the paper's repeller.
"""

from __future__ import annotations

import numpy as np

from ..conditioning import ConditioningSpec, TaskViaPoint, ViaPoint, selection_rows
from ..cpromp import ChanceConstraint
from ..geometry import box_sd, ground_boxes, segment_box_sd
from . import planar

__all__ = ["arm_distance", "chance_constraints", "conditioning_spec", "GROUND_OFFSET"]

#: The ground's offset [m]: u = max(sd + 1, 0), so a link up to 1 m deep in the ground still has a slope.
GROUND_OFFSET = 1.0


_LAST = {}


def _kinematics(task, q):
    """Forward kinematics and its Jacobian of ``q``, kept for the last array (the constraints of one evaluation
    share their sigma points)."""
    if _LAST.get("task") is task and _LAST.get("q") is q:
        return _LAST["value"]
    value = planar.forward_kinematics(q, task.link_lengths), planar.forward_kinematics_jacobian(q, task.link_lengths)
    _LAST.update(task=task, q=q, value=value)
    return value


def _chain(g, jac):
    """``g^T J``: a point gradient (..., 2) through its Jacobian (..., 2, n) to the joints (..., n)."""
    return g[..., 0, None] * jac[..., 0, :] + g[..., 1, None] * jac[..., 1, :]


def arm_distance(task, q, boxes, mounted=False):
    """The arm's signed distance to a union of boxes (minimum over links and boxes), and its gradient in q.

    Parameters
    ----------
    task : HoleReach
    q : array, shape (..., 5)
    boxes : sequence of boxes ``(x_min, y_min, x_max, y_max)``
    mounted : bool
        The boxes are the ground the arm stands on: the base (0, 0) lies on them and is free (the task's collision
        check treats the ground surface as free), so the first link counts by its far end only.

    Returns
    -------
    sd : array, shape (...)
    grad : array, shape (..., 5)
    """
    q = np.asarray(q, dtype=float)
    pts, jac = _kinematics(task, q)  # (..., 6, 2), (..., 6, 2, 5)
    best = np.full(q.shape[:-1], np.inf)
    grad = np.zeros(q.shape)
    first = 1 if mounted else 0
    for box in boxes:
        sd, g0, g1 = segment_box_sd(pts[..., first:-1, :], pts[..., first + 1:, :], box)  # (..., links) at once
        if mounted:  # the first link by its far end (point 1) alone
            s1, h1 = box_sd(pts[..., 1, :], box)
            sd = np.concatenate([s1[..., None], sd], axis=-1)
            g0 = np.concatenate([np.zeros_like(h1)[..., None, :], g0], axis=-2)
            g1 = np.concatenate([h1[..., None, :], g1], axis=-2)
        val = sd.min(axis=-1)
        better = val < best
        if not better.any():
            continue
        nearest = (sd == val[..., None])  # the nearest link (one-hot; a tie takes the first)
        nearest &= np.cumsum(nearest, axis=-1) == 1
        # link k runs from point k to point k + 1: its gradient through both ends' Jacobians, for every link, and
        # the nearest one's kept
        per_link = _chain(g0, jac[..., :-1, :, :]) + _chain(g1, jac[..., 1:, :, :])  # (..., links, 5)
        g = np.sum(per_link * nearest[..., None], axis=-2)
        best = np.where(better, val, best)
        grad = np.where(better[..., None], g, grad)
    return best, grad


def _offset_distance(task, boxes, offset, mounted=False):
    """``quantity(q) -> (u, du/dq)`` with ``u = max(sd + offset, 0)``."""
    def quantity(q):
        sd, g = arm_distance(task, q, boxes, mounted)
        u = sd + offset
        inside = u <= 0.0
        return np.where(inside, 0.0, u), np.where(inside[..., None], 0.0, g)
    return quantity


def _touches(task, box):
    """``event(q)``: a link touches ``box`` (the task's exact separating-axis test), for a repeller with margin 0.

    Links that cannot reach the box from the base (``sum_{j<=k} l_j`` below its distance) are not tested."""
    gap = float(np.hypot(max(box[0], 0.0, -box[2]), max(box[1], 0.0, -box[3])))
    first = int(np.searchsorted(np.cumsum(task.link_lengths), gap))  # the first link that can reach it

    def event(q):
        pts = planar.forward_kinematics(np.asarray(q, dtype=float), task.link_lengths)[..., first:, :]
        return planar.segment_hits_box(pts[..., :-1, 0], pts[..., :-1, 1], pts[..., 1:, 0], pts[..., 1:, 1],
                                       box).any(-1)
    return event


def _touches_ground(task):
    """``event(q)``: a link touches the solid ground or the hole walls: the task's own per-step check (its float32
    hot path, :func:`mpadapt.tasks.planar.step_collisions`), for q of shape (n, n_steps, 5)."""
    def event(q):
        q = np.asarray(q, dtype=float)
        phi = np.cumsum(q, axis=-1).transpose(0, 2, 1).astype(np.float32)  # absolute link angles (n, 5, steps)
        return planar.step_collisions(phi, task.link_lengths, task.hole_x, task.hole_width, task.hole_depth, None)
    return event


def _tip_distance(task, centre):
    centre = np.asarray(centre, dtype=float)

    def quantity(q):
        q = np.asarray(q, dtype=float)
        pts, jacs = _kinematics(task, q)
        tip, jac = pts[..., -1, :], jacs[..., -1, :, :]  # (..., 2), (..., 2, 5)
        d = tip - centre
        u = np.sqrt(np.sum(d * d, axis=-1))
        unit = d / np.where(u > 0, u, 1.0)[..., None]
        return u, _chain(unit, jac)
    return quantity


def chance_constraints(task, alpha=0.05, margin=0.0):
    """The chance constraints of Constrained ProMPs on this scene (module docstring).

    Parameters
    ----------
    task : HoleReach or HoleReachBrokenJoint
    alpha : float in (0, 1)
    margin : float >= 0
        Repellers: the event is "a link within ``margin`` of the obstacle" (0: touching it).

    Returns
    -------
    list of ChanceConstraint
    """
    steps = np.arange(task.n_steps)
    out = []
    if task.obstacle is not None:
        x0, y0, x1, y1 = task.obstacle
        offset = 0.5 * min(x1 - x0, y1 - y0)  # the inradius: sd >= -offset inside the box
        out.append(ChanceConstraint("block", "repeller", steps, _offset_distance(task, [task.obstacle], offset),
                                    offset + margin, alpha, _touches(task, task.obstacle) if margin == 0 else None))
    ground = ground_boxes(task.hole_x, task.hole_width, task.hole_depth)
    ground_distance = _offset_distance(task, ground, GROUND_OFFSET, mounted=True)
    out.append(ChanceConstraint("ground", "repeller", steps, ground_distance, GROUND_OFFSET + margin, alpha,
                                _touches_ground(task) if margin == 0 else None))
    out.append(ChanceConstraint("goal", "waypoint", [task.n_steps - 1], _tip_distance(task, task.goal),
                                task.goal_tolerance, alpha))
    return out


def tip_kinematics(task):
    """``kinematics(q, via) -> (tip, d tip / dq)`` for task-space via-points of the planar arm."""
    def kinematics(q, via):
        if via.point != "tip":
            raise ValueError(f"via-point point={via.point!r} is unknown here; known: tip")
        return (planar.forward_kinematics(q, task.link_lengths)[-1],
                planar.forward_kinematics_jacobian(q, task.link_lengths)[-1])
    return kinematics


def clearing_configuration(task, q, box, clearance, max_iter=50):
    """The configuration nearest ``q`` (first order, Gauss-Newton) whose arm clears ``box`` by ``clearance``.

    ``q <- q + J^T (clearance - sd(q)) / ||J||^2`` with ``J = d sd / dq`` until ``sd >= clearance``: each step is
    the minimum-norm joint change that the linearised distance asks for.

    Returns
    -------
    q : array, shape (5,)
    """
    q = np.array(q, dtype=float)
    for _ in range(max_iter):
        sd, g = arm_distance(task, q, [box])
        if sd >= clearance:
            break
        q = q + g * (clearance - sd + 1e-3) / max(float(g @ g), 1e-12)
    return q


def conditioning_spec(task, joint_std=1e-3, point_std=1e-3, clearance=0.1, tolerance=5e-3):
    """The via-points of ProMP conditioning on this scene (module docstring).

    Parameters
    ----------
    task : HoleReach or HoleReachBrokenJoint
    joint_std : float, > 0
        Standard deviation [rad] of a joint-space via-point.
    point_std : float, > 0
        Standard deviation [m] of a task-space via-point (per coordinate).
    clearance : float, >= 0
        How far [m] the obstacle via-point's arm clears the block.
    tolerance : float, > 0
        The iterated linearisation stops when the posterior mean's tip is this close [m] to a task-space
        via-point.  A via-point's standard deviation must be well below the prior's there for the posterior to
        pass through it (Bayes compromises: a via-point 10 prior standard deviations away with as much noise
        moves the mean halfway), hence the small defaults.

    Returns
    -------
    ConditioningSpec
    """
    goal = task.goal + np.array([0.0, task.demo_clearance])
    last = TaskViaPoint(1.0, goal, cov=point_std ** 2, tolerance=tolerance)
    joints, notes, equality = [], [], None
    if task.obstacle is not None:
        q = task.joint_trajectories(task.demo_policy.mean)  # (T, 5)
        sd, _ = arm_distance(task, q, [task.obstacle])
        k = int(np.argmin(sd))
        if sd[k] < clearance:
            qc = clearing_configuration(task, q[k], task.obstacle, clearance)
            joints.append(ViaPoint(float(task.basis.t[k]), qc, cov=joint_std ** 2))
            notes.append(f"joints at phase {task.basis.t[k]:.3f} (step {k}, where pi_d's mean is {-sd[k]:.3f} m deep "
                         f"in the block) moved to the nearest configuration clearing it by {clearance:g} m")
    forced = getattr(task, "forced_zero", None)
    if forced is not None and np.any(forced):
        equality = (selection_rows(forced), None)
        notes.append(f"the broken joint's {int(np.sum(forced))} weights equal to zero (exact)")
    notes.append(f"the tip {task.demo_clearance:g} m above the hole bottom at the end (+- {point_std:g} m)")
    return ConditioningSpec(tuple(joints), (last,), tip_kinematics(task), equality, "; ".join(notes))
