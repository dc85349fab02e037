"""``mpadapt run``: Hydra composes the config; each configuration runs its repeats into the store.

Single runs fan their repeats out over ``n_jobs`` processes with joblib (or over
a Dask cluster when ``dask_address`` is set).  In a multirun (``-m``) Hydra's
joblib launcher runs the jobs in parallel and each job runs its repeats one
after the other.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from importlib import metadata
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from mpadapt.runner import execute
from mpadapt.store import Store, StoreError, run_id_of

from .errors import CliError
from .progress import Progress
from .validate import identity, validate

#: the Hydra configs: the repository's conf/ (installs are editable), or $MPADAPT_CONF
CONF_DIR = os.environ.get("MPADAPT_CONF") or str(Path(__file__).resolve().parent.parent / "conf")
_VERSIONED = ("mpadapt", "numpy", "scipy", "pandas", "pyarrow", "hydra-core", "omegaconf", "joblib", "matplotlib")


def package_versions():
    """dict: versions of the packages that determine results, plus Python's."""
    out = {"python": platform.python_version()}
    for name in _VERSIONED:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def run_one(cfg, repeat, verbose=1):
    """Execute repeat ``repeat`` of normalised config ``cfg`` and store it; return a summary dict.

    Skips (and says so) when the store already holds the run.
    """
    store = Store(cfg["results_dir"])
    ident = identity(cfg, repeat)
    rid = run_id_of(ident)
    if store.is_complete(rid):
        old = store.manifest(rid).get("versions", {})
        now = package_versions()
        changed = sorted(k for k in now if k in old and old[k] != now[k])
        note = ", ".join(f"{k} {old[k]} -> {now[k]}" for k in changed)
        return {"run_id": rid, "skipped": True, "versions_changed": note}
    progress = Progress(verbose)
    res = execute(cfg["task"], cfg["algorithm"], cfg["gamma"], cfg["epsilon_w"], cfg["epsilon_a"], cfg["delta"],
                  cfg["n_samples"], cfg["n_iterations"], cfg["seed"], repeat, eval_samples=cfg["eval_samples"],
                  progress=progress.iteration, run_id=rid)
    config = dict(ident, epsilon=cfg["epsilon"], experiment=cfg.get("experiment"), repeats=cfg["repeats"])
    rng = {"bit_generator": "PCG64", "seed_sequence_entropy": cfg["seed"], "spawn_key": [repeat]}
    manifest = {"config": config, "rng": rng, "versions": package_versions(), "wall_s": res.wall_s,
                "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    store.write_run(rid, manifest, res.metrics, res.policies, res.evaluation, res.basis)
    last = res.metrics[-1]
    ev = {row["policy"]: row for row in res.evaluation}
    return {"run_id": rid, "skipped": False, "wall_s": res.wall_s, "reward": last["reward_mean"],
            "kl_target": last["kl_target"], "free": ev["combined"]["collision_free_rate"]}


def run_config(cfg, in_multirun=False):
    """Run all repeats of one normalised config; print one line per finished run."""
    store = Store(cfg["results_dir"])
    try:
        store.check_writable()
    except StoreError as exc:
        raise CliError(str(exc)) from None
    repeats, verbose = cfg["repeats"], cfg["verbose"]
    if in_multirun:
        n_jobs = 1  # the launcher already runs the jobs in parallel
    else:
        n_jobs = min(cfg["n_jobs"], repeats) if cfg["n_jobs"] > 0 else cfg["n_jobs"]
    label = f"task={cfg['task']['name']} gamma={cfg['gamma']:g} seed={cfg['seed']}"
    start = time.perf_counter()
    from joblib import Parallel, delayed, parallel_config

    backend, client = {}, None
    if cfg.get("dask_address"):
        from distributed import Client

        client = Client(cfg["dask_address"])
        backend = {"backend": "dask"}
    results = []
    try:
        with parallel_config(**backend):  # n_jobs=1 without Dask runs in this process, in order
            gen = Parallel(n_jobs=n_jobs, return_as="generator_unordered")(
                delayed(run_one)(cfg, i, verbose) for i in range(repeats))
            for res in gen:
                results.append(res)
                Progress.run_done(label, res, len(results), repeats, start, verbose)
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


def main(argv):
    """Entry for ``mpadapt run ARGS``: validate every job of the sweep first, then hand over to Hydra."""
    from .sweep import prevalidate

    if not os.path.isfile(os.path.join(CONF_DIR, "config.yaml")):
        raise CliError(f"the config folder {CONF_DIR} has no config.yaml; install mpadapt from its source "
                       "checkout with `pip install -e .`, or point $MPADAPT_CONF at a copy of conf/")
    if not any(a in ("--help", "-h", "--hydra-help", "--info", "--cfg", "-c", "--shell-completion")
               or a.startswith(("--cfg", "--info")) for a in argv):
        prevalidate(argv, CONF_DIR)
    sys.argv = ["mpadapt run", *argv]
    hydra_main()
