"""Build the report: every registered figure (PNG + PDF) and table (CSV + Markdown), and ``index.html``.

Reads only the store.  An entry is redrawn only when its inputs changed: the key hashes the ids of the
runs its sweep selects, each run's manifest (which holds every table's SHA-256), the experiment file, the
entry's module source and the shared helper modules.  The keys live in ``<out>/report-cache.json``.
One entry failing does not stop the others.

``index.html`` is self-contained (images alongside, relative links, no scripts or web fonts): each figure
with its thesis caption and ours, the runs it used (ids, seeds, repeats) and the sweep's settings, each
table inline, our numbers beside the thesis's (:mod:`experiments.thesis_numbers`) and the thesis's claims
measured.
"""

from __future__ import annotations

import hashlib
import html
import inspect
import io
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from mpadapt.store import StoreError, write_atomic

from . import SOURCES, CannotDraw, MissingRuns, registry
from .stats import counted
from .tables import format_cell, markdown
from .thesis_numbers import CAPTIONS, claims, comparisons

__all__ = ["Outcome", "build", "entry_key", "incomplete", "index_html", "minutes_to_run", "CACHE", "DPI",
           "SWEEP_SECONDS"]

CACHE = "report-cache.json"
DPI = 100
#: modules whose source is part of every entry's key (shared drawing, selection and statistics)
_HERE = Path(__file__).resolve().parent


def _code_digest():
    """bytes: SHA-256 over the sources of every module of ``mpadapt`` (tasks, kinematics, ...) and of
    ``mpadapt.experiments``.  Figures import each other's helpers and compute through the tasks' geometry, so
    any change of that code redraws every entry (a full report takes well under a minute); hashed once,
    when this module loads, so a file edited during a long ``--run-missing`` is not taken as drawn."""
    import mpadapt

    h = hashlib.sha256()
    for root in (Path(mpadapt.__file__).resolve().parent, _HERE):
        for path in sorted(root.rglob("*.py")):
            if "benchmarks" in path.parts or "ablations" in path.parts:
                continue
            h.update(f"{path.relative_to(root)}\n".encode())
            h.update(hashlib.sha256(path.read_bytes()).digest())
    return h.digest()


#: the sources the entries draw with (see :func:`_code_digest`)
_SHARED_SOURCES = _code_digest()


#: wall seconds of each sweep's new runs, in the order ``mpadapt report --run-missing`` runs them from an empty
#: store, on 2 cores at load about 1; what "about N minutes" adds up.  All but the ablations from one such call
#: (`/usr/bin/time mpadapt report --run-missing`: 4 min 41 s in all, 44 s of it drawing; docs/reproducing.md has
#: the table).  The on-demand ablations are estimates from CPU time at 0.33 s per CPU second, measured before the
#: faster kl_traj (so probably high): activations_obstacle 46 CPU-s (measured), activations_broken and
#: activations_wipe 99 and 323 CPU-s (scaled from activations_obstacle by the run times of a store where the
#: three ran together)
SWEEP_SECONDS = {"fig2_1": 3, "fig3_1": 1, "fig3_2": 15, "fig3_3": 3, "fig3_4": 2, "fig4_1": 6, "fig4_1_gamma": 14,
                 "fig4_1_cmaes": 8, "fig4_2": 27, "fig4_5": 24, "methods": 121, "fig4_1_estimators": 7,
                 "activations_obstacle": 15, "activations_broken": 33, "activations_wipe": 105}
#: seconds of a sweep that is not in SWEEP_SECONDS, and of drawing the report after the sweeps
_OTHER_SWEEP_S, _DRAW_S = 15, 44


def minutes_to_run(experiments):
    """str: about how long ``mpadapt report --run-missing`` takes for these sweeps (``about 4 minutes``)."""
    seconds = sum(SWEEP_SECONDS.get(name, _OTHER_SWEEP_S) for name in experiments) + _DRAW_S
    if seconds < 90:
        return f"about {10 * max(1, round(seconds / 10))} s"
    return f"about {round(seconds / 30) / 2:g} minutes"


