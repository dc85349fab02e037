"""The cases of ``mpadapt bench``: a registry of timed rows, each with a same-run baseline and optional peers.

A case is one entry of :data:`CASES` (:func:`case` registers it): a name, a one-line description,
whether it runs by default, and a function ``run(ctx) -> list[Row]``.  A case that cannot run here
(a task that is not registered yet, a CLI option that does not exist yet) raises :class:`Skip` with
the reason, which the table prints.  Adding a row for a new task is one decorated function.

Timing: every row is timed in this process with BLAS pinned to one thread (the CLI sets the
variables before numpy is imported, re-starting itself if it has to), as the median of
``ctx.iterations`` iterations of the process CPU time (one thread, so one core's work; much less
disturbed by other jobs on a shared machine than the wall clock, which the CSV keeps beside it).  The baseline
of a row (:mod:`.baselines`, straightforward per-sample Python loops) runs in the same process right
after, on fewer iterations or samples, extrapolated linearly where stated.  Peers run in the
interpreter ``ctx.peer_python`` (:mod:`.peers`) with the same sizes and seeds.

The REPS and Adapter rows optimise ``R(x) = -||x - x*||^2`` with ``x* = default_rng(seed).standard_normal(d)``
from ``N(0, I)`` with epsilon = 0.5 (gamma > 0: gamma = 1 and ``pi_d = N(0, I)``), samples from
``default_rng(seed + 1)``, so MushroomRL sees the same problem.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field

import numpy as np

#: the thesis's sizes (params x samples): hole reaching, table wiping, broken joint
THESIS_SIZES = ((60, 250), (400, 500), (50, 2500))
QUICK_SIZES = ((10, 40), (30, 60))
EPSILON = 0.5
GAMMA = 1.0


class Skip(Exception):
    """A case that cannot run here; the message says why (and what would make it run)."""


@dataclass
class Row:
    """One line of the table: our time, the same-run baseline's and the peer's (seconds per unit)."""

    case: str
    what: str
    size: str
    ours_s: float
    ours_wall_s: float = float("nan")
    baseline_s: float = float("nan")
    baseline_note: str = ""
    peer: str = ""
    peer_s: float = float("nan")
    peer_note: str = ""
    unit: str = "iteration"
    x: float = float("nan")  # for scaling rows: samples x steps (or dims)
    series: str = ""

    @property
    def per_second(self):
        return 1.0 / self.ours_s if self.ours_s > 0 else float("nan")

    def as_dict(self):
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["baseline_over_ours"] = self.baseline_s / self.ours_s if self.ours_s > 0 else float("nan")
        d["ours_over_peer"] = self.ours_s / self.peer_s if self.peer_s > 0 else float("nan")
        return d


@dataclass
class Context:
    """What every case gets: sizes, iterations, the peer interpreter (or None), the seed."""

    sizes: tuple = THESIS_SIZES
    iterations: int = 15
    baseline_iterations: int = 2
    quick: bool = False
    peer_python: str | None = None
    seed: int = 0
    hole_samples: int = 2500
    n_steps: int = 200
    rounds: int = 1  # reps with a peer: peer and ours alternate this many times (paired ratios)
    results_dir: str | None = None  # the bench's store (the store case copies its runs if it has some)
    store_from: str | None = None  # store case: the store whose runs are copied
    store_dir: str | None = None  # store case: where the synthetic stores are built and kept (default: a temp dir)
    store_before: str | None = None  # store case: an interpreter with another mpadapt, timed on the same stores
    store_sizes: tuple | None = None  # store case: the store sizes (default 1,000, 3,000 and 10,000 runs)
    log: callable = print
    notes: list = field(default_factory=list)


@dataclass
class Case:
    name: str
    description: str
    run: callable
    default: bool = True


#: name -> Case, in table order
CASES: dict[str, Case] = {}


def case(name, description, default=True):
    """Register ``run(ctx) -> list[Row]`` as the case ``name``."""
    def deco(fn):
        CASES[name] = Case(name, description, fn, default)
        return fn
    return deco


# -------------------------------------------------------------------- timing
clock = time.process_time  # CPU seconds of this process (BLAS pinned to one thread)


def _median_times(step, iterations):
    """Median wall and CPU seconds of ``step()`` (which returns a dict of named CPU times or None)."""
    from .timing import samples

    wall, cpu, named = samples(step, iterations)
    parts = {}
    for times in named:
        for k, v in (times or {}).items():
            parts.setdefault(k, []).append(v)
    return float(np.median(wall)), float(np.median(cpu)), {k: float(np.median(v)) for k, v in parts.items()}


def _quadratic(d, seed):
    return np.random.default_rng(seed).standard_normal(d)


# ----------------------------------------------------------------- peers
def run_peer(ctx, cases):
    """Results of :mod:`.peers` for ``cases`` under ``ctx.peer_python``; None without a peer interpreter."""
    if not ctx.peer_python:
        return None
    script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "peers.py")
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1",
               PYTHONNOUSERSITE="1")
    env.pop("PYTHONPATH", None)
    try:
        proc = subprocess.run([ctx.peer_python, script, json.dumps({"cases": cases})], capture_output=True,
                              text=True, env=env, timeout=3600)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return [{"error": f"peer interpreter {ctx.peer_python!r} failed: {exc}"}] * len(cases)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        return [{"error": f"peer interpreter failed: {tail[:200]}"}] * len(cases)
    out = json.loads(lines[-1])
    note = "peer versions: " + ", ".join(f"{k} {v}" for k, v in out["versions"].items()
                                         if not k.endswith("_error") and v and v != "?")
    if note not in ctx.notes:
        ctx.notes.append(note)
    return out["results"]


def _peer_fields(result, name):
    """(peer, peer_s, peer_note) from one peer result."""
    if result is None:
        return "", float("nan"), "peer not installed (give --peer-python)"
    if "error" in result:
        return name, float("nan"), result["error"]
    times = result.get("times") or []
    note = ""
    if result.get("crashed"):
        c = result["crashed"]
        note = f"{c['error']} at iteration {c['iteration']}"
    return name, (float(np.median(times)) if times else float("nan")), note


# -------------------------------------------------------------------- cases
@case("reps", "REPS (gamma = 0 and gamma > 0): one iteration (ask + tell) and tell alone; peer MushroomRL REPS._update")
def reps_rows(ctx):
    """REPS rows.  With a peer and ``ctx.rounds > 1``, the peer (all sizes) and ours alternate ``rounds`` times;
    each row gives the medians over the rounds and the range of the per-round ratios ours / peer (a paired
    comparison: the machine's slow and fast phases hit both sides of a round alike)."""
    from mpadapt import Gaussian

    from .baselines import loop_reps_tell, loop_sample

    peer_cases = [{"kind": "reps", "d": d, "n": n, "seed": ctx.seed, "iterations": ctx.iterations,
                   "epsilon": EPSILON} for d, n in ctx.sizes]
    rounds = ctx.rounds if ctx.peer_python else 1
    ours, peers = {}, []  # (d, n, gamma) -> [(ask+tell, tell, wall, statuses)] per round; peer results per round
    for _ in range(rounds):
        peers.append(run_peer(ctx, peer_cases))
        for d, n in ctx.sizes:
            for gamma in (0.0, GAMMA):
                ours.setdefault((d, n, gamma), []).append(_time_reps(ctx, d, n, gamma))
    rows = []
    for j, (d, n) in enumerate(ctx.sizes):
        x_star = _quadratic(d, ctx.seed)
        for gamma in (0.0, GAMMA):
            pd = Gaussian(np.zeros(d), np.eye(d))
            # baseline: the same iterations by per-sample loops, fewer of them (once)
            pol = Gaussian(np.zeros(d), np.eye(d))
            brng = np.random.default_rng(ctx.seed + 1)
            b_ask, b_tell = [], []
            for _ in range(ctx.baseline_iterations):
                t0 = clock()
                x = loop_sample(pol, n, brng)
                t1 = clock()
                r = -np.sum((x - x_star) ** 2, axis=1)
                t2 = clock()
                pol, _ = loop_reps_tell(pol, x, r, EPSILON, gamma, pd if gamma else None)
                b_tell.append(clock() - t2)
                b_ask.append(t1 - t0)
            per_round = ours[(d, n, gamma)]
            fields = [_peer_fields(None if p is None else p[j], "MushroomRL REPS._update") for p in peers]
            p_name, _, p_note = fields[0]
            peer_times = np.array([f[1] for f in fields])
            p_s = float(np.median(peer_times)) if np.all(np.isfinite(peer_times)) else float("nan")
            if gamma:
                p_note = (p_note + "; " if p_note else "") + "peer has no KL-to-target term (plain REPS)"
            jit = sum(s == "jitter" for s in per_round[0][3])
            note = f"{jit}/{len(per_round[0][3])} updates needed a covariance repair (jitter)" if jit else ""
            g = "0" if gamma == 0 else f"{gamma:g}"
            size = f"{d}x{n}"
            for k, what in ((0, "ask+tell"), (1, "tell")):
                ours_s = float(np.median([t[k] for t in per_round]))
                row_note = p_note
                if rounds > 1 and np.isfinite(p_s):
                    ratios = np.array([t[k] for t in per_round]) / peer_times
                    row_note = (row_note + "; " if row_note else "") + (
                        f"ours / peer per round: {ratios.min():.2f}-{ratios.max():.2f} ({rounds} paired rounds)")
                base = float(np.median(b_ask) + np.median(b_tell)) if k == 0 else float(np.median(b_tell))
                b_note = "per-sample loops" + (f"; {note}" if note and k == 1 else "")
                rows.append(Row("reps", f"REPS gamma={g} {what}", size, ours_s,
                                float(np.median([t[2] for t in per_round])) if k == 0 else float("nan"),
                                base, b_note, p_name, p_s, row_note))
    return rows


def _time_reps(ctx, d, n, gamma):
    """One round of a REPS row: (median ask+tell, median tell, median wall, update statuses) of a fresh run."""
    from mpadapt import REPS, Gaussian

    x_star = _quadratic(d, ctx.seed)
    pd = Gaussian(np.zeros(d), np.eye(d))
    opt = REPS(Gaussian(np.zeros(d), np.eye(d)), EPSILON, target=pd if gamma else None, gamma=gamma)
    rng = np.random.default_rng(ctx.seed + 1)
    statuses = []

    def step():
        t0 = clock()
        x = opt.ask(n, rng)
        t1 = clock()
        r = -np.sum((x - x_star) ** 2, axis=1)
        t2 = clock()
        statuses.append(opt.tell(x, r)["update"])
        return {"ask": t1 - t0, "tell": clock() - t2}

    wall, _, parts = _median_times(step, ctx.iterations)
    return parts["ask"] + parts["tell"], parts["tell"], wall, statuses


@case("adapter", "Adapter (two sub-policies, joint dual): one iteration (ask + tell) and tell alone")
def adapter_rows(ctx):
    from mpadapt import Adapter, Gaussian

    from .baselines import loop_reps_tell, loop_sample

    rows = []
    d_a = 10
    for d, n in ctx.sizes:
        w_star, a_star = _quadratic(d, ctx.seed), _quadratic(d_a, ctx.seed + 7)
        pd = Gaussian(np.zeros(d), np.eye(d))
        init_a = Gaussian(np.full(d_a, 0.5), 0.0625 * np.eye(d_a))
        opt = Adapter(Gaussian(np.zeros(d), np.eye(d)), init_a, pd, gamma=GAMMA, epsilon_w=EPSILON,
                      epsilon_a=EPSILON)
        rng = np.random.default_rng(ctx.seed + 1)

        def step(opt=opt, n=n, rng=rng, w_star=w_star, a_star=a_star):
            t0 = clock()
            w, a = opt.ask(n, rng)
            t1 = clock()
            r = -np.sum((w - w_star) ** 2, axis=1) - np.sum((a - a_star) ** 2, axis=1)
            t2 = clock()
            opt.tell(w, a, r)
            return {"ask": t1 - t0, "tell": clock() - t2}

        wall, cpu, parts = _median_times(step, ctx.iterations)
        pw, pa = Gaussian(np.zeros(d), np.eye(d)), init_a
        brng = np.random.default_rng(ctx.seed + 1)
        b_ask, b_tell = [], []
        for _ in range(ctx.baseline_iterations):
            t0 = clock()
            w, a = loop_sample(pw, n, brng), loop_sample(pa, n, brng)
            t1 = clock()
            r = -np.sum((w - w_star) ** 2, axis=1) - np.sum((a - a_star) ** 2, axis=1)
            t2 = clock()
            pw, _ = loop_reps_tell(pw, w, r, EPSILON, GAMMA, pd)
            pa, _ = loop_reps_tell(pa, a, r, EPSILON, 0.0)
            b_tell.append(clock() - t2)
            b_ask.append(t1 - t0)
        size = f"{d}+{d_a}x{n}"
        note = "per-sample loops, two separate duals"
        rows.append(Row("adapter", f"Adapter gamma={GAMMA:g} ask+tell", size, parts["ask"] + parts["tell"], wall,
                        float(np.median(b_ask) + np.median(b_tell)), note, "", float("nan"), "no peer"))
        rows.append(Row("adapter", f"Adapter gamma={GAMMA:g} tell", size, parts["tell"], float("nan"),
                        float(np.median(b_tell)), note, "", float("nan"), "no peer"))
    return rows


def _evaluate_row(ctx, task_name, n, label, baseline=None, peer_case=None, peer_name="", **task_kwargs):
    """Rollouts per second of ``task.evaluate(w, a, rng)`` on samples of the initial policies."""
    from mpadapt import tasks

    task = tasks.make(task_name, **task_kwargs)
    rng = np.random.default_rng(ctx.seed)
    w = task.init_policy_w().sample(n, rng)
    a = None if task.activation is None else task.init_policy_a().sample(n, rng)
    task.evaluate(w[:8], None if a is None else a[:8], np.random.default_rng(1))  # warm-up
    wall, cpu, _ = _median_times(lambda: task.evaluate(w, a, np.random.default_rng(1)), max(3, ctx.iterations // 2))
    row = Row(task_name, label, f"{n}x{getattr(task, 'n_steps', '?')}", cpu / n, wall / n, unit="rollout")
    if baseline is not None:
        m = max(2, min(n, 4 if ctx.quick else 20))
        wp = task.combined_weights(w[:m], a[:m], np.random.default_rng(1)) if a is not None else w[:m]
        t0 = clock()
        baseline(task, wp)
        row.baseline_s = (clock() - t0) / m
        row.baseline_note = f"per-sample per-step loop ({m} rollouts, collisions only)"
    if peer_case is not None:
        res = run_peer(ctx, [peer_case])
        row.peer, row.peer_s, row.peer_note = _peer_fields(None if res is None else res[0], peer_name)
    return row


@case("hole_reach",
      "hole reaching: task evaluation throughput (rollouts/s at 200 steps); peer fancy_gym HoleReacherEnv")
def hole_reach_rows(ctx):
    from .baselines import loop_hole_reach_collisions

    n = ctx.hole_samples
    peer = {"kind": "hole_reach", "n_rollouts": 3 if ctx.quick else 10, "n_steps": ctx.n_steps, "seed": ctx.seed}
    return [_evaluate_row(ctx, "hole_reach", n, "hole_reach evaluate", loop_hole_reach_collisions, peer,
                          "fancy_gym HoleReacherEnv", n_steps=ctx.n_steps)]


@case("table_wipe", "table wiping: task evaluation throughput (rollouts/s at 200 steps) and one fig4_5 iteration")
def table_wipe_rows(ctx):
    from mpadapt import tasks

    if "table_wipe" not in tasks.names():
        raise Skip("task 'table_wipe' is not registered yet (mpadapt.tasks.names()); the row appears when it is")
    n = 50 if ctx.quick else 500
    return [_evaluate_row(ctx, "table_wipe", n, "table_wipe evaluate"), _table_wipe_iteration_row(ctx, n)]


def _table_wipe_iteration_row(ctx, n):
    """One fig4_5 iteration: the Adapter's ask (350 weights + 50 activations), the evaluation of the combined
    samples (FK at every step, contact and collision checks) and the tell, as ``mpadapt run`` makes it."""
    from mpadapt import tasks
    from mpadapt.runner import _step, build_optimizer, make_rng

    task = tasks.make("table_wipe")
    optimizer = build_optimizer(task, {"name": "adapter"}, 1e-3, EPSILON, EPSILON, 0.0)
    rng = make_rng(ctx.seed, 0)
    parts = {}

    def step():
        _, _, evaluate_s, update_s = _step(task, optimizer, n, rng)
        parts.setdefault("evaluate", []).append(evaluate_s)
        parts.setdefault("update", []).append(update_s)

    wall, cpu, _ = _median_times(step, max(3, ctx.iterations // 3))
    note = (f"of which sampling + evaluate {np.median(parts['evaluate']) * 1e3:.0f} ms, "
            f"tell {np.median(parts['update']) * 1e3:.0f} ms (wall)")
    return Row("table_wipe", "table_wipe iteration (Adapter, gamma=1e-3)", f"400x{n}", cpu, wall,
               baseline_note=note)


@case("scaling", "iteration time (Adapter ask + hole-reaching evaluate + tell) against samples, steps and dims")
def scaling_rows(ctx):
    from mpadapt import Adapter, tasks

    if ctx.quick:
        samples, steps, bases = (50, 100, 200), (50, 100), (5, 8)
    else:
        samples, steps, bases = (250, 500, 1000, 2000), (100, 200, 400), (5, 10, 20)
    rows = []

    def one(n, n_steps, n_basis, series):
        task = tasks.make("hole_reach", n_steps=n_steps, n_basis=n_basis)
        opt = Adapter(task.init_policy_w(), task.init_policy_a(), task.demo_policy, gamma=0.1, epsilon_w=0.25,
                      epsilon_a=0.25)
        rng = np.random.default_rng(ctx.seed + 1)

        def step():
            w, a = opt.ask(n, rng)
            opt.tell(w, a, task.evaluate(w, a, rng)["reward"])

        step()  # warm-up
        wall, cpu, _ = _median_times(step, max(3, ctx.iterations // 3))
        x = {"samples": n * n_steps, "steps": n * n_steps, "dims": task.dim_w + task.dim_a}[series]
        rows.append(Row("scaling", f"iteration vs {series}", f"{n}x{n_steps}, dim {task.dim_w}+{task.dim_a}",
                        cpu, wall, baseline_note="reference: linear in samples x steps (plot)", unit="iteration",
                        x=x, series=series))

    for n in samples:
        one(n, steps[-1] if ctx.quick else 200, 10 if not ctx.quick else bases[-1], "samples")
    for t in steps:
        one(samples[1], t, 10 if not ctx.quick else bases[-1], "steps")
    for b in bases:
        one(samples[1], steps[-1] if ctx.quick else 200, b, "dims")
    for series in ("samples", "steps"):
        pts = [(r.x, r.ours_s) for r in rows if r.series == series]
        if len(pts) >= 2:
            xs, ys = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
            slope = float(np.polyfit(xs, ys, 1)[0])
            ctx.notes.append(f"scaling with samples x steps ({series} varied): time ~ (samples x steps)^{slope:.2f}")
    return rows


@case("reproduction", "the whole thesis reproduction: `mpadapt report --run-missing` from an empty store",
      default=False)
def reproduction_rows(ctx):
    exe = [sys.executable, "-m", "mpadapt.cli.main"]
    help_text = subprocess.run(exe + ["report", "--help"], capture_output=True, text=True, timeout=300).stdout
    if "--run-missing" not in help_text:
        raise Skip("`mpadapt report` has no --run-missing option yet; the row appears when it has")
    only = ["--only", "fig3_3", "table3_3"] if ctx.quick else []  # --quick: one small sweep (6 runs), seconds
    with tempfile.TemporaryDirectory() as store:
        t0 = time.perf_counter()
        proc = subprocess.run(exe + ["report", "--run-missing", "--results-dir", store, *only], capture_output=True,
                              text=True)
        wall = time.perf_counter() - t0
    note = "" if proc.returncode == 0 else f"exit {proc.returncode}: {(proc.stderr.strip().splitlines() or [''])[-1]}"
    what = "fig3_3 and table3_3 only (--quick)" if ctx.quick else "all figures"
    return [Row("reproduction", "mpadapt report --run-missing (empty store)", what, wall,
                baseline_note=note or ("" if ctx.quick else "target < 300 s on 2 cores"), unit="reproduction")]


@case("store", "the result store at 1,000-10,000 runs: ls cold/warm/filtered, the report's selection, a sweep's "
               "skip check, verify (synthetic stores of real runs)", default=False)
def store_rows_case(ctx):
    from .store_bench import store_rows

    try:
        return store_rows(ctx, Row)
    except ValueError as exc:
        raise Skip(str(exc)) from None


# --------------------------------------------------------------- output
def fmt_time(s):
    if not s == s:
        return "-"
    if s >= 1.0:
        return f"{s:.2f} s"
    if s >= 1e-3:
        return f"{s * 1e3:.2f} ms"
    return f"{s * 1e6:.1f} us"


def table_lines(rows):
    """The table as lines of Markdown (also what the terminal shows)."""
    head = ["row", "size", "ours (CPU)", "rollouts/s", "baseline loop", "baseline / ours", "peer", "ours / peer",
            "notes"]
    out = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    for r in rows:
        rate = f"{1.0 / r.ours_s:,.0f}" if r.unit == "rollout" else ""
        base = fmt_time(r.baseline_s)
        q = r.baseline_s / r.ours_s
        ratio = (f"{q:,.0f}x" if q >= 10 else f"{q:.1f}x") if q == q else "-"
        peer = f"{fmt_time(r.peer_s)}" if r.peer_s == r.peer_s else "-"
        pr = f"{r.ours_s / r.peer_s:.3g}" if r.peer_s == r.peer_s else "-"
        notes = "; ".join(x for x in (r.baseline_note, (r.peer + ": " if r.peer and r.peer_note else "")
                                      + r.peer_note if r.peer_note else "") if x)
        out.append(f"| {r.what} | {r.size} | {fmt_time(r.ours_s)}/{r.unit} | {rate} | {base} | {ratio} | {peer} | "
                   f"{pr} | {notes} |")
    return out


def scaling_figure(rows):
    """matplotlib Figure: iteration time against samples x steps (two series) and against dims, and the store's
    operations against the number of runs (whichever of these rows there are)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    iteration = any(r.series in ("samples", "steps", "dims") for r in rows)
    store = any(r.series.startswith("store: ") for r in rows)
    n = 2 * iteration + store
    fig, axes = plt.subplots(1, n, figsize=(5 * n + (1.5 if store else 0), 4), squeeze=False)
    axes = list(axes[0])
    if iteration:
        _iteration_panels(axes.pop(0), axes.pop(0), rows)
    if store:
        _store_panel(axes.pop(0), rows)
    fig.tight_layout()
    return fig


def _iteration_panels(ax, ax_dims, rows):
    from matplotlib.ticker import FuncFormatter, NullFormatter

    from ..plot_style import plain_log_ticks

    ticks = set()
    for series, marker in (("samples", "o"), ("steps", "s")):
        pts = sorted((r.x, r.ours_s) for r in rows if r.series == series)
        if not pts:
            continue
        xs, ys = np.array(pts).T
        ticks.update(xs.tolist())
        ax.loglog(xs, ys * 1e3, marker + "-", label=f"{series} varied")
        if series == "samples":
            ax.loglog(xs, ys[-1] * 1e3 * xs / xs[-1], "k:", label="linear in samples x steps")
    # plain numbers on the log axes (ms: 2, 3, 5, 10; samples x steps at the measured points: 50k, 100k)
    plain_log_ticks(ax.yaxis)
    if ticks:
        ax.set_xticks(sorted(ticks))
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v / 1e3:g}k"))
        ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("samples x steps")
    ax.set_ylabel("iteration time [ms]")
    ax.set_title("Adapter + hole reaching: one iteration")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    pts = sorted((r.x, r.ours_s) for r in rows if r.series == "dims")
    if pts:
        xs, ys = np.array(pts).T
        ax_dims.plot(xs, ys * 1e3, "o-")
    ax_dims.set_xlabel("dim_w + dim_a")
    ax_dims.set_ylabel("iteration time [ms]")
    ax_dims.set_title("against dimensions (fixed samples x steps)")
    ax_dims.grid(True, alpha=0.3)


def _store_panel(ax, rows):
    """Seconds per store operation against runs in the store (log-log), ours solid and --store-before dashed,
    with a line of slope one (time proportional to runs) through the largest cold ls."""
    from matplotlib.ticker import FuncFormatter, NullFormatter

    from ..plot_style import plain_log_ticks

    store = [r for r in rows if r.series.startswith("store: ") and r.what != "skip check cold"]
    ticks = sorted({r.x for r in store})
    for k, what in enumerate(dict.fromkeys(r.what for r in store)):
        mine = sorted((r.x, r.ours_s, r.peer_s) for r in store if r.what == what)
        xs, ys, before = np.array(mine).T
        line, = ax.loglog(xs, ys, "o-", color=f"C{k}", label=what)
        if np.isfinite(before).any():
            ax.loglog(xs, before, "x--", color=line.get_color(), alpha=0.6)
    cold = sorted((r.x, r.ours_s) for r in store if r.what == "ls cold")
    if cold:
        xs = np.array(ticks, float)
        ax.loglog(xs, cold[-1][1] * xs / cold[-1][0], "k:", label="proportional to runs")
    if any(np.isfinite(r.peer_s) for r in store):
        ax.plot([], [], "kx--", alpha=0.6, label="before (--store-before)")
    plain_log_ticks(ax.yaxis)
    ax.set_xticks(ticks)
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:,.0f}"))
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("runs in the store")
    ax.set_ylabel("CPU time [s]")
    ax.set_title("the result store: one call")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(True, which="both", alpha=0.3)
