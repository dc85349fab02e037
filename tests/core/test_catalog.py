"""The store's catalog: rebuilt when damaged or stale, never trusted over the run folders, safe with two writers;
the stat-signature cache that spares unchanged runs a re-read; bulk reads equal to reading run by run."""

import gc
import json
import os
import shutil
import subprocess
import sys
import time

import pandas as pd
import pytest

import mpadapt.catalog as catalog_mod
from mpadapt.cli.main import main
from mpadapt.store import Store
from tests.core.catalog_runs import write
from tests.core.test_store_faults import flip_byte


def age(store, seconds=60):
    """Set every file of the store's runs ``seconds`` into the past (as a store in use for a while)."""
    past = time.time() - seconds
    for folder in store.runs.iterdir():
        if folder.name.startswith("."):
            continue
        for f in folder.iterdir():
            os.utime(f, (past, past))


@pytest.fixture
def store(tmp_path, monkeypatch):
    """Six runs (gammas 0..0.5; the last two REPS with one more metric column), their files a minute old.

    Written without fsync (durability is test_store.py's and test_store_faults.py's; its 37 fsyncs took most of
    each test's time on a disk); the test itself runs with the real os.fsync."""
    s = Store(tmp_path / "results")
    with monkeypatch.context() as m:
        m.setattr(os, "fsync", lambda fd: None)
        for i in range(6):
            write(s, f"run{i:08d}", gamma=0.1 * i, algorithm="reps" if i >= 4 else "adapter",
                  extra_metric="eta_a" if i >= 4 else None, basis=i == 0)
    age(s)
    return s


def ls(store, capsys, *args):
    code = main(["ls", f"results_dir={store.root}", *args])
    out, err = capsys.readouterr()
    return code, out, err


def counting(monkeypatch):
    """A list that grows by a run id each time a run is read in full (its files hashed)."""
    calls = []
    real = Store._examine_files

    def examine(self, run_id, folder, read):
        calls.append(run_id)
        return real(self, run_id, folder, read)

    monkeypatch.setattr(Store, "_examine_files", examine)
    return calls


def fresh_process_view(store):
    """Forget what this process read of the store's catalog (as a new process would)."""
    catalog_mod._VIEWS.pop(os.path.abspath(str(store.runs)), None)


# ---------------------------------------------------------------------- stat-signature cache
def test_an_unchanged_run_is_not_read_again_a_changed_one_is(store, monkeypatch, capsys):
    code, first, _ = ls(store, capsys)  # checks every run in full (the writer's rows are not trusted verdicts)
    calls = counting(monkeypatch)
    fresh_process_view(store)
    code, again, _ = ls(store, capsys)
    assert code == 0 and again == first and calls == []  # from the catalog, by stat alone
    flip_byte(store.runs / "run00000002")  # same size, same inode, new mtime
    fresh_process_view(store)
    code, out, err = ls(store, capsys)
    assert calls == ["run00000002"] and "run00000002" not in out and "5 runs in" in out
    assert "run00000002" in err and "SHA-256" in err


def test_a_check_within_the_racy_window_is_not_trusted(store, monkeypatch):
    """A run checked less than RACY_NS after its files were written is read again next time (git's racy rule)."""
    fresh = Store(store.root)
    assert fresh.check_run("run00000001") is None
    calls = counting(monkeypatch)
    assert Store(store.root).check_run("run00000001") is None and calls == []
    now = time.time()
    for f in (store.runs / "run00000001").iterdir():
        os.utime(f, (now, now))  # as if just written: an edit in the same clock tick would keep the signature
    fresh_process_view(store)
    assert Store(store.root).check_run("run00000001") is None and calls == ["run00000001"]
    fresh_process_view(store)
    assert Store(store.root).check_run("run00000001") is None and calls == ["run00000001"] * 2


def test_verify_hashes_everything_unless_changed(store, monkeypatch, capsys):
    Store(store.root).sound_run_ids()
    calls = counting(monkeypatch)
    assert main(["verify", f"results_dir={store.root}", "--changed"]) == 0 and calls == []
    assert main(["verify", f"results_dir={store.root}"]) == 0 and sorted(calls) == store.run_folders()
    out = capsys.readouterr().out
    assert out.splitlines()[-1].startswith("6 runs in") and "verified" in out


# ---------------------------------------------------------------------- a damaged or stale catalog
def _truncate(path):
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _edit(path):
    """Change a run's status in the base by hand, keeping the JSON valid (a listing that trusted it would show it)."""
    head, body = path.read_text().split("\n", 1)
    assert '"complete"' in body
    path.write_text(head + "\n" + body.replace('"complete"', '"completE"', 1))


CATALOG_DAMAGE = {"deleted": lambda p: shutil.rmtree(p.parent), "truncated": _truncate, "edited": _edit,
                  "garbage": lambda p: p.write_bytes(b"\x00garbage")}