@dataclass
class Outcome:
    """What happened to one entry: status in {drawn, cached, missing, skipped, failed}.

    ``skipped``: this install cannot draw it (:class:`~mpadapt.experiments.CannotDraw`); ``error`` says why and
    ``install`` what enables it.
    """

    name: str
    status: str
    files: list = field(default_factory=list)
    runs: list = field(default_factory=list)
    seconds: float = 0.0
    error: str = ""
    install: str = ""


class _Frozen:
    """A Store whose ``runs_frame`` is read once (the store does not change while the report is built)."""

    def __init__(self, store):
        self._store = store
        self._frame = None

    def __getattr__(self, name):
        return getattr(self._store, name)

    def runs_frame(self):
        if self._frame is None:
            self._frame = self._store.runs_frame()
        return self._frame.copy()


class _Recorder:
    """A Store that remembers which runs were read (the runs a figure actually used)."""

    def __init__(self, store):
        self._store = store
        self.used = set()

    def __getattr__(self, name):
        return getattr(self._store, name)

    def read_table(self, name, run_ids=None):
        self.used.update(self._store.sound_run_ids() if run_ids is None else run_ids)
        return self._store.read_table(name, run_ids)

    def policies(self, run_id):
        self.used.add(run_id)
        return self._store.policies(run_id)

    def manifest(self, run_id):
        self.used.add(run_id)
        return self._store.manifest(run_id)


def _sha(data):
    return hashlib.sha256(data if isinstance(data, bytes) else data.encode()).hexdigest()


def _selected(store, entry):
    """Run ids the entry's sweep selects (MissingRuns if none)."""
    from .sweeps import load_sweep, select_sweep

    if not entry.experiment:
        return sorted(store.sound_run_ids())
    ids = set(select_sweep(store, load_sweep(entry.experiment))["run_id"])
    for name in entry.also:  # optional extra sweeps: read when they exist
        try:
            ids.update(select_sweep(store, load_sweep(name))["run_id"])
        except MissingRuns:
            pass
    return sorted(ids)


def entry_key(store, entry, run_ids, dpi=DPI):
    """str: hash of the entry's inputs (run ids + manifests, experiment file, module and helper sources)."""
    from mpadapt.configs import conf_dir

    h = hashlib.sha256()
    h.update(f"{entry.name}\n{entry.kind}\n{dpi}\n".encode())
    module = entry.func.__module__
    h.update((SOURCES.get(module) or _sha(inspect.getsource(sys.modules[module]))).encode())
    h.update(_SHARED_SOURCES)
    for name in entry.experiments:
        path = conf_dir() / "experiment" / f"{name}.yaml"
        h.update(path.read_bytes() if path.exists() else b"")
    for rid in run_ids:
        try:
            man = (store.runs / rid / "manifest.json").read_bytes()
        except OSError:
            man = b""
        h.update(f"{rid}:{_sha(man)}\n".encode())
    return h.hexdigest()


def incomplete(store, experiment):
    """(have, want): of the runs that the sweep ``experiment`` (an experiment file's name) makes, those present
    and sound in the store, and all of them (its jobs x repeats; jobs that give the same run count once,
    :func:`.sweeps.sweep_run_ids`).

    Only the sweep's own runs count: a run of another sweep that its selection also reads (fig4_1's repeats
    5-9 in fig4_1_gamma's, which makes 5 repeats per gamma) is not one of them.
    """
    from .sweeps import sweep_run_ids

    want = sweep_run_ids(experiment)
    sound = set(store.sound_run_ids()) if store.runs.is_dir() else set()
    return sum(rid in sound for rid in want), len(want)


def _render(entry, result, dpi=DPI):
    """dict of file name -> bytes/str for a drawn result."""
    if entry.kind == "figure":
        out = {}
        for ext in ("png", "pdf"):
            buf = io.BytesIO()
            result.savefig(buf, format=ext, dpi=dpi)
            out[f"{entry.name}.{ext}"] = buf.getvalue()
        return out
    return {f"{entry.name}.csv": result.to_csv(index=False), f"{entry.name}.md": markdown(result, digits=4)}


