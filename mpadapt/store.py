"""The result store: one folder per run of Parquet tables plus a manifest.  The only module that touches it.

Layout under the results folder::

    runs/<run_id>/manifest.json      written last: run_id, status "complete", config, versions, wall_s
    runs/<run_id>/metrics.parquet    one row per iteration
    runs/<run_id>/policies.parquet   name, dim, mean (list<double>), cov (list<double>, row-major d x d)
    runs/<run_id>/basis.parquet      primitive tasks: t, phi (list<double>) per time step
    runs/<run_id>/eval.parquet       post-hoc evaluation by sampling, one row per policy

A run is written into a hidden temporary folder ``runs/.tmp-<run_id>-<pid>-<random>``
(each file itself via a temporary name), the manifest last, and the folder is
then renamed into place in one atomic step: a folder ``runs/<run_id>`` always
holds a complete run, and an interrupted write leaves only a hidden
temporary folder, which readers ignore and the next write of that run clears
(once its process is gone).  Files are not fsync'ed: a power cut, unlike a
killed process, may lose the last runs.  Folders and files get the user's
umask (shared file systems, e.g. for SLURM).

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
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from .gaussian import Gaussian

__all__ = ["Store", "StoreError", "RunLock", "canonical", "run_id_of", "TABLES"]

TABLES = ("metrics", "policies", "basis", "eval")


class StoreError(RuntimeError):
    """A problem with the results folder (unwritable, corrupt file); the message names the path."""


def canonical(value):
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


def run_id_of(identity):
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


def _write_parquet(table, path):
    tmp = path.with_name(f".{path.name}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def policies_table(policies):
    """pyarrow.Table of named Gaussians: name, dim, mean (list<double>), cov (list<double> row-major)."""
    names = list(policies)
    return pa.table({
        "name": pa.array(names, pa.string()),
        "dim": pa.array([policies[n].dim for n in names], pa.int64()),
        "mean": pa.array([policies[n].mean.tolist() for n in names], pa.list_(pa.float64())),
        "cov": pa.array([policies[n].cov.reshape(-1).tolist() for n in names], pa.list_(pa.float64())),
    })


def basis_table(t, phi):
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

    def release(self):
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

    # ------------------------------------------------------------------ write
    def check_writable(self):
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

    def check_readable(self):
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

    def lock_run(self, run_id, wait=False):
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

    def write_report_file(self, name, data):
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
        folder = self.root / "report"
        path = folder / name
        tmp = folder / f".{name}.tmp-{os.getpid()}"
        try:
            folder.mkdir(parents=True, exist_ok=True)
            with open(tmp, "wb") as fh:
                fh.write(data.encode() if isinstance(data, str) else data)
            os.replace(tmp, path)
        except OSError as exc:
            try:
                tmp.unlink()
            except OSError:
                pass
            raise StoreError(f"cannot write {path}: {exc.strerror or exc}") from None
        return path

    def is_complete(self, run_id):
        """bool: a complete run with this id exists."""
        return (self.runs / run_id / "manifest.json").is_file()

    def write_run(self, run_id, manifest, metrics, policies, evaluation, basis=None):
        """Write one complete run atomically.

        Parameters
        ----------
        run_id : str
        manifest : dict
            JSON-serialisable; ``run_id`` and ``status`` are set here.
        metrics : list of dict
        policies : dict of str -> Gaussian
        evaluation : list of dict
        basis : tuple (t, phi), optional

        Returns
        -------
        Path
            The run's folder.  If another process completed the same run first,
            its folder is kept and this write is discarded.
        """
        final = self.runs / run_id
        try:
            self.runs.mkdir(parents=True, exist_ok=True)
            self._clear_stale(run_id)
            tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{run_id}-{os.getpid()}-", dir=self.runs))
        except OSError as exc:
            raise StoreError(f"cannot write into {self.runs}: {exc}") from None
        try:
            self._write_tables(tmp, run_id, manifest, metrics, policies, evaluation, basis)
            os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0700
            os.rename(tmp, final)
        except OSError as exc:
            shutil.rmtree(tmp, ignore_errors=True)
            if self.is_complete(run_id):
                return final  # another process completed the same run first
            raise StoreError(f"cannot write run {run_id} into {self.runs}: {exc}") from None
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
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
        mdf = pd.DataFrame(metrics)
        mdf.insert(0, "run_id", run_id)
        _write_parquet(pa.Table.from_pandas(mdf, preserve_index=False), tmp / "metrics.parquet")
        _write_parquet(policies_table(policies), tmp / "policies.parquet")
        edf = pd.DataFrame(evaluation)
        edf.insert(0, "run_id", run_id)
        _write_parquet(pa.Table.from_pandas(edf, preserve_index=False), tmp / "eval.parquet")
        if basis is not None:
            _write_parquet(basis_table(*basis), tmp / "basis.parquet")
        manifest = dict(manifest, run_id=run_id, status="complete")
        with open(tmp / ".manifest.json.tmp", "w") as fh:
            json.dump(manifest, fh, indent=2, sort_keys=True, default=str)
        os.replace(tmp / ".manifest.json.tmp", tmp / "manifest.json")  # written last: marks completion

    # ------------------------------------------------------------------- read
    def run_ids(self):
        """list of str: ids of complete runs, sorted."""
        if not self.runs.is_dir():
            return []
        return sorted(p.name for p in self.runs.iterdir() if not p.name.startswith(".") and
                      (p / "manifest.json").is_file())

    def manifest(self, run_id):
        """dict: the manifest of a run (StoreError if unreadable)."""
        path = self.runs / run_id / "manifest.json"
        try:
            with open(path) as fh:
                return json.load(fh)
        except (OSError, json.JSONDecodeError) as exc:
            raise StoreError(f"cannot read {path}: {exc}") from None

    def runs_frame(self):
        """pandas.DataFrame: one row per complete run with ``run_id``, ``wall_s`` and
        the flattened config (``task.name``, ``gamma``, ``seed``, ...)."""
        rows = []
        for rid in self.run_ids():
            man = self.manifest(rid)
            flat = pd.json_normalize(man.get("config", {}), sep=".").to_dict("records")[0] if man.get("config") else {}
            rows.append({"run_id": rid, "status": man.get("status"), "wall_s": man.get("wall_s"), **flat})
        return pd.DataFrame(rows)

    def read_table(self, name, run_ids=None):
        """Concatenate one table over runs.

        Parameters
        ----------
        name : {"metrics", "policies", "basis", "eval"}
        run_ids : list of str, optional
            Default: all complete runs.

        Returns
        -------
        pandas.DataFrame
            With a ``run_id`` column.

        Raises
        ------
        StoreError
            If a file is corrupt (the message names it).
        """
        if name not in TABLES:
            raise ValueError(f"table {name!r} is unknown; known: {', '.join(TABLES)}")
        frames = []
        for rid in self.run_ids() if run_ids is None else run_ids:
            path = self.runs / rid / f"{name}.parquet"
            if not path.is_file():
                continue
            try:
                df = pq.read_table(path).to_pandas()
            except (pa.ArrowException, OSError) as exc:
                raise StoreError(f"corrupt Parquet file {path}: {exc}") from None
            if "run_id" not in df.columns:
                df.insert(0, "run_id", rid)
            frames.append(df)
        return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()

    def policies(self, run_id):
        """dict of str -> Gaussian: the stored policies of one run."""
        df = self.read_table("policies", [run_id])
        out = {}
        for row in df.itertuples():
            d = int(row.dim)
            out[row.name] = Gaussian(np.asarray(row.mean, float), np.asarray(row.cov, float).reshape(d, d))
        return out
