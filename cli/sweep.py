"""Expand a command line into the jobs Hydra would run and validate each, before anything runs.

Hydra would otherwise start the first jobs of a sweep before a later job's bad
value is seen.  The expansion mirrors Hydra's basic sweeper: command-line
sweeps (``gamma=0,1``) and an experiment's ``hydra.sweeper.params`` form a
cartesian product (a key given on the command line wins over the experiment).
"""

from __future__ import annotations

import copy
import re

from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import HydraException
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from mpadapt.experiments.overrides import expand
from mpadapt.store import Store, StoreError

from .errors import CliError
from .validate import validate


def _expand(overrides):
    """List of override lists: the jobs of ``overrides``, as Hydra's basic sweeper makes them
    (:func:`mpadapt.experiments.overrides.expand`)."""
    return expand(overrides)


def _expand_or_explain(overrides):
    """:func:`_expand`, with Hydra's parse errors turned into one-line CliErrors."""
    try:
        return _expand(overrides)
    except (HydraException, OmegaConfBaseException, ValueError) as exc:
        first = next((line.strip() for line in str(exc).splitlines() if line.strip()), str(exc))
        raise CliError(f"cannot parse the overrides {' '.join(overrides)!r}: {first}") from None


def _unknown_option_message(exc):
    """One line from Hydra's MissingConfigException: ``group='value' is unknown; known: a, b``."""
    text = str(exc)
    found = re.search(r"Could not find '([^']+)/([^'/]+)'", text)
    if not found:
        return " ".join(line.strip() for line in text.splitlines() if line.strip())
    group, value = found.groups()
    known = []
    if "Available options" in text:
        block = text.split("Available options", 1)[1].split("Config search path", 1)[0]
        known = [line.strip() for line in block.splitlines()[1:] if line.strip()]
    from mpadapt.text import suggest

    return f"{group}={value!r} is unknown{suggest(value, known)}; known: {', '.join(known) or '(none)'}"


def _hydra_compose(overrides):
    """Hydra's composition of one job (the hydra node included)."""
    return compose("config", overrides=overrides, return_hydra_config=True)


def _compose(overrides, compose_once=None):
    """Compose one job with ``compose_once(overrides)`` (default: Hydra's full composition).  ``key=value`` for a
    key the config lacks is composed as ``+key=value``, so that the library's check rejects it (with the nearest
    known key) whether or not the user wrote the ``+``."""
    compose_once = compose_once or _hydra_compose
    overrides = list(overrides)
    for _ in range(len(overrides) + 1):
        try:
            return compose_once(overrides)
        except (HydraException, OmegaConfBaseException) as exc:
            found = re.match(r"Could not override '([^']+)'", str(exc))
            bad = [i for i, o in enumerate(overrides) if found and o.split("=", 1)[0] == found.group(1)]
            if not bad:
                raise CliError(_unknown_option_message(exc)) from None
            overrides[bad[0]] = "+" + overrides[bad[0]]
    raise CliError(f"cannot compose the overrides {' '.join(overrides)!r}")


class _Composer:
    """Hydra's composition of the jobs of one command line, one full composition per choice of config groups.

    Hydra composes a job in two steps: the defaults list, which only the overrides that name a config group
    (``task=...``, ``+experiment=...``) change, and then every other override (``gamma=0.1``) applied to the
    composed config in the order given (``ConfigLoaderImpl._apply_overrides_to_config``).  Jobs that differ only
    in values (most of a sweep) share the first step: it is done once per tuple of group overrides and copied, and
    the second is Hydra's own function.  The configs equal Hydra's job by job (tests/cli/test_sweep_compose.py).
    A full composition takes about 0.15 s, a copy with the values applied about 20 ms: checking the 16 jobs of
    ``+experiment=activations_wipe`` before they start took 2.4 s and takes 0.5 s (a sweep over config groups,
    such as ``+experiment=methods``, still composes each case).  An override of a ``hydra.`` key, or a config
    whose ``hydra.searchpath`` names more folders (config groups this class cannot see), takes Hydra's full
    composition of every job.

    Use inside ``initialize_config_dir``.
    """

    def __init__(self):
        from hydra._internal.config_loader_impl import ConfigLoaderImpl
        from hydra.core.override_parser.overrides_parser import OverridesParser

        self._apply_values = ConfigLoaderImpl._apply_overrides_to_config
        self._parser = OverridesParser.create()
        self._repo = GlobalHydra.instance().hydra.config_loader.repository
        self._bases = {}
        self._searchpath = False  # the config names more folders in hydra.searchpath: every job in full

    def __call__(self, overrides):
        return _compose(overrides, self._once)

    def _once(self, overrides):
        parsed = self._parser.parse_overrides(overrides)
        if self._searchpath or any(o.key_or_group.split(".", 1)[0] == "hydra" for o in parsed):
            return _hydra_compose(overrides)
        is_group = [self._repo.group_exists(o.key_or_group) and not isinstance(o.value(), dict) for o in parsed]
        groups = tuple(text for text, group in zip(overrides, is_group, strict=True) if group)
        if groups not in self._bases:
            base = _hydra_compose(list(groups))
            if base.hydra.searchpath:  # groups of other folders, which this repository does not know
                self._searchpath = True
                return _hydra_compose(overrides)
            self._bases[groups] = base
        cfg = copy.deepcopy(self._bases[groups])
        self._apply_values([o for o, group in zip(parsed, is_group, strict=True) if not group], cfg)
        return cfg