def _writer(store, out):
    """``(write(name, data) -> Path, folder)``: the store's own report folder, else atomically in ``out``."""
    if out is None:
        return store.write_report_file, store.root / "report"
    out = Path(out)
    return (lambda name, data: write_atomic(out / name, data)), out


def _runs_summary(store, ids):
    """list of dict (run_id, seed, repeat, gamma, algorithm, n_samples, n_iterations) of ``ids``."""
    frame = store.runs_frame()
    if frame.empty or not ids:
        return []
    frame = frame[frame["run_id"].isin(ids)]
    cols = [c for c in ("run_id", "algorithm.name", "gamma", "n_samples", "n_iterations", "seed", "repeat")
            if c in frame.columns]
    frame = frame[cols].sort_values([c for c in cols if c != "run_id"] + ["run_id"])
    return json.loads(frame.to_json(orient="records"))


def build(store, out=None, names=None, force=False, progress=None, dpi=DPI):
    """Draw the entries into ``out`` (default ``<store>/report``) and write index.html.

    Parameters
    ----------
    store : Store
    out : path-like, optional
    names : list of str, optional
        Only these entries (default: all registered).
    force : bool
        Redraw even when the inputs are unchanged.
    progress : callable, optional
        Called with one line per entry.
    dpi : int
        Resolution of the PNGs (part of the cache key).

    Returns
    -------
    list of Outcome
    """
    import matplotlib

    matplotlib.use("Agg")
    say = progress or (lambda line: None)
    store = store if isinstance(store, _Frozen) else _Frozen(store)
    entries = registry()
    names = list(entries) if names is None else list(names)
    write, folder = _writer(store, out)
    cache_path = folder / CACHE
    try:
        cache = json.loads(cache_path.read_text())
    except (OSError, ValueError):
        cache = {}
    outcomes = []
    for i, name in enumerate(names, 1):
        entry = entries[name]
        start = time.perf_counter()
        head = f"[{i}/{len(names)}] {name}"
        try:
            try:  # the sweep selects no runs, or the entry finds some of its runs missing
                ids = _selected(store, entry)
                key = entry_key(store, entry, ids, dpi)
                old = cache.get(name, {})
                if (not force and old.get("key") == key
                        and all((folder / f).is_file() for f in old.get("files", [])) and old.get("files")):
                    outcomes.append(Outcome(name, "cached", old["files"], old.get("runs", [])))
                    say(f"{head}: unchanged, kept {', '.join(str(folder / f) for f in old['files'])}")
                    continue
                rec = _Recorder(store)
                result = entry.func(rec)
            except MissingRuns:
                outcomes.append(Outcome(name, "missing"))
                say(f"{head}: missing runs; make them with: {entry.command}")
                cache.pop(name, None)
                continue
            except CannotDraw as exc:  # this install lacks what draws it (e.g. MuJoCo): said, not drawn
                outcomes.append(Outcome(name, "skipped", error=exc.reason, install=exc.install))
                say(f"{head}: skipped, this install cannot draw it: {exc.reason}"
                    + (f"; `{exc.install}` enables it" if exc.install else ""))
                cache.pop(name, None)
                continue
            files = _render(entry, result, dpi)
            if entry.kind == "figure":
                import matplotlib.pyplot as plt

                plt.close(result)
            paths = [write(fname, data) for fname, data in files.items()]
            runs = _runs_summary(store, sorted(rec.used))
            took = time.perf_counter() - start
            cache[name] = {"key": key, "files": list(files), "runs": runs}
            outcomes.append(Outcome(name, "drawn", list(files), runs, took))
            say(f"{head}: drawn from {counted(len(runs), 'run')} in {took:.1f} s -> "
                f"{', '.join(str(p) for p in paths)}")
        except StoreError:  # the report folder cannot be written: nothing else can be either
            raise
        except Exception as exc:  # one entry failing does not stop the others
            first = str(exc).splitlines()[0] if str(exc) else ""
            outcomes.append(Outcome(name, "failed", error=f"{type(exc).__name__}: {first}"))
            cache.pop(name, None)
            say(f"{head}: FAILED: {type(exc).__name__}: {first}")
    for name in [n for n in cache if n not in entries]:
        cache.pop(name)
    done = {o.name for o in outcomes}
    index_outcomes = outcomes + [Outcome(n, "cached", c.get("files", []), c.get("runs", []))
                                 for n, c in cache.items() if n not in done]
    write(CACHE, json.dumps(cache, indent=1, sort_keys=True))
    write("index.html", index_html(store, folder, entries, index_outcomes))
    return outcomes


