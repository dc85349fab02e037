"""A figure's sweep, read from its experiment file ``conf/experiment/<name>.yaml`` (never copied into code).

The file's fixed top-level keys (and the defaults of the algorithm it selects)
become selection criteria for :func:`experiments.selection.select_runs`; its
``hydra.sweeper.params`` are the swept values; its optional ``report`` block
holds settings that only the report reads (e.g. the rule that picks "ours").
"""

from __future__ import annotations

from dataclasses import dataclass, field

from omegaconf import OmegaConf

from mpadapt import methods
from mpadapt.configs import PACKAGED_CONF, conf_dir, file_stamp
from mpadapt.experiment import neutral_defaults
from mpadapt.methods import RUN_KEYS

from . import MissingRuns
from .overrides import values as sweep_values
from .selection import matches, select_runs

#: the package's conf/ (``conf_dir()`` is what the figures read: $MPADAPT_CONF, as for ``mpadapt run``, or this)
CONF = PACKAGED_CONF

#: run keys whose config.yaml default applies when an experiment file does not set them
_DEFAULTED = ("n_samples", "n_iterations", "eval_samples", "delta", "epsilon")



#: keys of an experiment file that are not selection criteria
_NOT_CRITERIA = ("defaults", "hydra", "experiment", "repeats", "report", "n_jobs", "verbose", "results_dir")


@dataclass(frozen=True)
class Sweep:
    """What an experiment file says.

    Attributes
    ----------
    name : str
    command : str
        ``mpadapt run -m +experiment=<name>``.
    task, algorithm : str
        The task and algorithm the file selects.
    criteria : dict
        Flattened config keys (``algorithm.name`` with dots) and their fixed values.
    params : dict of str -> list
        The swept keys and their values, in the file's order.
    repeats : int
    report : dict
        The file's ``report`` block (empty if none).
    per_algorithm : dict of str -> dict
        With a swept algorithm: the criteria that apply only to that algorithm's runs (None: the run keys
        that algorithm does not read, which its runs do not hold).
    unread : tuple of str
        The run keys the sweep's one algorithm does not read (:meth:`mpadapt.methods.MethodSpec.ignores`):
        its runs do not hold them, so a run that holds one was made under another identity rule.
    cases : tuple of Sweep
        A sweep over config groups (``+comparison/scene: a,b``, each option a partial experiment file): one
        sweep per combination of their options, named ``NAME[a,x]``, read as if the experiment file and the
        option files were one; the sweep itself is their union (no task or algorithm of its own).
    """

    name: str
    command: str
    task: str
    algorithm: str
    criteria: dict = field(default_factory=dict)
    params: dict = field(default_factory=dict)
    repeats: int = 1
    report: dict = field(default_factory=dict)
    per_algorithm: dict = field(default_factory=dict)
    unread: tuple = ()
    cases: tuple = ()


def _float_like(v):
    """YAML 1.1 reads 1e-6 as a string; make such strings numbers."""
    if isinstance(v, str):
        try:
            return float(v)
        except ValueError:
            return v
    return v


#: (conf folder, name, stamps of the files read) -> Sweep
_SWEEPS: dict = {}
#: (path, stamp) -> a YAML file's content
_FILES: dict = {}


def _yaml(path):
    """dict: the content of a YAML file (as OmegaConf reads it, interpolations unresolved), a fresh copy; read
    again only when the file changed (a sweep over config groups reads config.yaml and each group file once per
    case)."""
    import copy

    key = (str(path), file_stamp(path))
    if key not in _FILES:
        _FILES[key] = OmegaConf.to_container(OmegaConf.load(path))
    return copy.deepcopy(_FILES[key])


def load_sweep(name):
    """Read ``conf/experiment/<name>.yaml``, again only when a file it reads changed.

    The cache key is the conf folder, the name and the modification time and size of the experiment file,
    config.yaml and every group file (algorithms, tasks, the options of swept config groups); OmegaConf's YAML
    loading was most of the figures' time in tests;
    a :class:`Sweep` is frozen, so callers share it.

    Raises
    ------
    FileNotFoundError
        If there is no such experiment file.
    """
    conf = conf_dir()
    key = _stamps(conf, name)
    if key not in _SWEEPS:
        _SWEEPS[key] = _read_sweep(conf, name)
    return _SWEEPS[key]


def _stamps(conf, name):
    """The cache key of the sweep ``name`` in the conf folder ``conf`` (see :func:`load_sweep`)."""
    return (str(conf), name, file_stamp(conf / "experiment" / f"{name}.yaml"), file_stamp(conf / "config.yaml"),
            tuple(sorted((str(p.relative_to(conf)), file_stamp(p)) for p in conf.rglob("*.yaml")
                         if p.parent.name != "experiment")))


#: the cache key of load_sweep -> the sweep's run ids
_RUN_IDS: dict = {}


