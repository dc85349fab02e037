"""Same-run baselines of ``mpadapt bench``: straightforward per-sample Python loops doing the same computation.

They are slow on purpose and kept here only to be timed beside the vectorised code (and checked against
it in ``tests/core/test_speed_paths.py``): every row of the bench table gives our time and one of these,
measured in the same run, so that the ratio survives a noisy, shared machine.

- :func:`loop_sample`: ``x_i = mean + L z_i`` one sample at a time;
- :func:`loop_reps_tell`: one REPS step (eq. A.17, A.24-A.26, 2.9): per-sample log densities,
  log-sum-exp and dual derivative as Python sums, Brent's method on ``log eta``, per-sample
  weighted moments (one outer product per sample), eigenvalue repair, then the two info KLs;
- :func:`loop_hole_reach_collisions`: per-sample, per-step forward kinematics and segment tests.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq


def loop_sample(policy, n, rng):
    """``n`` samples of a full-support Gaussian, one ``mean + L z`` at a time (the same draws as ``sample``)."""
    z = rng.standard_normal((int(n), policy.dim))
    chol, mean = policy.chol, policy.mean
    return np.array([mean + chol @ z[i] for i in range(int(n))])


def _loop_logpdf(policy, x):
    chol, mean = policy.chol, policy.mean
    d = policy.dim
    out = np.empty(x.shape[0])
    const = -0.5 * (2.0 * float(np.sum(np.log(np.diag(chol)))) + d * math.log(2.0 * math.pi))
    for i in range(x.shape[0]):
        u = np.linalg.solve(chol, x[i] - mean)
        out[i] = const - 0.5 * float(u @ u)
    return out


def _loop_slope(eta, f, epsilon, gamma):
    tau = gamma + eta
    f_max = max(f)
    total = 0.0
    weighted = 0.0
    for fi in f:
        e = math.exp((fi - f_max) / tau)
        total += e
        weighted += e * (fi - f_max)
    return epsilon + math.log(total / len(f)) - weighted / (total * tau)


def loop_reps_tell(policy, samples, rewards, epsilon, gamma=0.0, target=None):
    """One REPS step by per-sample loops; returns ``(new policy, info dict with eta_w, kl_step, kl_target)``.

    The same mathematics as :meth:`mpadapt.REPS.tell` (without pinned dimensions or the covariance
    limiter).
    """
    from mpadapt.gaussian import Gaussian, repair_covariance

    samples = np.asarray(samples, dtype=float)
    n, d = samples.shape
    f = [float(r) for r in rewards]
    if gamma > 0:
        lt, lq = _loop_logpdf(target, samples), _loop_logpdf(policy, samples)
        f = [f[i] + gamma * (lt[i] - lq[i]) for i in range(n)]  # eq. A.24, numerator of s_i
    spread = max(f) - min(f)
    lo, hi = math.log(spread) - 40.0, math.log(spread) + 25.0
    slope = lambda x: _loop_slope(math.exp(x), f, epsilon, gamma)  # noqa: E731  eq. A.26
    if slope(lo) >= 0:
        x = lo
    elif slope(hi) <= 0:
        x = hi
    else:
        x = brentq(slope, lo, hi, xtol=1e-10, rtol=1e-12)
    eta = math.exp(x)
    tau = gamma + eta
    f_max = max(f)
    phi = [math.exp((fi - f_max) / tau) for fi in f]  # eq. A.17
    total = sum(phi)
    p = [v / total for v in phi]
    mean = np.zeros(d)
    for i in range(n):
        mean += p[i] * samples[i]  # eq. 2.9
    cov = np.zeros((d, d))
    for i in range(n):
        diff = samples[i] - mean
        cov += p[i] * np.outer(diff, diff)
    cov /= max(1.0 - sum(v * v for v in p), 1e-9)  # eq. 2.9, unbiased
    cov, _ = repair_covariance(cov)
    new = Gaussian(mean, cov)
    info = {"eta_w": eta, "kl_step": _loop_kl(new, policy),
            "kl_target": _loop_kl(new, target) if target is not None else float("nan")}
    return new, info


def _loop_kl(p, q):
    """eq. A.5 with an explicit inverse (the textbook formula)."""
    inv = np.linalg.inv(q.cov)
    dm = q.mean - p.mean
    _, ld_q = np.linalg.slogdet(q.cov)
    _, ld_p = np.linalg.slogdet(p.cov)
    return 0.5 * float(ld_q - ld_p + np.trace(inv @ p.cov) + dm @ inv @ dm - p.dim)


def loop_hole_reach_collisions(task, w):
    """Per-sample, per-step collisions of combined weights ``w`` (forward kinematics and segment tests with math)."""
    from mpadapt.tasks.planar import clip_segment_to_box

    q_all = task.joint_trajectories(w)  # (n, T, 5)
    hx, hw, hd = task.hole_x, 0.5 * task.hole_width, task.hole_depth
    box = task.obstacle
    lengths = [float(v) for v in task.link_lengths]

    def solid(x, y):
        return y < 0 and not (abs(x - hx) < hw and y > -hd)

    def seg_ground(x0, y0, x1, y1):
        if solid(x0, y0) or solid(x1, y1):
            return True
        if (y0 >= 0) != (y1 >= 0):
            xc = x0 + (x1 - x0) * y0 / (y0 - y1)
            return abs(xc - hx) >= hw
        return False

    out = np.zeros(q_all.shape[:2], dtype=bool)
    for i in range(q_all.shape[0]):
        for t in range(q_all.shape[1]):
            x0 = y0 = phi = 0.0
            hit = False
            for k in range(len(lengths)):
                phi += q_all[i, t, k]
                x1, y1 = x0 + lengths[k] * math.cos(phi), y0 + lengths[k] * math.sin(phi)
                hit = hit or seg_ground(x0, y0, x1, y1) or (
                    box is not None and clip_segment_to_box((x0, y0), (x1, y1), box)[0])
                x0, y0 = x1, y1
            out[i, t] = hit
    return out


def loop_table_wipe_terms(task, w):
    """Per-sample, per-step Python reference of table wiping's kinematic terms (float64 DH products, boxes only).

    Returns
    -------
    list of (collision, contact_fraction, sum over steps and joints of the squared joint-limit excess)
    """
    import math

    from mpadapt.kinematics import DH_A, DH_ALPHA, DH_D, JOINT_LIMITS, dh_transform

    q_all = task.joint_trajectories(w)  # (n, T, 7)
    z_c, tol, r = task.contact_z, task.contact_tolerance, task.sponge_radius
    contact = set(int(i) for i in task.contact_steps)
    out = []
    for i in range(q_all.shape[0]):
        hit, in_contact, jl = False, 0, 0.0
        for t in range(q_all.shape[1]):
            T = np.eye(4)
            for j in range(7):
                T = T @ dh_transform(q_all[i, t, j], DH_D[j], DH_A[j], DH_ALPHA[j])
                jl += max(abs(q_all[i, t, j]) - JOINT_LIMITS[j], 0.0) ** 2
            p = T[:3, 3] + T[:3, 2] * task.sponge_offset
            for bx, by, yaw, sx, sy, h in task.boxes:
                c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
                dx, dy = p[0] - bx, p[1] - by
                u = max(abs(c * dx + s * dy) - sx / 2, 0.0)
                v = max(abs(-s * dx + c * dy) - sy / 2, 0.0)
                wz = max(p[2] - (task.table_height + h), task.table_height - p[2], 0.0)
                hit = hit or u * u + v * v + wz * wz <= r * r
            if t in contact:
                in_contact += abs(p[2] - z_c) <= tol
        out.append((hit, in_contact / len(contact), jl))
    return out
