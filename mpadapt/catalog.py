"""The store's catalog: a derived, rebuildable index of its runs that doubles as a stat-signature cache.

Reading a run in full (its manifest, every table's SHA-256) costs milliseconds; a store of 10,000 runs would
cost minutes per ``ls``.  The catalog remembers, per run folder, what a full check found, together with the
stat signature (size, ``mtime_ns``, inode) of every file the check read, as git's index does for a work tree.
A run whose files still stat as recorded is not read again.  Only :mod:`mpadapt.store` uses this module.

Layout under ``<store>/.catalog/``, beside ``runs/``::

    base.json                          compacted rows: a header line (format, version, row count, SHA-256
                                       of the rest), then a JSON list of the rows, one per line
    journal/<host>-<pid>-<token>.jsonl one append-only segment per writing process: ``<crc32> <row>`` lines
    lock                               an ``flock`` held while a reader rewrites base.json from the journal

Why this shape (and not SQLite): a store lives on a shared file system when SLURM jobs write into it, and
SQLite's locking is unreliable over NFS.  Here no file is ever written by two processes: each process
appends only to its own journal segment (so nothing interleaves, whatever the file system does with
``O_APPEND`` across clients), and ``base.json`` is replaced whole by a rename.  A reader merges the base and
every segment; a reader that saw the whole store compacts them into a new base under a lock, and when the
lock is not to be had (another compaction, or a file system without ``flock``) it simply does not compact.

Rows are never trusted over the run folders:

- a row is used only for a run folder that is there now, and only while the files it lists stat exactly as
  recorded; otherwise the run is checked again in full and a new row is appended;
- a row's verdict is used without reading the files only if its check started at least :data:`RACY_NS` after
  the newest modification time of those files (git's "racily clean" rule): an edit within the file
  system's timestamp granularity after a check can then never leave the signature unchanged;
- a base whose header, checksum or format does not match, and a journal line whose CRC does not match, are
  ignored: their runs are checked again and the base is rewritten.  A catalog deleted, truncated or edited
  by hand is thus rebuilt, and a run folder removed by hand simply drops out.

What a signature cannot see: a change that keeps a file's size, inode and modification time (a byte flipped
on disk by the hardware, or an edit followed by restoring the old mtime).  ``mpadapt verify`` hashes every
file regardless of the catalog; reads still verify the Parquet page checksums.  On NFS, a client's attribute
cache can show another client's change only after ``actimeo`` seconds; a run is never changed in place by
mpadapt, so this only delays the detection of damage done by hand.
"""

from __future__ import annotations

import contextlib
import gc
import hashlib
import json
import os
import socket
import time
import zlib

__all__ = ["Catalog", "RACY_NS", "catalog_of", "paused_gc", "signature", "trusted"]

#: a row's verdict is trusted only if its check started this long after its files' newest mtime (ns)
RACY_NS = 2_000_000_000
#: compact when a full pass read this many journal segments ...
COMPACT_SEGMENTS = 8
#: ... or this many journal lines, or found the base missing, damaged or stale
COMPACT_LINES = 256
FORMAT = "mpadapt-catalog"
VERSION = 2
#: the folder itself, in a signature (its mtime changes when an entry is added or removed)
FOLDER = "."

_TOKEN = os.urandom(4).hex()  # this process's journal segment: <host>-<pid>-<token>.jsonl


@contextlib.contextmanager
def paused_gc():
    """Pause Python's cyclic garbage collector in the block (restored as it was after it).

    Reading 10,000 catalog rows makes some 300,000 small lists and dicts, none of them in a reference cycle;
    each 700 new containers start a collection that walks the young ones, and every few of those a full one
    that walks all of them: a third of the parse time of a 10,000-run base.  Reference counting still frees
    everything in the block; only cycles made in it wait for the next collection.
    """
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def signature(folder: str, names) -> list:
    """list: ``size, mtime_ns, inode`` of each file in ``folder``, flat (three ``None`` for a missing file).

    Parameters
    ----------
    folder : str
    names : iterable of str
        File names; :data:`FOLDER` stands for the folder itself.
    """
    out = []
    stat, sep = os.stat, os.sep
    for name in names:
        try:
            st = stat(folder if name == FOLDER else folder + sep + name)
        except OSError:
            out += (None, None, None)
            continue
        out += (st.st_size, st.st_mtime_ns, st.st_ino)
    return out