def sweep_run_ids(name):
    """list of str: the distinct run ids that ``mpadapt run -m +experiment=NAME`` makes, in the order of its jobs.

    Every job of :func:`sweep_configs`, normalised as ``mpadapt run`` does, times its repeats; jobs that give
    the same run (e.g. ``algorithm=cmaes epsilon=0.25,0.5``: CMA-ES does not read epsilon) count once.  Read
    again only when a file the sweep reads changed (as :func:`load_sweep`).
    """
    from mpadapt.experiment import normalise, run_id

    key = _stamps(conf_dir(), name)
    if key not in _RUN_IDS:
        ids = {}
        for raw in sweep_configs(name):
            cfg = normalise(raw)
            ids.update(dict.fromkeys(run_id(cfg, r) for r in range(cfg["repeats"])))
        _RUN_IDS[key] = list(ids)
    return list(_RUN_IDS[key])


def _swept(raw):
    """The ``hydra.sweeper.params`` of an experiment file, as written."""
    return dict(((raw.get("hydra") or {}).get("sweeper") or {}).get("params", {}) or {})


def _groups(conf, raw):
    """The swept keys of an experiment file that select options of a config group (not task or algorithm)."""
    return {k: v for k, v in _swept(raw).items()
            if k.lstrip("+") not in ("task", "algorithm") and (conf / k.lstrip("+")).is_dir()}


def _cases(conf, raw, groups):
    """[(options, raw)]: one experiment per combination of the group options, the options' files merged into the
    experiment file's keys in the order swept (their ``defaults`` appended), its other sweeps kept."""
    import itertools

    base = {k: v for k, v in raw.items() if k not in ("defaults", "hydra")}
    rest = {k: v for k, v in _swept(raw).items() if k not in groups}
    out = []
    options = [[v.strip() for v in str(values).split(",")] for values in groups.values()]
    for combo in itertools.product(*options):
        merged = OmegaConf.create(base)
        defaults = list(raw.get("defaults", []))
        for key, option in zip(groups, combo, strict=True):
            part = _yaml(conf / key.lstrip("+") / f"{option}.yaml")
            defaults += part.pop("defaults", [])
            merged = OmegaConf.merge(merged, part)
        case = OmegaConf.to_container(merged, resolve=True)
        case["defaults"] = defaults
        if rest:
            case["hydra"] = {"sweeper": {"params": rest}}
        out.append((combo, case))
    return out


def _read_sweep(conf, name):
    """:func:`load_sweep` without the cache."""
    path = conf / "experiment" / f"{name}.yaml"
    if not path.exists():
        known = ", ".join(sorted(p.stem for p in (conf / "experiment").glob("*.yaml")))
        raise FileNotFoundError(f"experiment {name!r} has no file {path}; known: {known}")
    raw = _yaml(path)
    command = f"mpadapt run -m +experiment={name}"
    groups = _groups(conf, raw)
    if groups:  # a sweep over config groups: one sweep per case, the whole their union
        cases = tuple(_sweep_of(conf, f"{name}[{','.join(options)}]", case, command)
                      for options, case in _cases(conf, raw, groups))
        return Sweep(name, command, None, None, {}, _swept(raw), int(raw.get("repeats", 1)),
                     dict(raw.get("report") or {}), cases=cases)
    return _sweep_of(conf, name, raw, command)


def _sweep_of(conf, name, raw, command):
    """The :class:`Sweep` of an experiment's keys ``raw`` (one file, or a case of a sweep over config groups)."""
    top = _yaml(conf / "config.yaml")
    for key in _DEFAULTED:
        raw.setdefault(key, top[key])
    overrides = {}
    for item in raw.get("defaults", []):
        if isinstance(item, dict):
            for key, value in item.items():
                overrides[key.replace("override ", "").strip().lstrip("/")] = value
    task, algorithm = overrides.get("task"), overrides.get("algorithm", "adapter")
    criteria = {}
    algo_defaults = _yaml(conf / "algorithm" / f"{algorithm}.yaml")
    criteria.update({f"algorithm.{k}": v for k, v in algo_defaults.items()})
    for key, value in raw.items():
        if key in ("task", "algorithm") and isinstance(value, dict):  # task or algorithm keys set by the file
            criteria.update({f"{key}.{k}": _float_like(v) for k, v in value.items() if k != "name"})
        elif key not in _NOT_CRITERIA:
            criteria[key] = _float_like(value)
    if "epsilon" in criteria:
        criteria.setdefault("epsilon_w", criteria["epsilon"])
        criteria.setdefault("epsilon_a", criteria["epsilon"])
        criteria.pop("epsilon")
    swept = ((raw.get("hydra") or {}).get("sweeper") or {}).get("params", {})
    params = {k: sweep_values(k, v) for k, v in swept.items()}
    per_algorithm = {}
    for key in params:
        criteria.pop(key, None)
        if key == "algorithm":  # a swept algorithm: each run must match its own algorithm's defaults
            for k in [k for k in criteria if k.startswith("algorithm.")]:
                criteria.pop(k)
            for algo in params[key]:
                opts = _yaml(conf / "algorithm" / f"{algo}.yaml")
                per_algorithm[algo] = {f"algorithm.{k}": v for k, v in opts.items()}
    reads = {algo: methods.find(algo).reads for algo in (per_algorithm or [algorithm])}
    for key in [k for k in RUN_KEYS if k in criteria]:  # a run key that some algorithm does not read
        if all(key in r for r in reads.values()):
            continue
        value = criteria.pop(key)
        for algo in per_algorithm:
            per_algorithm[algo][key] = value if key in reads[algo] else None
    unread = () if per_algorithm else methods.find(algorithm).ignores()
    return Sweep(name, command, task, algorithm, criteria, params, int(raw.get("repeats", 1)),
                 dict(raw.get("report") or {}), per_algorithm, unread)


