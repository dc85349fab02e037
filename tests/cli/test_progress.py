"""Progress: the event file, the sweep ETA (synthetic clock), the monitor's lines on a terminal and elsewhere."""

import copy
import io
import json
import multiprocessing
import re
import time
from pathlib import Path

import pytest

from mpadapt.cli.progress import EtaEstimator, EventLog, SweepMonitor, job_label, swept_keys
from mpadapt.cli.run import CONF_DIR
from mpadapt.cli.sweep import prevalidate
from mpadapt.experiment import run_id
from mpadapt.store import Store
from tests.cli.event_writers import write_many

SWEEP_2X2 = ["-m", "task=hole_reach", "gamma=0,0.01", "epsilon=0.25,0.5", "n_iterations=5"]


#: command line -> its prevalidated jobs (composed, validated and checked once; the tests reuse a few sweeps)
_PREVALIDATED = {}


def _jobs(tmp_path, *args):
    """``prevalidate(ARGS results_dir=tmp_path)``: composed once per command line, then given ``tmp_path`` (the
    normalised folder the override would give) and its store checked writable, as prevalidate does."""
    if args not in _PREVALIDATED:
        _PREVALIDATED[args] = prevalidate([*args, f"results_dir={tmp_path}"], CONF_DIR)
    folder = str(Path(tmp_path).expanduser().resolve())
    Store(folder).check_writable()
    return [{**copy.deepcopy(cfg), "results_dir": folder} for cfg in _PREVALIDATED[args]]


@pytest.mark.slow  # two writer processes, 1.4-2.0 s
def test_events_of_two_processes_never_mix(tmp_path):
    """2 processes x 400 events of ~380 bytes into one file: every line reads back whole, each writer's in order."""
    path = tmp_path / "events.jsonl"
    path.touch()
    procs = [multiprocessing.get_context("spawn").Process(target=write_many, args=(path, tag, 400))
             for tag in ("a", "b")]
    for p in procs:
        p.start()
    log = EventLog(path)
    seen = []
    while any(p.is_alive() for p in procs):
        seen += log.read()  # reading while they write: only complete lines come back
        time.sleep(0.002)  # leave the writers the cores
    for p in procs:
        p.join()
    seen += log.read()
    assert len(seen) == 800 and len(path.read_text().splitlines()) == 800
    for tag in ("a", "b"):
        assert [e["it"] for e in seen if e["run_id"] == tag] == list(range(400))


def test_an_event_file_that_is_gone_costs_the_writer_nothing(tmp_path):
    EventLog(tmp_path / "nowhere" / "events.jsonl").emit("start", run_id="r")  # another machine: no such folder
    assert EventLog(tmp_path / "nowhere" / "events.jsonl").read() == []


def test_swept_keys_are_the_keys_that_differ_without_the_ones_that_follow(tmp_path):
    jobs = _jobs(tmp_path, *SWEEP_2X2)
    assert swept_keys(jobs) == ["gamma", "epsilon"]  # epsilon_w and epsilon_a follow epsilon
    assert [job_label(j, swept_keys(jobs)) for j in jobs] == [
        "gamma=0 epsilon=0.25", "gamma=0 epsilon=0.5", "gamma=0.01 epsilon=0.25", "gamma=0.01 epsilon=0.5"]
    tasks = _jobs(tmp_path, "-m", "task=toy_gamma,hole_reach", "n_iterations=5")
    assert swept_keys(tasks) == ["task"]  # not every task.* key of two different tasks
    assert swept_keys(_jobs(tmp_path, "task=toy_gamma", "repeats=3")) == []


def _feed(runs, costs, workers=2):
    """Play runs through ``est`` as a launcher with ``workers`` processes would: each unit runs its runs in
    turn, a free worker takes the next unit.  Returns the finish time of each run."""
    free = [0.0] * workers
    events = []
    for unit in runs:
        w = min(range(workers), key=lambda i: free[i])
        for rid in unit:
            events.append((free[w], "start", rid, w))
            free[w] += costs[rid]
            events.append((free[w], "done", rid, w))
    events.sort(key=lambda e: (e[0], e[1] == "start"))
    return events


def _play(est, events, until):
    """Feed ``events`` (time, kind, run, worker) up to and including time ``until`` (finishes before starts)."""
    for t, kind, rid, worker in events:
        if t > until:
            break
        if kind == "start":
            est.start(rid, t, worker)
        else:
            est.finish(rid, t, worker)