def entries_count(n):
    """``1 entry``, ``3 entries``."""
    return f"{n} entr{'y' if n == 1 else 'ies'}"


def _not_drawn_html(rest, entries):
    """The page's last section: missing entries grouped by the command that makes their runs, then the entries
    this install cannot draw (with what enables them) and the failed ones."""
    missing = {}
    for o in rest:
        if o.status == "missing":
            missing.setdefault(entries[o.name].command, []).append(o.name)
    parts = ["<section id='not-drawn'><h2>Not drawn yet</h2>"]
    if missing:
        todo = list(dict.fromkeys(exp for names in missing.values() for n in names for exp in entries[n].experiments))
        n = sum(map(len, missing.values()))
        parts.append(f"<p>{entries_count(n)} need runs: <code>mpadapt report --run-missing</code> makes all of them"
                     f" ({minutes_to_run(todo)} on 2 cores), or one sweep each:</p><ul>")
        for command, names in missing.items():
            parts.append(f"<li><code>{html.escape(command)}</code> makes the runs of {', '.join(names)}</li>")
        parts.append("</ul>")
    for o in rest:
        if o.status == "skipped":
            fix = f"; <code>{html.escape(o.install)}</code> enables it" if o.install else ""
            parts.append(f"<p><b>{o.name}</b>: skipped, this install cannot draw it: {html.escape(o.error)}{fix}</p>")
        elif o.status == "failed":
            parts.append(f"<p><b>{o.name}</b>: <span class=bad>failed: {html.escape(o.error)}</span></p>")
    parts.append("</section>")
    return "".join(parts)


def _tables_in(folder, entries):
    """dict name -> DataFrame of every table CSV in ``folder``."""
    out = {}
    for name, entry in entries.items():
        path = folder / f"{name}.csv"
        if entry.kind == "table" and path.is_file():
            try:
                out[name] = pd.read_csv(path)
            except (OSError, ValueError, pd.errors.ParserError):
                pass
    return out


def _fmt(v, digits=4):
    """An HTML table cell: a float as the Markdown tables write it (:func:`.tables.format_cell`), else escaped text."""
    if isinstance(v, float):
        return format_cell(v, digits)
    return html.escape(str(v))


def _sweep_settings(entry):
    from .sweeps import load_sweep  # cached by name and file stamps

    if not entry.experiment:
        return ""
    try:
        sweep = load_sweep(entry.experiment)
    except FileNotFoundError:
        return ""
    if sweep.cases:
        names = ", ".join(case.name.split("[", 1)[1].rstrip("]") + f" ({counted(case.repeats, 'repeat')})"
                          for case in sweep.cases)
        return (f"<p class=small><b>Sweep</b> <code>conf/experiment/{entry.experiment}.yaml</code> over config "
                f"groups, {counted(len(sweep.cases), 'case')}: {html.escape(names)}.</p>")
    fixed = ", ".join(f"{k}={v}" for k, v in sweep.criteria.items() if not k.startswith("algorithm."))
    swept = ", ".join(f"{k} in {{{', '.join(map(str, v))}}}" for k, v in sweep.params.items())
    return (f"<p class=small><b>Sweep</b> <code>conf/experiment/{entry.experiment}.yaml</code> "
            f"(task {sweep.task}, algorithm {sweep.algorithm}, {counted(sweep.repeats, 'repeat')} per setting). "
            f"Fixed: {html.escape(fixed)}. Swept: {html.escape(swept) or 'nothing'}.</p>")


