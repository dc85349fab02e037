"""``mpadapt run``: Hydra composes the config; each configuration runs its repeats into the store.

Single runs fan their repeats out over ``n_jobs`` processes with joblib (or over
a Dask cluster when ``dask_address`` is set).  In a multirun (``-m``) Hydra's
joblib launcher runs the jobs in parallel and each job runs its repeats one
after the other.  What a run is, and how it is made and stored, is
:mod:`mpadapt.experiment`; this module wires Hydra, joblib and the terminal.
"""

from __future__ import annotations

import json
import logging
import os
import sys

import hydra
from omegaconf import DictConfig, OmegaConf

from mpadapt.configs import conf_dir
from mpadapt.experiment import run_one
from mpadapt.runner import TaskOutputError
from mpadapt.store import Store, StoreError

from .errors import CliError
from .progress import EVENTS_ENV, EventLog, Progress, SweepMonitor
from .validate import force_params, validate

#: the Hydra configs (:func:`mpadapt.configs.conf_dir`: $MPADAPT_CONF, else the package's conf/), as at import
CONF_DIR = str(conf_dir())
#: seconds to wait for a Dask scheduler before giving up
DASK_TIMEOUT_S = 4


def run_repeat(cfg, repeat, verbose=1, wait=False, events=None):
    """:func:`mpadapt.experiment.run_one` that tells the monitor about its run (what joblib runs in the workers).

    ``events`` is the path of the command's event file (:class:`cli.progress.EventLog`); without one the run
    is silent (the caller prints its result).
    """
    from mpadapt import methods
    from mpadapt.experiment import run_id

    rollouts = methods.spec_of(cfg["algorithm"]).rollouts  # False: one solve, then the evaluation
    rows = 3 if cfg["algorithm"].get("reward_estimator") == "mean" else 1  # evaluations per sample pair
    eval_ratio = 4 * cfg["eval_samples"] / (rows * cfg["n_samples"])  # 4 policies are evaluated at the end
    log = EventLog(events) if events else None
    rid = run_id(cfg, repeat)
    sink = None if log is None else (lambda ev: log.emit("iter", **ev))
    progress = Progress(verbose, eval_ratio=eval_ratio, sink=sink, rollouts=rollouts)
    if log is not None:
        log.emit("start", run_id=rid, **({} if rollouts else {"solve": True}))
    try:
        res = dict(run_one(cfg, repeat, progress=progress.iteration, wait=wait), repeat=repeat)
    except StoreError as exc:  # e.g. no space left on device: one line, exit 1; nothing partial is visible
        raise CliError(str(exc), code=1) from None
    except TaskOutputError as exc:  # a (user's) task broke its contract mid-run: one line, exit 1
        raise CliError(str(exc), code=1) from None
    if log is not None:
        log.emit("in_flight" if res.get("in_flight") else "done", **res)
    return res


def _dask_client(address):
    """A distributed.Client for ``address``, or a one-line CliError (exit 1) within DASK_TIMEOUT_S."""
    try:
        from distributed import Client
    except ImportError:
        raise CliError("dask_address is set but dask.distributed is not installed; "
                       "pip install 'mpadapt[cluster]'", code=1) from None
    try:
        return Client(address, timeout=DASK_TIMEOUT_S)
    except (OSError, TimeoutError, ValueError) as exc:
        first = (str(exc).splitlines() or [type(exc).__name__])[0]
        raise CliError(f"dask_address={address!r}: cannot reach the Dask scheduler within {DASK_TIMEOUT_S} s "
                       f"({first})", code=1) from None


def run_config(cfg, in_multirun=False):
    """Run all repeats of one normalised config; its runs tell the command's monitor (``$MPADAPT_PROGRESS``).

    Runs that another process is making are left to it and waited for at the end
    (and made here if that process died first).  Without a reachable event file
    (a worker on another machine) each finished run prints one line itself.
    """
    store = Store(cfg["results_dir"])
    try:
        store.check_writable()
    except StoreError as exc:
        raise CliError(str(exc), code=1) from None
    repeats, verbose = cfg["repeats"], cfg["verbose"]
    if in_multirun:
        n_jobs = 1  # the launcher already runs the jobs in parallel
    else:
        n_jobs = min(cfg["n_jobs"], repeats) if cfg["n_jobs"] > 0 else cfg["n_jobs"]
    events = os.environ.get(EVENTS_ENV)
    events = events if events and os.path.exists(events) else None
    from joblib import Parallel, delayed, parallel_config

    backend, client = {}, None
    if cfg.get("dask_address"):
        client = _dask_client(cfg["dask_address"])
        backend = {"backend": "dask"}
    results = []

    def _collect(res):
        if not res.get("in_flight"):
            results.append(res)
        if events is None and verbose:  # nobody watches the event file: say it here, one write per line
            what = ("is in flight in another process" if res.get("in_flight") else "already in the store, skipped"
                    if res.get("skipped") else f"done in {res['wall_s']:.1f} s")
            print(f"task={cfg['task']['name']} gamma={cfg['gamma']:g} seed={cfg['seed']} repeat {res['repeat']}: "
                  f"run {res['run_id']} {what}", file=sys.stderr, flush=True)

    try:
        with parallel_config(**backend):  # n_jobs=1 without Dask runs in this process, in order
            pending = []
            for res in Parallel(n_jobs=n_jobs, return_as="generator_unordered")(
                    delayed(run_repeat)(cfg, i, verbose, False, events) for i in range(repeats)):
                if res.get("in_flight"):
                    pending.append(res)
                _collect(res)
            if pending:  # wait for the other process (or take over if it died)
                for res in Parallel(n_jobs=min(n_jobs, len(pending)) if n_jobs > 0 else n_jobs,
                                    return_as="generator_unordered")(
                        delayed(run_repeat)(cfg, res["repeat"], verbose, True, events) for res in pending):
                    _collect(res)
    finally:
        if client is not None:
            client.close()
    return results


