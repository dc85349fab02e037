"""Signed distances to the box obstacles of the tasks, with their gradients, vectorised.

The chance constraints of Constrained ProMPs (:mod:`mpadapt.cpromp`) need a
distance from the robot to each obstacle that is smooth almost everywhere and
keeps a slope inside the obstacle (where a plain distance is 0 and flat).  The
*signed distance* ``sd`` does: the Euclidean distance outside a closed convex
set, minus the distance to its boundary inside.  For an axis-aligned box with
centre ``c`` and half sizes ``h``::

    outside:  sd(p) = || max(|p - c| - h, 0) ||
    inside:   sd(p) = max_i (|p_i - c_i| - h_i)          (<= 0)

It is convex, so along a segment ``p(t) = p0 + t (p1 - p0)``, ``t in [0, 1]``,
its minimum is found exactly (:func:`segment_box_sd`): if the segment meets the
box, the minimum is that of the piecewise linear inside form, at an end or at
a crossing of two of its pieces; otherwise it is the smallest distance between
a segment end and the box or between a box corner and the segment (the closest
pair of two disjoint convex polygons has a vertex of one of them).  The
gradients with respect to ``p0`` and ``p1`` follow from the envelope theorem
at the minimiser ``t*`` (``(1 - t*) g`` and ``t* g`` with ``g`` the gradient
of ``sd`` there), and at a crossing of two inside pieces from their dual
weights (the sensitivity of the linear programme ``min_t max_k l_k(t)``).

Collisions of the tasks are ``sd <= 0`` (closed sets): a link of the planar arm
against the block (:func:`segment_box_sd`) and against the solid ground with
its hole (three boxes, :func:`ground_boxes`, exactly the solid region of
:func:`mpadapt.tasks.planar.point_in_solid`), and the sponge of table wiping
against the items (:func:`point_item_sd`: a yawed box or a cylinder standing on
the table; the sponge touches it when ``sd <= radius``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["box_sd", "segment_box_sd", "ground_boxes", "point_item_sd", "BIG"]

#: Half size [m] used for the unbounded sides of the ground's boxes (far beyond any arm in the scenes).
BIG = 1.0e3


def _centre_half(box):
    bx0, by0, bx1, by1 = (float(v) for v in box)
    return np.array([0.5 * (bx0 + bx1), 0.5 * (by0 + by1)]), np.array([0.5 * (bx1 - bx0), 0.5 * (by1 - by0)])


def _sd_local(q, h):
    """Signed distance of points ``q`` (..., k) in a box frame (centre 0, half sizes ``h``), and its gradient.

    Written per coordinate (k is 2 or 3): numpy's reductions over a last axis that short are slow."""
    k = q.shape[-1]
    comps = [q[..., i] for i in range(k)]
    excess = [np.abs(comps[i]) - h[i] for i in range(k)]  # per-axis excess
    outside = [np.maximum(e, 0.0) for e in excess]
    dist = np.sqrt(sum(o * o for o in outside))
    inside = dist == 0.0
    deepest = excess[0]
    axis = np.zeros(q.shape[:-1], dtype=np.int8)
    for i in range(1, k):
        more = excess[i] > deepest
        deepest = np.where(more, excess[i], deepest)
        axis = np.where(more, np.int8(i), axis)
    sd = np.where(inside, deepest, dist)
    safe = np.where(inside, 1.0, dist)
    grad = np.empty(q.shape)
    for i in range(k):
        sign = np.where(comps[i] >= 0, 1.0, -1.0)
        grad[..., i] = sign * np.where(inside, (axis == i).astype(float), outside[i] / safe)
    return sd, grad


