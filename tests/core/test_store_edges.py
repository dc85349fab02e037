"""The store's edges: every damage reason word for word, the messages of its errors, the run id's exact text,
the lock and the stale temporary folders, the helpers that turn table cells and configs into catalog facts.

Each test's docstring names the mutations of ``mpadapt/store.py`` it fails on (mutmut 3, see
``experiments/benchmarks/mutation.py --module store``).
"""

import hashlib
import json
import os
import re
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import mpadapt.store as store_mod
from mpadapt.gaussian import Gaussian
from mpadapt.store import RunDamaged, Store, StoreError, canonical, config_summary, run_id_of, write_atomic
from tests.core.catalog_runs import write
from tests.core.test_catalog import age

RID = "run00000001"
SUMMARY = "task=toy_gamma algorithm=adapter gamma=0 seed=0 repeat=0"


@pytest.fixture
def one(tmp_path):
    """A store with one aged three-iteration run ``RID`` (and its folder)."""
    store = Store(tmp_path / "results")
    write(store, RID)
    age(store)
    return store, store.runs / RID


def _manifest(folder, edit):
    path = folder / "manifest.json"
    man = json.loads(path.read_text())
    edit(man)
    path.write_text(json.dumps(man))


def _size(folder, name="metrics.parquet"):
    return (folder / name).stat().st_size


def _parquet_error(folder):
    """The eval table replaced by text, its hash and size dropped from the manifest: opened as Parquet, it fails."""
    (folder / "eval.parquet").write_bytes(b"PAR1 not really")

    def edit(man):
        man["tables"]["eval"] = {"file": "eval.parquet"}

    _manifest(folder, edit)


def _dir_instead(folder, name):
    (folder / name).unlink()
    (folder / name).mkdir()


#: damage -> the exact reason check_run gives (``{n}`` the damaged file's size, filled in by the test)
DAMAGE = {
    "manifest missing": (lambda f: (f / "manifest.json").unlink(), "manifest.json is missing"),
    "manifest a folder": (lambda f: _dir_instead(f, "manifest.json"), "manifest.json cannot be read (Is a directory)"),
    "manifest not UTF-8": (lambda f: (f / "manifest.json").write_bytes(b'{"a": "\xff"}'),
                           "manifest.json does not parse as JSON (not UTF-8 text)"),
    "manifest cut": (lambda f: (f / "manifest.json").write_text('{"a": 1\n'),
                     "manifest.json does not parse as JSON (Expecting ',' delimiter at line 2 column 1)"),
    "manifest a list": (lambda f: (f / "manifest.json").write_text("[1]"), "manifest.json is not a JSON object"),
    "other run": (lambda f: _manifest(f, lambda m: m.update(run_id="run00000002")),
                  f"manifest.json is not the complete manifest of {RID}"),
    "not complete": (lambda f: _manifest(f, lambda m: m.update(status="partial")),
                     f"manifest.json is not the complete manifest of {RID}"),
    "no metrics": (lambda f: _manifest(f, lambda m: m["tables"].pop("metrics")),
                   "manifest.json lists no metrics table"),
    "tables a list": (lambda f: _manifest(f, lambda m: m.update(tables=["metrics"])),
                      "manifest.json lists no metrics table"),
    "table missing": (lambda f: (f / "eval.parquet").unlink(), "eval.parquet is missing"),
    "table a folder": (lambda f: _dir_instead(f, "policies.parquet"),
                       "policies.parquet cannot be read (Is a directory)"),
    "truncated": (lambda f: (f / "metrics.parquet").write_bytes((f / "metrics.parquet").read_bytes()[:100]),
                  "metrics.parquet has 100 bytes, the manifest says {n} (truncated or changed)"),
    "changed": (lambda f: (f / "policies.parquet").write_bytes(bytes(b ^ 1 for b in
                                                                      (f / "policies.parquet").read_bytes())),
                "policies.parquet does not match its SHA-256 in the manifest (changed on disk)"),
    "not Parquet": (_parquet_error, "eval.parquet is not a readable Parquet file (Parquet magic bytes not found in "
                                    "footer. Either the file is corrupted or this is not a parquet file.)"),
    "rows": (lambda f: _manifest(f, lambda m: m["tables"]["eval"].update(rows=4)),
             "eval.parquet has 3 rows, the manifest says 4"),
    "iterations": (lambda f: _manifest(f, lambda m: m["config"].update(n_iterations=4)),
                   "metrics.parquet has 3 iteration rows, not one per iteration (1..4)"),
}


@pytest.mark.parametrize("damage", list(DAMAGE))
def test_check_run_gives_each_reason_word_for_word(one, damage):
    """Kills the mutants of ``_examine_files`` that change a reason's text (``"XX...XX"`` strings, ``None``
    instead of ``exc.strerror``, ``[:101]``, ``splitlines()[1]``), the ``!=`` and ``or`` of the run_id/status
    check, ``"metrics" in entries`` and the ``int(n_iter) + 2`` of the iteration range."""
    store, folder = one
    n = _size(folder)
    make, reason = DAMAGE[damage]
    make(folder)
    assert Store(store.root).check_run(RID) == reason.format(n=n)