@hydra.main(config_path=CONF_DIR, config_name="config", version_base="1.3")
def hydra_main(dcfg: DictConfig):
    """Hydra's task function: one configuration (all its repeats)."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    raw = OmegaConf.to_container(dcfg, resolve=True)
    raw.pop("hydra", None)
    cfg = validate(raw)
    in_multirun = HydraConfig.get().mode == RunMode.MULTIRUN
    results = run_config(cfg, in_multirun=in_multirun)
    return json.loads(json.dumps(results, default=str))


def _results_dir_option(argv):
    """``--results-dir X`` / ``--results-dir=X`` as the override ``results_dir=X``."""
    out, it = [], iter(argv)
    for arg in it:
        if arg == "--results-dir":
            value = next(it, None)
            if value is None:
                raise CliError("--results-dir needs a folder, e.g. --results-dir results")
            out.append(f"results_dir={value}")
        elif arg.startswith("--results-dir="):
            out.append("results_dir=" + arg.split("=", 1)[1])
        else:
            out.append(arg)
    return out


#: Hydra's own command-line flags that ``mpadapt run`` passes on (short and long forms)
HYDRA_FLAGS = ("-m", "--multirun", "-h", "--help", "--hydra-help", "--version", "-c", "--cfg", "--resolve", "-p",
               "--package", "-r", "--run", "-sc", "--shell-completion", "-i", "--info")


def _refuse_unknown_options(argv):
    """CliError (one line) for an option that is neither Hydra's nor ours (Hydra would print its usage)."""
    from .sweep import _CONFIG_OPTIONS

    for arg in argv:
        flag = arg.split("=", 1)[0]
        if arg.startswith("-") and arg != "-" and flag not in HYDRA_FLAGS and flag not in _CONFIG_OPTIONS:
            raise CliError(f"option {arg} is unknown; known: -m/--multirun (a sweep), --results-dir PATH, --help, "
                           "--cfg job|hydra|all, --resolve, --info, --hydra-help")


def main(argv, run_lines=True):
    """Entry for ``mpadapt run ARGS``: validate every job of the sweep first, then hand over to Hydra.

    ``run_lines=False`` keeps the progress to the live line and the sweep's summary (no line per run).
    """
    from .sweep import prevalidate

    monitor = None
    if not os.path.isfile(os.path.join(CONF_DIR, "config.yaml")):
        raise CliError(f"the config folder {CONF_DIR} has no config.yaml; install mpadapt from its source "
                       "checkout with `pip install -e .`, or point $MPADAPT_CONF at a copy of conf/")
    argv = force_params(_results_dir_option(argv))
    _refuse_unknown_options(argv)
    if any(a in ("--help", "-h") for a in argv):
        from .help import run_help

        print(run_help([a for a in argv if a not in ("--help", "-h")], CONF_DIR))
        return
    if not any(a in ("--hydra-help", "--info", "--cfg", "-c", "--shell-completion")
               or a.startswith(("--cfg", "--info")) for a in argv):
        all_jobs = prevalidate(argv, CONF_DIR)
        for address in sorted({cfg["dask_address"] for cfg in all_jobs if cfg.get("dask_address")}):
            _dask_client(address).close()  # fail once, here, before the launcher starts any job
        monitor = SweepMonitor(all_jobs, verbose=max(cfg["verbose"] for cfg in all_jobs), run_lines=run_lines)
        events = monitor.start()
        if any(a in ("-m", "--multirun") for a in argv):  # each job of the launcher, in whatever process
            argv = [*argv, f"++hydra.job.env_set.{EVENTS_ENV}={events}"]
    sys.argv = ["mpadapt run", *argv]
    os.environ["HYDRA_FULL_ERROR"] = "1"  # Hydra re-raises; cli.main shows a CliError as one line
    logging.getLogger("hydra.core.utils").setLevel(logging.CRITICAL)  # no "Error executing job ..." line
    stderr = sys.stderr
    sys.stderr = _WithoutHydraJobLine(stderr)  # Hydra also writes that line straight to stderr
    failed = True
    try:
        hydra_main()
        failed = False
    finally:
        sys.stderr = stderr
        if monitor is not None:
            monitor.stop(failed=failed)


class _WithoutHydraJobLine:
    """A stderr that drops Hydra's "Error executing job with overrides: ..." (the error follows as one line)."""

    def __init__(self, stream):
        self._stream = stream

    def write(self, text):
        if text.startswith("Error executing job with overrides:"):
            return len(text)
        return self._stream.write(text)

    def __getattr__(self, name):
        return getattr(self._stream, name)