def box_sd(p: ArrayLike, box: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance from points to a closed axis-aligned 2-D box, and its gradient.

    Parameters
    ----------
    p : array, shape (..., 2)
    box : sequence of 4 float
        ``(x_min, y_min, x_max, y_max)``.

    Returns
    -------
    sd : array, shape (...)
        > 0 outside (Euclidean distance), <= 0 inside (minus the depth).
    grad : array, shape (..., 2)
        Unit length except on the medial axis inside, where a face's normal is taken.
    """
    c, h = _centre_half(box)
    return _sd_local(np.asarray(p, dtype=float) - c, h)


def _crossing_pieces(a0, b0):
    """The exact minimum over t in [0, 1] of ``max_k (a0_k + b0_k t)`` (4 lines), its minimiser and dual weights.

    Parameters
    ----------
    a0, b0 : arrays, shape (..., 4)

    Returns
    -------
    val, t : arrays, shape (...)
    lam : array, shape (..., 4)
        Convex weights of the active lines whose slopes cancel (the LP sensitivity).
    """
    cand = [np.zeros(a0.shape[:-1]), np.ones(a0.shape[:-1])]
    pairs = [(0, 2), (0, 3), (1, 2), (1, 3), (0, 1), (2, 3)]
    for j, k in pairs:
        db = b0[..., j] - b0[..., k]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (a0[..., k] - a0[..., j]) / db
        cand.append(np.where(np.isfinite(t), np.clip(t, 0.0, 1.0), 0.0))
    ts = np.stack(cand, axis=-1)  # (..., 8)
    vals = np.max(a0[..., None, :] + b0[..., None, :] * ts[..., None], axis=-1)  # (..., 8)
    i = np.argmin(vals, axis=-1)
    t = np.take_along_axis(ts, i[..., None], -1)[..., 0]
    val = np.take_along_axis(vals, i[..., None], -1)[..., 0]
    lines = a0 + b0 * t[..., None]  # (..., 4)
    active = lines >= val[..., None] - 1e-12 * (1.0 + np.abs(val[..., None]))
    # at an inner crossing of a rising and a falling active line, their weights make the slopes cancel:
    # lambda_pos = -b_neg / (b_pos - b_neg), lambda_neg = b_pos / (b_pos - b_neg); otherwise (an end of [0, 1],
    # or a flat active line) one active line takes weight 1
    rising = np.where(active & (b0 > 0), b0, np.inf)
    falling = np.where(active & (b0 < 0), b0, -np.inf)
    j_pos, j_neg = np.argmin(rising, -1), np.argmax(falling, -1)
    b_pos, b_neg = rising.min(-1), falling.max(-1)
    flat = np.any(active & (b0 == 0), -1)
    pair = (t > 0.0) & (t < 1.0) & np.isfinite(b_pos) & np.isfinite(b_neg) & ~flat
    w_pos = np.where(pair, -b_neg / np.where(pair, b_pos - b_neg, 1.0), 0.0)
    one = np.argmax(np.where(active, np.where(b0 == 0, 2.0, 1.0), 0.0), -1)  # a flat active line first
    idx = np.arange(4)
    lam = np.where(pair[..., None], w_pos[..., None] * (idx == j_pos[..., None])
                   + (1.0 - w_pos)[..., None] * (idx == j_neg[..., None]),
                   (idx == one[..., None]).astype(float))
    return val, t, lam


def segment_box_sd(p0: ArrayLike, p1: ArrayLike, box: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact minimum of the signed distance to a 2-D box along segments, and its gradient.

    Parameters
    ----------
    p0, p1 : array, shape (..., 2)
        Segment ends.
    box : sequence of 4 float
        ``(x_min, y_min, x_max, y_max)``, closed.  Sides at ``+-BIG`` or beyond stand for unbounded ones (the
        ground): their corners are never the closest point.

    Returns
    -------
    sd : array, shape (...)
        ``min_t sd(p0 + t (p1 - p0))``: the segment-box distance if they are apart, minus the deepest
        penetration of the segment if they meet (<= 0 exactly when the segment touches the box).
    g0, g1 : arrays, shape (..., 2)
        Gradients with respect to ``p0`` and ``p1``.
    """
    c, h = _centre_half(box)
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    shape = np.broadcast_shapes(p0.shape, p1.shape)
    p0 = np.broadcast_to(p0, shape).reshape(-1, 2)
    p1 = np.broadcast_to(p1, shape).reshape(-1, 2)
    d = p1 - p0
    u0 = p0 - c
    # apart: the ends against the box, the (finite) corners against the segment
    s0, g_end0 = _sd_local(u0, h)
    s1, g_end1 = _sd_local(u0 + d, h)
    first = s0 <= s1
    best = np.where(first, s0, s1)
    t = np.where(first, 0.0, 1.0)
    g = np.where(first[:, None], g_end0, g_end1)
    dd = np.einsum("ij,ij->i", d, d)
    inv = np.where(dd > 0, 1.0 / np.where(dd > 0, dd, 1.0), 0.0)
    lo, hi = c - h, c + h
    for cx in (lo[0], hi[0]):
        for cy in (lo[1], hi[1]):
            if max(abs(cx), abs(cy)) >= BIG:
                continue
            corner = np.array([cx, cy]) - c
            tc = np.clip(np.einsum("ij,ij->i", corner - u0, d) * inv, 0.0, 1.0)
            r = u0 + tc[:, None] * d - corner
            dist = np.sqrt(np.einsum("ij,ij->i", r, r))
            better = dist < best
            if better.any():
                best = np.where(better, dist, best)
                t = np.where(better, tc, t)
                g = np.where(better[:, None], r / np.where(dist > 0, dist, 1.0)[:, None], g)
    # meeting the box (separating-axis test): the minimum of the piecewise linear inside form, on those only
    mid = u0 + 0.5 * d
    meets = (np.abs(mid[:, 0]) <= 0.5 * np.abs(d[:, 0]) + h[0]) & (np.abs(mid[:, 1]) <= 0.5 * np.abs(d[:, 1]) + h[1])
    meets &= np.abs(d[:, 0] * mid[:, 1] - d[:, 1] * mid[:, 0]) <= np.abs(d[:, 0]) * h[1] + np.abs(d[:, 1]) * h[0]
    i = np.flatnonzero(meets)
    if i.size:
        normals = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
        hk = np.array([h[0], h[0], h[1], h[1]])
        v_in, t_in, lam = _crossing_pieces(u0[i] @ normals.T - hk, d[i] @ normals.T)
        best[i] = np.minimum(v_in, 0.0)
        t[i] = t_in
        g[i] = lam @ normals
    out = shape[:-1]
    return best.reshape(out), ((1.0 - t)[:, None] * g).reshape(shape), (t[:, None] * g).reshape(shape)


def ground_boxes(hole_x: float, hole_width: float, hole_depth: float) -> tuple[tuple[float, ...], ...]:
    """The solid ground of the hole-reaching scene as three boxes (closed; their union is the solid region).

    Left of the hole, right of the hole, and below its bottom: ``y < 0`` outside ``|x - hole_x| < w / 2``,
    and ``y <= -hole_depth`` everywhere (:func:`mpadapt.tasks.planar.point_in_solid`, up to the boundaries,
    which have measure zero).

    Returns
    -------
    tuple of 3 boxes ``(x_min, y_min, x_max, y_max)``
    """
    hw = 0.5 * float(hole_width)
    hx, hd = float(hole_x), float(hole_depth)
    return ((-BIG, -BIG, hx - hw, 0.0), (hx + hw, -BIG, BIG, 0.0), (-BIG, -BIG, BIG, -hd))


def point_item_sd(p: ArrayLike, item: ArrayLike, kind: str, table_height: float) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance from 3-D points to an item standing on the table, and its gradient.

    Parameters
    ----------
    p : array, shape (..., 3)
    item : sequence of float
        ``kind="box"``: ``[x, y, yaw_deg, size_x, size_y, height]``; ``kind="cylinder"``: ``[x, y, radius,
        height]`` (as :func:`mpadapt.tasks.table_wipe.check_items`).
    kind : {"box", "cylinder"}
    table_height : float

    Returns
    -------
    sd : array, shape (...)
        Its positive part is ``sqrt(item_distance2)`` of :mod:`mpadapt.tasks.table_wipe`.
    grad : array, shape (..., 3)
    """
    p = np.asarray(p, dtype=float)
    if kind == "box":
        bx, by, yaw, sx, sy, hgt = (float(v) for v in item)
        c, s = np.cos(np.deg2rad(yaw)), np.sin(np.deg2rad(yaw))
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])  # box frame -> world
        centre = np.array([bx, by, table_height + 0.5 * hgt])
        sd, g = _sd_local((p - centre) @ rot, np.array([0.5 * sx, 0.5 * sy, 0.5 * hgt]))
        return sd, g @ rot.T
    if kind == "cylinder":
        cx, cy, rc, hgt = (float(v) for v in item)
        rel = p - np.array([cx, cy, table_height + 0.5 * hgt])
        rho = np.hypot(rel[..., 0], rel[..., 1])
        q = np.stack([rho, rel[..., 2]], axis=-1)  # (radial, axial) in the half plane rho >= 0
        sd, g2 = _sd_local(q, np.array([rc, 0.5 * hgt]))
        unit = np.where(rho[..., None] > 0, rel[..., :2] / np.where(rho > 0, rho, 1.0)[..., None], [1.0, 0.0])
        return sd, np.concatenate([g2[..., :1] * unit, g2[..., 1:]], axis=-1)
    raise ValueError(f"item kind={kind!r} is unknown; known: box, cylinder")