def _runs_html(runs):
    if not runs:
        return ""
    frame = pd.DataFrame(runs)
    groups = [c for c in ("algorithm.name", "gamma", "n_samples", "n_iterations") if c in frame.columns]
    seeds = sorted(set(frame["seed"])) if "seed" in frame.columns else []
    lines = []
    if groups:
        for key, grp in frame.groupby(groups, sort=True, dropna=False):
            key = key if isinstance(key, tuple) else (key,)
            label = ", ".join(f"{g.split('.')[0]}={_fmt(v)}" for g, v in zip(groups, key, strict=True))
            reps = sorted(set(grp["repeat"])) if "repeat" in grp.columns else []
            lines.append(f"<li>{label}: {len(grp)} runs (repeats {_span(reps)})</li>")
    ids = " ".join(f"<code>{html.escape(r['run_id'])}</code>" for r in runs)
    return (f"<details><summary>{len(runs)} runs read (seeds {_span(seeds)}; the caption says which are drawn)"
            f"</summary><ul>{''.join(lines)}</ul>"
            f"<p class=small>run ids: {ids}</p></details>")


def _span(values):
    values = list(values)
    if not values:
        return "-"
    if all(isinstance(v, int) for v in values) and values == list(range(values[0], values[0] + len(values))):
        return f"{values[0]}" if len(values) == 1 else f"{values[0]}-{values[-1]}"
    return ", ".join(map(str, values))


def _df_html(df):
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns)
    rows = "".join("<tr>" + "".join(f"<td>{_fmt(v)}</td>" for v in row) + "</tr>" for row in df.itertuples(index=False))
    return f"<div class=scroll><table><tr>{head}</tr>{rows}</table></div>"


_CSS = """body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em;line-height:1.4}
img{max-width:100%;border:1px solid #ccc}table{border-collapse:collapse;font-size:0.85em}
td,th{border:1px solid #bbb;padding:2px 6px;text-align:right}th{background:#eee}.small{font-size:0.85em;color:#333}
.scroll{overflow-x:auto}.ok{color:#176a17}.bad{color:#a11}blockquote{margin:0.3em 1em;color:#444;font-style:italic}
section{border-top:2px solid #ddd;margin-top:1.5em}"""


def _order(entry):
    """Sort key: thesis figure, then our additions to it (``fig4_1_tradeoff`` after 4.1), figures before tables."""
    import re

    found = re.match(r"(?:fig|table)(\d+)_(\d+)", entry.name)
    place = entry.thesis or (f"{found[1]}.{found[2]}~" if found else "9")
    return (place, entry.kind != "figure", entry.name)