@pytest.mark.parametrize("damage", list(CATALOG_DAMAGE))
def test_a_damaged_catalog_is_rebuilt_and_ls_lists_the_same(store, damage, capsys):
    code, first, _ = ls(store, capsys, "--format", "csv")
    base = store.root / ".catalog" / "base.json"
    assert base.is_file()
    fresh_process_view(store)
    CATALOG_DAMAGE[damage](base)
    fresh_process_view(store)
    code, again, err = ls(store, capsys, "--format", "csv")
    assert code == 0 and again == first and "completE" not in again
    head, body = base.read_bytes().split(b"\n", 1)
    import hashlib

    header = json.loads(head)
    assert header["rows"] == 6 and header["sha256"] == hashlib.sha256(body).hexdigest()  # written again, whole


def test_a_torn_or_edited_journal_line_is_ignored(store, capsys):
    """Journal lines carry a CRC: a line edited by hand (here: a run declared damaged, its signature intact) and a
    line cut short by a kill are skipped; the run is listed from the other rows or read again."""
    code, first, _ = ls(store, capsys)
    cat = catalog_mod.Catalog(store.runs)
    cat.refresh()
    (row,) = cat.rows_of("run00000003")
    forged = catalog_mod._line(dict(row, checked_ns=row["checked_ns"] + 1, reason="forged")).replace(b"forged",
                                                                                                    b"Forged")
    assert catalog_mod._parse_line(forged.rstrip(b"\n")) is None  # the same line with its CRC would be read:
    assert catalog_mod._parse_line(catalog_mod._line(dict(row, reason="forged")).rstrip(b"\n"))["reason"] == "forged"
    journal = store.root / ".catalog" / "journal"
    journal.mkdir(exist_ok=True)
    (journal / "elsewhere-1-abcd.jsonl").write_bytes(forged + catalog_mod._line(dict(row, reason="torn"))[:40])
    fresh_process_view(store)
    code, again, err = ls(store, capsys)
    assert code == 0 and again == first and not err


def test_a_run_folder_removed_by_hand_disappears_from_ls(store, capsys):
    code, out, _ = ls(store, capsys)
    assert "run00000003" in out and "6 runs in" in out
    shutil.rmtree(store.runs / "run00000003")
    fresh_process_view(store)
    code, out, err = ls(store, capsys)
    assert code == 0 and "run00000003" not in out and "5 runs in" in out and not err


def test_a_run_replaced_by_another_shows_the_new_one(store, capsys):
    """A folder quarantined and made again (new files, new inodes) is listed with its new numbers."""
    ls(store, capsys)
    shutil.rmtree(store.runs / "run00000001")
    write(store, "run00000001", n_iter=5, gamma=0.1)
    fresh_process_view(store)
    code, out, _ = ls(store, capsys, "--format", "json")
    (row,) = [r for r in json.loads(out) if r["run_id"] == "run00000001"]
    assert row["iterations"] == 5 and row["final_reward"] == pytest.approx(-0.2)


WRITER = """
import os, sys, time
sys.path.insert(0, sys.argv[3])
from tests.core.catalog_runs import write
from mpadapt.store import Store
store = Store(sys.argv[1])
print("ready", flush=True)
while not os.path.exists(sys.argv[5]):  # start together
    time.sleep(0.005)
for i in range(int(sys.argv[2])):
    write(store, f"{sys.argv[4]}{i:06d}", gamma=0.01 * i)
"""


@pytest.mark.slow  # two writer processes, 2.5-3.4 s
def test_two_processes_writing_at_once_leave_a_correct_catalog(tmp_path, capsys):
    """Two writers append to their own journal segments at the same time; every row they wrote is what a full
    check of its folder finds, the merged catalog lists every run, and a compaction folds both into one base."""
    root = tmp_path / "results"
    go = tmp_path / "go"
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    procs = [subprocess.Popen([sys.executable, "-c", WRITER, str(root), "40", repo, prefix, str(go)],
                              stdout=subprocess.PIPE, text=True) for prefix in ("aaaa", "bbbb")]
    assert [p.stdout.readline().strip() for p in procs] == ["ready", "ready"]
    go.write_text("")
    assert [p.wait(120) for p in procs] == [0, 0]
    segments = sorted((root / ".catalog" / "journal").iterdir())
    assert len(segments) == 2 and all(len(p.read_bytes().splitlines()) == 40 for p in segments)
    store = Store(root)
    cat = catalog_mod.Catalog(store.runs)
    cat.refresh()
    assert sorted(cat.run_ids()) == store.run_folders() and len(cat.run_ids()) == 80
    for rid in cat.run_ids():
        (row,) = cat.rows_of(rid)
        reason, facts, read = store._examine(rid)
        assert reason is None and row["reason"] is None
        assert row["files"] == [f for f, _, _ in read] and row["rows"] == [n for _, _, n in read]
        assert row["stat"] == [x for _, st, _ in read for x in st]
        assert json.dumps({k: row[k] for k in facts}) == json.dumps(facts)  # NaN-safe comparison
    age(store)
    assert [r["run_id"] for r in store.catalog_rows()] == store.run_folders()
    assert (root / ".catalog" / "base.json").is_file() and not list((root / ".catalog" / "journal").iterdir())
    fresh_process_view(store)
    assert [r["run_id"] for r in Store(root).catalog_rows() if r["reason"] is None] == store.run_folders()


