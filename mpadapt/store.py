"""The result store: one folder per run of Parquet tables plus a manifest.  The only module that touches it.

Layout under the results folder::

    runs/<run_id>/manifest.json      written last: run_id, status "complete", config, versions, wall_s
    runs/<run_id>/metrics.parquet    one row per iteration
    runs/<run_id>/policies.parquet   name, dim, mean (list<double>), cov (list<double>, row-major d x d)
    runs/<run_id>/basis.parquet      primitive tasks: t, phi (list<double>) per time step
    runs/<run_id>/eval.parquet       post-hoc evaluation by sampling, one row per policy

A run is written into a hidden temporary folder ``runs/.tmp-<run_id>-<pid>-<random>``,
the manifest last; every file is flushed and ``fsync``'ed, then the folder
itself, and the folder is renamed into place in one atomic step, after which
``runs/`` is ``fsync``'ed.  So a folder ``runs/<run_id>`` holds a complete run
even after a power cut, and an interrupted write leaves only a hidden
temporary folder, which readers ignore and the next write of that run clears
(once its process is gone).  Folders and files get the user's umask (shared
file systems, e.g. for SLURM).

Integrity: the manifest's ``tables`` records each table's SHA-256, size and
row count; Parquet files carry page checksums, verified on every read.
:meth:`Store.check_run` checks one run (manifest, files, hashes, row counts,
one metrics row per iteration); readers (:meth:`Store.runs_frame`,
:meth:`Store.read_table`) skip a damaged run and record it in
:attr:`Store.damaged`; :meth:`Store.quarantine` moves a damaged run to
``runs/.corrupt/<run_id>-<time>/`` (nothing is deleted).

Speed at scale: a check's verdict is kept in the store's catalog
(``.catalog/`` beside ``runs/``, :mod:`mpadapt.catalog`) with the stat signature of every
file it read, so a run whose files are unchanged is not read again; the
catalog also holds what listing and selecting runs need (the flattened config,
status, table sizes and rows, the final iteration's numbers), and it is derived
data: deleted or damaged, it is rebuilt from the run folders.
:meth:`Store.read_table` reads one table of many runs as one pyarrow dataset
scan.

A run is made under a per-run lock (:meth:`Store.lock_run`, an ``flock`` on
``runs/.lock-<run_id>``, released by the system when its process dies), so
concurrent sweeps into one store do not compute the same run twice.

The report's files go to ``report/<name>`` through :meth:`Store.write_report_file`.
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import os
import shutil
import socket
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .catalog import FOLDER, catalog_of, signature

if TYPE_CHECKING:  # numpy, pandas and pyarrow load where they are used: `mpadapt ls` needs none of them
    import numpy as np
    import pandas as pd
    import pyarrow as pa

    from .gaussian import Gaussian

#: Tables here are small: read them on the calling thread, without Arrow's CPU and I/O thread pools, whose
#: teardown at interpreter exit can abort a finished process ("terminate called without an active
#: exception", apache/arrow#34314).
_READ_OPTIONS = {"use_threads": False, "pre_buffer": False}

__all__ = ["Store", "StoreError", "RunDamaged", "RunLock", "canonical", "config_summary", "run_id_of", "TABLES"]

TABLES = ("metrics", "policies", "basis", "eval")


class StoreError(RuntimeError):
    """A problem with the results folder (unwritable, corrupt file); the message names the path."""


class RunDamaged(StoreError):
    """A run in the store fails its checks (:meth:`Store.check_run`); ``run_id`` and ``reason`` say which and why."""

    def __init__(self, run_id, reason, summary=""):
        super().__init__(f"run {run_id}{' (' + summary + ')' if summary else ''} is damaged: {reason}")
        self.run_id, self.reason, self.summary = run_id, reason, summary


def write_atomic(path: Path | str, data: bytes | str) -> Path:
    """Write ``data`` to ``path`` atomically (a temporary name beside it, then a rename), creating the folder.

    Raises
    ------
    StoreError
        Naming the path, if it cannot be written; no temporary file is left behind.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as fh:
            fh.write(data.encode() if isinstance(data, str) else data)
        os.replace(tmp, path)
    except OSError as exc:
        try:
            tmp.unlink()
        except OSError:  # never made, or its folder is not one
            pass
        raise StoreError(f"cannot write {path}: {exc.strerror or exc}") from None
    return path