def index_html(store, folder, entries, outcomes):
    """str: the report page (see the module docstring)."""
    by = {o.name: o for o in outcomes}
    current = {o.name for o in outcomes if o.status in ("drawn", "cached")}  # files of the others may be stale
    tables = _tables_in(folder, {n: e for n, e in entries.items() if n in current})
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>mpadapt report</title><style>{_CSS}"
             "</style></head><body><h1>Context-driven Movement Primitive Adaptation: the thesis reproduced</h1>",
             f"<p class=small>Store: <code>{html.escape(str(store.root))}</code>; written "
             f"{time.strftime('%Y-%m-%d %H:%M:%S UTC', time.gmtime())}. Every number below is read from the "
             "store's runs; nothing is recomputed.</p>"]
    shown = [o for o in outcomes if o.status in ("drawn", "cached")]
    rest = [o for o in outcomes if o.status not in ("drawn", "cached")]
    parts.append(f"<p>{entries_count(len(shown))} drawn"
                 + (f"; <a href='#not-drawn'>{len(rest)} not drawn yet</a> (what makes them is at the end)"
                    if rest else "") + ".</p>")
    rows = comparisons(tables)
    parts.append("<h2>Our numbers beside the thesis's</h2><table><tr><th>quantity</th><th>thesis</th><th>ours</th>"
                 "<th>difference (ours - thesis)</th><th>unit</th><th>table</th><th>source</th></tr>")
    for r in rows:
        parts.append(f"<tr><td style='text-align:left'>{html.escape(r['quantity'])}</td><td>{_fmt(r['thesis'])}</td>"
                     f"<td>{_fmt(r['ours']) or 'missing'}</td><td>{_fmt(r['difference'])}</td><td>{r['unit']}</td>"
                     f"<td><a href='#{r['table']}'>{r['table']}</a></td>"
                     f"<td style='text-align:left' class=small>{html.escape(r['source'])}</td></tr>")
    parts.append("</table>")
    measured = claims(tables)
    parts.append("<h2>The thesis's claims, measured</h2><table><tr><th>figure</th><th>claim</th><th>measured</th>"
                 "<th>holds</th></tr>")
    for c in measured:
        mark = {True: "<span class=ok>yes</span>", False: "<span class=bad>no</span>", None: "-"}[c["holds"]]
        parts.append(f"<tr><td>{c['figure']}</td><td style='text-align:left'>{html.escape(c['claim'])}</td>"
                     f"<td style='text-align:left'>{html.escape(c['measured'])} (<a href='#{c['table']}'>"
                     f"{c['table']}</a>)</td><td>{mark}</td></tr>")
    parts.append("</table>")
    # only this build's (or the cache's) files: a missing or failed entry's old files are not shown
    order = [e for e in sorted(entries.values(), key=_order) if e.name in current]
    for e in (e for e in order if e.summary is not None and e.name in tables):  # a table's words, from its numbers
        parts.append(f"<h2 id='{e.name}-summary'>In words: <a href='#{e.name}'>{e.name}</a></h2>")
        parts.extend(f"<p><b>{html.escape(heading)}.</b> {html.escape(text)}</p>"
                     for heading, text in e.summary(tables[e.name]))
    parts.append("<h2>Contents</h2><ul>" + "".join(
        f"<li><a href='#{e.name}'>{e.name}</a> ({e.kind}{', thesis Fig. ' + e.thesis if e.thesis else ''})</li>"
        for e in order) + (f"<li><a href='#not-drawn'>not drawn yet ({len(rest)})</a></li>" if rest else "")
        + "</ul>")
    for e in order:
        o = by.get(e.name)
        files = [f for f in o.files if (folder / f).is_file()]
        title = f"{e.name}" + (f" &mdash; thesis Figure {e.thesis}" if e.thesis else " &mdash; not in the thesis")
        parts.append(f"<section id='{e.name}'><h2>{title}</h2>")
        if e.thesis in CAPTIONS:
            parts.append(f"<p class=small><b>Thesis caption (Fig. {e.thesis}):</b></p>"
                         f"<blockquote>{html.escape(CAPTIONS[e.thesis])}</blockquote>")
        parts.append(f"<p><b>Ours:</b> {html.escape(e.caption)}</p>")
        if e.kind == "figure" and f"{e.name}.png" in files:
            parts.append(f"<a href='{e.name}.pdf'><img src='{e.name}.png' alt='{e.name}'></a>")
        elif e.kind == "table" and e.name in tables:
            parts.append(_df_html(tables[e.name]))
        if files:
            parts.append("<p class=small>Files: " + ", ".join(f"<a href='{f}'>{f}</a>" for f in files) + "</p>")
        parts.append(_sweep_settings(e))
        parts.append(_runs_html(o.runs if o else []))
        parts.append("</section>")
    plots = sorted(p.name for p in folder.glob("plot_*.png"))
    if plots:  # what `mpadapt plot` drew into this folder
        parts.append("<section id='plots'><h2>Plots of your runs (<code>mpadapt plot</code>)</h2>")
        for name in plots:
            stem = html.escape(name[:-4])
            parts.append(f"<h3>{stem[5:]}</h3><a href='{stem}.pdf'><img src='{html.escape(name)}' alt='{stem}'></a>")
        parts.append("</section>")
    if rest:
        parts.append(_not_drawn_html(rest, entries))
    parts.append("</body></html>")
    return "\n".join(parts)