def select_sweep(store, sweep, **extra):
    """The store's runs of ``sweep`` (fixed keys match; swept keys take one of their values).

    Raises
    ------
    MissingRuns
        If none match.
    """
    if sweep.cases:  # a sweep over config groups: the union of its cases' runs
        import pandas as pd

        found = []
        for case in sweep.cases:
            try:
                found.append(select_sweep(store, case, **extra))
            except MissingRuns:
                pass
        if not found:
            raise MissingRuns(sweep.command)
        return pd.concat(found, ignore_index=True).drop_duplicates("run_id")
    criteria = {k.replace(".", "__"): v for k, v in sweep.criteria.items()}
    criteria.update(extra)
    runs = select_runs(store, sweep.command, sweep.task, skip=[k for k in sweep.params if k.startswith("task.")],
                       **criteria)
    neutral = neutral_defaults(sweep.task, sweep.algorithm)
    for key, values in sweep.params.items():
        col = key if key in runs.columns else f"{key}.name" if f"{key}.name" in runs.columns else None
        if col is None or key in extra:
            continue
        mask = False
        for v in values:
            mask = mask | matches(runs, col, v, neutral)
        runs = runs[mask]
    for key in sweep.unread:  # runs of another identity rule (e.g. CMA-ES runs that held epsilon) do not count
        if key in runs.columns:
            runs = runs[runs[key].isna()]
    if sweep.per_algorithm and not runs.empty:
        keep = False
        for name, crit in sweep.per_algorithm.items():
            mine = runs["algorithm.name"] == name
            neutral = neutral_defaults(sweep.task, name)
            for col, value in crit.items():
                mine = mine & matches(runs, col, value, neutral)
            keep = keep | mine
        runs = runs[keep]
    if runs.empty:
        raise MissingRuns(sweep.command)
    return runs


def _set_dotted(cfg, key, value, conf):
    """Set ``a.b=value`` in a nested dict; ``algorithm=NAME`` / ``task=NAME`` load that group file."""
    if key in ("algorithm", "task") and isinstance(value, str):
        cfg[key] = _yaml(conf / key / f"{value}.yaml")
        return
    head, _, rest = key.partition(".")
    if rest:
        cfg.setdefault(head, {})
        _set_dotted(cfg[head], rest, value, conf)
    else:
        cfg[head] = value


def sweep_configs(name, **overrides):
    """The resolved configs of every job of ``mpadapt run -m +experiment=NAME`` (plain dicts), without Hydra.

    config.yaml, the task and algorithm files the experiment selects, the experiment's own keys, then
    one job per combination of its swept values; ``overrides`` (dotted keys) are applied last.  Hydra's
    expansion (``mpadapt.cli.sweep.jobs``) gives the same configs; a test in tests/cli checks that.  A sweep
    over config groups gives its cases' jobs, case by case.

    Returns
    -------
    list of dict
    """
    conf = conf_dir()
    sweep = load_sweep(name)
    raw = _yaml(conf / "experiment" / f"{name}.yaml")
    groups = _groups(conf, raw)
    if groups:
        return [cfg for (_, case_raw), case in zip(_cases(conf, raw, groups), sweep.cases, strict=True)
                for cfg in _configs(conf, case, case_raw, overrides)]
    return _configs(conf, sweep, raw, overrides)


def _configs(conf, sweep, raw, overrides):
    """:func:`sweep_configs` of one sweep whose experiment keys are ``raw``."""
    import itertools

    top = _yaml(conf / "config.yaml")
    top.pop("defaults", None)
    top.pop("hydra", None)
    base = dict(top)
    base["task"] = _yaml(conf / "task" / f"{sweep.task}.yaml")
    base["algorithm"] = _yaml(conf / "algorithm" / f"{sweep.algorithm}.yaml")
    for key, value in raw.items():
        if key in ("defaults", "hydra"):
            continue
        if key in ("task", "algorithm") and isinstance(value, dict):  # keys of the selected task / algorithm
            base[key].update(value)
        else:
            base[key] = value
    out = []
    for combo in itertools.product(*sweep.params.values()):
        cfg = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
        for key, value in zip(sweep.params, combo, strict=True):
            _set_dotted(cfg, key, value, conf)
        for key, value in overrides.items():
            _set_dotted(cfg, key.replace("__", "."), value, conf)
        out.append(OmegaConf.to_container(OmegaConf.create(cfg), resolve=True))
    return out