def test_a_parquet_error_is_cut_to_its_first_line_and_100_characters(one, monkeypatch):
    """Kills ``[:100]`` -> ``[:101]`` / ``[:None]`` and ``splitlines()[0]`` -> ``[1]`` in ``_examine_files``
    (pyarrow's own messages are shorter than 100 characters: this one is made up)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    store, folder = one

    def broken(*args, **kwargs):
        raise pa.ArrowInvalid("x" * 99 + "yz\nsecond line")

    monkeypatch.setattr(pq, "ParquetFile", broken)
    assert Store(store.root).check_run(RID) == f"eval.parquet is not a readable Parquet file ({'x' * 99}y)"


def test_a_damaged_run_is_named_with_its_config_and_reason(one):
    """``RunDamaged``'s one line: ``run ID (summary) is damaged: reason``, without the parentheses when the
    config is unreadable; readers record it in ``damaged``.  Kills mutants of ``RunDamaged.__init__`` (the
    parenthesis text, ``summary`` dropped), of ``_damage`` (``summary is not None``) and of ``policies``."""
    store, folder = one
    DAMAGE["changed"][0](folder)
    fresh = Store(store.root)
    reason = DAMAGE["changed"][1]
    with pytest.raises(RunDamaged) as info:
        fresh.policies(RID)
    assert str(info.value) == f"run {RID} ({SUMMARY}) is damaged: {reason}"
    assert (info.value.run_id, info.value.reason, info.value.summary) == (RID, reason, SUMMARY)
    assert list(fresh.damaged) == [RID] and fresh.damaged[RID] is info.value
    (folder / "manifest.json").write_bytes(b"\xff")
    fresh = Store(store.root)
    assert fresh.read_table("metrics").empty
    assert str(fresh.damaged[RID]) == f"run {RID} is damaged: manifest.json does not parse as JSON (not UTF-8 text)"
    assert RunDamaged("r", "why").summary == "" and str(RunDamaged("r", "why")) == "run r is damaged: why"


def test_a_run_without_hashes_is_checked_by_its_rows(one):
    """A manifest without ``tables`` (an old run): every table is opened and its rows counted; a basis file is
    checked only if it is there.  Kills ``n != "basis" or`` -> ``and``, the ``None`` of the folder's signature
    entry and ``hashed and name not in _KEPT`` -> ``or``."""
    store, folder = one
    _manifest(folder, lambda m: m.pop("tables"))
    assert Store(store.root).check_run(RID) is None
    (folder / "basis.parquet").write_bytes(b"PAR1 not really")
    assert Store(store.root).check_run(RID).startswith("basis.parquet is not a readable Parquet file (")
    (folder / "basis.parquet").unlink()
    (folder / "policies.parquet").write_bytes(b"PAR1")
    assert Store(store.root).check_run(RID).startswith("policies.parquet is not a readable Parquet file (")


def test_rows_the_check_records_are_those_of_the_manifest(one):
    """The catalog row of a full check: files in manifest order (sorted), their Parquet rows (None for the
    manifest), the facts (final iteration, combined policy's rates, flattened config).  Kills mutants of
    ``_check_and_record`` / ``read_log[-1][2] = ...`` and of ``_facts``."""
    store, folder = one
    fresh = Store(store.root)
    (row,) = fresh.catalog_rows(full=True)
    assert row["files"] == ["manifest.json", "eval.parquet", "metrics.parquet", "policies.parquet"]
    assert row["rows"] == [None, 3, 3, 1] and row["reason"] is None
    assert row["stat"] == store_mod.signature(str(folder), row["files"])
    assert row["final"] == {"iteration": 3, "reward_mean": -1 / 3, "kl_target": 30.0}
    assert row["eval"] == {"collision_free_rate": 0.5, "success_rate": None}
    assert row["config"]["task.name"] == "toy_gamma" and row["config"]["task.optimum"] == [2.0, 2.0]
    assert row["status"] == "complete" and row["wall_s"] == 0.5


# ---------------------------------------------------------------------- identity
def test_canonical_makes_whole_numbers_floats_below_2_to_the_53():
    """Kills ``< 2**53`` -> ``<=``, ``2**54``, ``abs`` dropped, the bool exclusion, ``str(k)`` and tuples."""
    assert canonical(2**53 - 1) == 2.0**53 - 1 and isinstance(canonical(2**53 - 1), float)
    assert canonical(2**53) == 2**53 and isinstance(canonical(2**53), int)
    assert isinstance(canonical(-(2**53) + 1), float) and isinstance(canonical(-(2**53)), int)
    assert canonical(True) is True and canonical(4) == 4.0 and isinstance(canonical(4), float)
    assert canonical({1: (2, [3, "x"])}) == {"1": [2.0, [3.0, "x"]]}


def test_run_id_is_the_sha256_of_the_sorted_compact_json():
    """The id written out by hand: sorted keys, no spaces, floats by repr, other objects as str, 12 hex digits.
    Kills mutants of ``run_id_of`` (``sort_keys``, ``separators``, ``default``, ``[:12]``, ``encode``)."""
    text = b'{"a":[1e-07,"x",4.0],"b":{"c":"/p","d":true}}'
    assert run_id_of({"b": {"d": True, "c": Path("/p")}, "a": (1e-7, "x", 4)}) == hashlib.sha256(text).hexdigest()[:12]


def test_config_summary_shows_each_key_as_typed():
    """Kills mutants of ``config_summary``: the keys it shows, ``:g`` for floats, a task or algorithm without a
    name, ``is not None`` (0 is shown), and the separator."""
    cfg = {"task": {"name": "toy"}, "algorithm": {"name": "reps"}, "experiment": "fig3_3", "gamma": 0.30000000000000004,
           "epsilon": 1e-07, "seed": 0, "repeat": 2, "delta": 0.5}
    assert config_summary(cfg) == "task=toy algorithm=reps experiment=fig3_3 gamma=0.3 epsilon=1e-07 seed=0 repeat=2"
    assert config_summary({"task": {}, "algorithm": "reps", "gamma": 0, "seed": None}) == "gamma=0"
    assert config_summary({"task": ["toy"], "algorithm": {"name": ""}}) == "" and config_summary([1]) == ""


# ---------------------------------------------------------------------- errors of the store's folder
def test_the_store_errors_name_the_path_and_the_reason(tmp_path):
    """Kills the message mutants of ``check_writable``, ``lock_run``, ``quarantine``, ``manifest`` and
    ``write_atomic`` (and ``exc.strerror or exc`` -> ``and``), and the probe file left behind."""
    (tmp_path / "f").write_text("")
    with pytest.raises(StoreError, match=rf"^results_dir='{tmp_path}/f' is not writable \(Not a directory\)$"):
        Store(tmp_path / "f").check_writable()
    with pytest.raises(StoreError, match=rf"^cannot write into {tmp_path}/f/runs: \[Errno 20\] Not a directory"):
        Store(tmp_path / "f").lock_run("x")
    store = Store(tmp_path / "s")
    store.check_writable()
    assert list(store.runs.iterdir()) == []
    with pytest.raises(StoreError, match=rf"^cannot move damaged run nope to {store.runs}/\.corrupt: "
                                         r"No such file or directory$"):
        store.quarantine("nope")
    with pytest.raises(StoreError, match=rf"^cannot read {store.runs}/nope/manifest\.json: \[Errno 2\] "):
        store.manifest("nope")
    (store.runs / "r").mkdir()
    (store.runs / "r" / "manifest.json").write_text("[]")
    with pytest.raises(StoreError, match=rf"^cannot read {store.runs}/r/manifest\.json: not a JSON object$"):
        store.manifest("r")
    with pytest.raises(StoreError, match=rf"^cannot write {tmp_path}/f/x: File exists$"):
        write_atomic(tmp_path / "f" / "x", "text")
    assert write_atomic(tmp_path / "new" / "t.txt", "é").read_bytes() == "é".encode()
    assert sorted(p.name for p in (tmp_path / "new").iterdir()) == ["t.txt"]


def test_the_writable_check_needs_no_free_space(tmp_path, monkeypatch):
    """The probe is an empty file: a disk with inodes but no free blocks passes the check (the first write of a run
    then fails in one line, naming the run).  Kills the probe's ``"XXXX"`` content."""
    real = Path.write_text

    def full_disk(self, data, *args, **kwargs):
        if data:
            raise OSError(28, "No space left on device")
        return real(self, data, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", full_disk)
    Store(tmp_path).check_writable()
    assert list((tmp_path / "runs").iterdir()) == []


@pytest.mark.parametrize("name", ["", "a/b", ".hidden", "../x"])
def test_report_file_names_are_plain(tmp_path, name):
    """Kills the ``or`` -> ``and`` mutants of ``write_report_file``'s name check and its message."""
    with pytest.raises(ValueError, match=rf"^report file name {re.escape(repr(name))} is not allowed; allowed: a "
                                         r"plain file name$"):
        Store(tmp_path).write_report_file(name, b"")


def test_the_run_lock_is_exclusive_names_its_holder_and_goes_on_release(tmp_path):
    """A second lock of the same run (another open file) is refused at once; the lock file says host and pid and is
    removed on release (twice is harmless); the context manager gives the lock.  Kills mutants of ``lock_run``
    (``LOCK_NB``, the errno set, the content written) and of ``RunLock`` (``release``, ``__enter__``)."""
    store = Store(tmp_path)
    lock = store.lock_run(RID)
    path = store.runs / f".lock-{RID}"
    assert path.read_text() == f"{socket.gethostname()} {os.getpid()}\n"
    assert store.lock_run(RID) is None and store.lock_run(RID, wait=False) is None
    lock.release()
    assert not path.exists()
    lock.release()
    with store.lock_run(RID) as again:
        assert isinstance(again, store_mod.RunLock) and path.exists()
    assert not path.exists() and again._fd is None


def test_stale_temporary_folders_of_dead_writers_are_cleared(tmp_path):
    """Before writing a run: its temporary folders of processes that are gone are removed; those of live processes,
    of other runs and with no pid in their name stay.  Kills mutants of ``_clear_stale`` (``split("-")[2]``,
    ``not _process_alive``, ``continue`` -> ``break``) and of ``_process_alive``."""
    store = Store(tmp_path)
    store.runs.mkdir(parents=True)
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    dead, alive = child.pid, os.getpid()
    names = [f".tmp-{RID}-x-1", f".tmp-{RID}-{dead}-a", f".tmp-{RID}-{alive}-b", f".tmp-run00000009-{dead}-c",
             f".tmp-{RID}-{dead}-d"]
    for n in names:
        (store.runs / n).mkdir()
    write(store, RID)
    left = sorted(p.name for p in store.runs.iterdir() if p.name.startswith(".tmp-"))
    assert left == sorted([names[0], names[2], names[3]])
    assert store_mod._process_alive(alive) and not store_mod._process_alive(dead)


def test_a_process_of_another_user_is_alive(monkeypatch):
    """``os.kill(pid, 0)`` refused (another user's process): alive.  Kills ``except PermissionError: return False``."""
    def kill(pid, sig):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "kill", kill)
    assert store_mod._process_alive(1) is True


def test_a_run_another_process_completed_first_is_kept(one):
    """Writing a run whose folder exists: a sound one is kept (the write is discarded), a damaged one is an error
    naming the run; nothing temporary is left.  Kills mutants of ``write_run``'s ``except OSError`` branch."""
    store, folder = one
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    assert store.write_run(RID, {"config": {}}, [{"iteration": 1}], {}, [{"policy": "x"}]) == folder
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
    (folder / "eval.parquet").unlink()
    with pytest.raises(StoreError, match=rf"^cannot write run {RID} into {store.runs}: Directory not empty$"):
        store.write_run(RID, {"config": {}}, [{"iteration": 1}], {}, [{"policy": "x"}])
    assert not [p for p in store.runs.iterdir() if p.name.startswith(".tmp-")]


def test_a_run_that_cannot_be_synced_is_one_line(tmp_path, monkeypatch):
    """Kills the message mutants of ``write_run``'s last step (``runs/`` not synced after the rename)."""
    store = Store(tmp_path)
    real = store_mod._fsync_dir

    def fsync_dir(path):
        if Path(path) == store.runs:
            raise OSError(5, "Input/output error")
        return real(path)

    monkeypatch.setattr(store_mod, "_fsync_dir", fsync_dir)
    with pytest.raises(StoreError, match=rf"^run {RID} is in {store.runs} but the folder could not be synced to disk "
                                         r"\(Input/output error\); it may be lost on a power cut$"):
        write(store, RID)


def test_every_file_is_flushed_before_its_fsync(tmp_path, monkeypatch):
    """At each fsync of a run's file, the file already holds all its bytes (the buffer was flushed), and the
    folder is made with the umask's mode.  Kills ``fh.flush()`` removed in ``_write_bytes``."""
    sizes = []
    real = os.fsync

    def fsync(fd):
        path = os.readlink(f"/proc/self/fd/{fd}")
        if os.path.isfile(path):
            sizes.append((os.path.basename(path), os.fstat(fd).st_size))
        return real(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    store = Store(tmp_path)
    write(store, RID, basis=True)
    final = {p.name: p.stat().st_size for p in (store.runs / RID).iterdir()}
    assert sorted(sizes) == sorted(final.items())


# ---------------------------------------------------------------------- reading
def test_run_ids_and_folders_list_what_is_there(one):
    """``run_ids``: complete runs (a manifest), sorted, hidden names left out; ``run_folders``: every visible folder.
    Kills mutants of ``run_ids``, ``run_folders`` and ``is_complete``."""
    store, folder = one
    (store.runs / "aaa").mkdir()
    (store.runs / ".hidden").mkdir()
    (store.runs / ".hidden" / "manifest.json").write_text("{}")
    (store.runs / "zzz").write_text("a file")
    write(store, "run00000000")
    assert store.run_ids() == ["run00000000", RID]
    assert store.run_folders() == ["aaa", "run00000000", RID]
    assert store.is_complete(RID) and not store.is_complete("aaa")
    assert Store(store.root / "nothing").run_ids() == [] and Store(store.root / "nothing").run_folders() == []
    assert Store(store.runs / "zzz").run_folders() == []


def test_read_table_refuses_an_unknown_table_and_reads_nothing_of_an_empty_store(tmp_path):
    """Kills the message mutants of ``read_table`` and ``not ids``."""
    with pytest.raises(ValueError, match=r"^table 'nope' is unknown; known: metrics, policies, basis, eval$"):
        Store(tmp_path).read_table("nope")
    assert Store(tmp_path).read_table("metrics").empty
    store = Store(tmp_path)
    write(store, RID)
    assert store.read_table("basis").empty and store.read_table("basis", [RID]).empty


def test_policies_and_the_basis_read_back_exactly(tmp_path):
    """A 3-d Gaussian with a full covariance and the basis matrix round-trip through their tables (row-major
    cov, step numbers).  Kills mutants of ``policies_table``, ``basis_table`` and ``Store.policies``."""
    rng = np.random.default_rng(0)
    a = rng.standard_normal((3, 3))
    pol = {"demo": Gaussian(np.array([1.0, -2.0, 0.5]), a @ a.T + np.eye(3)), "x": Gaussian(np.array([3.0]),
                                                                                         np.array([[2.0]]))}
    t, phi = np.linspace(0, 1, 5), rng.standard_normal((5, 3))
    store = Store(tmp_path)
    store.write_run(RID, {"config": {}}, [{"iteration": 1, "reward_mean": 0.0}], pol, [{"policy": "demo"}], (t, phi))
    back = store.policies(RID)
    assert list(back) == ["demo", "x"]
    for name, g in pol.items():
        np.testing.assert_array_equal(back[name].mean, g.mean)
        np.testing.assert_array_equal(back[name].cov, g.cov)
    basis = store.read_table("basis", [RID])
    assert basis["step"].tolist() == [0, 1, 2, 3, 4] and basis["t"].tolist() == t.tolist()
    np.testing.assert_array_equal(np.stack(basis["phi"].to_numpy()), phi)
    raw = store.read_table("policies", [RID])
    assert raw["dim"].tolist() == [3, 1] and list(raw["cov"][0]) == pol["demo"].cov.reshape(-1).tolist()


def test_catalog_rows_report_progress_per_run(one):
    """Kills mutants of ``catalog_rows``' progress call (``i + 2``, ``len(folders)`` dropped)."""
    store, _ = one
    write(store, "run00000002")
    write(store, "run00000003")
    calls = []
    Store(store.root).catalog_rows(progress=lambda done, total: calls.append((done, total)))
    assert calls == [(1, 3), (2, 3), (3, 3)]


def test_quarantine_moves_the_run_to_a_stamped_folder(one):
    """Kills mutants of ``quarantine``'s stamp (format, microseconds) and of ``damaged.pop``."""
    store, folder = one
    store.damaged[RID] = RunDamaged(RID, "why")
    dest = store.quarantine(RID)
    assert re.fullmatch(rf"{RID}-\d{{8}}T\d{{6}}\.\d{{6}}Z", dest.name) and dest.parent == store.runs / ".corrupt"
    assert not folder.exists() and (dest / "manifest.json").is_file() and store.damaged == {}


# ---------------------------------------------------------------------- what the catalog keeps
def test_plain_cells_are_json_scalars():
    """Kills mutants of ``_plain``: numpy scalars to Python, NaN to None, other objects to str."""
    out = [store_mod._plain(v) for v in (np.float64(0.5), np.int64(3), np.bool_(True), float("nan"), np.float32("nan"),
                                         None, "s", 7, Path("/p"))]
    assert out == [0.5, 3, True, None, None, None, "s", 7, "/p"]
    assert [type(v) for v in out[1:3]] == [int, bool]


def test_final_and_eval_pick_the_last_iteration_and_the_combined_policy():
    """Kills mutants of ``_final_of`` (``max``, ``or 0``, the keys) and ``_eval_of`` (``== "combined"``)."""
    records = [{"iteration": 2, "reward_mean": -2.0, "kl_target": 1.0}, {"iteration": None, "reward_mean": 9.0},
               {"iteration": 3, "reward_mean": -3.0}, {"iteration": 1, "reward_mean": -1.0, "kl_target": 0.0}]
    assert store_mod._final_of(records) == {"iteration": 3, "reward_mean": -3.0, "kl_target": None}
    assert store_mod._final_of([]) == {"iteration": None, "reward_mean": None, "kl_target": None}
    assert store_mod._final_of([{"reward_mean": 4.0}]) == {"iteration": None, "reward_mean": 4.0, "kl_target": None}
    ev = [{"policy": "demo", "collision_free_rate": 0.1}, {"policy": "combined", "collision_free_rate": 0.7,
                                                           "success_rate": np.float64(0.25)}]
    assert store_mod._eval_of(ev) == {"collision_free_rate": 0.7, "success_rate": 0.25}
    assert store_mod._eval_of(ev[:1]) == {"collision_free_rate": None, "success_rate": None}


def test_flatten_config_is_json_normalize():
    """Top-level values first, nested mappings depth first with dots, empty mappings vanish, lists stay; the same
    columns and order as pandas.json_normalize.  Kills mutants of ``flatten_config`` and ``_facts``."""
    cfg = {"task": {"name": "t", "p": {"a": {"b": 1}, "e": {}}, "l": [1, {"x": 2}]}, "gamma": 0.5, "empty": {},
           "algorithm": {"name": "r"}, "seed": None}
    flat = store_mod.flatten_config(cfg)
    assert list(flat.items()) == [("gamma", 0.5), ("seed", None), ("task.name", "t"), ("task.p.a.b", 1),
                                  ("task.l", [1, {"x": 2}]), ("algorithm.name", "r")]
    assert list(pd.json_normalize(cfg, sep=".").columns) == [k for k in flat]
    assert store_mod._facts({"config": [1], "status": "s", "wall_s": 2.0}, {}, {}) == {
        "config": {}, "status": "s", "wall_s": 2.0, "final": {}, "eval": {}}


# ---------------------------------------------------------------------- a bulk read that fails
def _restamped_flip(store, rid, name="metrics.parquet"):
    """A byte flipped in a data page of the run's table, its stat restored (the catalog cannot see it)."""
    from tests.core.test_store import data_page_byte

    path = store.runs / rid / name
    st = path.stat()
    data = bytearray(path.read_bytes())
    data[data_page_byte(path)] ^= 0x01
    with open(path, "r+b") as fh:
        fh.write(bytes(data))
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))