def trusted(row: dict) -> bool:
    """bool: the row's check started at least :data:`RACY_NS` after the newest mtime of its files."""
    newest = max((m for m in row["stat"][1::3] if m is not None), default=None)
    return newest is not None and row["checked_ns"] - newest >= RACY_NS


def _line(row):
    text = json.dumps(row, separators=(",", ":"), default=str)
    return f"{zlib.crc32(text.encode()):08x} {text}\n".encode()


def _parse_line(line):
    """The row of one journal line, or None if it is torn or does not match its CRC."""
    if len(line) < 10 or line[8:9] != b" ":
        return None
    body = line[9:]
    try:
        if int(line[:8], 16) != zlib.crc32(body):
            return None
        row = json.loads(body)
    except ValueError:
        return None
    return row if isinstance(row, dict) and isinstance(row.get("run_id"), str) and "stat" in row else None


#: the fields of a row, in the order base.json stores them (positionally: a 10,000-row base parses 3x faster)
FIELDS = ("run_id", "checked_ns", "reason", "files", "stat", "rows", "config", "status", "wall_s", "final", "eval",
          "summary")
#: the fields that are mappings: stored as [index of their keys in the header's ``keys``, values]
MAPPINGS = ("final", "eval")


def _encode(row, header):
    """A row as base.json stores it: a list in :data:`FIELDS` order.  File names and the keys of mappings are
    indices into the header's ``files`` and ``keys`` lists, and the config is ``[template, changes]``: the
    index of a config in the header's ``templates`` (keys and values) and the ``[position, value]`` pairs where
    this run's config differs from it (the runs of a sweep differ in a few keys: a 10,000-run base parses in
    a fifth of the time of one JSON object per run)."""
    out = []
    for field in FIELDS:
        value = row.get(field)
        if field == "files":
            value = _index(header["files"], list(value))
        elif field in MAPPINGS:
            keys = list(value or {})
            value = [_index(header["keys"], keys), [value[k] for k in keys]]
        elif field == "config":
            value = _template(header, value or {})
        out.append(value)
    return out


def _template(header, config):
    """``[template, changes]`` of a config (see :func:`_encode`); a new template when none is close."""
    keys_at = _index(header["keys"], list(config))
    values = list(config.values())
    for i, (k, template) in enumerate(header["templates"]):
        if k == keys_at:
            changes = [[j, v] for j, (v, t) in enumerate(zip(values, template, strict=True)) if not _same(v, t)]
            if len(changes) <= len(values) // 3:
                return [i, changes]
    header["templates"].append([keys_at, values])
    return [len(header["templates"]) - 1, []]


