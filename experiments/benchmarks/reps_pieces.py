"""Where a REPS ``tell`` spends its time at one size, piece by piece, and what the repair fast paths save.

Run ``python experiments/benchmarks/reps_pieces.py [--size 400x500] [--rounds 6]``.  Pins BLAS to one thread.
Prints (median CPU time of the 15 iterations of a fresh run, the bench's problem):

- ``ask`` (not part of ``tell``; MushroomRL's update is timed without sampling) and its normals alone;
- the pieces of ``tell`` in place (weighted moments, Cholesky, condition estimate, the repair's second
  factorisation, the triangular inverse for ``tr(Sigma_old^-1)``), and the sums that make the floor of a
  step with and without a repair;
- ``tell`` with ``factor_or_repair(suspect=...)`` on and off, alternating ``--rounds`` times (paired);
- ``tell`` as it is and with the exact ``kl_step``'s ``tr(Sigma_old^-1)`` term left out (paired the same way):
  what the exact KL after a repair costs;
- LAPACK ``trtri`` against the blocked ``lower_triangular_inverse``, and ``trsm`` against ``trmm`` with
  the inverse factor (whitening), at the size's dimension;
- what the repair checks decided at each step, against the eigenvalues, and the step's ``kl_step`` with its
  ``jitter tr(Sigma_old^-1) / 2`` term, sample estimate and ESS (:func:`verdicts`);
- how many dual evaluations a ``tell`` takes: REPS's Newton search, and the Adapter's joint Newton steps
  on hole reaching.

Not a test; docs/performance.md quotes it.
"""

from mpadapt.process import prepare_process

prepare_process()  # one BLAS thread and the CLI's malloc settings, before numpy loads

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy.linalg import blas, lapack, solve_triangular  # noqa: E402

from mpadapt import REPS, Gaussian  # noqa: E402
from mpadapt import dual as D  # noqa: E402
from mpadapt import gaussian as G  # noqa: E402
from mpadapt import reps as R  # noqa: E402
from mpadapt.experiments.benchmarks.timing import samples  # noqa: E402

clock = time.process_time


def _problem(d, n):
    """The bench's REPS problem: (optimiser, reward function, rng)."""
    x_star = np.random.default_rng(0).standard_normal(d)
    return REPS(Gaussian(np.zeros(d), np.eye(d)), 0.5), (lambda x: -np.sum((x - x_star) ** 2, axis=1)), \
        np.random.default_rng(1)


def pieces(d, n, iterations=15):
    """Median CPU seconds of each piece of ``tell``, measured on the states of a real run."""
    opt, reward, rng = _problem(d, n)
    times = {}

    def tick(key, t0):
        t = clock()
        times.setdefault(key, []).append(t - t0)
        return t

    spare = np.random.default_rng(99)  # normals for timing alone, leaving the run's stream as it is
    for _ in range(iterations):
        t = clock()
        x = opt.ask(n, rng)
        t = tick("ask (not part of tell): normals, trmm, copy of the samples", t)
        spare.standard_normal((n, d))
        tick("  of which the normals alone", t)
        r = reward(x)
        z = opt._asked.of(x, opt.policy)
        p = R.normalised_weights(r, R.solve_dual(r, 0.5)[0])
        t = clock()
        mean, cov = G.weighted_moments(x, p)
        t = tick("weighted moments (centring, scaling, syrk)", t)
        chol, _ = G._potrf(cov)
        t = tick("Cholesky (potrf)", t)
        anorm = G._norm_inf(cov)
        lapack.dpocon(chol, anorm, uplo="L")
        t = tick("condition estimate (norm + pocon)", t)
        G._eig_min_upper(chol, 6)
        G._eig_max_lower(cov)
        t = tick("eigenvalue bounds (<= 6 inverse, 3 power steps)", t)
        G._jittered(cov, G._bounded_jitter(cov, 1e-12, anorm))
        t = tick("jittered copy + its Cholesky", t)
        G._sum_of_squares(G.lower_triangular_inverse(opt.policy.chol))
        t = tick("tr(Sigma_old^-1): triangular inverse, ||.||_F^2", t)
        np.einsum("ij,ij->i", z, z)
        np.array_equal(x, x.copy())
        t = tick("normals: ||z||^2, pristine check", t)
        status = opt.tell(x, r)["update"]
        tick(f"the whole tell, steps with update {status!r}", t)
    return {k: float(np.median(v)) for k, v in times.items()}


def _no_suspect_path():
    """Patch: ``factor_or_repair`` without its suspect path; returns the undo."""
    real = R.factor_or_repair
    R.factor_or_repair = lambda cov, **k: real(cov, **{**k, "suspect": False})
    return lambda: setattr(R, "factor_or_repair", real)