def test_a_bulk_read_past_a_damaged_run_keeps_the_columns_asked_for(tmp_path):
    """The scan fails on one run's page checksum; the others are read again with the same ``columns``; all
    damaged gives an empty frame.  Kills ``_scan_each``'s ``columns`` -> ``None`` and ``if good`` mutants."""
    store = Store(tmp_path)
    for i in range(3):
        write(store, f"run{i:08d}")
    age(store)
    Store(tmp_path).sound_run_ids()
    _restamped_flip(store, "run00000001")
    fresh = Store(tmp_path)
    got = fresh.read_table("metrics", columns=["kl_target"])
    assert list(got.columns) == ["run_id", "kl_target"] and list(fresh.damaged) == ["run00000001"]
    assert got["run_id"].tolist() == ["run00000000"] * 3 + ["run00000002"] * 3
    assert fresh.damaged["run00000001"].reason.startswith("metrics.parquet is not a readable Parquet file (")
    for rid in ("run00000000", "run00000002"):
        _restamped_flip(store, rid)
    fresh = Store(tmp_path)
    assert fresh.read_table("metrics").empty and sorted(fresh.damaged) == [f"run{i:08d}" for i in range(3)]


def test_a_bulk_read_cuts_a_file_error_to_its_first_line_and_100_characters(tmp_path, monkeypatch):
    """Kills ``[:100]`` -> ``[:101]`` and ``splitlines()[0]`` -> ``[1]`` in ``_scan_each`` (a made-up message:
    pyarrow's own are shorter)."""
    import pyarrow as pa

    store = Store(tmp_path)
    write(store, "run00000000")
    write(store, "run00000001")
    age(store)
    Store(tmp_path).sound_run_ids()
    _restamped_flip(store, "run00000001")
    real = store_mod._read_parquet

    def read(path, columns=None):
        if "run00000001" in str(path):
            raise pa.ArrowInvalid("x" * 99 + "yz\nsecond line")
        return real(path, columns)

    monkeypatch.setattr(store_mod, "_read_parquet", read)
    fresh = Store(tmp_path)
    assert fresh.read_table("metrics")["run_id"].unique().tolist() == ["run00000000"]
    assert fresh.damaged["run00000001"].reason == f"metrics.parquet is not a readable Parquet file ({'x' * 99}y)"


