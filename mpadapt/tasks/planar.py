"""Planar serial-arm kinematics and exact collision geometry, vectorised (thesis 4.1).

A planar arm has ``n_dofs`` revolute joints and links of lengths ``l_k``; the
base sits at the origin on the ground.  Joint angles are *relative*: the first
is measured from the +x axis, every other one from the previous link.  The
absolute angle of link ``k`` is therefore the cumulative sum
``phi_k = sum_{j <= k} q_j`` and the joint positions are

    p_0 = 0,   p_{k+1} = p_k + l_k (cos phi_k, sin phi_k).

The scene of the hole-reaching task is

- the *ground* ``y = 0`` with solid material below it,
- an open *hole* ``|x - hole_x| < hole_width / 2, -hole_depth < y < 0`` cut
  into the ground (the free region is ``{y >= 0}`` united with the hole),
- optionally an axis-aligned *box* ``[x_min, y_min, x_max, y_max]`` (closed).

A link segment collides when any of its points lies in the solid region or in
the box.  Both tests are exact (no sampling):

- solid: the free region is the union of two convex sets, so a segment is free
  iff both end points are free and, if it crosses ``y = 0``, the crossing lies
  in the hole opening (:func:`segment_hits_ground`);
- box: the separating-axis test with the axes x, y and the segment normal,
  which is equivalent to the Liang-Barsky / slab clipping test but needs no
  division (:func:`segment_hits_box`).

Everything works on arrays of any batch shape; the hot path
(:func:`step_collisions`) works chunk by chunk in float32 with the time axis
contiguous, reusing the cosines and sines of the cumulative angles.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "forward_kinematics",
    "forward_kinematics_jacobian",
    "link_angles",
    "point_in_solid",
    "segment_hits_ground",
    "segment_hits_box",
    "segment_collisions",
    "step_collisions",
    "step_collisions_from_weights",
    "clip_segment_to_box",
    "DEFAULT_CHUNK",
]

#: Samples per chunk in :func:`step_collisions`; 128 x 200 steps x float32 is 100 kB per array, and the
#: cosines and sines of all links of a chunk (1 MB) stay in L2 (128 measured fastest of 32-512).
DEFAULT_CHUNK = 128


# ------------------------------------------------------------------ kinematics
def link_angles(q):
    """Absolute link angles from relative joint angles.

    Parameters
    ----------
    q : array, shape (..., n_dofs)
        Relative joint angles (rad); the first from the +x axis.

    Returns
    -------
    phi : array, shape (..., n_dofs)
        ``phi_k = sum_{j <= k} q_j``.
    """
    return np.cumsum(np.asarray(q), axis=-1)


def forward_kinematics(q, link_lengths):
    """Positions of the base, every joint and the end effector.

    Parameters
    ----------
    q : array, shape (..., n_dofs)
        Relative joint angles (rad).
    link_lengths : array, shape (n_dofs,)

    Returns
    -------
    points : array, shape (..., n_dofs + 1, 2)
        ``points[..., 0, :]`` is the base (0, 0), ``points[..., -1, :]`` the end effector.
    """
    q = np.asarray(q)
    lengths = np.asarray(link_lengths, dtype=q.dtype if q.dtype.kind == "f" else float)
    if q.shape[-1] != lengths.shape[0]:
        raise ValueError(f"q has {q.shape[-1]} joints but there are {lengths.shape[0]} link lengths")
    phi = link_angles(q)
    steps = np.stack((lengths * np.cos(phi), lengths * np.sin(phi)), axis=-1)  # l_k (cos phi_k, sin phi_k)
    points = np.zeros(q.shape[:-1] + (q.shape[-1] + 1, 2), dtype=steps.dtype)
    np.cumsum(steps, axis=-2, out=points[..., 1:, :])  # p_{k+1} = p_k + l_k (cos, sin)
    return points


def forward_kinematics_jacobian(q, link_lengths):
    """Jacobians of the base, every joint and the end effector with respect to the joint angles.

    ``p_k = sum_{i<k} l_i (cos phi_i, sin phi_i)`` with ``phi_i = sum_{j<=i} q_j``, so
    ``dp_k / dq_j = sum_{j<=i<k} l_i (-sin phi_i, cos phi_i)``.

    Parameters
    ----------
    q : array, shape (..., n_dofs)
    link_lengths : array, shape (n_dofs,)

    Returns
    -------
    jac : array, shape (..., n_dofs + 1, 2, n_dofs)
        ``jac[..., k, :, j] = dp_k / dq_j`` (zero for j >= k).
    """
    q = np.asarray(q, dtype=float)
    lengths = np.asarray(link_lengths, dtype=float)
    n = q.shape[-1]
    if lengths.shape != (n,):
        raise ValueError(f"q has {n} joints but there are {lengths.shape[0]} link lengths")
    phi = link_angles(q)
    d = np.stack((-lengths * np.sin(phi), lengths * np.cos(phi)), axis=-2)  # (..., 2, n): d(l_i (cos, sin)) / d phi_i
    prefix = np.zeros(q.shape[:-1] + (2, n + 1))
    np.cumsum(d, axis=-1, out=prefix[..., 1:])  # C_m = sum_{i<m} d_i
    # dp_k / dq_j = sum_{j<=i<k} d_i = C_k - C_j for j < k, 0 otherwise
    jac = prefix[..., :, :, None] - prefix[..., :, None, :n]  # (..., 2, n + 1, n): [.., c, k, j] = C_k - C_j
    jac = np.swapaxes(jac, -3, -2)  # (..., n + 1, 2, n)
    return np.where(np.arange(n)[None, None, :] < np.arange(n + 1)[:, None, None], jac, 0.0)


# ---------------------------------------------------------------- primitives
def point_in_solid(x, y, hole_x, hole_width, hole_depth):
    """Whether points lie in the solid ground (below ``y = 0`` and outside the open hole).

    Parameters
    ----------
    x, y : array, shape (...)
    hole_x, hole_width, hole_depth : float

    Returns
    -------
    solid : array of bool, shape (...)
    """
    in_hole = (np.abs(x - hole_x) < 0.5 * hole_width) & (y > -hole_depth)
    return (y < 0) & ~in_hole


def segment_hits_ground(x0, y0, x1, y1, hole_x, hole_width, hole_depth):
    """Exact test of segments against the solid ground with its hole.

    The free region is ``{y >= 0}`` united with the open hole rectangle; both
    are convex.  A segment is free iff both end points are free and, if the
    end points lie on different sides of ``y = 0``, the crossing point lies in
    the opening ``|x - hole_x| < hole_width / 2``.  With
    ``x_c = x0 + (x1 - x0) y0 / (y0 - y1)`` that condition is written without a
    division: ``|(x1 - h) y0 - (x0 - h) y1| < (w / 2) |y0 - y1|``.

    Parameters
    ----------
    x0, y0, x1, y1 : array, shape (...)
        End points of the segments.
    hole_x, hole_width, hole_depth : float

    Returns
    -------
    hit : array of bool, shape (...)
    """
    hw = 0.5 * hole_width
    hit = point_in_solid(x0, y0, hole_x, hole_width, hole_depth)
    hit |= point_in_solid(x1, y1, hole_x, hole_width, hole_depth)
    crosses = (y0 >= 0) != (y1 >= 0)
    num = (x1 - hole_x) * y0 - (x0 - hole_x) * y1  # (x_c - h)(y0 - y1)
    hit |= crosses & (np.abs(num) >= hw * np.abs(y0 - y1))
    return hit


def segment_hits_box(x0, y0, x1, y1, box):
    """Exact test of segments against a closed axis-aligned box.

    Separating-axis test: a segment and a box are disjoint iff they are
    separated along x, along y or along the segment normal.  With the segment
    midpoint ``m``, half direction ``d / 2``, box centre ``c`` and half sizes
    ``(h_x, h_y)`` the segment touches the box iff

    - ``|m_x - c_x| <= |d_x| / 2 + h_x`` and ``|m_y - c_y| <= |d_y| / 2 + h_y``, and
    - ``|d_x (c_y - m_y) - d_y (c_x - m_x)| <= |d_x| h_y + |d_y| h_x``.

    This gives the same answer as Liang-Barsky clipping (tested against it)
    without divisions.

    Parameters
    ----------
    x0, y0, x1, y1 : array, shape (...)
    box : sequence of 4 float
        ``(x_min, y_min, x_max, y_max)``.

    Returns
    -------
    hit : array of bool, shape (...)
    """
    bx0, by0, bx1, by1 = (float(v) for v in box)
    cx, cy = 0.5 * (bx0 + bx1), 0.5 * (by0 + by1)
    hx, hy = 0.5 * (bx1 - bx0), 0.5 * (by1 - by0)
    dx, dy = x1 - x0, y1 - y0
    adx, ady = np.abs(dx), np.abs(dy)
    ux = cx - 0.5 * (x0 + x1)  # c - m
    uy = cy - 0.5 * (y0 + y1)
    hit = np.abs(ux) <= 0.5 * adx + hx
    hit &= np.abs(uy) <= 0.5 * ady + hy
    hit &= np.abs(dx * uy - dy * ux) <= adx * hy + ady * hx
    return hit


def segment_collisions(points, hole_x, hole_width, hole_depth, obstacle=None):
    """Collisions of every link of arm poses, exact, any batch shape (float64 friendly).

    Parameters
    ----------
    points : array, shape (..., n_dofs + 1, 2)
        Output of :func:`forward_kinematics`.
    hole_x, hole_width, hole_depth : float
    obstacle : sequence of 4 float, optional
        ``(x_min, y_min, x_max, y_max)``.

    Returns
    -------
    hit : array of bool, shape (..., n_dofs)
        Per link: touches the solid ground or the obstacle.
    """
    p = np.asarray(points)
    x0, y0 = p[..., :-1, 0], p[..., :-1, 1]
    x1, y1 = p[..., 1:, 0], p[..., 1:, 1]
    hit = segment_hits_ground(x0, y0, x1, y1, hole_x, hole_width, hole_depth)
    if obstacle is not None:
        hit |= segment_hits_box(x0, y0, x1, y1, obstacle)
    return hit


# ------------------------------------------------------------------ hot path
def step_collisions(cum_angles, link_lengths, hole_x, hole_width, hole_depth, obstacle=None,
                    chunk=DEFAULT_CHUNK):
    """Per time step: does any link touch the ground or the obstacle?

    The input holds *absolute* link angles (cumulative joint angles) with the
    time axis last and contiguous; the computation goes chunk by chunk over
    samples, link by link, so that every temporary is a small ``(chunk, n_steps)``
    array that stays in cache.  The dtype of ``cum_angles`` is kept (float32 is
    about twice as fast as float64 and accurate to ~1e-6 m here).

    Parameters
    ----------
    cum_angles : array, shape (n_samples, n_dofs, n_steps)
        ``phi_k(t)``, see :func:`link_angles`.
    link_lengths : array, shape (n_dofs,)
    hole_x, hole_width, hole_depth : float
    obstacle : sequence of 4 float, optional
    chunk : int
        Samples per chunk.

    Returns
    -------
    hit : array of bool, shape (n_samples, n_steps)
    """
    phi = np.asarray(cum_angles)
    if phi.ndim != 3:
        raise ValueError(f"cum_angles must have shape (n_samples, n_dofs, n_steps), got {phi.shape}")
    n, n_dofs, n_steps = phi.shape
    dt = phi.dtype if phi.dtype.kind == "f" else np.dtype(float)
    lengths = np.asarray(link_lengths, dtype=float)
    if lengths.shape != (n_dofs,):
        raise ValueError(f"need {n_dofs} link lengths, got shape {lengths.shape}")
    out = np.zeros((n, n_steps), dtype=bool)
    scene = _Scene(dt, lengths, hole_x, hole_width, hole_depth, obstacle)
    for lo in range(0, n, chunk):
        src = phi[lo:lo + chunk].transpose(1, 0, 2)  # (n_dofs, m, n_steps), a view
        ph = scene.angles(src.shape)
        np.copyto(ph, src, casting="unsafe")  # into the chunk's buffer (overwritten by the kernel)
        scene.chunk(ph, out[lo:lo + ph.shape[1]])
    return out


def step_collisions_from_weights(cum_weights, basis_t, link_lengths, hole_x, hole_width, hole_depth,
                                 obstacle=None, chunk=DEFAULT_CHUNK):
    """:func:`step_collisions` of a radial-basis primitive, with the rollout fused into the chunks.

    The absolute link angles are linear in the weights (``phi_k = Phi sum_{j<=k} w_j``), so each chunk
    computes its angles by one matrix product straight into the links-outermost layout, and the
    ``(n_samples, n_dofs, n_steps)`` angle array is never built.

    Parameters
    ----------
    cum_weights : array, shape (n_samples, n_dofs, n_basis)
        Weights summed over the joints up to each link, ``sum_{j<=k} w_j``; its dtype is the compute
        dtype (float32 for the hot path).
    basis_t : array, shape (n_basis, n_steps)
        The basis functions over time (``basis.phi.T``).
    link_lengths, hole_x, hole_width, hole_depth, obstacle, chunk
        As :func:`step_collisions`.

    Returns
    -------
    hit : array of bool, shape (n_samples, n_steps)
    """
    cw = np.asarray(cum_weights)
    n, n_dofs, n_basis = cw.shape
    basis_t = np.asarray(basis_t, dtype=cw.dtype)
    if basis_t.shape[0] != n_basis:
        raise ValueError(f"basis_t must have {n_basis} rows, got shape {basis_t.shape}")
    lengths = np.asarray(link_lengths, dtype=float)
    if lengths.shape != (n_dofs,):
        raise ValueError(f"need {n_dofs} link lengths, got shape {lengths.shape}")
    n_steps = basis_t.shape[1]
    out = np.zeros((n, n_steps), dtype=bool)
    scene = _Scene(cw.dtype, lengths, hole_x, hole_width, hole_depth, obstacle)
    links_first = cw.transpose(1, 0, 2)  # (n_dofs, n, n_basis), a view
    for lo in range(0, n, chunk):
        w_chunk = links_first[:, lo:lo + chunk]
        ph = np.matmul(w_chunk, basis_t, out=scene.angles((n_dofs, w_chunk.shape[1], n_steps)))
        scene.chunk(ph, out[lo:lo + ph.shape[1]])
    return out


class _Workspace:
    """The buffers of one chunk size, reused from chunk to chunk (no allocation, no page faults in the loop)."""

    def __init__(self, dt, n_dofs, size):
        self.n_dofs, self.size = n_dofs, size
        self.angles = np.empty(n_dofs * size, dt)
        self.cos = np.empty(n_dofs * size, dt)
        self.x = (np.empty(size, dt), np.empty(size, dt))  # end points, alternating between links
        self.y = (np.empty(size, dt), np.empty(size, dt))
        self.below = (np.empty(size, bool), np.empty(size, bool))
        self.f = (np.empty(size, dt), np.empty(size, dt))  # float temporaries
        self.b = (np.empty(size, bool), np.empty(size, bool), np.empty(size, bool))  # bool temporaries
        # per end point, alternating: x >= x_lo, x <= x_hi, y >= y_lo, y <= y_hi of the grown box
        self.sides = tuple(tuple(np.empty(size, bool) for _ in range(4)) for _ in range(2))


class _Scene:
    """The constants of the collision tests in the compute dtype, the test of one chunk and its buffers."""

    def __init__(self, dt, lengths, hole_x, hole_width, hole_depth, obstacle):
        self.dt = dt = np.dtype(dt)
        self.lengths = [dt.type(v) for v in lengths]
        self.hw = dt.type(0.5 * hole_width)
        self.hx, self.hd = dt.type(hole_x), dt.type(hole_depth)
        self.neg_hd = dt.type(-self.hd)
        self.box_links = ()
        if obstacle is not None:
            bx0, by0, bx1, by1 = (float(v) for v in obstacle)
            self.cx, self.cy = dt.type(0.5 * (bx0 + bx1)), dt.type(0.5 * (by0 + by1))
            self.ex, self.ey = dt.type(0.5 * (bx1 - bx0)), dt.type(0.5 * (by1 - by0))
            # link k stays within the reach sum_{j<=k} l_j of the base: links that cannot reach the box
            # are not tested against it (exact; a small margin covers float32 rounding)
            gap = float(np.hypot(max(bx0, 0.0, -bx1), max(by0, 0.0, -by1)))
            reach = np.cumsum(np.asarray(lengths, dtype=float))
            self.box_links = tuple(k for k in range(len(lengths)) if reach[k] * (1.0 + 1e-5) + 1e-6 >= gap)
            # the box grown by a margin far above the rounding of the compute dtype (1e-4 m for the hole
            # scene): a segment whose bounding box misses it cannot touch the box, in exact or rounded arithmetic
            margin = 1e-5 * (1.0 + float(reach[-1]) + max(abs(bx0), abs(by0), abs(bx1), abs(by1)))
            self.box_lo_hi = tuple(dt.type(v) for v in (bx0 - margin, bx1 + margin, by0 - margin, by1 + margin))
        self._ws = None

    def _workspace(self, n_dofs, size):
        ws = self._ws
        if ws is None or ws.n_dofs != n_dofs or ws.size < size:
            ws = self._ws = _Workspace(self.dt, n_dofs, size)
        return ws

    def angles(self, shape):
        """A contiguous buffer of ``shape`` ``(n_dofs, m, n_steps)`` for a chunk's angles (reused)."""
        n_dofs, m, n_steps = shape
        return self._workspace(n_dofs, m * n_steps).angles[:n_dofs * m * n_steps].reshape(shape)

    def chunk(self, ph, out):
        """OR the collisions of one chunk into ``out``.

        Parameters
        ----------
        ph : array, shape (n_dofs, m, n_steps), contiguous
            Absolute link angles (overwritten).
        out : array of bool, shape (m, n_steps)
        """
        n_dofs, m, n_steps = ph.shape
        size = m * n_steps
        ws = self._workspace(n_dofs, size)
        hx, hw, hd = self.hx, self.hw, self.hd
        c = np.cos(ph, out=ws.cos[:ph.size].reshape(ph.shape))  # cos phi_k, once per chunk
        s = np.sin(ph, out=ph)
        hit = out.reshape(-1)  # a view: (m * n_steps,)
        x0 = y0 = None  # the base (0, 0): on the ground and free
        below0 = sides0 = None
        for k, lk in enumerate(self.lengths):
            dx = c[k].reshape(-1)  # a view
            dy = s[k].reshape(-1)
            if lk != 1:  # (x * 1 is x exactly)
                dx *= lk  # link vector d = l_k (cos phi_k, sin phi_k), in place in the chunk's buffer
                dy *= lk
            if x0 is None:
                x1, y1 = dx, dy
            else:
                x1 = np.add(x0, dx, out=ws.x[k % 2][:size])
                y1 = np.add(y0, dy, out=ws.y[k % 2][:size])
            # --- ground with hole (segment_hits_ground): only segments with an end point below y = 0
            # can touch the solid; they are gathered and tested exactly (no per-sample Python)
            below1 = np.less(y1, 0, out=ws.below[k % 2][:size])
            cand = below1 if below0 is None else np.logical_or(below1, below0, out=ws.b[0][:size])
            count = int(np.count_nonzero(cand))
            if count > size // 4:  # dense: the exact test on all segments is cheaper than gathering
                if x0 is None:
                    hit |= _ground_hits(0.0, 0.0, x1, y1, dy, hx, hw, hd)
                else:
                    self._ground_dense(ws, size, x0, y0, x1, y1, dy, below0, below1, hit)
            elif count:
                i = np.flatnonzero(cand)
                hit[i] |= _ground_hits(_take(x0, i), _take(y0, i), x1[i], y1[i], dy[i], hx, hw, hd)
            # --- obstacle (segment_hits_box): only segments whose bounding box meets the (slightly grown)
            # box can touch it; the end points' sides of the box are found once and kept for the next link,
            # the candidates get the exact separating-axis test
            if k in self.box_links:
                if sides0 is None:
                    sides0 = self._sides((0.0, 0.0) if x0 is None else (x0, y0), ws.sides[k % 2], size)
                sides1 = self._sides((x1, y1), ws.sides[(k + 1) % 2], size)
                cand, tmp = ws.b[0][:size], ws.b[1][:size]
                np.logical_or(sides0[0], sides1[0], out=cand)  # not both left of the box
                for q in (1, 2, 3):  # not both right, not both below, not both above
                    cand &= np.logical_or(sides0[q], sides1[q], out=tmp)
                count = int(np.count_nonzero(cand))
                if count > size // 4:
                    hit |= _box_hits(0.0 if x0 is None else x0, 0.0 if y0 is None else y0, dx, dy, self.cx,
                                     self.cy, self.ex, self.ey)
                elif count:
                    i = np.flatnonzero(cand)
                    hit[i] |= _box_hits(_take(x0, i), _take(y0, i), dx[i], dy[i], self.cx, self.cy, self.ex,
                                        self.ey)
            else:
                sides1 = None
            x0, y0, below0, sides0 = x1, y1, below1, sides1

    def _sides(self, point, out, size):
        """``(x >= x_lo, x <= x_hi, y >= y_lo, y <= y_hi)`` of end points against the grown box."""
        (x, y), (x_lo, x_hi, y_lo, y_hi) = point, self.box_lo_hi
        if np.ndim(x) == 0:  # the base
            return tuple(np.full(size, v) for v in (x >= x_lo, x <= x_hi, y >= y_lo, y <= y_hi))
        return (np.greater_equal(x, x_lo, out=out[0][:size]), np.less_equal(x, x_hi, out=out[1][:size]),
                np.greater_equal(y, y_lo, out=out[2][:size]), np.less_equal(y, y_hi, out=out[3][:size]))

    def _ground_dense(self, ws, size, x0, y0, x1, y1, dy, below0, below1, hit):
        """:func:`_ground_hits` of all segments of a chunk into ``hit``, in the workspace's buffers (the same
        operations in the same order, so the same bits)."""
        hx, hw = self.hx, self.hw
        f1, f2 = ws.f[0][:size], ws.f[1][:size]
        b1, b2 = ws.b[1][:size], ws.b[2][:size]
        # end point 1 in the solid: below1 & ~(|x1 - hx| < hw & y1 > -hd)
        xr1 = np.subtract(x1, hx, out=f1)
        np.less(np.abs(xr1, out=f2), hw, out=b1)
        b1 &= np.greater(y1, self.neg_hd, out=b2)
        np.greater(below1, b1, out=b1)  # below1 & ~in_hole (for booleans a > b is a & ~b)
        hit |= b1
        # crossing y = 0 outside the opening: |(x1 - hx) y0 - (x0 - hx) y1| >= hw |dy|
        crosses = np.not_equal(below0, below1, out=b1)
        if not crosses.any():
            return
        xr1 *= y0
        xr0 = np.subtract(x0, hx, out=f2)
        xr0 *= y1
        xr1 -= xr0
        num = np.abs(xr1, out=f1)
        lim = np.abs(dy, out=f2)
        lim *= hw
        crosses &= np.greater_equal(num, lim, out=b2)
        hit |= crosses