def test_sweep_eta_on_a_synthetic_clock_prices_each_configuration_by_its_own_runs():
    """Two workers, configurations A (10 runs of 1 s; the first pays 5 s of warm-up) and B (10 of 2 s); the sweep
    ends at 20 s.  At 10 s, 10 of 20 runs done, the estimate is the truth, 10 s: A's remaining 5 runs at 1 s
    (the warm-up left out), B's 5 at 2 s, each in its own worker.  The first run's time alone would say 30 s."""
    units = [[(f"A{i}", ("0", "30")) for i in range(10)], [(f"B{i}", ("0", "60")) for i in range(10)]]
    costs = {f"A{i}": 1.0 for i in range(10)} | {f"B{i}": 2.0 for i in range(10)}
    costs["A0"] += 5.0
    events = _feed([[rid for rid, _ in u] for u in units], costs)
    assert max(t for t, *_ in events) == 20.0
    est = EtaEstimator(units)
    _play(est, events, 10.0)
    assert len(est.finished) == 10 and est.run_time(("0", "30")) == 1.0
    assert est.eta(10.0) == pytest.approx(10.0)


def test_an_unseen_configuration_is_priced_by_the_one_most_like_it():
    """C (3 s a run) has not started when A (1 s) and half of B (2 s) are done; it shares n_iterations=30 with A,
    so it is priced at A's 1 s: the estimate says 4 s where 12 s are left.  This is the honest limit of an
    estimate from measured runs (the report of the fig3_2 sweep shows how far off it is there)."""
    units = [[(f"A{i}", ("0", "30")) for i in range(4)], [(f"B{i}", ("0", "60")) for i in range(4)],
             [(f"C{i}", ("1", "30")) for i in range(4)]]
    costs = {rid: {"A": 1.0, "B": 2.0, "C": 3.0}[rid[0]] for u in units for rid, _ in u}
    events = _feed([[rid for rid, _ in u] for u in units], costs)
    est = EtaEstimator(units)
    _play(est, [e for e in events if not (e[0] == 4.0 and e[1] == "start")], 4.0)
    assert est.run_time(("1", "30")) == 1.0
    assert est.eta(4.0) == pytest.approx(4.0)  # B2, B3 (4 s) on one worker, C (4 x 1 s) on the idle one
    assert max(t for t, *_ in events) - 4.0 == pytest.approx(12.0)


def test_sweep_eta_uses_the_workers_it_saw_and_the_tail_of_one_long_unit():
    """A last unit of 5 runs of 3 s, left to one worker while the other is idle, takes 15 s, not 7.5."""
    units = [[(f"A{i}", ("a",)) for i in range(2)], [(f"B{i}", ("b",)) for i in range(6)]]
    est = EtaEstimator(units)
    est.start("A0", 0.0, 0)
    est.start("B0", 0.0, 1)
    est.finish("A0", 1.0, 0)
    est.start("A1", 1.0, 0)
    est.finish("A1", 2.0, 0)
    est.finish("B0", 3.0, 1)
    assert est.workers == 2
    assert est.eta(3.0) == pytest.approx(15.0)
    est.start("B1", 3.0, 1)
    assert est.eta(4.0) == pytest.approx(14.0)  # B1 has run 1 of its 3 s
    est.iteration("B1", 4.0, left_s=0.5)  # its iterations say half a second more
    assert est.eta(4.0) == pytest.approx(12.5)


def _events_2x2(jobs, walls=(0.4, 0.3, 0.5, 0.2)):
    """Events of the 2 x 2 sweep run by 2 workers (pids 1, 2), one run per job, with synthetic times."""
    out, t = [], 100.0
    for i, (job, wall) in enumerate(zip(jobs, walls, strict=True)):
        rid = run_id(job, 0)
        pid = 1 + i % 2
        start = t + i // 2 * 1.0
        out.append({"kind": "start", "t": start, "pid": pid, "run_id": rid})
        out.append({"kind": "done", "t": start + wall, "pid": pid, "run_id": rid, "skipped": False, "wall_s": wall,
                    "reward": -0.5, "kl_target": 100.0 + i, "free": 0.9, "repeat": 0})
    return sorted(out, key=lambda e: e["t"])