def test_tables_that_do_not_concatenate_are_an_error_not_an_empty_frame(tmp_path):
    """Two sound runs whose metrics hold numbers in one and text in the other: the one-line StoreError (it was an
    empty frame, no run damaged).  Kills ``len(good) == len(ids)`` mutants and the message's."""
    store = Store(tmp_path)
    write(store, "run00000000")
    store.write_run("run00000001", {"config": {"n_iterations": 1}}, [{"iteration": 1, "reward_mean": "text"}],
                    {"o": Gaussian(np.zeros(1), np.eye(1))}, [{"policy": "combined"}])
    with pytest.raises(StoreError, match=r"^metrics\.parquet of 2 runs cannot be read as one table \(Unable to merge: "
                                         r"Field reward_mean has incompatible types: double vs large_string\)$"):
        store.read_table("metrics")
    assert store.damaged == {} and len(store.read_table("metrics", ["run00000000"])) == 3


# ---------------------------------------------------------------------- more of what is written and read
def test_table_types_hold_for_any_input():
    """An empty set of policies keeps its typed schema, integer times are stored as doubles.  Kills the type
    arguments dropped from ``policies_table`` and ``basis_table`` (``pa.string()`` -> ``None``, ``list_`` dropped,
    ``np.asarray(t, float)`` -> ``np.asarray(t)``)."""
    import pyarrow as pa

    assert store_mod.policies_table({}).schema == pa.schema([("name", pa.string()), ("dim", pa.int64()),
                                                              ("mean", pa.list_(pa.float64())),
                                                              ("cov", pa.list_(pa.float64()))])
    table = store_mod.basis_table(np.arange(3), np.eye(3, dtype=int))
    assert table.schema == pa.schema([("step", pa.int64()), ("t", pa.float64()), ("phi", pa.list_(pa.float64()))])


