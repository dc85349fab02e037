"""``mpadapt run --help``: one line per key with its meaning, what it allows and its current value."""

from __future__ import annotations

import json
import re
from pathlib import Path

from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import OmegaConf

from mpadapt.experiment import KEYS

from .sweep import _compose, _expand_or_explain, overrides_of


def _comments(path):
    """dict key -> the comment at the end of its line in a YAML file ({} for a task without one: a plugin)."""
    out = {}
    if not Path(path).is_file():
        return out
    for line in Path(path).read_text().splitlines():
        found = re.match(r"^(\w+):[^#]*#\s*(.+)$", line)
        if found:
            out[found.group(1)] = found.group(2).strip()
    return out


def _options(conf_dir, group):
    found = {p.stem for p in (Path(conf_dir) / group).glob("*.yaml")}
    if group in ("task", "algorithm"):  # tasks and methods of installed packages (entry points), cli/validate.py
        from mpadapt import methods, tasks

        found |= set((tasks if group == "task" else methods).plugins())
    return sorted(found)


def _value(v):
    if isinstance(v, (dict, list)):
        return json.dumps(v)
    return "null" if v is None else str(v)


def _reads(algorithm):
    """``algorithm=X reads ... of the top-level keys, not ...`` (or why the method cannot be found)."""
    from mpadapt import methods

    try:
        return methods.spec_of(algorithm).describe_reads()
    except ValueError as exc:
        return str(exc)


def _settings_source(job, overrides):
    """Lines: the experiment file whose settings this config has (or the defaults), and how to run one setting."""
    experiment = job.get("experiment")
    given = [o for o in overrides if not o.lstrip("+").startswith("experiment=")]
    if not experiment:
        return ["  conf/config.yaml's defaults and the command line: not a thesis study's settings. A study's are in",
                "  conf/experiment/NAME.yaml; one setting of it is one job: mpadapt run +experiment=fig4_1 gamma=0.05"]
    from mpadapt.experiments.sweeps import load_sweep

    try:
        sweep = load_sweep(experiment)
        swept = ", ".join(f"{k}={','.join(map(str, v))}" for k, v in sweep.params.items())
    except (FileNotFoundError, KeyError, ValueError):
        swept = ""
    out = [f"  experiment {experiment}: conf/experiment/{experiment}.yaml over conf/config.yaml's defaults"
           + (f", then the command line ({' '.join(given)})" if given else "")]
    if swept:
        out.append(f"  its sweep: {swept}; a value of each on the command line makes one job (no -m), e.g. "
                   f"mpadapt run +experiment={experiment} " + " ".join(
                       f"{k}={v[-1]}" for k, v in sweep.params.items()))
    return out


def _custom_task_params(task):
    """Lines: for ``task=custom`` with a ``task.target``, the target's parameters with their defaults."""
    if task.get("name") != "custom" or not task.get("target"):
        return []
    import inspect

    from mpadapt.tasks import load

    try:
        params = inspect.signature(load(str(task["target"]))).parameters
    except (ValueError, TypeError):
        return ["", f"== task.params.* of {task['target']} ==", "  (cannot be imported here: check task.target)"]
    given = task.get("params") or {}
    lines = ["", f"== task.params.* keys of task.target={task['target']} (its keyword arguments) =="]
    keys = [k for k, p in params.items() if k != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]
    width = max((len(k) for k in keys), default=0) + len("task.params.") + 2
    for key in keys:
        default = params[key].default
        default = list(default) if isinstance(default, tuple) else default
        shown = "required" if default is inspect.Parameter.empty else f"default {_value(default)}"
        now = f"; now {_value(given[key])}" if key in given else ""
        lines.append(f"  {'task.params.' + key + ':':<{width}}[{shown}{now}]")
    if not keys:
        lines.append("  (none)")
    return lines


def run_help(argv, conf_dir):
    """str: the help of ``mpadapt run`` for the config that ``argv``'s overrides select (first job of a sweep)."""
    overrides = _expand_or_explain(overrides_of(argv))[0]  # the first job of a sweep
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=conf_dir, version_base="1.3"):
            cfg = _compose(overrides)
            header = str(cfg.hydra.help.header).rstrip().replace("$$", "$")
            footer = str(cfg.hydra.help.footer).rstrip()
            job = OmegaConf.to_container(OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"]), resolve=True)
            plain = compose("config")  # the defaults without overrides
            defaults = OmegaConf.to_container(plain, resolve=True)
    finally:
        GlobalHydra.instance().clear()
    width = max(len(k) for k in KEYS) + 2
    lines = [header, "", "== Config groups (GROUP=NAME) =="]
    for group in ("task", "algorithm"):
        lines.append(f"  {group}: {', '.join(_options(conf_dir, group))}  (now: {job[group]['name']}; "
                     f"default: {defaults[group]['name']})")
    lines.append(f"  experiment: {', '.join(_options(conf_dir, 'experiment'))}  (a named sweep: -m +experiment=NAME)")
    from mpadapt import methods, tasks

    for group, module in (("task", tasks), ("algorithm", methods)):
        for name, where in module.plugins().items():
            lines.append(f"  {group}={name} is installed by a package: {where}")
    lines += ["", "== Where this run's settings come from ==", *_settings_source(job, overrides)]
    lines += ["", "== Keys (key=value): meaning [allowed; default; now] =="]
    for key, spec in KEYS.items():
        now, default = _value(job.get(key)), _value(defaults.get(key))
        extra = "" if now == default else f"; now {now}"
        lines.append(f"  {key + ':':<{width}}{spec.meaning} [{spec.allowed}; default {default}{extra}]")
    lines += _custom_task_params(job["task"])
    for group in ("task", "algorithm"):
        name = job[group]["name"]
        comments = _comments(Path(conf_dir) / group / f"{name}.yaml")
        keys = [k for k in job[group] if k != "name"]
        if not keys:
            lines.append(f"  {group}={name} has no {group}.* keys")
        else:
            lines += ["", f"== {group}.* keys of {group}={name} =="]
            w = max(len(k) for k in keys) + len(group) + 3
            for key in keys:
                meaning = comments.get(key, "")
                label = f"{group}.{key}:"
                lines.append(f"  {label:<{w}}{meaning + ' ' if meaning else ''}[now {_value(job[group][key])}]")
        if group == "algorithm":
            lines.append(f"  {_reads(job[group])}")
    lines += ["", footer]
    return "\n".join(lines)
