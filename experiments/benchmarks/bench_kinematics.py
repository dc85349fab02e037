"""Benchmark: forward kinematics of the KUKA LBR iiwa 14 on a (n_samples, n_steps, 7) batch, one core.

Run ``python experiments/benchmarks/bench_kinematics.py [--samples 500] [--n-steps 200] [--repeats 15]``.
Pins BLAS to one thread (and sets the CLI's malloc) before numpy is imported and times, in the same
run on the same random configurations:

- ``iiwa14_flange(q)``: the float64 closed-form kernel (the reference path);
- ``iiwa14_flange_fast(q)``: the same kernel in float32 (the optimiser's path);
- ``iiwa14_tool_positions(q, offset, dtype)``: positions only of a point on the
  flange (a backward recursion on one vector), float64 and float32;
- batched 4x4 homogeneous products (``T = T @ T_i`` over the batch) in float64
  and float32, the obvious vectorised alternative the kernel was chosen over;
- a naive per-configuration loop (seven 4x4 DH products per configuration with
  numpy), on a few configurations, extrapolated.

Prints best and median wall time, best CPU time of the process (less disturbed by
other jobs on a shared machine), rollouts/s (one rollout = one sample's
``n_steps`` configurations) and the ratios, plus the float32 path's maximum error
against float64.  Not a test.
"""

from mpadapt.process import prepare_process

prepare_process()  # one BLAS thread and the CLI's malloc settings, before numpy loads

import argparse  # noqa: E402
import os  # noqa: E402

import numpy as np  # noqa: E402

from mpadapt.experiments.benchmarks.timing import timed  # noqa: E402
from mpadapt.kinematics import (  # noqa: E402
    DH_ALPHA,
    DH_D,
    dh_transform,
    iiwa14_flange,
    iiwa14_flange_fast,
    iiwa14_tool_positions,
    random_configurations,
)


def batched_matrix_fk(q):
    """Flange pose by batched 4x4 products, in the dtype of ``q``: positions (..., 3), rotations (..., 3, 3)."""
    c, s = np.cos(q), np.sin(q)
    T = np.zeros(q.shape + (4,), dtype=q.dtype)[..., None].repeat(4, -1)  # (..., 7, 4, 4)
    ca, sa = np.cos(DH_ALPHA).astype(q.dtype), np.sin(DH_ALPHA).astype(q.dtype)
    T[..., 0, 0], T[..., 0, 1], T[..., 0, 2] = c, -s * ca, s * sa
    T[..., 1, 0], T[..., 1, 1], T[..., 1, 2] = s, c * ca, -c * sa
    T[..., 2, 1], T[..., 2, 2], T[..., 2, 3] = sa, ca, DH_D.astype(q.dtype)
    T[..., 3, 3] = 1
    M = T[..., 0, :, :]
    for i in range(1, 7):
        M = M @ T[..., i, :, :]
    return M[..., :3, 3], M[..., :3, :3]


def naive_fk(q):
    """One configuration at a time: the product of seven 4x4 DH transforms."""
    flat = q.reshape(-1, 7)
    pos, rot = np.empty((len(flat), 3)), np.empty((len(flat), 3, 3))
    for k, qk in enumerate(flat):
        T = np.eye(4)
        for i in range(7):
            T = T @ dh_transform(qk[i], DH_D[i], 0.0, DH_ALPHA[i])
        pos[k], rot[k] = T[:3, 3], T[:3, :3]
    return pos, rot


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=500)
    parser.add_argument("--n-steps", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--naive-configs", type=int, default=2000)
    args = parser.parse_args(argv)

    rng = np.random.default_rng(0)
    n, T = args.samples, args.n_steps
    q64 = random_configurations(n * T, rng).reshape(n, T, 7)
    q32 = q64.astype(np.float32)

    iiwa14_flange(q64[:2])  # warm-up
    iiwa14_flange_fast(q32[:2])
    rows = [
        ("iiwa14_flange (float64 kernel)", lambda: iiwa14_flange(q64), args.repeats),
        ("iiwa14_flange_fast (float32 kernel)", lambda: iiwa14_flange_fast(q32), args.repeats),
        ("iiwa14_tool_positions (positions only), float64",
         lambda: iiwa14_tool_positions(q64, (0.0, 0.0, 0.05)), args.repeats),
        ("iiwa14_tool_positions (positions only), float32",
         lambda: iiwa14_tool_positions(q32, (0.0, 0.0, 0.05), dtype=np.float32), args.repeats),
        ("batched 4x4 products, float64", lambda: batched_matrix_fk(q64), max(3, args.repeats // 3)),
        ("batched 4x4 products, float32", lambda: batched_matrix_fk(q32), max(3, args.repeats // 3)),
    ]
    results = {name: timed(fn, reps) for name, fn, reps in rows}
    m = min(args.naive_configs, n * T)
    naive_wall, _, naive_cpu = timed(lambda: naive_fk(q64.reshape(-1, 7)[:m]), 1)
    scale = n * T / m
    results[f"naive per-configuration loop ({m} configs, extrapolated)"] = (
        naive_wall * scale, naive_wall * scale, naive_cpu * scale)

    p64, R64 = iiwa14_flange(q64)
    p32, R32 = iiwa14_flange_fast(q32)
    pm, Rm = batched_matrix_fk(q64)
    pn, Rn = naive_fk(q64.reshape(-1, 7)[:m])

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"samples x steps: {n} x {T} = {n * T:,} configurations, one thread, load average {load:.1f}")
    print(f"{'method':58s} {'best wall':>10s} {'median':>10s} {'best CPU':>10s} {'rollouts/s':>12s}")
    for name, (best, med, cpu) in results.items():
        print(f"{name:58s} {best * 1e3:7.1f} ms {med * 1e3:7.1f} ms {cpu * 1e3:7.1f} ms {n / best:12,.0f}")
    ref = results["iiwa14_flange (float64 kernel)"]
    fast = results["iiwa14_flange_fast (float32 kernel)"]
    print("ratios (best wall / best CPU):")
    for name, (best, _, cpu) in results.items():
        print(f"  {name:56s} {best / fast[0]:7.1f}x / {cpu / fast[2]:7.1f}x  the fast path's time")
    print(f"fast path speed-up over float64 kernel: {ref[0] / fast[0]:.1f}x (CPU {ref[2] / fast[2]:.1f}x)")
    print(f"max |float32 - float64|: position {np.abs(p32 - p64).max():.2e} m, rotation {np.abs(R32 - R64).max():.2e}")
    err_m = max(np.abs(pm - p64).max(), np.abs(Rm - R64).max())
    err_n = max(np.abs(pn - p64.reshape(-1, 3)[:m]).max(), np.abs(Rn - R64.reshape(-1, 3, 3)[:m]).max())
    print(f"max |4x4 products - kernel| (float64): {err_m:.1e}; naive loop: {err_n:.1e}")


if __name__ == "__main__":
    main()