def canonical(value: Any) -> Any:
    """The form of a config value that is hashed: whole numbers compare equal whatever their type.

    ``4`` and ``4.0`` become ``4.0``; integers beyond 2**53 stay exact integers;
    mappings and sequences are converted recursively.
    """
    if isinstance(value, dict):
        return {str(k): canonical(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [canonical(v) for v in value]
    if isinstance(value, int) and not isinstance(value, bool):
        return float(value) if abs(value) < 2**53 else value
    return value


def run_id_of(identity: dict) -> str:
    """A stable 12-hex-digit id of a run's identity (a JSON-serialisable mapping).

    Keys are sorted, numbers made canonical (:func:`canonical`) and floats
    written with ``repr``, so ``1e-7`` and ``1e-07``, ``4`` and ``4.0`` give
    the same id.
    """
    text = json.dumps(canonical(identity), sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def _process_alive(pid):
    """bool: a process with this id exists on this machine."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _umask():
    """int: the process's umask (read without changing it for longer than a call)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _write_bytes(path, data):
    """Write ``data`` to a new file ``path``, flush and fsync it."""
    with open(path, "xb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())


def _fsync_dir(path):
    """fsync a folder (its entries: files created or renamed in it)."""
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _parquet_bytes(table):
    """bytes: ``table`` as a Parquet file with page checksums."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, write_page_checksum=True)
    return sink.getvalue().to_pybytes()


def _write_parquet(table, path):
    """Write ``table`` to ``path`` (durably); return its manifest entry: file, sha256, size, rows."""
    data = _parquet_bytes(table)
    _write_bytes(path, data)
    return {"file": path.name, "sha256": hashlib.sha256(data).hexdigest(), "size": len(data), "rows": table.num_rows}


def _read_parquet(path, columns=None):
    """pyarrow.Table of a Parquet file (``columns`` of it, or all), its page checksums verified."""
    import pyarrow.parquet as pq

    return pq.read_table(path, columns=columns, page_checksum_verification=True, **_READ_OPTIONS)


def config_summary(config: dict | None) -> str:
    """str: ``task=... algorithm=... gamma=... seed=... repeat=...`` of a run's config (how a user knows it)."""
    if not isinstance(config, dict):
        return ""
    parts = []
    task, algorithm = config.get("task"), config.get("algorithm")
    if isinstance(task, dict) and task.get("name"):
        parts.append(f"task={task['name']}")
    if isinstance(algorithm, dict) and algorithm.get("name"):
        parts.append(f"algorithm={algorithm['name']}")
    for key in ("experiment", "gamma", "epsilon", "seed", "repeat"):
        value = config.get(key)
        if value is not None:
            parts.append(f"{key}={value:g}" if isinstance(value, float) else f"{key}={value}")
    return " ".join(parts)


def policies_table(policies: dict[str, Gaussian]) -> pa.Table:
    """pyarrow.Table of named Gaussians: name, dim, mean (list<double>), cov (list<double> row-major)."""
    import pyarrow as pa

    names = list(policies)
    return pa.table({
        "name": pa.array(names, pa.string()),
        "dim": pa.array([policies[n].dim for n in names], pa.int64()),
        "mean": pa.array([policies[n].mean.tolist() for n in names], pa.list_(pa.float64())),
        "cov": pa.array([policies[n].cov.reshape(-1).tolist() for n in names], pa.list_(pa.float64())),
    })


def basis_table(t: np.ndarray, phi: np.ndarray) -> pa.Table:
    """pyarrow.Table with one row per time step: step, t, phi (list<double>)."""
    import numpy as np
    import pyarrow as pa

    return pa.table({
        "step": pa.array(np.arange(len(t)), pa.int64()),
        "t": pa.array(np.asarray(t, float)),
        "phi": pa.array([row.tolist() for row in np.asarray(phi, float)], pa.list_(pa.float64())),
    })


class RunLock:
    """An exclusive lock on one run of a store (a context manager; :meth:`release` to let go).

    Made by :meth:`Store.lock_run`.  The lock file is removed on release; a
    process that dies holding it loses the lock (``flock`` is released by the
    system), and the next holder removes the file.
    """

    def __init__(self, path, fd):
        self.path, self._fd = path, fd

    def release(self) -> None:
        if self._fd is None:
            return
        try:
            os.unlink(self.path)  # while still locked: nobody can lock this inode and keep it
        except OSError:
            pass
        os.close(self._fd)
        self._fd = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()


class Store:
    """A results folder.

    Parameters
    ----------
    root : str or Path
        Created on first write.
    """

    def __init__(self, root):
        self.root = Path(root)
        self.runs = self.root / "runs"
        #: run_id -> RunDamaged: the damaged runs that readers skipped (and :meth:`sound_run_ids` found)
        self.damaged = {}
        self._checked = {}

    # ------------------------------------------------------------------ write
    def check_writable(self) -> None:
        """Create the folder if needed and prove it is writable.

        Raises
        ------
        StoreError
            Naming the folder and the reason.
        """
        try:
            self.runs.mkdir(parents=True, exist_ok=True)
            probe = self.runs / f".probe-{os.getpid()}"
            probe.write_text("")
            probe.unlink()
        except OSError as exc:
            raise StoreError(f"results_dir={str(self.root)!r} is not writable ({exc.strerror or exc})") from None

    def check_readable(self) -> None:
        """Prove the folder exists and is a folder (an empty or new store is fine).

        Raises
        ------
        StoreError
            Naming the path: it does not exist, or it is a file.
        """
        if not self.root.exists():
            raise StoreError(f"results_dir={str(self.root)!r} does not exist")
        if not self.root.is_dir():
            raise StoreError(f"results_dir={str(self.root)!r} is not a folder")

    def lock_run(self, run_id: str, wait: bool = False) -> RunLock | None:
        """Take the per-run lock of ``run_id``.

        Parameters
        ----------
        run_id : str
        wait : bool
            Wait while another process holds it; otherwise return None at once.

        Returns
        -------
        RunLock or None
            None if another process holds the lock and ``wait`` is false.
        """
        path = self.runs / f".lock-{run_id}"
        try:
            self.runs.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise StoreError(f"cannot write into {self.runs}: {exc}") from None
        while True:
            try:
                fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
            except OSError as exc:
                raise StoreError(f"cannot lock run {run_id} in {self.runs}: {exc}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
            except OSError as exc:
                os.close(fd)
                if exc.errno in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                    return None
                raise StoreError(f"cannot lock run {run_id} in {self.runs}: {exc}") from None
            try:
                same = os.stat(path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:  # else the holder removed the file on release: lock the new one
                os.ftruncate(fd, 0)
                os.write(fd, f"{socket.gethostname()} {os.getpid()}\n".encode())
                return RunLock(path, fd)
            os.close(fd)

    def write_report_file(self, name: str, data: bytes | str) -> Path:
        """Write ``report/<name>`` atomically (a temporary name, then a rename); return its Path.

        Parameters
        ----------
        name : str
            A file name (no folders), e.g. ``fig3_3.png``.
        data : bytes or str

        Raises
        ------
        StoreError
            Naming the path, if it cannot be written (e.g. a read-only store).
        """
        if not name or Path(name).name != name or name.startswith("."):
            raise ValueError(f"report file name {name!r} is not allowed; allowed: a plain file name")
        return write_atomic(self.root / "report" / name, data)

    def is_complete(self, run_id: str) -> bool:
        """bool: a run folder with this id and a manifest exists (cheap; :meth:`check_run` verifies it)."""
        return (self.runs / run_id / "manifest.json").is_file()

    def write_run(self, run_id: str, manifest: dict, metrics: list[dict], policies: dict[str, Gaussian],
                  evaluation: list[dict], basis: tuple[np.ndarray, np.ndarray] | None = None) -> Path:
        """Write one complete run atomically and durably.

        Every file and the temporary folder are fsync'ed before the folder is
        renamed into place, and ``runs/`` is fsync'ed after the rename.

        Parameters
        ----------
        run_id : str
        manifest : dict
            JSON-serialisable; ``run_id``, ``status`` and ``tables`` (SHA-256, size and
            rows of each table file) are set here.
        metrics : list of dict
        policies : dict of str -> Gaussian
        evaluation : list of dict
        basis : tuple (t, phi), optional

        Returns
        -------
        Path
            The run's folder.  If another process completed the same run first,
            its folder is kept and this write is discarded.

        Raises
        ------
        StoreError
            One line naming the run, the folder and the reason (e.g. no space
            left on device).  Nothing of this run is then visible in ``runs/``,
            and the other runs are untouched.
        """
        final = self.runs / run_id
        started = time.time_ns()
        try:
            self.runs.mkdir(parents=True, exist_ok=True)
            self._clear_stale(run_id)
            tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{run_id}-{os.getpid()}-", dir=self.runs))
        except OSError as exc:
            raise StoreError(f"cannot write into {self.runs}: {exc.strerror or exc}") from None
        try:
            written = self._write_tables(tmp, run_id, manifest, metrics, policies, evaluation, basis)
            os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0700
            _fsync_dir(tmp)
            os.rename(tmp, final)
        except OSError as exc:
            shutil.rmtree(tmp, ignore_errors=True)
            if final.is_dir() and self.check_run(run_id) is None:
                return final  # another process completed the same run first
            raise StoreError(f"cannot write run {run_id} into {self.runs}: {exc.strerror or exc}") from None
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        try:
            _fsync_dir(self.runs)
        except OSError as exc:
            raise StoreError(f"run {run_id} is in {self.runs} but the folder could not be synced to disk "
                             f"({exc.strerror or exc}); it may be lost on a power cut") from None
        self._record_written(run_id, written, metrics, evaluation, started)
        return final

    def _record_written(self, run_id, manifest, metrics, evaluation, started):
        """Put the run just written into the catalog (what ls lists), without reading it back.

        Its files were written after ``started``, so the row is never trusted as a verdict: the first reader
        checks the run in full once and records a row of its own (git's "racily clean" rule, see
        :func:`mpadapt.catalog.trusted`; about 2.5 ms a run).  The row makes every writer's runs visible in
        the journal as they are written, and counts towards the next compaction.
        """
        files = ["manifest.json", *(e["file"] for e in manifest["tables"].values())]
        rows = [None, *(e["rows"] for e in manifest["tables"].values())]
        row = {"run_id": run_id, "files": files, "stat": signature(str(self.runs / run_id), files),
               "checked_ns": started, "reason": None, "rows": rows,
               **_facts(manifest, _final_of(metrics), _eval_of(evaluation))}
        catalog_of(self.runs).record(row)

    def _clear_stale(self, run_id):
        """Remove temporary folders of ``run_id`` left by processes that no longer exist."""
        for tmp in self.runs.glob(f".tmp-{run_id}-*"):
            try:
                pid = int(tmp.name.split("-")[2])
            except (IndexError, ValueError):
                continue
            if not _process_alive(pid):
                shutil.rmtree(tmp, ignore_errors=True)

    @staticmethod
    def _write_tables(tmp, run_id, manifest, metrics, policies, evaluation, basis):
        """Write the tables and then the manifest into ``tmp``; return the manifest as written."""
        import pandas as pd
        import pyarrow as pa

        entries = {}
        mdf = pd.DataFrame(metrics)
        mdf.insert(0, "run_id", run_id)
        entries["metrics"] = _write_parquet(pa.Table.from_pandas(mdf, preserve_index=False, nthreads=1),
                                            tmp / "metrics.parquet")
        entries["policies"] = _write_parquet(policies_table(policies), tmp / "policies.parquet")
        edf = pd.DataFrame(evaluation)
        edf.insert(0, "run_id", run_id)
        entries["eval"] = _write_parquet(pa.Table.from_pandas(edf, preserve_index=False, nthreads=1),
                                         tmp / "eval.parquet")
        if basis is not None:
            entries["basis"] = _write_parquet(basis_table(*basis), tmp / "basis.parquet")
        manifest = dict(manifest, run_id=run_id, status="complete", tables=entries)
        text = json.dumps(manifest, indent=2, sort_keys=True, default=str)
        _write_bytes(tmp / "manifest.json", text.encode())  # written last: marks completion
        return json.loads(text)  # as a reader sees it (e.g. numpy numbers as JSON numbers)

    # ----------------------------------------------------------------- verify
    def run_folders(self) -> list[str]:
        """list of str: every run folder in ``runs/`` (not hidden), complete or not, sorted."""
        try:
            with os.scandir(self.runs) as entries:
                return sorted(e.name for e in entries if not e.name.startswith(".") and e.is_dir())
        except (FileNotFoundError, NotADirectoryError):
            return []

    def check_run(self, run_id: str) -> str | None:
        """Check one run: its manifest parses; its files exist with their sizes and SHA-256;
        the Parquet files open (page checksums verified) with their row counts; the metrics
        hold one row per iteration.

        A table whose SHA-256 matches its manifest is the very file the writer made, so its
        pages are decoded only where the catalog needs numbers from it (metrics, eval); a table
        without a recorded hash is decoded in full, its page checksums verified.

        Returns
        -------
        str or None
            None if the run is sound, else the reason (one line).  The verdict is kept in the
            store's catalog with the stat signature of the files read (:mod:`mpadapt.catalog`)
            and used again, without reading the run, while the files stat the same.
        """
        cat = catalog_of(self.runs)
        row = cat.lookup(run_id, str(self.runs / run_id))
        if row is None:
            row = self._check_and_record(run_id, cat)
        return row["reason"]

    def _check_and_record(self, run_id, cat):
        """The catalog row of a full check of ``run_id``, recorded unless the run changed while it was read."""
        started = time.time_ns()
        reason, facts, read = self._examine(run_id)
        row = {"run_id": run_id, "checked_ns": started, "reason": reason, **facts}
        if read is not None:
            row.update(files=[f for f, _, _ in read], stat=[x for _, st, _ in read for x in st],
                       rows=[n for _, _, n in read])
            cat.record(row)
        return row

    def _examine(self, run_id):
        """(reason, facts, read) of a full check: the reason as :meth:`check_run` returns it, what the catalog
        keeps of the run (:func:`_facts`), and ``(file, its stat signature taken before it was read, its
        Parquet rows or None)`` per file read (None if the folder is missing or a file changed meanwhile)."""
        folder = self.runs / run_id
        if not folder.is_dir():
            return "the run folder is missing", {}, None
        read = []
        reason, facts = self._examine_files(run_id, folder, read)
        if signature(str(folder), [f for f, _, _ in read]) != [x for _, st, _ in read for x in st]:
            return reason, facts, None
        return reason, facts, read

    def _examine_files(self, run_id, folder, read_log):
        """(reason, facts) of :meth:`_examine`; appends each file's stat to ``read_log`` before reading it."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        def read(name):
            path = folder / name
            stat = signature(str(folder), [name])
            read_log.append([name, stat, None])
            if stat[0] is None:
                raise FileNotFoundError(path)
            return path.read_bytes()

        try:
            text = read("manifest.json").decode("utf-8")
        except FileNotFoundError:
            return "manifest.json is missing", {}
        except OSError as exc:
            return f"manifest.json cannot be read ({exc.strerror or exc})", {}
        except ValueError:
            return "manifest.json does not parse as JSON (not UTF-8 text)", {}
        try:
            man = json.loads(text)
        except json.JSONDecodeError as exc:
            return f"manifest.json does not parse as JSON ({exc.msg} at line {exc.lineno} column {exc.colno})", {}
        if not isinstance(man, dict):
            return "manifest.json is not a JSON object", {}
        brief = {"summary": config_summary(man.get("config"))}  # for the damage message
        if man.get("run_id") != run_id or man.get("status") != "complete":
            return f"manifest.json is not the complete manifest of {run_id}", brief
        entries = man.get("tables")
        if entries is None:  # written before the manifest recorded hashes: the files must open
            read_log.append([FOLDER, signature(str(folder), [FOLDER]), None])  # the files read depend on it
            entries = {n: {"file": f"{n}.parquet"} for n in TABLES
                       if n != "basis" or (folder / "basis.parquet").exists()}
        if not isinstance(entries, dict) or "metrics" not in entries:
            return "manifest.json lists no metrics table", brief
        tables = {}
        for name, entry in entries.items():
            fname = Path(str(entry.get("file", f"{name}.parquet"))).name
            try:
                data = read(str(entry.get("file", f"{name}.parquet")))
            except FileNotFoundError:
                return f"{fname} is missing", brief
            except OSError as exc:
                return f"{fname} cannot be read ({exc.strerror or exc})", brief
            if "size" in entry and len(data) != entry["size"]:
                return f"{fname} has {len(data)} bytes, the manifest says {entry['size']} (truncated or changed)", brief
            hashed = "sha256" in entry
            if hashed and hashlib.sha256(data).hexdigest() != entry["sha256"]:
                return f"{fname} does not match its SHA-256 in the manifest (changed on disk)", brief
            read_log[-1][2] = entry.get("rows")
            if hashed and name not in _KEPT:  # the writer's own bytes: nothing in them to check again
                continue
            try:
                pf = pq.ParquetFile(pa.BufferReader(data), page_checksum_verification=True)
                have = set(pf.schema_arrow.names)
                cols = [c for c in _KEPT[name] if c in have] if hashed else None
                table = pf.read(columns=cols, use_threads=False)
            except (pa.ArrowException, OSError) as exc:
                return f"{fname} is not a readable Parquet file ({str(exc).splitlines()[0][:100]})", brief
            if "rows" in entry and table.num_rows != entry["rows"]:
                return f"{fname} has {table.num_rows} rows, the manifest says {entry['rows']}", brief
            read_log[-1][2] = table.num_rows
            tables[name] = table
        n_iter = (man.get("config") or {}).get("n_iterations")
        if n_iter is not None and "iteration" in tables["metrics"].column_names:
            its = sorted(tables["metrics"].column("iteration").to_pylist())
            if its != list(range(1, int(n_iter) + 1)):
                return f"metrics.parquet has {len(its)} iteration rows, not one per iteration (1..{int(n_iter)})", brief
        final = _final_of(tables["metrics"].to_pylist())
        ev = _eval_of(tables["eval"].to_pylist()) if "eval" in tables else {}
        return None, _facts(man, final, ev)

    def summary(self, run_id: str) -> str:
        """str: the config summary of a run (``task=... gamma=...``), or ``""`` if its manifest is unreadable."""
        try:
            man = json.loads((self.runs / run_id / "manifest.json").read_bytes())
        except (OSError, ValueError):
            return ""
        return config_summary(man.get("config")) if isinstance(man, dict) else ""

    def _damage(self, run_id, reason, summary=None):
        self.damaged[run_id] = RunDamaged(run_id, reason, self.summary(run_id) if summary is None else summary)
        return self.damaged[run_id]

    def catalog_rows(self, full: bool = False, progress=None) -> list[dict]:
        """The catalog row of every run folder, sorted by run id; damaged runs go into :attr:`damaged` too.

        A run whose files stat as when it was last checked is not read; the others are checked in full
        (:meth:`check_run`) and their rows recorded.  The pass may compact the catalog's journal.

        Parameters
        ----------
        full : bool
            Check every run in full, whatever the catalog holds (``mpadapt verify``).
        progress : callable, optional
            ``progress(done, total)`` after each run.

        Returns
        -------
        list of dict
            ``run_id``, ``reason`` (None if sound; then ``summary`` names the config), ``config``
            (flattened, as in :meth:`runs_frame`), ``status``, ``wall_s``, ``final`` (the last iteration's
            ``iteration``, ``reward_mean``, ``kl_target``), ``eval`` (the combined policy's
            ``collision_free_rate`` and ``success_rate``), ``files`` (the files checked), ``stat`` (their
            size, mtime_ns and inode, flat), ``rows`` (their Parquet rows), ``checked_ns``.
        """
        cat = catalog_of(self.runs)
        cat.refresh()
        folders = self.run_folders()
        out = []
        prefix = str(self.runs) + os.sep
        for i, rid in enumerate(folders):
            row = None if full else cat.match(rid, prefix + rid)
            if row is None:
                row = self._check_and_record(rid, cat)
            if row["reason"] is not None:
                self._damage(rid, row["reason"], row.get("summary"))
            out.append(row)
            if progress is not None:
                progress(i + 1, len(folders))
        present = set(folders)
        gone = sum(rid not in present for rid in cat.run_ids())  # folders removed (or quarantined) since
        if cat.needs_compaction(gone):
            cat.compact({r["run_id"]: r for r in out if "stat" in r})
        return out

    def sound_run_ids(self) -> list[str]:
        """list of str: ids of the runs that pass :meth:`check_run`; the others go into :attr:`damaged`."""
        return [r["run_id"] for r in self.catalog_rows() if r["reason"] is None]

    def quarantine(self, run_id: str) -> Path:
        """Move run folder ``run_id`` to ``runs/.corrupt/<run_id>-<time>/`` (nothing deleted); return the new Path."""
        corrupt = self.runs / ".corrupt"
        now = time.time()
        stamp = time.strftime("%Y%m%dT%H%M%S", time.gmtime(now)) + f".{int(now % 1 * 1e6):06d}Z"
        dest = corrupt / f"{run_id}-{stamp}"
        try:
            corrupt.mkdir(exist_ok=True)
            os.rename(self.runs / run_id, dest)
            _fsync_dir(corrupt)
            _fsync_dir(self.runs)
        except OSError as exc:
            raise StoreError(f"cannot move damaged run {run_id} to {corrupt}: {exc.strerror or exc}") from None
        self.damaged.pop(run_id, None)
        return dest

    # ------------------------------------------------------------------- read
    def run_ids(self) -> list[str]:
        """list of str: ids of complete runs, sorted."""
        if not self.runs.is_dir():
            return []
        return sorted(p.name for p in self.runs.iterdir() if not p.name.startswith(".") and
                      (p / "manifest.json").is_file())

    def manifest(self, run_id: str) -> dict:
        """dict: the manifest of a run (StoreError if unreadable)."""
        path = self.runs / run_id / "manifest.json"
        try:
            with open(path) as fh:
                man = json.load(fh)
        except (OSError, ValueError) as exc:
            raise StoreError(f"cannot read {path}: {exc}") from None
        if not isinstance(man, dict):
            raise StoreError(f"cannot read {path}: not a JSON object")
        return man

    def runs_frame(self) -> pd.DataFrame:
        """pandas.DataFrame: one row per sound run with ``run_id``, ``wall_s`` and
        the flattened config (``task.name``, ``gamma``, ``seed``, ...).

        Damaged runs (:meth:`check_run`) are left out and recorded in :attr:`damaged`.
        Served from the catalog: a run is read only if it changed since it was last checked."""
        import pandas as pd

        return pd.DataFrame([{"run_id": r["run_id"], "status": r.get("status"), "wall_s": r.get("wall_s"),
                              **r.get("config", {})} for r in self.catalog_rows() if r["reason"] is None])

    def _sound_rows(self, run_ids):
        """The catalog rows of the sound runs among ``run_ids`` (all sound runs if None); the others are damaged."""
        if run_ids is None:
            return [r for r in self.catalog_rows() if r["reason"] is None]
        cat = catalog_of(self.runs)
        out = []
        for rid in run_ids:
            row = cat.lookup(rid, str(self.runs / rid)) or self._check_and_record(rid, cat)
            if row["reason"] is None:
                out.append(row)
            else:
                self._damage(rid, row["reason"], row.get("summary"))
        return out

    def read_table(self, name: str, run_ids: list[str] | None = None,
                   columns: list[str] | None = None) -> pd.DataFrame:
        """Concatenate one table over runs: one pyarrow dataset scan of their files.

        Parameters
        ----------
        name : {"metrics", "policies", "basis", "eval"}
        run_ids : list of str, optional
            Default: all sound runs.
        columns : list of str, optional
            Only these columns (and ``run_id``); default all.  Columns that no run has are left out.

        Returns
        -------
        pandas.DataFrame
            With a ``run_id`` column, runs in the order given (default: by id).  A column that some runs
            lack is null (NaN) for them.  Damaged runs (:meth:`check_run`, or a page checksum that fails on
            this read) are left out and recorded in :attr:`damaged`.

        Raises
        ------
        StoreError
            If the runs' tables do not make one table (a column holds numbers in one run, text in another).
        """
        if name not in TABLES:
            raise ValueError(f"table {name!r} is unknown; known: {', '.join(TABLES)}")
        import pandas as pd

        fname = f"{name}.parquet"
        ids = [r["run_id"] for r in self._sound_rows(run_ids) if fname in r.get("files", ())]
        if not ids:
            return pd.DataFrame()
        table = self._scan(fname, ids, columns)
        return table.to_pandas(use_threads=False) if table is not None else pd.DataFrame()

    def _scan(self, fname, ids, columns):
        """pyarrow.Table of ``fname`` of the runs ``ids`` (run_id first), or None if every one fails to read."""
        import pyarrow as pa
        import pyarrow.dataset as ds
        import pyarrow.fs as pafs

        paths = [str(self.runs / rid / fname) for rid in ids]
        fmt = ds.ParquetFileFormat(default_fragment_scan_options=ds.ParquetFragmentScanOptions(
            page_checksum_verification=True, pre_buffer=False))
        try:
            factory = ds.FileSystemDatasetFactory(pafs.LocalFileSystem(), paths, fmt)
            schema = factory.inspect(promote_options="permissive", fragments=None)
            names = [c for c in schema.names if columns is None or c in columns or c == "run_id"]
            scanner = factory.finish(schema).scanner(columns=names, use_threads=False)
            where = {p: i for i, p in enumerate(paths)}
            batches, owner = [], []
            for tagged in scanner.scan_batches():  # fragments in the order of ``paths``
                batches.append(tagged.record_batch)
                owner.append((where[tagged.fragment.path], tagged.record_batch.num_rows))
            table = pa.Table.from_batches(batches, schema=scanner.projected_schema)
        except (pa.ArrowException, OSError) as exc:  # a file fails to open or its pages their checksums: find which
            return self._scan_each(fname, ids, columns, exc)
        if "run_id" not in names:
            import numpy as np

            index = np.repeat([i for i, _ in owner], [n for _, n in owner]).astype(np.int64)
            table = table.add_column(0, "run_id", pa.array(ids, pa.large_string()).take(pa.array(index)))
        return table

    def _scan_each(self, fname, ids, columns, error):
        """:meth:`_scan` file by file: the runs whose file fails to read are damaged, the others are returned.
        If every file reads on its own, they do not make one table (``error``, the scan's: a column's types
        differ between runs): a StoreError, not an empty frame."""
        import pyarrow as pa

        good = []
        for rid in ids:
            path = self.runs / rid / fname
            try:
                _read_parquet(path)
            except (pa.ArrowException, OSError) as exc:
                self._damage(rid, f"{fname} is not a readable Parquet file ({str(exc).splitlines()[0][:100]})")
                continue
            good.append(rid)
        if len(good) == len(ids):
            first = str(error).partition("\n")[0][:200]
            raise StoreError(f"{fname} of {len(ids)} runs cannot be read as one table ({first})")
        return self._scan(fname, good, columns) if good else None

    def policies(self, run_id: str) -> dict[str, Gaussian]:
        """dict of str -> Gaussian: the stored policies of one run (RunDamaged if it is damaged)."""
        import numpy as np

        from .gaussian import Gaussian

        df = self.read_table("policies", [run_id])
        if run_id in self.damaged:
            raise self.damaged[run_id]
        out = {}
        for row in df.itertuples():
            d = int(row.dim)
            out[row.name] = Gaussian(np.asarray(row.mean, float), np.asarray(row.cov, float).reshape(d, d))
        return out


#: the numbers the catalog keeps of a run (what ``ls`` shows): the last iteration's, the combined policy's evaluation
FINAL = ("iteration", "reward_mean", "kl_target")
EVAL = ("collision_free_rate", "success_rate")
#: the columns of a hashed table that a check decodes, for the catalog
_KEPT = {"metrics": FINAL, "eval": ("policy", *EVAL)}


def _plain(value):
    """A JSON-safe scalar of a table cell: numpy numbers as Python numbers, NaN as None (Parquet stores the
    writer's NaN as null, so the writer's row and a reader's agree)."""
    if hasattr(value, "item") and not isinstance(value, (bool, str, int, float)):
        value = value.item()
    if isinstance(value, float) and value != value:
        return None
    return value if value is None or isinstance(value, (bool, str, int, float)) else str(value)


def _final_of(records):
    """dict: :data:`FINAL` of the last iteration (``records``: one dict per iteration; None where missing)."""
    last = max(records, key=lambda r: r.get("iteration") or 0) if records else {}
    return {k: _plain(last.get(k)) for k in FINAL}


def _eval_of(records):
    """dict: :data:`EVAL` of the combined policy (None where missing)."""
    combined = next((r for r in records if r.get("policy") == "combined"), {})
    return {k: _plain(combined.get(k)) for k in EVAL}


def flatten_config(config: dict) -> dict:
    """dict: a run's config flattened with dots as :func:`pandas.json_normalize` does (``task.name``).

    Top-level values first, then the nested mappings depth first; empty mappings vanish; lists stay lists.
    """
    out = {k: v for k, v in config.items() if not isinstance(v, dict)}

    def walk(prefix, d):
        for k, v in d.items():
            if isinstance(v, dict):
                walk(f"{prefix}{k}.", v)
            else:
                out[f"{prefix}{k}"] = v

    for k, v in config.items():
        if isinstance(v, dict):
            walk(f"{k}.", v)
    return out


def _facts(manifest, final, ev):
    """What the catalog keeps of a sound run: flattened config, status, wall time, the last iteration's numbers
    and the combined policy's evaluation."""
    config = manifest.get("config")
    return {"config": flatten_config(config) if isinstance(config, dict) else {}, "status": manifest.get("status"),
            "wall_s": manifest.get("wall_s"), "final": final, "eval": ev}