def _no_inverse_trace():
    """Patch: ``tr(Sigma_old^-1)`` taken as 0, i.e. ``kl_step`` without its exact term after a repair (wrong by
    ``jitter tr(Sigma_old^-1)``; only ``info`` changes, not the step); returns the undo."""
    real = Gaussian.inverse_trace
    Gaussian.inverse_trace = lambda self: 0.0
    return lambda: setattr(Gaussian, "inverse_trace", real)


def paired_tells(d, n, rounds, variant, iterations=15):
    """Median ``tell`` CPU seconds of fresh runs as they are and with ``variant`` (a patch that returns its undo),
    alternating ``rounds`` times: ``(as is, variant)``, arrays of shape (rounds,)."""
    out = {"as is": [], "variant": []}
    for _ in range(rounds):
        for mode in out:
            undo = variant() if mode == "variant" else (lambda: None)
            try:
                opt, reward, rng = _problem(d, n)
                tells = []
                for _ in range(iterations):
                    x = opt.ask(n, rng)
                    r = reward(x)
                    t0 = clock()
                    opt.tell(x, r)
                    tells.append(clock() - t0)
            finally:
                undo()
            out[mode].append(float(np.median(tells)))
    return np.array(out["as is"]), np.array(out["variant"])


def _print_pair(label, on, off):
    print(f"{label}, per round: {', '.join(f'{v:.3f}' for v in on / off)} "
          f"(median {np.median(on / off):.3f}; medians {1e3 * np.median(on):.2f} / {1e3 * np.median(off):.2f} ms)")


def kernels(d, n, repeats=30):
    """Median CPU seconds of trtri vs the blocked inverse, and trsm vs trmm with the inverse, at (d, n)."""
    rng = np.random.default_rng(2)
    a = np.cov(rng.standard_normal((2 * d, d)).T)
    chol = np.asfortranarray(np.linalg.cholesky(a))
    inv = G.lower_triangular_inverse(chol)
    diff = rng.standard_normal((n, d))

    def med(fn):
        return float(np.median(samples(fn, repeats)[1]))  # CPU seconds

    return {
        "LAPACK trtri": med(lambda: lapack.dtrtri(chol, lower=1)),
        "blocked lower_triangular_inverse": med(lambda: G.lower_triangular_inverse(chol)),
        "whitening by trsm (solve_triangular)": med(lambda: solve_triangular(chol, diff.T, lower=True)),
        "whitening by trmm with L^-1": med(lambda: blas.dtrmm(1.0, inv, diff.T, side=0, lower=1)),
        "||L^-1||_F^2 by np.vdot (copies to C order)": med(lambda: np.vdot(inv, inv)),
        "||L^-1||_F^2 by _sum_of_squares (flat view)": med(lambda: G._sum_of_squares(inv)),
    }


def verdicts(d, n, iterations=15):
    """What the repair checks decided at each step of the bench's run, against the eigenvalues.

    Returns
    -------
    list of dict
        Per step: ``it``, ``update`` (status), ``rcond`` (LAPACK's 1-norm reciprocal condition estimate, or
        None), ``true`` (the 2-norm ratio eig_min / eig_max, or None), ``shifted`` (a shifted Cholesky
        decided), ``kl_step``, ``kl_step_sample`` and ``ess`` of ``info``, and ``trace_term``: the part
        ``jitter tr(Sigma_old^-1) / 2`` of ``kl_step`` (eq. A.5) after a repair (0 without one).
    """
    real_check, real_shifted = G._factor_check, G._clearly_well_conditioned
    step = {}

    def check(cov, min_rcond, margin=1e3, anorm=None):
        chol, verdict = real_check(cov, min_rcond, margin, anorm)
        if chol is not None:
            step["rcond"] = lapack.dpocon(chol, G._norm_inf(cov), uplo="L")[0]
        eig = np.linalg.eigvalsh(cov)
        step["true"] = eig[0] / eig[-1]
        return chol, verdict

    def shifted(*a, **k):
        step["shifted"] = True
        return real_shifted(*a, **k)

    G._factor_check, G._clearly_well_conditioned = check, shifted
    out = []
    try:
        opt, reward, rng = _problem(d, n)
        for it in range(1, iterations + 1):
            step.clear()
            old = opt.policy
            x = opt.ask(n, rng)
            info = opt.tell(x, reward(x))
            jitter = opt.policy.jitter
            out.append({"it": it, "update": info["update"], "rcond": step.get("rcond"), "true": step.get("true"),
                        "shifted": step.get("shifted", False), "kl_step": info["kl_step"],
                        "kl_step_sample": info["kl_step_sample"], "ess": info["ess"],
                        "trace_term": 0.5 * jitter * old.inverse_trace() if jitter > 0.0 else 0.0})  # eq. A.5
    finally:
        G._factor_check, G._clearly_well_conditioned = real_check, real_shifted
    return out