def test_eval_and_metrics_tables_start_with_the_run_id(one):
    """Each written table's first column is ``run_id`` holding the run's id, then the caller's columns.  Kills
    ``insert(0, "RUN_ID", ...)``, ``insert(0, ..., None)`` and ``insert(1, ...)`` in ``_write_tables``."""
    import pyarrow.parquet as pq

    store, folder = one
    for name, columns in (("eval", ["run_id", "policy", "n_samples", "collision_free_rate", "success_rate"]),
                          ("metrics", ["run_id", "iteration", "reward_mean", "kl_target"])):
        table = pq.read_table(folder / f"{name}.parquet")
        assert table.column_names == columns and set(table.column("run_id").to_pylist()) == {RID}


def test_a_missing_folder_and_a_renamed_table_are_named(one):
    """``check_run`` of a run id without a folder; a manifest whose table file has another name: that name in the
    reason.  Kills the message of ``_examine`` and ``entry.get("file", ...)`` -> ``entry.get(None, ...)``."""
    store, folder = one
    assert Store(store.root).check_run("run99999999") == "the run folder is missing"
    (folder / "metrics.parquet").rename(folder / "m.parquet")
    _manifest(folder, lambda m: m["tables"]["metrics"].update(file="m.parquet"))
    assert Store(store.root).check_run(RID) is None
    (folder / "m.parquet").unlink()
    assert Store(store.root).check_run(RID) == "m.parquet is missing"