def test_a_2x2_sweep_is_five_plain_lines_that_name_the_swept_keys(tmp_path):
    jobs = _jobs(tmp_path, *SWEEP_2X2)
    out = io.StringIO()
    clock = [100.0]
    mon = SweepMonitor(jobs, verbose=1, stream=out, tty=False, clock=lambda: clock[0])
    for ev in _events_2x2(jobs):
        clock[0] = ev["t"]
        mon.handle([ev])
        mon.tick()
    clock[0] = 102.0
    mon.summary()
    lines = out.getvalue().splitlines()
    assert len(lines) == 5, lines
    labels = ["gamma=0 epsilon=0.25", "gamma=0 epsilon=0.5", "gamma=0.01 epsilon=0.25", "gamma=0.01 epsilon=0.5"]
    assert sorted(re.search(r"\] (.*): done in", line)[1] for line in lines[:4]) == labels
    assert lines[0].startswith("[1/4, ~") and " left] " in lines[0] and lines[3].startswith("[4/4] ")
    assert all(not re.search(r"[0-9a-f]{12}", line) for line in lines)  # no run ids at verbose=1
    assert "done in 0.4 s" in out.getvalue()
    assert lines[-1] == "sweep: 4 runs in 2 s (4 made); 0 of 4 in the store"


def test_verbose_2_adds_the_run_id_and_numbers_and_verbose_0_only_warnings(tmp_path):
    jobs = _jobs(tmp_path, *SWEEP_2X2)
    events = _events_2x2(jobs)
    out = io.StringIO()
    SweepMonitor(jobs, verbose=2, stream=out, tty=False).handle(events)
    rid = run_id(jobs[0], 0)
    assert f"gamma=0 epsilon=0.25: done in 0.4 s: reward -0.5, KL(pi||pi_d) 100, collision free 90.0 % (run {rid})" \
        in out.getvalue()
    quiet = io.StringIO()
    done = next(e for e in events if e["kind"] == "done" and e["run_id"] == rid)
    damaged = dict(done, damaged="eval.parquet is missing", quarantined="/s/runs/.corrupt/x")
    SweepMonitor(jobs, verbose=0, stream=quiet, tty=False).handle([events[0], damaged])
    (line,) = quiet.getvalue().splitlines()
    assert line.startswith("mpadapt: warning: gamma=0 epsilon=0.25 run ") and "eval.parquet is missing" in line
    loud = io.StringIO()
    SweepMonitor(jobs, verbose=1, stream=loud, tty=False).handle([events[0], damaged])
    assert "was damaged (eval.parquet is missing); moved to /s/runs/.corrupt/x and recomputed: done" in loud.getvalue()


def test_skipped_runs_of_a_sweep_are_counted_not_listed(tmp_path):
    jobs = _jobs(tmp_path, *SWEEP_2X2)
    out = io.StringIO()
    mon = SweepMonitor(jobs, verbose=1, stream=out, tty=False)
    for i, job in enumerate(jobs):
        mon.handle([{"kind": "done", "t": 1.0 + i, "pid": 1, "run_id": run_id(job, 0), "skipped": True,
                     "by_other": i == 3, "repeat": 0}])
    mon.summary()
    (line,) = out.getvalue().splitlines()
    assert re.fullmatch(r"sweep: 4 runs in \d+ s \(0 made, 3 already in the store, 1 made by another process\); "
                        r"0 of 4 in the store", line), line


def test_on_a_terminal_the_sweep_is_one_live_line(tmp_path):
    jobs = _jobs(tmp_path, *SWEEP_2X2)
    out = io.StringIO()
    clock = [100.0]
    mon = SweepMonitor(jobs, verbose=1, stream=out, tty=True, clock=lambda: clock[0])
    events = _events_2x2(jobs)
    for ev in events[:3]:  # two started, one done
        clock[0] = ev["t"]
        mon.handle([ev])
        mon.tick()
    text = out.getvalue()
    assert "\r" in text and "sweep 1/4 |" in text and "runs/s" in text
    assert "now: gamma=0 epsilon=0.25" in text.split("\r")[-1]  # the run in flight, by its swept keys
    assert "[1/4] gamma=0 epsilon=0.5: done in 0.3 s" in text
    mon.stop()
    assert len([line for line in out.getvalue().split("\n") if line.strip("\r ")]) <= 6


