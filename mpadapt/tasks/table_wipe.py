"""The table-wiping task of thesis 4.2 on a simulated KUKA LBR iiwa 14 (7 joints, 350 weights, 50 activations).

The arm picks up a sponge and wipes the table (:mod:`mpadapt.tasks.table_wipe_demos`
builds the scene and three demonstrations).  ``pi_d`` is learned from them
with ``n_basis`` radial basis functions per joint (50: 350 weights) and the
demonstration prior (shrinkage by default).  The task constraint is contact:
the **contact steps** are the steps at which the sponge of the demonstrated
mean (``pi_d``'s mean) is on the table, ``|z - z_c| <= contact_tolerance``
with ``z_c = table_height + sponge_radius`` the sponge centre resting on the
table.  The context is items on the wiping path: boxes
``[x, y, yaw_deg, size_x, size_y, height]`` and cylinders
``[x, y, radius, height]`` standing on the table.  As in the thesis only the
end effector (the sponge, a sphere of ``sponge_radius``) is checked for
collisions, in task space.

Reward (maximised, per sample)::

    R(w) = - collision_penalty * [any step collides]
           - collision_step_cost * mean_t max(1 - d_t / sponge_radius, 0)
           - contact_weight * mean_{contact steps} ((z_t - z_c) / contact_tolerance)^2
           - acc_weight * acc_cost(w)
           - joint_limit_weight * mean_t sum_j max(|q_j,t| - limit_j, 0)^2

with ``d_t`` the distance from the sponge centre to the nearest item (the
sponge touches it for ``d_t <= sponge_radius``; the graded term gives the
optimiser a slope out of an item), ``acc_cost = 1/T sum_t ||qdd_t||^2`` (rad^2/s^4, exact quadratic form of
the basis, duration 1 s).  Everything is vectorised over samples x steps; the
forward kinematics is the float32 tool-point path
(:func:`mpadapt.kinematics.iiwa14_tool_positions`).

Per-sample terms: ``collision``, ``collision_fraction`` (share of the
steps that collide), ``collision_depth`` (the graded term above), ``contact_fraction``
(share of the contact steps with the sponge on the table within
``contact_tolerance``), ``contact_error`` (m, mean ``|z - z_c|`` at the
contact steps), ``acc_cost``, ``joint_limit_violation`` (bool, any joint
beyond its limit at any step), ``joint_limit_excess`` (rad, the largest excess)
and ``success`` (collision free and ``contact_fraction >= contact_success``).
"""

from __future__ import annotations

import numpy as np

from ..combination import ACTIVATION_KINDS, ActivationMap
from ..kinematics import N_JOINTS, iiwa14_tool_positions, joint_limit_violation
from ..primitives import PRIORS, acceleration_gram
from .base import Task
from .checks import check_choice, check_float, check_int, check_name, check_pin_ends, check_prior
from .table_wipe_demos import AREA_CENTER, AREA_SIZE, SPONGE_PICK, cached_demos

__all__ = ["TableWipe", "DEFAULT_BOXES", "DEFAULT_CYLINDERS", "check_items", "item_distance2", "item_hits"]

#: A box on the wiping path: [x, y, yaw_deg, size_x, size_y, height] (m, deg).
DEFAULT_BOXES = ((0.515, -0.02, 0.0, 0.04, 0.06, 0.10),)
#: No cylinder by default; e.g. [[0.60, 0.12, 0.035, 0.10]] is a cup ([x, y, radius, height]).
DEFAULT_CYLINDERS = ()

_ITEM_FIELDS = {"boxes": ("x", "y", "yaw_deg", "size_x", "size_y", "height"),
                "cylinders": ("x", "y", "radius", "height")}
_POSITIVE = {"boxes": (3, 4, 5), "cylinders": (2, 3)}