def test_a_listing_records_each_damaged_run_with_its_reason(one):
    """``sound_run_ids`` (a full listing) leaves the damaged run out and keeps its reason.  Kills
    ``_damage(rid, None, ...)`` in ``catalog_rows``."""
    store, folder = one
    write(store, "run00000002")
    DAMAGE["changed"][0](folder)
    fresh = Store(store.root)
    assert fresh.sound_run_ids() == ["run00000002"]
    assert fresh.damaged[RID].reason == DAMAGE["changed"][1]


def test_the_writable_check_passes_again_on_an_existing_store(tmp_path):
    """Kills ``mkdir(..., exist_ok=False)`` in ``check_writable``."""
    store = Store(tmp_path)
    store.check_writable()
    store.check_writable()


def test_the_quarantine_stamp_is_utc_whatever_the_time_zone(one, monkeypatch):
    """Kills ``time.strftime(fmt)`` (local time) for ``time.strftime(fmt, time.gmtime(now))``."""
    import time

    store, _ = one
    monkeypatch.setenv("TZ", "Asia/Kathmandu")  # UTC+5:45: no hour or minute in common with UTC
    time.tzset()
    try:
        before = time.time()
        dest = store.quarantine(RID)
    finally:
        monkeypatch.delenv("TZ")
        time.tzset()
    stamp = dest.name.split("-", 1)[1]
    assert time.strftime("%Y%m%dT%H%M", time.gmtime(before)) <= stamp[:13] <= time.strftime(
        "%Y%m%dT%H%M", time.gmtime(before + 120))


# ---------------------------------------------------------------------- the write path's edges
def test_a_report_file_makes_every_missing_folder_above_it(tmp_path):
    """A report into a store whose folder does not exist yet (two levels missing) is written.  Kills
    ``mkdir(parents=True)`` -> ``parents=None`` / ``False`` / dropped in ``write_atomic``."""
    store = Store(tmp_path / "a" / "b")
    path = store.write_report_file("fig.txt", "x")
    assert path == tmp_path / "a" / "b" / "report" / "fig.txt" and path.read_text() == "x"
    assert sorted(p.name for p in path.parent.iterdir()) == ["fig.txt"]


def test_a_live_writer_is_only_asked_whether_it_exists(tmp_path):
    """Clearing stale folders sends a live writer signal 0 (existence), nothing it would receive: a SIGHUP handler
    here is never called, and the live writer's folder stays.  Kills ``os.kill(pid, 0)`` -> ``os.kill(pid, 1)``
    (SIGHUP, which ends a process that does not ignore it)."""
    import signal

    got = []
    previous = signal.signal(signal.SIGHUP, lambda signum, frame: got.append(signum))
    try:
        store = Store(tmp_path)
        store.runs.mkdir(parents=True)
        mine = store.runs / f".tmp-{RID}-{os.getpid()}-live"
        mine.mkdir()
        write(store, RID)
        assert store_mod._process_alive(os.getpid()) is True
    finally:
        signal.signal(signal.SIGHUP, previous)
    assert got == [] and mine.is_dir() and store.check_run(RID) is None


def test_a_basis_is_a_table_of_doubles_for_any_shape_and_dtype():
    """No time steps, no basis functions, or integers beyond 2**53 (not exact in a double): ``phi`` is still
    ``list<double>``, rounded as ``float()`` rounds.  Kills ``pa.list_(pa.float64())`` -> ``None`` / dropped and
    ``np.asarray(phi, float)`` -> ``np.asarray(phi, None)`` / ``np.asarray(phi)`` in ``basis_table`` (Arrow infers
    ``null`` from no values and refuses such integers)."""
    import pyarrow as pa

    schema = pa.schema([("step", pa.int64()), ("t", pa.float64()), ("phi", pa.list_(pa.float64()))])
    for t, phi in ((np.zeros(0), np.zeros((0, 3))), (np.arange(2.0), np.zeros((2, 0)))):
        table = store_mod.basis_table(t, phi)
        assert table.schema == schema and table.num_rows == len(t)
        assert table.column("phi").to_pylist() == [[] for _ in t]
    big = np.array([[2**60 + 1, 3]], dtype=np.int64)
    table = store_mod.basis_table(np.zeros(1), big)
    assert table.schema == schema and table.column("phi").to_pylist() == [[float(2**60 + 1), 3.0]]