def test_a_single_long_run_shows_its_iterations(tmp_path, monkeypatch):
    """Plain output: the first iteration line after 2 s, then one every 10 s; none for a run shorter than that."""
    (job,) = _jobs(tmp_path, "task=hole_reach", "n_iterations=40")
    rid = run_id(job, 0)
    out = io.StringIO()
    mon = SweepMonitor([job], verbose=1, stream=out, tty=False)
    mon.handle([{"kind": "start", "t": 0.0, "pid": 1, "run_id": rid}])
    for it in range(1, 41):  # 0.5 s per iteration
        mon.handle([{"kind": "iter", "t": 0.5 * it, "pid": 1, "run_id": rid, "it": it, "total": 40, "reward": -1.0,
                     "best": -0.5, "kl": 3.0, "left_s": 0.5 * (40 - it)}])
    lines = out.getvalue().splitlines()
    assert [re.search(r"iteration (\d+)/40", line)[1] for line in lines] == ["4", "24"]
    assert "~18 s left" in lines[0]
    monkeypatch.setenv("COLUMNS", "200")
    tty = io.StringIO()
    mon = SweepMonitor([job], verbose=1, stream=tty, tty=True, clock=lambda: 3.0)
    mon.handle([{"kind": "start", "t": 0.0, "pid": 1, "run_id": rid},
                {"kind": "iter", "t": 3.0, "pid": 1, "run_id": rid, "it": 6, "total": 40, "reward": -1.0,
                 "best": -0.5, "kl": 3.0, "left_s": 17.0}])
    mon.tick()
    assert tty.getvalue().split("\r")[-1] == ("task=hole_reach algorithm=adapter gamma=0: iteration 6/40 "
                                              "|##4             | reward -1, KL(pi||pi_d) 3, ~17 s left")


def test_the_monitor_counts_runs_it_hears_nothing_of_in_the_store(tmp_path):
    """A worker on another machine cannot reach the event file; its finished runs still count (from the store)."""
    from mpadapt.experiment import run_one

    jobs = _jobs(tmp_path, "-m", "task=toy_gamma", "gamma=0,1", "n_iterations=2", "n_samples=20",
                 "eval_samples=20")
    clock = [0.0]
    mon = SweepMonitor(jobs, verbose=1, stream=io.StringIO(), tty=False, clock=lambda: clock[0])
    run_one(jobs[1], 0)
    assert mon.n_done() == 0  # counted again every 3 s
    clock[0] = 3.0
    assert mon.n_done() == 1 and mon.status().startswith("1/2 runs")
    assert json.loads(json.dumps(mon.keys)) == ["gamma"]


def test_plain_status_lines_come_at_doubling_intervals(tmp_path):
    """A sweep of 10 minutes without a finished run: status lines at 30, 90, 210 and 450 s (4, not 20)."""
    jobs = _jobs(tmp_path, *SWEEP_2X2)
    out = io.StringIO()
    clock = [0.0]
    mon = SweepMonitor(jobs, verbose=1, stream=out, tty=False, clock=lambda: clock[0])
    at = []
    for t in range(0, 601):
        clock[0] = float(t)
        before = out.getvalue().count("\n")
        mon.tick()
        if out.getvalue().count("\n") > before:
            at.append(t)
    assert at == [30, 90, 210, 450]
    assert out.getvalue().splitlines()[0] == "sweep: 0/4 runs"


def test_jobs_that_give_one_run_are_counted_as_one_run(tmp_path):
    """algorithm=conditioning reads neither n_samples nor n_iterations: `n_samples=10,20` is 2 jobs and 1 run.  The
    monitor counts the run once, names it by what tells runs apart (nothing here, so task, algorithm and gamma,
    not n_samples=10), says nothing of the second job waiting for the first, and closes with the sharing said."""
    jobs = _jobs(tmp_path, "-m", "task=hole_reach", "algorithm=conditioning", "n_samples=10,20")
    (rid,) = {run_id(job, 0) for job in jobs}
    out = io.StringIO()
    clock = [0.0]
    mon = SweepMonitor(jobs, verbose=1, stream=out, tty=False, clock=lambda: clock[0])
    assert (mon.total, mon.keys, mon.single) == (1, [], True)
    assert sum(len(unit) for unit in mon.eta.units) == 1  # laid out once
    mon.handle([{"kind": "start", "t": 0.1, "pid": 1, "run_id": rid, "solve": True},
                {"kind": "start", "t": 0.2, "pid": 2, "run_id": rid, "solve": True},
                {"kind": "in_flight", "t": 0.3, "pid": 2, "run_id": rid, "skipped": False, "in_flight": True},
                {"kind": "done", "t": 0.9, "pid": 1, "run_id": rid, "skipped": False, "wall_s": 0.8,
                 "reward": float("nan"), "kl_target": 30.4, "free": 0.024, "repeat": 0},
                {"kind": "done", "t": 1.0, "pid": 2, "run_id": rid, "skipped": True, "by_other": True, "repeat": 0}])
    clock[0] = 3.0
    mon.summary()
    assert out.getvalue().splitlines() == [
        f"task=hole_reach algorithm=conditioning gamma=0: done in 0.8 s: KL(pi||pi_d) 30.4, collision free 2.4 % "
        f"(run {rid})",
        "sweep: 1 run (2 jobs share it) in 3 s (1 made); it is not in the store"]
    cmaes = _jobs(tmp_path, "-m", "task=hole_reach", "algorithm=cmaes", "epsilon=0.25,0.5", "repeats=2")
    mon = SweepMonitor(cmaes, verbose=1, stream=io.StringIO(), tty=False, clock=lambda: 0.0)
    assert (mon.total, mon.shared(), mon.keys) == (2, " (2 jobs share each)", [])
    assert mon.label(run_id(cmaes[1], 1)) == "task=hole_reach algorithm=cmaes gamma=0 repeat 1"
    mixed = _jobs(tmp_path, "-m", "task=hole_reach", "algorithm=cmaes,adapter", "epsilon=0.25,0.5")
    mon = SweepMonitor(mixed, verbose=1, stream=io.StringIO(), tty=False)
    assert (mon.total, mon.shared(), mon.keys) == (3, " (1 of them given by several jobs)", ["algorithm", "epsilon"])