def _same(a, b):
    """bool: equal and of the same JSON type, also inside lists (``0`` is not ``0.0``, ``True`` is not ``1``)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def _index(table, item):
    try:
        return table.index(item)
    except ValueError:
        table.append(item)
        return len(table) - 1


def _decode(values, files, keys, templates):
    """The row of one base.json entry (:func:`_encode` undone; ``files``, ``keys``, ``templates`` the header's)."""
    rid, checked, reason, names, stat, rows, (at, changes), status, wall, final, ev, summary = values
    config_keys, config = templates[at]
    if changes:
        config = list(config)
        for j, v in changes:
            config[j] = v
    return {"run_id": rid, "checked_ns": checked, "reason": reason, "files": files[names], "stat": stat,
            "rows": rows, "config": dict(zip(keys[config_keys], config, strict=True)), "status": status,
            "wall_s": wall, "final": dict(zip(keys[final[0]], final[1], strict=True)),
            "eval": dict(zip(keys[ev[0]], ev[1], strict=True)), "summary": summary}


class Catalog:
    """The catalog of one store's ``runs/`` folder, as this process has read it (see the module docstring).

    Parameters
    ----------
    runs : str or Path
        The store's ``runs/`` folder.
    """

    def __init__(self, runs):
        self.runs = str(runs)
        self.dir = os.path.join(os.path.dirname(self.runs), ".catalog")
        self.base = os.path.join(self.dir, "base.json")
        self.journal = os.path.join(self.dir, "journal")
        self._rows = {}  # run_id -> rows (a run replaced or damaged has several signatures)
        self._base_stamp = False  # no base read yet: unlike None (base missing), the first refresh reads all
        self._offsets = {}  # journal segment -> bytes read
        self._refreshed = float("-inf")
        #: what the last :meth:`refresh` found: base "ok", "missing" or "damaged"; journal lines and segments
        self.base_state = "missing"
        self.journal_lines = 0
        self.base_rows = 0
        #: rows this process appended since the last compaction
        self.own_lines = 0

    # ------------------------------------------------------------------ read
    def refresh(self) -> None:
        """Read what changed on disk: base.json (again, if it was replaced) and new journal lines."""
        with paused_gc():
            self._refresh()

    def _refresh(self):
        self._refreshed = time.monotonic()
        try:
            st = os.stat(self.base)
            stamp = (st.st_size, st.st_mtime_ns, st.st_ino)
        except OSError:
            stamp = None
        reloaded = stamp != self._base_stamp
        if reloaded:
            self._base_stamp = stamp
            self._rows, self._offsets, self.journal_lines, self.own_lines = {}, {}, 0, 0
            self.base_state, self.base_rows = ("missing", 0) if stamp is None else self._read_base()
        try:
            names = sorted(os.listdir(self.journal))
        except OSError:
            names = []
        own = self._segment_name()
        for name in [n for n in self._offsets if n not in names]:
            del self._offsets[name]
        for name in names:
            if name.startswith(".") or (name == own and not reloaded):  # our own rows are in memory already
                continue
            self._read_segment(name)

    def _read_base(self):
        """("ok" | "damaged", rows): base.json's rows into memory, if its header and checksum hold."""
        try:
            with open(self.base, "rb") as fh:
                data = fh.read()
        except OSError:
            return "missing", 0
        head, _, body = data.partition(b"\n")
        try:
            header = json.loads(head)
            ok = (isinstance(header, dict) and header.get("format") == FORMAT and header.get("version") == VERSION
                  and header.get("sha256") == hashlib.sha256(body).hexdigest())
            rows = [_decode(values, header["files"], header["keys"], header["templates"])
                    for values in json.loads(body)] if ok else []
        except (ValueError, TypeError, LookupError):
            ok = False
        if not ok or len(rows) != header.get("rows"):
            return "damaged", 0
        for row in rows:
            self._add(row)
        return "ok", len(rows)

    def _read_segment(self, name):
        path = os.path.join(self.journal, name)
        start = self._offsets.get(name, 0)
        try:
            with open(path, "rb") as fh:
                fh.seek(start)
                data = fh.read()
        except OSError:  # removed by a compaction meanwhile: its rows are in the new base
            return
        end = data.rfind(b"\n") + 1  # a line being written (no newline yet) is read next time
        for line in data[:end].splitlines():
            row = _parse_line(line)
            if row is not None:
                self._add(row)
                self.journal_lines += 1
        self._offsets[name] = start + end

    def _add(self, row):
        rows = self._rows.get(row["run_id"])
        if rows is None:
            self._rows[row["run_id"]] = [row]
        else:  # the newest last, one per signature, at most three
            rows[:] = [r for r in rows if (r["files"], r["stat"]) != (row["files"], row["stat"])][-2:] + [row]

    def rows_of(self, run_id: str) -> list:
        """list of dict: the rows of ``run_id`` read so far (newest last)."""
        return self._rows.get(run_id, [])

    def run_ids(self) -> list:
        """list of str: every run id that has a row."""
        return list(self._rows)

    def match(self, run_id: str, folder: str) -> dict | None:
        """The newest trusted row of ``run_id`` whose files stat as recorded now, or None.

        Parameters
        ----------
        run_id : str
        folder : str
            The run's folder.
        """
        rows = self._rows.get(run_id)
        if not rows:
            return None
        if len(rows) == 1:  # the usual case
            row = rows[0]
            return row if signature(folder, row["files"]) == row["stat"] and trusted(row) else None
        taken = {}  # file names -> their signature now: each file is stat'ed once
        for row in reversed(rows):
            names = tuple(row["files"])
            if names not in taken:
                taken[names] = signature(folder, names)
            if taken[names] == row["stat"] and trusted(row):
                return row
        return None

    def lookup(self, run_id: str, folder: str) -> dict | None:
        """:meth:`match`, reading the disk again first if it has no row and the last read is over a second old."""
        row = self.match(run_id, folder)
        if row is None and time.monotonic() - self._refreshed > 1.0:
            self.refresh()
            row = self.match(run_id, folder)
        return row

    # ----------------------------------------------------------------- write
    def _segment_name(self):
        return f"{socket.gethostname()}-{os.getpid()}-{_TOKEN}.jsonl"

    def record(self, row: dict) -> None:
        """Keep ``row`` in memory and append it to this process's journal segment (best effort: a store that
        cannot be written, e.g. read-only, is only slower)."""
        self._add(row)
        if not os.path.isdir(self.runs):
            return
        try:
            os.makedirs(self.journal, exist_ok=True)
            fd = os.open(os.path.join(self.journal, self._segment_name()), os.O_WRONLY | os.O_CREAT | os.O_APPEND,
                         0o666)
        except OSError:
            return
        try:
            os.write(fd, _line(row))
            self.own_lines += 1
        except OSError:
            pass
        finally:
            os.close(fd)

    def needs_compaction(self, stale: int) -> bool:
        """bool: a full pass that found ``stale`` rows of the base unusable (a run changed or removed) should
        rewrite base.json: the base is missing or damaged, or the journal and the stale rows have grown to a
        tenth of the base (so rewriting costs O(1) per changed run), or many segments wait."""
        if self.base_state != "ok":
            return True
        changed = self.journal_lines + self.own_lines + stale
        return changed >= max(COMPACT_LINES, self.base_rows // 10) or len(self._offsets) >= COMPACT_SEGMENTS

    def compact(self, rows: dict) -> bool:
        """Rewrite base.json as ``rows`` (run_id -> the row valid now, for every run folder) and remove the
        journal segments read so far, under the catalog's lock; return whether it was done.

        Segments that grew since they were read are kept (their new lines are read next time).  Without the
        lock (another process compacts, or the file system has no ``flock``), nothing is done.
        """
        import fcntl

        if not os.path.isdir(self.runs) or not (rows or self._base_stamp):  # never makes runs/ of an empty store
            return False
        try:
            os.makedirs(self.dir, exist_ok=True)
            lock = os.open(os.path.join(self.dir, "lock"), os.O_RDWR | os.O_CREAT, 0o666)
        except OSError:
            return False
        try:
            try:
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                return False
            header = {"format": FORMAT, "version": VERSION, "rows": len(rows), "keys": [], "files": [], "templates": []}
            body = b"[\n" + b",\n".join(json.dumps(_encode(rows[rid], header), separators=(",", ":"),
                                                    default=str).encode() for rid in sorted(rows)) + b"\n]\n"
            header.update(sha256=hashlib.sha256(body).hexdigest(), written=time.strftime("%Y-%m-%dT%H:%M:%S%z"))
            text = json.dumps(header, separators=(",", ":")).encode()
            tmp = os.path.join(self.dir, f".base.json.tmp-{os.getpid()}-{_TOKEN}")
            try:
                with open(tmp, "wb") as fh:
                    fh.write(text + b"\n" + body)
                os.replace(tmp, self.base)
            except OSError:
                try:
                    os.unlink(tmp)
                except OSError:
                    pass
                return False
            own = self._segment_name()
            for name, offset in [*self._offsets.items(), (own, None)]:
                path = os.path.join(self.journal, name)
                try:
                    if offset is None or os.stat(path).st_size == offset:
                        os.unlink(path)
                except OSError:
                    pass
            st = os.stat(self.base)
            self._base_stamp = (st.st_size, st.st_mtime_ns, st.st_ino)
            self._rows = {rid: [row] for rid, row in rows.items()}
            self._offsets, self.journal_lines, self.own_lines = {}, 0, 0
            self.base_state, self.base_rows = "ok", len(rows)
            return True
        finally:
            os.close(lock)


#: runs folder -> its Catalog in this process (rows stay valid across Store objects: they are checked by stat)
_VIEWS: dict = {}


def catalog_of(runs) -> Catalog:
    """The process-wide :class:`Catalog` of a ``runs/`` folder (made and read on first use)."""
    key = os.path.abspath(str(runs))
    view = _VIEWS.get(key)
    if view is None:
        if len(_VIEWS) >= 64:  # long-lived processes (tests) open many stores
            _VIEWS.pop(next(iter(_VIEWS)))
        view = _VIEWS[key] = Catalog(key)
        view.refresh()
    return view
