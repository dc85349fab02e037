"""Scene and demonstrations of the table-wiping task (thesis 4.2): pick up a sponge, wipe the empty table.

Scene (base frame of the iiwa 14, metres): the table top is the plane
``z = table_height`` in front of the robot; the wiping area is about
0.3 x 0.6 m centred at ``(0.55, 0)``; the sponge waits at :data:`SPONGE_PICK`
beside it.  The sponge, once picked up, is modelled as a sphere of radius
``sponge_radius`` whose centre sits ``sponge_offset`` below the flange on the
tool axis (the flange points down), so it touches the table when its centre
is at ``table_height + sponge_radius``.

A demonstration (kinesthetic-teaching style, synthesised in task space):

1. from above the sponge, go down to it and rest on it (grasp), lift it;
2. move over the start of the wiping area, put the sponge down;
3. wipe ``n_strokes`` strokes to and fro along y while drifting in +x (a smooth
   zig-zag over the area, in contact with the table throughout);
4. lift off and move back up.

Segments are minimum-jerk between via points (human reaching is close to
minimum jerk), the wiping is a cosine sweep in y with a minimum-jerk drift in
x.  Every demonstration draws its own timing, stroke amplitude, start and end
of the drift, a small rotation of the stroke direction, lift heights and tool
yaw (:data:`DEMO_VARIATION`), so the three demonstrations differ as a
person's would.  The flange path is mapped to joints by damped-least-squares
IK warm-started along the path (:func:`mpadapt.kinematics.iiwa14_ik_path`).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..kinematics import REST_POSTURE, iiwa14_ik, iiwa14_ik_path
from ..primitives import RBFBasis, learn_demo_policy, min_jerk

__all__ = ["SPONGE_PICK", "AREA_CENTER", "AREA_SIZE", "DEMO_VARIATION", "down_rotation", "sample_demo_params",
           "sponge_path", "synthesize_demos", "cached_demos"]

#: Where the sponge waits on the table (x, y) [m].
SPONGE_PICK = (0.40, -0.42)
#: Centre (x, y) and size (along x, along y) of the wiping area [m].
AREA_CENTER = (0.55, 0.0)
AREA_SIZE = (0.3, 0.6)

#: Uniform ranges of the per-demonstration variation (lengths in m, phases in [0, 1], angles in deg).
DEMO_VARIATION = {
    "t_touch": (0.07, 0.09),     # sponge reached
    "t_lift": (0.17, 0.19),      # sponge lifted
    "t_above": (0.25, 0.27),     # over the start of the wiping area
    "t_down": (0.30, 0.32),      # sponge on the table, wiping starts
    "t_up": (0.86, 0.88),        # wiping ends, lift-off done at t_up + 0.06
    "amplitude": (0.21, 0.27),   # half length of a stroke along y
    "x_start": (0.41, 0.49),     # drift in x from ...
    "x_end": (0.61, 0.69),       # ... to
    "y_shift": (-0.03, 0.03),    # centre of the strokes in y
    "angle": (-8.0, 8.0),        # rotation of the stroke direction about z
    "lift": (0.09, 0.13),        # height of the sponge over the table when carried
    "yaw": (-6.0, 6.0),          # tool yaw about the vertical
    "pick_jitter": (-0.01, 0.01),
}


def down_rotation(yaw):
    """Flange orientations pointing straight down with a yaw about the vertical.

    Parameters
    ----------
    yaw : array, shape (n,)
        [rad].

    Returns
    -------
    R : array, shape (n, 3, 3)
        ``Rz(yaw) Rx(pi)``: the flange z-axis is ``-e_z``.
    """
    yaw = np.atleast_1d(np.asarray(yaw, dtype=float))
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.zeros(yaw.shape + (3, 3))
    R[:, 0, 0], R[:, 0, 1] = c, s
    R[:, 1, 0], R[:, 1, 1] = s, -c
    R[:, 2, 2] = -1.0
    return R


def _min_jerk(s):
    """:func:`mpadapt.primitives.min_jerk` on [0, 1], clipped outside."""
    return min_jerk(np.clip(s, 0.0, 1.0))


def sample_demo_params(n_demos, rng, variation=None):
    """Draw the variation of ``n_demos`` demonstrations.

    Parameters
    ----------
    n_demos : int
    rng : numpy.random.Generator
    variation : mapping, optional
        Ranges as :data:`DEMO_VARIATION` (the default).

    Returns
    -------
    list of dict
        One mapping of the keys of ``variation`` to floats per demonstration.
    """
    v = DEMO_VARIATION if variation is None else variation
    draws = {k: rng.uniform(*r, size=n_demos) for k, r in v.items()}
    return [{k: float(d[i]) for k, d in draws.items()} for i in range(n_demos)]


def sponge_path(params, t, contact_z, n_strokes):
    """Sponge-centre positions of one demonstration.

    Parameters
    ----------
    params : mapping
        One entry of :func:`sample_demo_params`.
    t : array, shape (n_steps,)
        Phases in [0, 1].
    contact_z : float
        Height of the sponge centre when the sponge rests on the table [m].
    n_strokes : int
        Strokes along y (half periods of the to-and-fro motion).

    Returns
    -------
    p : array, shape (n_steps, 3)
    """
    p = params
    pick = np.array([SPONGE_PICK[0] + p["pick_jitter"], SPONGE_PICK[1] - p["pick_jitter"], contact_z])
    lift = np.array([0.0, 0.0, p["lift"]])
    ang = np.deg2rad(p["angle"])
    along = np.array([-np.sin(ang), np.cos(ang), 0.0])  # stroke direction (y rotated by angle)
    drift = np.array([np.cos(ang), np.sin(ang), 0.0])
    centre = np.array([AREA_CENTER[0], AREA_CENTER[1] + p["y_shift"], contact_z])

    def wipe(s):  # s in [0, 1] over the wiping phase -> (n, 3)
        x = p["x_start"] + (p["x_end"] - p["x_start"]) * _min_jerk(s)
        y = -p["amplitude"] * np.cos(np.pi * n_strokes * s)
        return centre + (x - AREA_CENTER[0])[:, None] * drift + y[:, None] * along

    start = wipe(np.zeros(1))[0]
    end = wipe(np.ones(1))[0]
    home = np.array([AREA_CENTER[0] - 0.1, -0.15, contact_z + 0.2])
    t_off = p["t_up"] + 0.06
    # via points (phase, position); min-jerk between consecutive ones, rest at each
    vias = [(0.0, pick + 1.6 * lift), (p["t_touch"], pick), (p["t_touch"] + 0.03, pick), (p["t_lift"], pick + lift),
            (p["t_above"], start + lift), (p["t_down"], start)]
    out = np.empty((t.size, 3))
    for (t0, a), (t1, b) in zip(vias[:-1], vias[1:], strict=True):
        m = (t >= t0) & (t <= t1)
        out[m] = a + (b - a) * _min_jerk((t[m] - t0) / (t1 - t0))[:, None]
    m = (t > p["t_down"]) & (t < p["t_up"])
    out[m] = wipe((t[m] - p["t_down"]) / (p["t_up"] - p["t_down"]))
    for (t0, a), (t1, b) in (((p["t_up"], end), (t_off, end + lift)), ((t_off, end + lift), (1.0, home))):
        m = (t >= t0) & (t <= t1)
        out[m] = a + (b - a) * _min_jerk((t[m] - t0) / (t1 - t0))[:, None]
    return out


def synthesize_demos(n_demos, n_steps, rng, contact_z, sponge_offset, n_strokes=4, variation=None):
    """Three (or more) human-like demonstrations in joint space.

    Parameters
    ----------
    n_demos, n_steps : int
    rng : numpy.random.Generator
    contact_z : float
        Sponge-centre height on the table [m].
    sponge_offset : float
        Sponge centre below the flange along the tool axis [m].
    n_strokes : int
    variation : mapping, optional
        See :func:`sample_demo_params`.

    Returns
    -------
    q : array, shape (n_demos, n_steps, 7)
        Joint trajectories from IK [rad].
    sponge : array, shape (n_demos, n_steps, 3)
        The task-space sponge paths they were made from.

    Raises
    ------
    ValueError
        If IK misses a target by more than 1 mm or 0.01 rad.
    """
    params = sample_demo_params(n_demos, rng, variation)
    t = np.linspace(0.0, 1.0, int(n_steps))
    sponge = np.stack([sponge_path(p, t, contact_z, n_strokes) for p in params])
    flange = sponge + float(sponge_offset) * np.array([0.0, 0.0, 1.0])  # the tool axis points down
    # the tool turns with the arm (its yaw follows the azimuth of the flange), plus the demonstrator's offset
    # (yaw pi is the rest posture's: joint 7 near zero)
    yaw = np.pi + np.arctan2(flange[..., 1], flange[..., 0]) + np.deg2rad([p["yaw"] for p in params])[:, None]
    Rs = down_rotation(yaw.reshape(-1)).reshape(n_demos, t.size, 3, 3)
    rest = REST_POSTURE.copy()
    rest[0] = np.arctan2(SPONGE_PICK[1], SPONGE_PICK[0])  # facing the sponge: one IK branch for every demo
    q0 = iiwa14_ik(flange[:, 0], Rs[:, 0], rest, rest=rest, max_iter=400).q
    res = iiwa14_ik_path(flange, Rs, q0, rest=REST_POSTURE, max_iter=50)
    if res.position_error.max() > 1e-3 or res.rotation_error.max() > 1e-2:
        raise ValueError(f"IK of the demonstrations misses by {res.position_error.max():.2g} m, "
                         f"{res.rotation_error.max():.2g} rad")
    return res.q, sponge


@lru_cache(maxsize=16)
def cached_demos(n_demos, n_basis, n_steps, demo_seed, contact_z, sponge_offset, n_strokes, ridge, cov_reg, prior,
                 prior_strength):
    """Basis, demonstrations (joints and sponge), pi_d (the KL target) and the replay Gaussian, cached."""
    basis = RBFBasis(n_basis, n_steps)
    q, sponge = synthesize_demos(n_demos, n_steps, np.random.default_rng(demo_seed), contact_z, sponge_offset,
                                 n_strokes)
    target = learn_demo_policy(basis, q, ridge=ridge, prior=prior, prior_strength=prior_strength, cov_reg=cov_reg)
    replay = learn_demo_policy(basis, q, ridge=ridge, prior="ridge", cov_reg=cov_reg)
    q.flags.writeable = False
    sponge.flags.writeable = False
    return basis, q, sponge, target, replay
