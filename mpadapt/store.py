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
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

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
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, write_page_checksum=True)
    return sink.getvalue().to_pybytes()


def _write_parquet(table, path):
    """Write ``table`` to ``path`` (durably); return its manifest entry: file, sha256, size, rows."""
    data = _parquet_bytes(table)
    _write_bytes(path, data)
    return {"file": path.name, "sha256": hashlib.sha256(data).hexdigest(), "size": len(data), "rows": table.num_rows}


def _sha256_file(path):
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _read_parquet(path):
    """pyarrow.Table of a Parquet file, its page checksums verified."""
    return pq.read_table(path, page_checksum_verification=True, **_READ_OPTIONS)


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
    names = list(policies)
    return pa.table({
        "name": pa.array(names, pa.string()),
        "dim": pa.array([policies[n].dim for n in names], pa.int64()),
        "mean": pa.array([policies[n].mean.tolist() for n in names], pa.list_(pa.float64())),
        "cov": pa.array([policies[n].cov.reshape(-1).tolist() for n in names], pa.list_(pa.float64())),
    })


def basis_table(t: np.ndarray, phi: np.ndarray) -> pa.Table:
    """pyarrow.Table with one row per time step: step, t, phi (list<double>)."""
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
        try:
            self.runs.mkdir(parents=True, exist_ok=True)
            self._clear_stale(run_id)
            tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{run_id}-{os.getpid()}-", dir=self.runs))
        except OSError as exc:
            raise StoreError(f"cannot write into {self.runs}: {exc.strerror or exc}") from None
        try:
            self._write_tables(tmp, run_id, manifest, metrics, policies, evaluation, basis)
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
        return final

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

    # ----------------------------------------------------------------- verify
    def run_folders(self) -> list[str]:
        """list of str: every run folder in ``runs/`` (not hidden), complete or not, sorted."""
        if not self.runs.is_dir():
            return []
        return sorted(p.name for p in self.runs.iterdir() if not p.name.startswith(".") and p.is_dir())

    def _stamp(self, run_id):
        folder = self.runs / run_id
        try:
            return tuple(sorted((e.name, e.stat().st_size, e.stat().st_mtime_ns, e.inode())
                                for e in os.scandir(folder)))
        except OSError:
            return None

    def check_run(self, run_id: str) -> str | None:
        """Check one run: its manifest parses; its files exist with their sizes and SHA-256;
        the Parquet files open (page checksums verified) with their row counts; the metrics
        hold one row per iteration.

        Returns
        -------
        str or None
            None if the run is sound, else the reason (one line).  Results are
            cached while the folder's files are unchanged.
        """
        stamp = self._stamp(run_id)
        cached = self._checked.get(run_id)
        if stamp is not None and cached is not None and cached[0] == stamp:
            return cached[1]
        reason = self._check(run_id)
        if stamp is not None:
            self._checked[run_id] = (stamp, reason)
        return reason

    def _check(self, run_id):
        folder = self.runs / run_id
        if not folder.is_dir():
            return "the run folder is missing"
        path = folder / "manifest.json"
        if not path.is_file():
            return "manifest.json is missing"
        try:
            man = json.loads(path.read_text(encoding="utf-8"))
        except OSError as exc:
            return f"manifest.json cannot be read ({exc.strerror or exc})"
        except json.JSONDecodeError as exc:
            return f"manifest.json does not parse as JSON ({exc.msg} at line {exc.lineno} column {exc.colno})"
        except ValueError:
            return "manifest.json does not parse as JSON (not UTF-8 text)"
        if not isinstance(man, dict):
            return "manifest.json is not a JSON object"
        if man.get("run_id") != run_id or man.get("status") != "complete":
            return f"manifest.json is not the complete manifest of {run_id}"
        entries = man.get("tables")
        if entries is None:  # written before the manifest recorded hashes: the files must open
            entries = {n: {"file": f"{n}.parquet"} for n in TABLES
                       if n != "basis" or (folder / "basis.parquet").exists()}
        if not isinstance(entries, dict) or "metrics" not in entries:
            return "manifest.json lists no metrics table"
        tables = {}
        for name, entry in entries.items():
            fpath = folder / str(entry.get("file", f"{name}.parquet"))
            try:
                data = fpath.read_bytes()
            except FileNotFoundError:
                return f"{fpath.name} is missing"
            except OSError as exc:
                return f"{fpath.name} cannot be read ({exc.strerror or exc})"
            if "size" in entry and len(data) != entry["size"]:
                return f"{fpath.name} has {len(data)} bytes, the manifest says {entry['size']} (truncated or changed)"
            if "sha256" in entry and hashlib.sha256(data).hexdigest() != entry["sha256"]:
                return f"{fpath.name} does not match its SHA-256 in the manifest (changed on disk)"
            try:
                table = pq.read_table(pa.BufferReader(data), page_checksum_verification=True, **_READ_OPTIONS)
            except (pa.ArrowException, OSError) as exc:
                return f"{fpath.name} is not a readable Parquet file ({str(exc).splitlines()[0][:100]})"
            if "rows" in entry and table.num_rows != entry["rows"]:
                return f"{fpath.name} has {table.num_rows} rows, the manifest says {entry['rows']}"
            tables[name] = table
        n_iter = (man.get("config") or {}).get("n_iterations")
        if n_iter is not None and "iteration" in tables["metrics"].column_names:
            its = sorted(tables["metrics"].column("iteration").to_pylist())
            if its != list(range(1, int(n_iter) + 1)):
                return f"metrics.parquet has {len(its)} iteration rows, not one per iteration (1..{int(n_iter)})"
        return None

    def summary(self, run_id: str) -> str:
        """str: the config summary of a run (``task=... gamma=...``), or ``""`` if its manifest is unreadable."""
        try:
            man = json.loads((self.runs / run_id / "manifest.json").read_bytes())
        except (OSError, ValueError):
            return ""
        return config_summary(man.get("config")) if isinstance(man, dict) else ""

    def _damage(self, run_id, reason):
        self.damaged[run_id] = RunDamaged(run_id, reason, self.summary(run_id))
        return self.damaged[run_id]

    def sound_run_ids(self) -> list[str]:
        """list of str: ids of the runs that pass :meth:`check_run`; the others go into :attr:`damaged`."""
        out = []
        for rid in self.run_folders():
            reason = self.check_run(rid)
            if reason is None:
                out.append(rid)
            else:
                self._damage(rid, reason)
        return out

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
        self._checked.pop(run_id, None)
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

        Damaged runs (:meth:`check_run`) are left out and recorded in :attr:`damaged`."""
        rows = []
        for rid in self.sound_run_ids():
            man = self.manifest(rid)
            flat = pd.json_normalize(man.get("config", {}), sep=".").to_dict("records")[0] if man.get("config") else {}
            rows.append({"run_id": rid, "status": man.get("status"), "wall_s": man.get("wall_s"), **flat})
        return pd.DataFrame(rows)

    def read_table(self, name: str, run_ids: list[str] | None = None) -> pd.DataFrame:
        """Concatenate one table over runs.

        Parameters
        ----------
        name : {"metrics", "policies", "basis", "eval"}
        run_ids : list of str, optional
            Default: all sound runs.

        Returns
        -------
        pandas.DataFrame
            With a ``run_id`` column.  Damaged runs (:meth:`check_run`, or a
            page checksum that fails on this read) are left out and recorded
            in :attr:`damaged`.
        """
        if name not in TABLES:
            raise ValueError(f"table {name!r} is unknown; known: {', '.join(TABLES)}")
        frames = []
        for rid in self.sound_run_ids() if run_ids is None else run_ids:
            if run_ids is not None and (reason := self.check_run(rid)) is not None:
                self._damage(rid, reason)
                continue
            path = self.runs / rid / f"{name}.parquet"
            if not path.is_file():
                continue
            try:
                df = _read_parquet(path).to_pandas(use_threads=False)
            except (pa.ArrowException, OSError) as exc:
                self._damage(rid, f"{path.name} is not a readable Parquet file ({str(exc).splitlines()[0][:100]})")
                continue
            if "run_id" not in df.columns:
                df.insert(0, "run_id", rid)
            frames.append(df)
        return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()

    def policies(self, run_id: str) -> dict[str, Gaussian]:
        """dict of str -> Gaussian: the stored policies of one run (RunDamaged if it is damaged)."""
        df = self.read_table("policies", [run_id])
        if run_id in self.damaged:
            raise self.damaged[run_id]
        out = {}
        for row in df.itertuples():
            d = int(row.dim)
            out[row.name] = Gaussian(np.asarray(row.mean, float), np.asarray(row.cov, float).reshape(d, d))
        return out