def evaluations(d, n, iterations=15):
    """Mean dual evaluations per ``tell``: REPS's Newton search (this size) and the Adapter's joint dual on hole
    reaching (250 samples, gamma 0.01: the separate start, the Newton steps and the result), with the share of
    Adapter steps Newton decided."""
    from mpadapt import Adapter, tasks
    from mpadapt import adapter as A

    counts = {"reps": 0, "joint": 0, "newton": 0, "adapter_tells": 0}
    real_slope, real_joint, real_newton = D.dual_slope_and_curvature, A.joint_dual, A._projected_newton

    def slope(*a, **k):
        counts["reps"] += 1
        return real_slope(*a, **k)

    def joint(*a, **k):
        counts["joint"] += 1
        return real_joint(*a, **k)

    def newton(*a, **k):
        y = real_newton(*a, **k)
        counts["newton"] += y is not None
        return y

    D.dual_slope_and_curvature, A.joint_dual, A._projected_newton = slope, joint, newton
    try:
        opt, reward, rng = _problem(d, n)
        for _ in range(iterations):
            x = opt.ask(n, rng)
            opt.tell(x, reward(x))
        counts["reps_per_tell"] = counts["reps"] / iterations  # the Adapter below solves REPS duals too
        task = tasks.make("hole_reach")
        ad = Adapter(task.init_policy_w(), task.init_policy_a(), task.demo_policy, gamma=0.01, epsilon_w=0.25,
                     epsilon_a=0.25)
        rng = np.random.default_rng(0)
        for _ in range(30):
            w, a = ad.ask(250, rng)
            ad.tell(w, a, task.evaluate(w, a, rng)["reward"])
            counts["adapter_tells"] += 1
    finally:
        D.dual_slope_and_curvature, A.joint_dual, A._projected_newton = real_slope, real_joint, real_newton
    return counts


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="400x500", help="params x samples (default 400x500)")
    parser.add_argument("--rounds", type=int, default=6, help="paired rounds of each A/B (default 6)")
    args = parser.parse_args(argv)
    d, n = (int(v) for v in args.size.lower().split("x"))
    print(f"REPS tell at {d} x {n}, one BLAS thread, median CPU time of 15 iterations")
    part = pieces(d, n)
    for k, v in part.items():
        print(f"  {k:52s} {1e3 * v:7.3f} ms")
    base = part["weighted moments (centring, scaling, syrk)"] + part["normals: ||z||^2, pristine check"]
    # without repair: one Cholesky and the condition estimate; after a repaired step (suspect): the jittered
    # Cholesky, the bounds that prove the repair, and the inverse for the KL step
    fine = base + part["Cholesky (potrf)"] + part["condition estimate (norm + pocon)"]
    repaired = base + part["jittered copy + its Cholesky"] + part["eigenvalue bounds (<= 6 inverse, 3 power steps)"] \
        + part["tr(Sigma_old^-1): triangular inverse, ||.||_F^2"]
    print(f"  floor of a step without repair: {1e3 * fine:.2f} ms; "
          f"with a repair (suspect path): {1e3 * repaired:.2f} ms")
    _print_pair("tell with suspect / without", *paired_tells(d, n, args.rounds, _no_suspect_path))
    _print_pair("tell with the exact kl_step / without its tr(Sigma_old^-1) term (what exactness after a repair "
                "costs)", *paired_tells(d, n, args.rounds, _no_inverse_trace))
    for k, v in kernels(d, n).items():
        print(f"  {k:52s} {1e3 * v:7.3f} ms")
    print("the repair checks per step (1-norm estimate of LAPACK's pocon, true 2-norm ratio; a step after a "
          "repair is proven from the jittered factor and shows neither), and the step's KL:")
    for v in verdicts(d, n):
        true, rcond = v["true"], v["rcond"]
        seen = "" if true is None else f": pocon {rcond:.2e}, eig_min / eig_max {true:.2e}" if rcond else \
            f": not positive definite, eig_min / eig_max {true:.2e}"
        kl = (f"; kl_step {v['kl_step']:.1f} (of which jitter tr(Sigma_old^-1) / 2: {v['trace_term']:.1f}), sample "
              f"estimate {v['kl_step_sample']:.3f}, ESS {v['ess']:.0f}")
        print(f"  {v['it']:2d} {v['update']}{seen}" + (" (decided by a shifted Cholesky)" if v["shifted"] else "")
              + kl)
    c = evaluations(d, n)
    print(f"REPS dual: {c['reps_per_tell']:.1f} evaluations per tell at {d} x {n}; Adapter on hole reaching: "
          f"{c['joint'] / c['adapter_tells']:.1f} joint-dual evaluations per tell (start, Newton steps, result), "
          f"Newton decided "
          f"{c['newton']} of {c['adapter_tells']} tells")


if __name__ == "__main__":
    main()