def test_a_rollout_free_run_says_it_solves_then_evaluates_and_guesses_no_time(tmp_path, monkeypatch):
    """Constrained ProMPs: one solve, then the evaluation.  Its progress says so, with the time it has run and
    no time left (there are no iterations to price; n_samples is not what it does)."""
    from mpadapt.cli.progress import Progress

    sent, now = [], [0.0]
    progress = Progress(verbose=1, sink=sent.append, clock=lambda: now[0], rollouts=False, eval_ratio=8.0)
    now[0] = 5.0
    progress.iteration("r", 1, 1, {"reward_max": float("nan"), "kl_target": 20.3})
    assert sent == [{"run_id": "r", "solved_s": 5.0, "kl": 20.3}]

    (job,) = _jobs(tmp_path, "task=hole_reach", "algorithm=cpromp")
    rid = run_id(job, 0)
    start = {"kind": "start", "t": 0.0, "pid": 1, "run_id": rid, "solve": True}
    solved = {"kind": "iter", "t": 5.0, "pid": 1, "run_id": rid, "solved_s": 5.0, "kl": 20.3}
    done = {"kind": "done", "t": 6.0, "pid": 1, "run_id": rid, "skipped": False, "wall_s": 6.0,
            "reward": float("nan"), "kl_target": 20.3, "free": 0.97, "repeat": 0}
    out = io.StringIO()
    mon = SweepMonitor([job], verbose=1, stream=out, tty=False, clock=lambda: 3.0)
    mon.handle([start])
    assert mon.status() == "0/1 runs; now: task=hole_reach algorithm=cpromp gamma=0 (solving)"
    mon.handle([solved, done])
    assert out.getvalue().splitlines() == [
        "  task=hole_reach algorithm=cpromp gamma=0: solved in 5.0 s (no rollouts), KL(pi||pi_d) 20.3; evaluating",
        f"task=hole_reach algorithm=cpromp gamma=0: done in 6.0 s: KL(pi||pi_d) 20.3, collision free 97.0 % "
        f"(run {rid})"]
    monkeypatch.setenv("COLUMNS", "200")
    clock = [3.0]
    tty = io.StringIO()
    mon = SweepMonitor([job], verbose=1, stream=tty, tty=True, clock=lambda: clock[0])
    mon.handle([start])
    mon.tick()
    assert tty.getvalue().split("\r")[-1] == ("task=hole_reach algorithm=cpromp gamma=0: solving (one solve, no "
                                              "rollouts), 3 s so far")
    clock[0] = 7.0
    mon.handle([solved])
    mon.tick()
    assert tty.getvalue().split("\r")[-1] == ("task=hole_reach algorithm=cpromp gamma=0: solved in 5.0 s (no "
                                              "rollouts), KL(pi||pi_d) 20.3; evaluating, 7 s so far")


def test_a_rollout_free_run_sends_its_solve_not_iterations(tmp_path):
    """The events of a real ProMP-conditioning run (run_repeat, as the workers call it): a start that says it
    solves, one event with the solve's time and no time left, then done."""
    from mpadapt.cli.run import run_repeat

    (job,) = _jobs(tmp_path, "task=hole_reach", "algorithm=conditioning", "eval_samples=20")
    events = tmp_path / "events.jsonl"
    events.touch()
    run_repeat(job, 0, verbose=1, events=str(events))
    kinds = [(e["kind"], sorted(set(e) - {"kind", "t", "pid"})) for e in EventLog(events).read()]
    assert kinds[0] == ("start", ["run_id", "solve"]) and kinds[1] == ("iter", ["kl", "run_id", "solved_s"])
    assert kinds[2][0] == "done" and len(kinds) == 3
