"""What ProMP conditioning and Constrained ProMPs use on table wiping (thesis 4.2).

Hand-chosen rules, as for the hole scenes (:mod:`mpadapt.tasks.hole_reach_rivals`):

Conditioning (:func:`conditioning_spec`): one task-space via-point, a point above the
item: at the phase where the sponge of ``pi_d``'s mean penetrates an item deepest,
the sponge centre at the same x, y, lifted to the item's top plus the sponge
radius plus ``clearance``; through the iiwa's forward kinematics by iterated
linearisation.

Constrained ProMPs (:func:`chance_constraints`), per time step:

- a repeller for each item, at every step: the sponge (a sphere of
  ``sponge_radius``) within ``margin`` of it with probability at most
  ``alpha`` (``margin = 0``: touching it, the task's collision);
- a waypoint for contact at the contact steps (the task constraint of thesis
  4.2): the sponge centre within ``contact_tolerance`` of its height on the
  table with probability at least ``1 - alpha`` -- except at the contact steps
  where ``pi_d``'s mean sponge comes within one sponge radius of touching an
  item, where contact and avoidance would contradict each other.

As for the block, the repeller's distance is shifted to be non-negative,
``u = max(sd + offset, 0)`` with the item's inradius as offset, and the event is
``u <= offset + radius + margin``.
"""

from __future__ import annotations

import numpy as np

from ..conditioning import ConditioningSpec, TaskViaPoint
from ..cpromp import ChanceConstraint
from ..geometry import point_item_sd
from ..kinematics import iiwa14_tool_jacobian, iiwa14_tool_positions
from .table_wipe import item_hits

__all__ = ["items", "chance_constraints", "conditioning_spec", "sponge_item_distance"]


def items(task):
    """list of (kind, item, inradius) of the task's boxes and cylinders."""
    out = [("box", b, 0.5 * min(b[3], b[4], b[5])) for b in task.boxes]
    out += [("cylinder", c, min(c[2], 0.5 * c[3])) for c in task.cylinders]
    return out


_LAST = {}


def _tool(task, q):
    """Sponge positions and Jacobians of ``q``, kept for the last array (the constraints of one evaluation share
    their sigma points)."""
    if _LAST.get("task") is task and _LAST.get("q") is q:
        return _LAST["value"]
    value = iiwa14_tool_jacobian(q, task._tool)
    _LAST.update(task=task, q=q, value=value)
    return value


def sponge_item_distance(task, q, item):
    """Signed distance of the sponge centre to one item and its gradient in the joints.

    Parameters
    ----------
    task : TableWipe
    q : array, shape (..., 7)
    item : (kind, values, inradius)

    Returns
    -------
    sd : array, shape (...)
    grad : array, shape (..., 7)
    """
    pos, jac = _tool(task, q)  # (..., 3), (..., 3, 7)
    sd, g = point_item_sd(pos, item[1], item[0], task.table_height)
    return sd, np.einsum("...i,...ij->...j", g, jac)


def _offset_item(task, item):
    offset = item[2]

    def quantity(q):
        sd, g = sponge_item_distance(task, q, item)
        u = sd + offset
        inside = u <= 0.0
        return np.where(inside, 0.0, u), np.where(inside[..., None], 0.0, g)
    return quantity


def _sponge_event(task, item, margin):
    """``event(q)``: the sponge within ``margin`` of the item (margin 0: the task's own collision test)."""
    boxes = np.array([item[1]]) if item[0] == "box" else np.zeros((0, 6))
    cylinders = np.array([item[1]]) if item[0] == "cylinder" else np.zeros((0, 4))

    def event(q):
        p = iiwa14_tool_positions(q, task._tool)
        return item_hits(p, boxes, cylinders, task.table_height, task.sponge_radius + margin)
    return event


def _on_table(task):
    """``event(q)``: the sponge within ``contact_tolerance`` of its height on the table (the task's contact test)."""
    def event(q):
        return np.abs(iiwa14_tool_positions(q, task._tool)[..., 2] - task.contact_z) <= task.contact_tolerance
    return event


def _contact_error(task):
    def quantity(q):
        pos, jac = _tool(task, q)
        dz = pos[..., 2] - task.contact_z
        u = np.abs(dz)
        return u, np.where(dz >= 0, 1.0, -1.0)[..., None] * jac[..., 2, :]
    return quantity


def contact_steps_clear_of_items(task):
    """The contact steps at which pi_d's mean sponge is more than one sponge radius from touching any item."""
    q = task.joint_trajectories(task.demo_policy.mean)[task.contact_steps]
    near = np.zeros(task.contact_steps.size, bool)
    for item in items(task):
        sd, _ = sponge_item_distance(task, q, item)
        near |= sd - task.sponge_radius < task.sponge_radius
    return task.contact_steps[~near]


def chance_constraints(task, alpha=0.05, margin=0.0):
    """The chance constraints of Constrained ProMPs on table wiping (module docstring).

    Returns
    -------
    list of ChanceConstraint
    """
    steps = np.arange(task.n_steps)
    out = []
    for i, item in enumerate(items(task)):
        out.append(ChanceConstraint(f"{item[0]}{i}", "repeller", steps, _offset_item(task, item),
                                    item[2] + task.sponge_radius + margin, alpha, _sponge_event(task, item, margin)))
    contact = contact_steps_clear_of_items(task)
    if contact.size:
        out.append(ChanceConstraint("contact", "waypoint", contact, _contact_error(task), task.contact_tolerance,
                                    alpha, _on_table(task)))
    return out


def conditioning_spec(task, joint_std=1e-3, point_std=1e-3, clearance=0.02, tolerance=5e-3):
    """The via-point of ProMP conditioning on table wiping (module docstring); ``joint_std`` is unused here.

    Returns
    -------
    ConditioningSpec
    """
    q = task.joint_trajectories(task.demo_policy.mean)
    best, where, top = np.inf, None, None
    for item in items(task):
        sd, _ = sponge_item_distance(task, q, item)
        k = int(np.argmin(sd))
        if sd[k] - task.sponge_radius < best:
            height = item[1][5] if item[0] == "box" else item[1][3]
            best, where, top = sd[k] - task.sponge_radius, k, task.table_height + height
    if where is None or best > clearance:
        raise ValueError("table_wipe: pi_d's mean clears every item; conditioning has no via-point to add")
    pos = iiwa14_tool_jacobian(q[where], task._tool)[0]
    target = np.array([pos[0], pos[1], top + task.sponge_radius + clearance])

    def kinematics(qq, via):
        if via.point != "sponge":
            raise ValueError(f"via-point point={via.point!r} is unknown here; known: sponge")
        return iiwa14_tool_jacobian(qq, task._tool)

    via = TaskViaPoint(float(task.basis.t[where]), target, cov=point_std ** 2, tolerance=tolerance, point="sponge")
    note = (f"the sponge above the item at phase {task.basis.t[where]:.3f} (step {where}, where pi_d's mean sponge is "
            f"{-best:.3f} m into it): {clearance:g} m above its top (+- {point_std:g} m)")
    return ConditioningSpec((), (via,), kinematics, None, note)