def test_the_lock_file_gets_the_umask_mode(tmp_path):
    """The lock file is made ``0o666`` less the umask, as every file of the store (``-rw-r--r--`` under 022).
    Kills ``os.open(..., 0o666)`` -> ``os.open(...)`` (0o777) and -> ``439`` (0o667) in ``lock_run``."""
    mask = os.umask(0o022)
    try:
        with Store(tmp_path).lock_run(RID) as lock:
            mode = os.stat(lock.path).st_mode & 0o777
    finally:
        os.umask(mask)
    assert mode == 0o644


def test_a_lock_that_cannot_be_taken_is_one_line(tmp_path, monkeypatch):
    """The lock file's name taken by a folder, or a file system without ``flock`` (ENOLCK, e.g. NFS without a lock
    daemon): a StoreError naming the run, the folder and the reason.  Kills both ``StoreError(None)`` mutants of
    ``lock_run``."""
    import errno
    import fcntl

    store = Store(tmp_path)
    (store.runs / f".lock-{RID}").mkdir(parents=True)
    with pytest.raises(StoreError, match=rf"^cannot lock run {RID} in {store.runs}: \[Errno 21\] Is a directory: "):
        store.lock_run(RID)

    def no_locks(fd, op):
        raise OSError(errno.ENOLCK, os.strerror(errno.ENOLCK))

    monkeypatch.setattr(fcntl, "flock", no_locks)
    with pytest.raises(StoreError, match=rf"^cannot lock run other in {store.runs}: \[Errno 37\] No locks available$"):
        store.lock_run("other", wait=True)


def test_waiting_for_a_lock_takes_it_once_its_holder_lets_go(tmp_path):
    """``wait=True``: a free lock is taken at once; a held one is waited for and taken after its holder releases it
    (the holder's file is gone by then: the waiter locks a new one).  Kills ``0 if wait`` -> ``0 if wait and False``
    (never waits: None) and -> ``1 if wait`` (``LOCK_EX | LOCK_SH``: EINVAL, a StoreError)."""
    import threading

    store = Store(tmp_path)
    with store.lock_run(RID, wait=True) as free:
        assert isinstance(free, store_mod.RunLock)
    holder = store.lock_run(RID)
    released = []

    def let_go():
        released.append(True)
        holder.release()

    timer = threading.Timer(0.1, let_go)
    timer.start()
    try:
        waited = store.lock_run(RID, wait=True)
    finally:
        timer.join()
    assert isinstance(waited, store_mod.RunLock) and released == [True]
    assert os.stat(waited.path).st_ino == os.fstat(waited._fd).st_ino
    waited.release()


def test_a_lock_file_removed_while_it_is_taken_is_made_again(tmp_path, monkeypatch):
    """The holder releases (and removes the file) between this process's open and its ``flock``: the lock is taken
    on a new file at the path, so a third process cannot take it too.  Kills ``same = False`` -> ``same = True``
    (a lock on a removed file) and ``os.close(fd)`` -> ``os.close(None)`` in ``lock_run``."""
    import fcntl

    store = Store(tmp_path)
    path = store.runs / f".lock-{RID}"
    real = fcntl.flock
    calls = []

    def released_meanwhile(fd, op):
        calls.append(op)
        if len(calls) == 1:
            os.unlink(path)
        return real(fd, op)

    monkeypatch.setattr(fcntl, "flock", released_meanwhile)
    lock = store.lock_run(RID)
    monkeypatch.setattr(fcntl, "flock", real)
    assert len(calls) == 2 and os.stat(path).st_ino == os.fstat(lock._fd).st_ino
    assert store.lock_run(RID) is None
    lock.release()


def test_a_run_is_made_inside_runs_whatever_tmpdir_says(tmp_path, monkeypatch):
    """The temporary folder is made in ``runs/`` (one file system: the rename is atomic), not in the system's
    temporary folder, here one that does not exist.  Kills ``mkdtemp(..., dir=self.runs)`` -> ``dir=None`` /
    dropped in ``write_run``."""
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "no-such-folder"))
    store = Store(tmp_path / "results")
    write(store, RID)
    assert store.check_run(RID) is None and store.run_ids() == [RID]


def test_a_runs_folder_that_is_a_file_is_named_with_the_reason_only(tmp_path):
    """Kills ``exc.strerror or exc`` -> ``exc.strerror and exc`` in ``write_run``'s first message (which then
    repeats the errno and the path)."""
    store = Store(tmp_path)
    store.runs.write_text("not a folder")
    with pytest.raises(StoreError, match=rf"^cannot write into {store.runs}: File exists$"):
        write(store, RID)


def test_a_failed_write_on_bad_input_raises_its_own_error_and_leaves_nothing(tmp_path):
    """Metrics that are not a list of mappings: pandas' ValueError, as raised, and no temporary folder left.  Kills
    ``shutil.rmtree(None, ...)`` (the folder stays) and ``shutil.rmtree(ignore_errors=True)`` (a TypeError) in
    ``write_run``'s ``except BaseException`` branch."""
    store = Store(tmp_path)
    with pytest.raises(ValueError, match=r"^DataFrame constructor not properly called!$"):
        store.write_run(RID, {}, "bad", {}, [])
    assert list(store.runs.iterdir()) == []


@pytest.fixture
def taken_away(monkeypatch):
    """Writes whose temporary folder is removed before their tables are written (another host clearing what it
    takes for a dead process's folder: the pid it sees is not alive on that host)."""
    import shutil

    real = Store._write_tables

    def write_tables(tmp, *args):
        shutil.rmtree(tmp)
        return real(tmp, *args)

    monkeypatch.setattr(Store, "_write_tables", staticmethod(write_tables))