#: Hydra options that would load another primary config; mpadapt's configs live in conf/ only
_CONFIG_OPTIONS = ("-cn", "--config-name", "-cp", "--config-path", "-cd", "--config-dir", "--experimental-rerun")


def overrides_of(argv):
    """The ``key=value`` overrides of a command line (flags such as ``-m`` dropped).

    Raises
    ------
    CliError
        For options that select another primary config.
    """
    for arg in argv:
        if arg.split("=", 1)[0] in _CONFIG_OPTIONS:
            raise CliError(f"option {arg.split('=', 1)[0]} is not supported by mpadapt run; the configs are "
                           "conf/ (use +experiment=NAME for a named sweep)")
    return [a for a in argv if not a.startswith("-")]


def jobs(argv, conf_dir):
    """The resolved configs (plain dicts, without ``hydra``) of every job of a command line."""
    overrides = overrides_of(argv)
    GlobalHydra.instance().clear()
    out = []
    try:
        with initialize_config_dir(config_dir=conf_dir, version_base="1.3"):
            compose_job = _Composer()
            for combo in _expand_or_explain(overrides):
                cfg = compose_job(combo)
                params = OmegaConf.to_container(cfg.hydra.sweeper.params) if cfg.hydra.sweeper.get("params") else {}
                given = {o.lstrip("+~").split("=")[0] for o in combo}
                extra = [f"{k}={v}" for k, v in (params or {}).items() if k not in given]
                for sub in _expand_or_explain(extra) if extra else [[]]:
                    full = compose_job(combo + sub) if sub else cfg
                    job = OmegaConf.masked_copy(full, [k for k in full if k != "hydra"])
                    try:
                        raw = OmegaConf.to_container(job, resolve=True)
                    except OmegaConfBaseException as exc:
                        raise CliError(str(exc).splitlines()[0]) from None
                    out.append(raw)
    finally:
        GlobalHydra.instance().clear()
    return out


def _is_multirun(argv):
    return any(a in ("-m", "--multirun") for a in argv)


def _refuse_repeated_keys(overrides):
    """CliError if a key is given twice (``gamma=1 gamma=2``: Hydra would silently take the last)."""
    seen = {}
    for ov in overrides:
        key, sep, _ = ov.partition("=")
        if not sep or key.startswith("~"):  # ~key deletes: ~key +key=v (Hydra's delete-then-add) is legal
            continue
        name = key.lstrip("+")
        shown = ov[2:] if ov.startswith("++") else ov  # force_params adds ++ to task.params.*; show what was typed
        if name in seen:
            raise CliError(f"{name} is given twice ({seen[name]}, {shown}); give it once (a sweep: {name}=a,b "
                           "with -m)")
        seen[name] = shown


def _note_unread_keys(overrides, all_jobs):
    """One stderr line per method for top-level keys given on the command line that the method does not read
    (``algorithm=cmaes epsilon=0.5,1.0`` is one run: its jobs after the first are skipped)."""
    import sys

    from mpadapt import methods

    given = {o.lstrip("+~").split("=", 1)[0] for o in overrides}
    seen = set()
    for cfg in all_jobs:
        spec = methods.spec_of(cfg["algorithm"])
        ignored = [k for k in ("epsilon", *spec.ignores())
                   if k in given and (k != "epsilon" or {"epsilon_w", "epsilon_a"} <= set(spec.ignores()))]
        if ignored and spec.name not in seen:
            seen.add(spec.name)
            print(f"mpadapt run: note: {spec.describe_reads()}; {', '.join(ignored)} on the command line "
                  f"{'does' if len(ignored) == 1 else 'do'} not change its runs", file=sys.stderr)


def prevalidate(argv, conf_dir):
    """Validate every job of ``argv``; raise CliError on the first bad one.

    Returns
    -------
    list of dict
        The normalised configs of the jobs.
    """
    overrides = overrides_of(argv)
    _refuse_repeated_keys(overrides)
    if not _is_multirun(argv):
        for ov in overrides:
            if len(_expand_or_explain([ov])) > 1:
                raise CliError(f"{ov} is a sweep; add -m to run it: mpadapt run -m {' '.join(argv)}")
    raw_jobs = jobs(argv, conf_dir)
    if not _is_multirun(argv) and len(raw_jobs) > 1:
        names = sorted({str(raw.get("experiment")) for raw in raw_jobs})
        raise CliError(f"experiment {', '.join(names)} defines a sweep of {len(raw_jobs)} jobs; add -m to run it: "
                       f"mpadapt run -m {' '.join(argv)}")
    all_jobs = [validate(raw) for raw in raw_jobs]
    _note_unread_keys(overrides, all_jobs)
    for folder in {raw["results_dir"] for raw in all_jobs}:
        try:
            Store(folder).check_writable()
        except StoreError as exc:
            raise CliError(str(exc)) from None
    return all_jobs