# ---------------------------------------------------------------------- what the catalog serves
def _old_runs_frame(store):
    """runs_frame as it was computed from every manifest (json_normalize), for comparison."""
    rows = []
    for rid in store.run_folders():
        man = json.loads((store.runs / rid / "manifest.json").read_text())
        flat = pd.json_normalize(man["config"], sep=".").to_dict("records")[0]
        rows.append({"run_id": rid, "status": man.get("status"), "wall_s": man.get("wall_s"), **flat})
    return pd.DataFrame(rows)


def test_runs_frame_from_the_catalog_equals_reading_every_manifest(store):
    write(store, "nested00", task={"name": "custom", "target": "m:T", "params": {}, "deep": {"a": {"b": 1}, "c": 2}})
    pd.testing.assert_frame_equal(Store(store.root).runs_frame(), _old_runs_frame(store))


def _old_read_table(store, name, run_ids):
    """read_table as it was: each run's file to pandas, then one concat."""
    import pyarrow.parquet as pq

    frames = []
    for rid in run_ids:
        path = store.runs / rid / f"{name}.parquet"
        if path.is_file():
            df = pq.read_table(path).to_pandas()
            if "run_id" not in df.columns:
                df.insert(0, "run_id", rid)
            frames.append(df)
    return pd.concat(frames, ignore_index=True)


@pytest.mark.parametrize("name", ["metrics", "eval", "policies", "basis"])
def test_a_bulk_read_equals_reading_run_by_run(store, name):
    """One dataset scan over runs whose tables differ in columns (REPS runs have eta_a): the same frame as
    reading each run and concatenating, in the order asked for; ``columns`` keeps those and run_id."""
    ids = ["run00000005", "run00000000", "run00000004", "run00000001"]
    got = Store(store.root).read_table(name, ids)
    pd.testing.assert_frame_equal(got, _old_read_table(store, name, ids), check_dtype=False)
    if name == "metrics":
        assert got["eta_a"].isna().sum() == 6 and (got.loc[got["run_id"] == "run00000005", "eta_a"] == 0.5).all()
        part = Store(store.root).read_table(name, ids, columns=["iteration", "kl_target"])
        assert list(part.columns) == ["run_id", "iteration", "kl_target"]
        assert part["kl_target"].tolist() == [10.0, 20.0, 30.0] * 4


def test_a_bulk_read_still_checks_page_checksums(store, monkeypatch):
    """A byte flipped in a data page with the file's stat restored (the catalog cannot see it): the scan's page
    checksum fails, that run is left out as damaged and the others are read."""
    from tests.core.test_store import data_page_byte

    Store(store.root).sound_run_ids()
    path = store.runs / "run00000002" / "metrics.parquet"
    st = path.stat()
    data = bytearray(path.read_bytes())
    data[data_page_byte(path)] ^= 0x01
    with open(path, "r+b") as fh:  # same inode, same size
        fh.write(bytes(data))
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    fresh = Store(store.root)
    got = fresh.read_table("metrics", ["run00000001", "run00000002", "run00000003"])
    assert sorted(set(got["run_id"])) == ["run00000001", "run00000003"]
    assert "CRC" in fresh.damaged["run00000002"].reason


IMPORTS = """
import sys
import mpadapt.cli.main as m
m.main(["ls", "--results-dir", sys.argv[1]])
heavy = ("numpy", "pandas", "pyarrow", "scipy", "hydra", "omegaconf", "matplotlib")
print(sorted(n for n in heavy if n in sys.modules))
"""


def test_ls_of_a_catalogued_store_imports_only_what_it_uses(store, capsys):
    """``ls`` served by the catalog loads none of numpy, pandas, pyarrow, scipy, Hydra (0.74 s of imports before)."""
    ls(store, capsys)
    out = subprocess.run([sys.executable, "-c", IMPORTS, str(store.root)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "6 runs in" in out.stdout and out.stdout.strip().splitlines()[-1] == "[]"


def test_paused_gc_restores_the_collector_as_it_was():
    """Inside the block the cyclic collector is off; after it (also after an exception) it is as before:
    on stays on, off stays off."""
    assert gc.isenabled()
    with catalog_mod.paused_gc():
        assert not gc.isenabled()
    assert gc.isenabled()
    with pytest.raises(KeyError, match="boom"), catalog_mod.paused_gc():
        raise KeyError("boom")
    assert gc.isenabled()
    gc.disable()
    try:
        with catalog_mod.paused_gc():
            assert not gc.isenabled()
        assert not gc.isenabled()
    finally:
        gc.enable()