def check_items(key, items):
    """Validate ``task.boxes`` or ``task.cylinders``: a list of items, each a list of numbers.

    Parameters
    ----------
    key : {"boxes", "cylinders"}
    items : sequence of sequences of float, or None
        Boxes ``[x, y, yaw_deg, size_x, size_y, height]``, cylinders ``[x, y, radius, height]``;
        sizes, radii and heights > 0, positions on the table within 1.2 m of the base.

    Returns
    -------
    array, shape (n_items, 6) or (n_items, 4)

    Raises
    ------
    ValueError
        ``task.<key>[i]=<value> must be [fields] ...`` naming the item and what is allowed.
    """
    fields = _ITEM_FIELDS[key]
    if items is None:
        return np.zeros((0, len(fields)))
    if isinstance(items, (str, bytes)) or not hasattr(items, "__len__"):
        raise ValueError(f"task.{key}={items!r} must be a list of items [{', '.join(fields)}]")
    rows = []
    for i, item in enumerate(items):
        what = f"task.{key}[{i}]={item!r} must be [{', '.join(fields)}]"
        try:
            v = np.array(item, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{what} (numbers)") from None
        if v.shape != (len(fields),) or not np.all(np.isfinite(v)):
            raise ValueError(f"{what} ({len(fields)} finite numbers)")
        bad = [fields[j] for j in _POSITIVE[key] if v[j] <= 0]
        if bad:
            raise ValueError(f"{what} with {', '.join(bad)} > 0")
        if np.hypot(v[0], v[1]) > 1.2:
            raise ValueError(f"{what} with (x, y) within 1.2 m of the robot base (the table in reach)")
        rows.append(v)
    return np.array(rows).reshape(len(rows), len(fields))


def item_distance2(p, boxes, cylinders, table_height):
    """Squared distance from sponge centres to the nearest item (boxes and cylinders standing on the table).

    Parameters
    ----------
    p : array, shape (..., 3)
        Sponge centres [m] (float32 or float64).
    boxes : array, shape (n_boxes, 6)
        ``[x, y, yaw_deg, size_x, size_y, height]``.
    cylinders : array, shape (n_cylinders, 4)
        ``[x, y, radius, height]``.
    table_height : float
        Table top [m]; the items stand on it.

    Returns
    -------
    d2 : array, shape (...), dtype of ``p``
        0 inside an item, ``inf`` without items.
    """
    dt = p.dtype
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    d2min = np.full(p.shape[:-1], np.inf, dtype=dt)
    for bx, by, yaw, sx, sy, h in boxes:
        c, s = np.cos(np.deg2rad(yaw)), np.sin(np.deg2rad(yaw))
        dx, dy = x - dt.type(bx), y - dt.type(by)
        u = np.abs(dt.type(c) * dx + dt.type(s) * dy) - dt.type(0.5 * sx)  # distances outside, box frame
        v = np.abs(dt.type(-s) * dx + dt.type(c) * dy) - dt.type(0.5 * sy)
        w = np.maximum(z - dt.type(table_height + h), dt.type(table_height) - z)
        np.minimum(d2min, np.maximum(u, 0) ** 2 + np.maximum(v, 0) ** 2 + np.maximum(w, 0) ** 2, out=d2min)
    for cx, cy, rc, h in cylinders:
        rad = np.maximum(np.hypot(x - dt.type(cx), y - dt.type(cy)) - dt.type(rc), 0)
        w = np.maximum(np.maximum(z - dt.type(table_height + h), dt.type(table_height) - z), 0)
        np.minimum(d2min, rad ** 2 + w ** 2, out=d2min)
    return d2min


def item_hits(p, boxes, cylinders, table_height, radius):
    """Whether the sponge (a sphere of ``radius`` around ``p``) touches an item (closed sets).

    Parameters and shapes as :func:`item_distance2`; returns bool, shape (...).
    """
    return item_distance2(p, boxes, cylinders, table_height) <= np.asarray(radius * radius, dtype=p.dtype)


class TableWipe(Task):
    """KUKA LBR iiwa 14 wiping a table around items (thesis 4.2, Figure 4.5).

    Parameters
    ----------
    n_steps : int, >= 50
    n_basis : int, >= 4
        Basis functions per joint (50 in the thesis: 350 weights, 50 activations).
    n_demos : int, >= 3
    demo_seed : int, >= 0
        Seed of the demonstrations' variation; pi_d is a function of it.
    n_strokes : int in [2, 8]
        Wiping strokes of the demonstrations.
    table_height : float in [-0.3, 0.3]
        Table top in the robot's base frame [m].
    sponge_offset : float in [0.0, 0.15]
        Sponge centre below the flange [m].
    sponge_radius : float in [0.01, 0.06]
        [m].
    boxes, cylinders : list of lists of float
        The items, see :func:`check_items`; default one box on the path
        (:data:`DEFAULT_BOXES`), no cylinder.
    contact_tolerance : float in (0, 0.05]
        The sponge is on the table when its centre is within this distance
        [m] of ``table_height + sponge_radius`` (default 0.01).
    contact_success : float in [0, 1]
        A sample is in contact when this share of the contact steps is
        (default 0.9).
    ridge, cov_reg, prior, prior_strength
        As in :class:`mpadapt.tasks.hole_reach.HoleReach`.
    collision_penalty, collision_step_cost, contact_weight, acc_weight, joint_limit_weight : float, >= 0
        Reward coefficients (module docstring).
    use_activation, activation_kind, binarize, pin_ends, activation_init_mean, activation_init_std
        The activations (:class:`mpadapt.combination.ActivationMap`); the
        thesis: one per basis index shared by the joints, binarised.
    activation_cost, switch_cost : float, >= 0
        Reward charged per unit of the share of basis functions pi+ takes from pi* and per switch
        between pi* and pi_d along the basis index (:meth:`mpadapt.tasks.Task._charge_activations`);
        0 (default) charges nothing, as in the thesis.

    Attributes
    ----------
    demos : array, shape (n_demos, n_steps, 7)
        The IK demonstrations pi_d is learned from (read-only).
    demo_sponge : array, shape (n_demos, n_steps, 3)
        Their task-space sponge paths.
    contact_steps : array of int, shape (n_contact,)
        The task constraint.
    contact_z : float
        Sponge-centre height on the table [m].
    """

    name = "table_wipe"
    has_collisions = True
    #: keys added after runs were stored, at the value that reproduces the task from before them: left out of a
    #: run's identity at that value (:func:`mpadapt.experiment.neutral_defaults`)
    identity_defaults = {"activation_cost": 0.0, "switch_cost": 0.0}
    n_dofs = N_JOINTS
    #: eval.parquet columns (runner): the mean over samples of these per-sample terms
    eval_rates = {"contact_rate": "contact_fraction", "joint_limit_violation_rate": "joint_limit_violation"}

    def __init__(self, n_steps=200, n_basis=50, n_demos=3, demo_seed=0, n_strokes=4, table_height=0.0,
                 sponge_offset=0.045, sponge_radius=0.03, boxes=DEFAULT_BOXES, cylinders=DEFAULT_CYLINDERS,
                 contact_tolerance=0.01, contact_success=0.9, ridge=1e-6, cov_reg=1e-6, prior="shrinkage",
                 prior_strength="auto", collision_penalty=1.0, collision_step_cost=40.0, contact_weight=1.0,
                 acc_weight=1e-6, joint_limit_weight=10.0, use_activation=True, activation_kind="per_basis",
                 binarize=True, pin_ends=True, activation_init_mean=0.5, activation_init_std=0.25,
                 activation_cost=0.0, switch_cost=0.0, name=None):
        check_name(type(self), name)
        self.n_steps = check_int("n_steps", n_steps, 50)
        self.n_basis = check_int("n_basis", n_basis, 4)
        self.n_demos = check_int("n_demos", n_demos, 3)
        self.demo_seed = check_int("demo_seed", demo_seed, 0)
        self.n_strokes = check_int("n_strokes", n_strokes, 2, 8)
        self.table_height = check_float("table_height", table_height, -0.3, 0.3)
        self.sponge_offset = check_float("sponge_offset", sponge_offset, 0.0, 0.15)
        self.sponge_radius = check_float("sponge_radius", sponge_radius, 0.01, 0.06)
        self.boxes = check_items("boxes", boxes)
        self.cylinders = check_items("cylinders", cylinders)
        self.contact_tolerance = check_float("contact_tolerance", contact_tolerance, 0.0, 0.05, lo_open=True)
        self.contact_success = check_float("contact_success", contact_success, 0.0, 1.0)
        self.ridge = check_float("ridge", ridge, 0.0)
        self.cov_reg = check_float("cov_reg", cov_reg, 0.0, lo_open=True)
        prior_strength = check_prior(prior, prior_strength, PRIORS)
        self.collision_penalty = check_float("collision_penalty", collision_penalty, 0.0)
        self.collision_step_cost = check_float("collision_step_cost", collision_step_cost, 0.0)
        self.contact_weight = check_float("contact_weight", contact_weight, 0.0)
        self.acc_weight = check_float("acc_weight", acc_weight, 0.0)
        self.joint_limit_weight = check_float("joint_limit_weight", joint_limit_weight, 0.0)
        check_pin_ends(pin_ends)
        self.activation_cost = check_float("activation_cost", activation_cost, 0.0)
        self.switch_cost = check_float("switch_cost", switch_cost, 0.0)
        check_choice("activation_kind", activation_kind, ACTIVATION_KINDS)
        check_float("activation_init_std", activation_init_std, 0.0, lo_open=True)

        self.contact_z = self.table_height + self.sponge_radius
        self.basis, self.demos, self.demo_sponge, self.demo_policy, self.demo_replay = cached_demos(
            self.n_demos, self.n_basis, self.n_steps, self.demo_seed, self.contact_z, self.sponge_offset,
            self.n_strokes, self.ridge, self.cov_reg, prior, prior_strength)
        self.dim_w = self.basis.n_params(N_JOINTS)
        self._tool = (0.0, 0.0, self.sponge_offset)
        self._gram = acceleration_gram(self.basis)
        self._phi32 = np.ascontiguousarray(self.basis.phi, dtype=np.float32)  # (T, S)
        mean_sponge = self.sponge_positions(self.demo_policy.mean)
        self.contact_steps = np.flatnonzero(np.abs(mean_sponge[:, 2] - self.contact_z) <= self.contact_tolerance)
        if self.contact_steps.size == 0:
            raise ValueError("task: the demonstrated mean never touches the table; check table_height and "
                             "sponge_offset")
        self.activation = None
        if use_activation:
            self.activation = ActivationMap(activation_kind, N_JOINTS, self.n_basis, centers=self.basis.centers,
                                            binarize=bool(binarize), pin_ends=pin_ends,
                                            init_mean=activation_init_mean, init_std=activation_init_std)

    # ------------------------------------------------------------ geometry
    def sponge_positions(self, w):
        """Sponge-centre paths of weights (float64).

        Parameters
        ----------
        w : array, shape (n, dim_w) or (dim_w,)

        Returns
        -------
        p : array, shape (n, n_steps, 3) (or (n_steps, 3) for one w)
        """
        return iiwa14_tool_positions(self.joint_trajectories(w), self._tool)

    def step_collisions(self, p):
        """Per-step collisions of sponge paths with the items.

        Parameters
        ----------
        p : array, shape (..., 3)

        Returns
        -------
        hit : array of bool, shape (...)
        """
        return item_hits(np.asarray(p), self.boxes, self.cylinders, self.table_height, self.sponge_radius)

    def step_failures(self, w):
        """bool, shape (n, n_steps): where the sponge of weights ``w`` (n, dim_w) touches an item
        (the failures :mod:`mpadapt.localisation` reads)."""
        return self.step_collisions(self.sponge_positions(self.as_weights(w)))

    def match_points(self, w):
        """The sponge centre per step, shape (n, n_steps, 1, 3) [m], the point whose path must match pi_d's."""
        return self.sponge_positions(self.as_weights(w))[:, :, None, :]

    # ---------------------------------------------------------- evaluation
    def evaluate_weights(self, w):
        """Score plain weights, vectorised over samples x steps (float32 kinematics).

        Parameters
        ----------
        w : array, shape (n, dim_w)

        Returns
        -------
        dict of arrays, shape (n,)
            See the module docstring.
        """
        w = self.as_weights(w)
        n, s = w.shape[0], self.n_basis
        wj = w.reshape(n, N_JOINTS, s)
        # rollout q = Phi w per joint as one (T, S) @ (S, n * 7) product: twice as fast as (7n, S) @ (S, T) here
        b = np.ascontiguousarray(wj.astype(np.float32).transpose(2, 0, 1).reshape(s, n * N_JOINTS))
        q = (self._phi32 @ b).reshape(-1, n, N_JOINTS).transpose(1, 0, 2)  # (n, T, 7)
        p = iiwa14_tool_positions(q, self._tool, dtype=np.float32)  # (n, T, 3)
        r = self.sponge_radius
        d2 = item_distance2(p, self.boxes, self.cylinders, self.table_height)
        hits = d2 <= np.float32(r * r)
        collision = hits.any(axis=1)
        frac = hits.mean(axis=1)
        depth = np.mean(np.maximum(1.0 - np.sqrt(d2.astype(float)) / r, 0.0), axis=1)  # graded: penetration / r
        dz = (p[:, self.contact_steps, 2] - np.float32(self.contact_z)).astype(float)
        contact_fraction = np.mean(np.abs(dz) <= self.contact_tolerance, axis=1)
        contact_cost = np.mean((dz / self.contact_tolerance) ** 2, axis=1)
        excess = joint_limit_violation(q, per_joint=True)  # (n, T, 7), float32 like q
        jl_cost = np.mean(np.sum(excess.astype(float) ** 2, axis=2), axis=1)
        jl_excess = excess.max(axis=(1, 2)).astype(float)
        acc = np.sum((wj @ self._gram) * wj, axis=(1, 2))  # 1/T sum_t ||qdd_t||^2, exact
        reward = -(self.collision_penalty * collision + self.collision_step_cost * depth
                   + self.contact_weight * contact_cost + self.acc_weight * acc + self.joint_limit_weight * jl_cost)
        return {"reward": reward, "collision": collision, "collision_fraction": frac,
                "collision_depth": depth, "contact_fraction": contact_fraction,
                "contact_error": np.mean(np.abs(dz), axis=1),
                "acc_cost": acc, "joint_limit_violation": jl_excess > 0, "joint_limit_excess": jl_excess,
                "success": ~collision & (contact_fraction >= self.contact_success)}

    # ------------------------------------------------- what the rival methods use
    def conditioning_spec(self, joint_std=1e-3, point_std=1e-3, clearance=0.02, tolerance=5e-3):
        """The via-point of ProMP conditioning (``algorithm=conditioning``): a point above the item.

        At the phase where pi_d's mean sponge penetrates an item deepest, the sponge lifted ``clearance`` above
        the item's top (:mod:`mpadapt.tasks.table_wipe_rivals`); hand-chosen.

        Returns
        -------
        mpadapt.conditioning.ConditioningSpec
        """
        from .table_wipe_rivals import conditioning_spec

        return conditioning_spec(self, joint_std, point_std, clearance, tolerance)

    def chance_constraints(self, alpha=0.05, margin=0.0):
        """The chance constraints of Constrained ProMPs (``algorithm=cpromp``): a repeller per item at every step,
        and contact at the contact steps clear of the items (:mod:`mpadapt.tasks.table_wipe_rivals`).

        Returns
        -------
        list of mpadapt.cpromp.ChanceConstraint
        """
        from .table_wipe_rivals import chance_constraints

        return chance_constraints(self, alpha, margin)

    def describe(self):
        """dict: dimensions, scene and how the demonstrations fare (cheap)."""
        out = super().describe()
        out.update({
            "n_steps": self.n_steps, "n_basis": self.n_basis, "n_demos": self.n_demos, "demo_seed": self.demo_seed,
            "area_center": list(AREA_CENTER), "area_size": list(AREA_SIZE), "sponge_pick": list(SPONGE_PICK),
            "boxes": self.boxes.tolist(), "cylinders": self.cylinders.tolist(),
            "n_contact_steps": int(self.contact_steps.size),
            "demo_collision_free": float(np.mean(~self.step_collisions(self.demo_sponge).any(-1))),
        })
        return out