def test_a_temporary_folder_taken_away_is_an_error_of_the_run(tmp_path, taken_away):
    """The OSError of a vanished temporary folder is the one-line StoreError naming the run; any other error is
    raised as it is.  Kills ``shutil.rmtree(tmp, ignore_errors=True)`` -> ``ignore_errors=None`` / ``False`` /
    dropped in both except branches of ``write_run`` (removing the vanished folder fails)."""
    store = Store(tmp_path)
    with pytest.raises(StoreError, match=rf"^cannot write run {RID} into {store.runs}: No such file or directory$"):
        write(store, RID)
    with pytest.raises(ValueError, match=r"^DataFrame constructor not properly called!$"):
        store.write_run(RID, {}, "bad", {}, [])
    assert list(store.runs.iterdir()) == []


def test_a_stale_folder_cleared_by_another_writer_meanwhile_is_no_error(tmp_path, monkeypatch):
    """Two writers of one run clear the same stale folder: the one that finds it gone writes its run all the same.
    Kills ``shutil.rmtree(tmp, ignore_errors=True)`` -> ``None`` / ``False`` / dropped in ``_clear_stale``."""
    import shutil

    store = Store(tmp_path)
    stale = store.runs / f".tmp-{RID}-{2**31 - 1}-x"
    stale.mkdir(parents=True)

    def other_writer_first(pid):
        shutil.rmtree(stale)
        return False

    monkeypatch.setattr(store_mod, "_process_alive", other_writer_first)
    write(store, RID)
    assert store.check_run(RID) is None and not stale.exists()


def test_the_writers_catalog_row_is_what_a_full_check_records(tmp_path):
    """The row a write appends to the catalog's journal (and keeps in memory) holds what a full check of the run
    records: files, their stat, their rows, no reason, the flattened config, status, wall time, the last
    iteration's numbers and the combined policy's evaluation; its ``checked_ns`` is when the write began.  Kills
    every mutant of ``_record_written`` (the file name, ``rows = None``, ``signature(str(None), ...)``, the keys,
    ``_final_of(None)``, ``final`` / ``eval`` -> None, ``catalog_of(None)``) and ``_record_written(..., None, ...)``
    in ``write_run``."""
    import time

    from mpadapt.catalog import _parse_line, catalog_of

    store = Store(tmp_path)
    before = time.time_ns()
    write(store, RID, basis=True)
    reason, facts, read = store._examine(RID)
    assert reason is None and read is not None
    expected = {"run_id": RID, "reason": None, **facts, "files": [f for f, _, _ in read],
                "stat": [x for _, st, _ in read for x in st], "rows": [n for _, _, n in read]}
    assert expected["files"] == ["manifest.json", "basis.parquet", "eval.parquet", "metrics.parquet",
                                 "policies.parquet"] and expected["rows"] == [None, 4, 3, 3, 1]
    assert expected["final"] == {"iteration": 3, "reward_mean": -1 / 3, "kl_target": 30.0}
    assert expected["eval"] == {"collision_free_rate": 0.5, "success_rate": None}
    journal = [_parse_line(line) for seg in (store.root / ".catalog" / "journal").iterdir()
               for line in seg.read_bytes().splitlines()]
    for row in (*journal, catalog_of(store.runs).rows_of(RID)[-1]):
        assert before <= row.pop("checked_ns") <= time.time_ns()
        assert row == expected
    assert len(journal) == 1


def test_the_manifest_names_each_table_and_is_indented_sorted_json(tmp_path):
    """``manifest.json`` holds the four tables under their names, values JSON cannot hold as their ``str``, and is
    the text ``json.dumps(..., indent=2, sort_keys=True)`` (one key a line, for a human reading it).  Kills
    ``entries["basis"]`` -> ``"XXbasisXX"`` / ``"BASIS"``, ``indent=2`` -> None / 3 / dropped and ``default=str``
    -> None / dropped in ``_write_tables``."""
    store = Store(tmp_path)
    store.write_run(RID, {"config": {"seed": np.int64(3), "where": Path("/x")}}, [{"iteration": 1}],
                    {"o": Gaussian(np.zeros(1), np.eye(1))}, [{"policy": "combined"}], (np.zeros(2), np.eye(2)))
    man = store.manifest(RID)
    assert sorted(man["tables"]) == ["basis", "eval", "metrics", "policies"]
    assert {k: e["file"] for k, e in man["tables"].items()} == {k: f"{k}.parquet" for k in man["tables"]}
    assert man["config"] == {"seed": "3", "where": "/x"}
    text = (store.runs / RID / "manifest.json").read_text()
    assert text == json.dumps(man, indent=2, sort_keys=True) and text.startswith('{\n  "config": {\n    "seed": "3"')


def test_the_stored_tables_carry_no_pandas_index(one):
    """The metrics and eval files hold their columns and no pandas index, not even a range one in their metadata.
    Kills ``preserve_index=False`` -> ``None`` / dropped in ``_write_tables`` (a RangeIndex in the file's pandas
    metadata)."""
    import pyarrow.parquet as pq

    _, folder = one
    for name in ("metrics", "eval"):
        assert pq.read_schema(folder / f"{name}.parquet").pandas_metadata["index_columns"] == []


@pytest.mark.parametrize("now, stamp", [(1500000001.25, "20170714T024001.250000Z"),
                                        (1500000001.9999993, "20170714T024001.999999Z")])
def test_the_quarantine_stamp_is_the_utc_second_and_its_microseconds(one, monkeypatch, now, stamp):
    """At a known time (2017-07-14 02:40:01 UTC and a fraction): the seconds of that moment and its microseconds,
    truncated.  Kills ``time.gmtime(now)`` -> ``time.gmtime(None)`` (today), ``now % 1 * 1e6`` -> ``/ 1e6``, ``% 2``
    and ``* 1000001.0`` in ``quarantine``."""
    import time
    import types

    store, _ = one
    clock = types.SimpleNamespace(time=lambda: now, gmtime=time.gmtime, strftime=time.strftime)
    monkeypatch.setattr(store_mod, "time", clock)
    assert store.quarantine(RID).name == f"{RID}-{stamp}"