def _take(a, i):
    """``a[i]``, or the scalar 0 for the base (``a`` is None)."""
    return 0.0 if a is None else a[i]


def _ground_hits(x0, y0, x1, y1, dy, hx, hw, hd):
    """Exact ground-with-hole test of gathered segments (the formulas of :func:`segment_hits_ground`)."""
    below0 = y0 < 0
    below1 = y1 < 0
    hit = below1 & ~((np.abs(x1 - hx) < hw) & (y1 > -hd))  # end point 1 in the solid
    # end point 0 needs no test: it is the previous link's end point 1 (tested then), or the base (0, 0)
    crosses = below0 != below1
    num = np.abs((x1 - hx) * y0 - (x0 - hx) * y1)  # (x_c - h)(y0 - y1)
    hit |= crosses & (num >= hw * np.abs(dy))
    return hit


def _box_hits(x0, y0, dx, dy, cx, cy, ex, ey):
    """Exact separating-axis test of gathered segments (the formulas of :func:`segment_hits_box`)."""
    adx = np.abs(dx)
    ady = np.abs(dy)
    ux = cx - (x0 + dx * 0.5)
    uy = cy - (y0 + dy * 0.5)
    box = np.abs(ux) <= adx * 0.5 + ex
    box &= np.abs(uy) <= ady * 0.5 + ey
    box &= np.abs(dx * uy - dy * ux) <= adx * ey + ady * ex
    return box


def clip_segment_to_box(p0, p1, box):
    """Scalar Liang-Barsky clip of one segment to a closed box: the slow reference of the box test.

    Used by the tests and the benchmark as the per-segment baseline of
    :func:`segment_hits_box`.

    Parameters
    ----------
    p0, p1 : (float, float)
        Segment end points.
    box : (x_min, y_min, x_max, y_max)

    Returns
    -------
    hit : bool
        Whether the segment touches the box.
    length : float
        Length of the part of the segment inside the box (0 without a hit).
    """
    (x0, y0), (x1, y1) = p0, p1
    dx, dy = x1 - x0, y1 - y0
    t0, t1 = 0.0, 1.0
    for p, q in ((-dx, x0 - box[0]), (dx, box[2] - x0), (-dy, y0 - box[1]), (dy, box[3] - y0)):
        if p == 0.0:
            if q < 0:
                return False, 0.0
            continue
        r = q / p
        if p < 0:
            t0 = max(t0, r)
        else:
            t1 = min(t1, r)
        if t0 > t1:
            return False, 0.0
    return True, (t1 - t0) * float(np.hypot(dx, dy))
