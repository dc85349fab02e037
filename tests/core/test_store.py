"""The store: durable writes (fsync around the rename), what it records (hashes, sizes, rows), report files."""

import hashlib
import json
import os

import pyarrow.parquet as pq
import pytest

from mpadapt.experiment import normalise, run_one
from mpadapt.store import Store, StoreError, config_summary

TOY = {"name": "toy_gamma", "optimum": [2.0, 2.0], "target_mean": [-1.0, -1.0], "target_std": 0.3,
       "disc_center": [0.5, 0.5], "disc_radius": 0.8, "disc_penalty": 4.0, "init_std": 2.0}


def toy_cfg(root, **kw):
    """A normalised two-iteration toy config writing into ``root``."""
    cfg = {"task": dict(TOY), "algorithm": {"name": "adapter"}, "gamma": 0.0, "epsilon": 0.5, "epsilon_w": 0.5,
           "epsilon_a": 0.5, "delta": 0.0, "n_samples": 10, "n_iterations": 2, "eval_samples": 10, "seed": 0,
           "repeats": 1, "n_jobs": 1, "dask_address": None, "results_dir": str(root), "verbose": 0,
           "experiment": None, "report": None}
    cfg.update(kw)
    return normalise(cfg)


@pytest.fixture
def made(tmp_path):
    """(store, run_id) of one toy run."""
    res = run_one(toy_cfg(tmp_path / "results"), 0)
    return Store(tmp_path / "results"), res["run_id"]


def test_manifest_records_sha256_size_and_rows_of_every_table(made):
    store, rid = made
    man = store.manifest(rid)
    assert set(man["tables"]) == {"metrics", "policies", "eval"}
    for name, entry in man["tables"].items():
        path = store.runs / rid / entry["file"]
        assert entry["file"] == f"{name}.parquet"
        assert entry["size"] == path.stat().st_size
        assert entry["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
        assert entry["rows"] == pq.read_metadata(path).num_rows
    assert man["tables"]["metrics"]["rows"] == 2
    assert store.check_run(rid) is None
    assert store.sound_run_ids() == [rid] and not store.damaged


def data_page_byte(path, column="reward_mean"):
    """Offset of a byte inside a float column's data page (not a header, not the footer) of a Parquet file."""
    meta = pq.ParquetFile(path).metadata
    i = meta.schema.names.index(column)
    cc = meta.row_group(0).column(i)
    return cc.data_page_offset + cc.total_compressed_size - 3


def test_parquet_files_carry_page_checksums_that_reads_verify(made):
    """A flipped byte in a data page: unchecked, pyarrow reads other numbers; the store's read fails the CRC."""
    store, rid = made
    path = store.runs / rid / "metrics.parquet"
    good = pq.read_table(path)
    data = bytearray(path.read_bytes())
    data[data_page_byte(path)] ^= 0x01
    path.write_bytes(bytes(data))
    assert not pq.read_table(path).equals(good)  # without the checksum, damage reads as data
    with pytest.raises(OSError, match="CRC checksum verification failed"):
        pq.read_table(path, page_checksum_verification=True)
    man = json.loads((store.runs / rid / "manifest.json").read_text())
    del man["tables"]  # no hashes to compare: the page checksum alone catches it
    (store.runs / rid / "manifest.json").write_text(json.dumps(man))
    assert "CRC checksum verification failed" in Store(store.root).check_run(rid)


def test_write_run_fsyncs_each_file_the_folder_and_runs_after_the_rename(tmp_path, monkeypatch):
    """Every file and the temporary folder are fsync'ed before the rename, runs/ after it."""
    events = []
    real_fsync, real_rename = os.fsync, os.rename

    def fsync(fd):
        events.append(("fsync", os.readlink(f"/proc/self/fd/{fd}")))
        return real_fsync(fd)

    def rename(src, dst):
        events.append(("rename", str(dst)))
        return real_rename(src, dst)

    monkeypatch.setattr(os, "fsync", fsync)
    monkeypatch.setattr(os, "rename", rename)
    res = run_one(toy_cfg(tmp_path / "results"), 0)
    rid = res["run_id"]
    runs = str((tmp_path / "results" / "runs").resolve())
    i = events.index(("rename", f"{runs}/{rid}"))
    before = [os.path.basename(p) for kind, p in events[:i] if kind == "fsync"]
    for name in ("metrics.parquet", "policies.parquet", "eval.parquet", "manifest.json"):
        assert name in before
    assert before[-2:] == ["manifest.json", os.path.basename(before[-1])] and before[-1].startswith(".tmp-")
    assert ("fsync", runs) in events[i + 1:]


def test_config_summary_names_the_run():
    cfg = {"task": {"name": "toy_gamma"}, "algorithm": {"name": "reps"}, "gamma": 0.1, "seed": 3, "repeat": 1}
    assert config_summary(cfg) == "task=toy_gamma algorithm=reps gamma=0.1 seed=3 repeat=1"
    assert config_summary(None) == ""


def test_runs_without_hashes_are_still_checked_by_opening_them(made):
    """A run written before the manifest had ``tables`` verifies if its Parquet files open with their rows."""
    store, rid = made
    path = store.runs / rid / "manifest.json"
    man = json.loads(path.read_text())
    del man["tables"]
    path.write_text(json.dumps(man))
    assert Store(store.root).check_run(rid) is None
    (store.runs / rid / "eval.parquet").write_bytes(b"PAR1 not really")
    assert "eval.parquet is not a readable Parquet file" in Store(store.root).check_run(rid)


def test_run_folders_and_report_files_get_the_umask(tmp_path):
    old = os.umask(0o002)
    try:
        res = run_one(toy_cfg(tmp_path), 0)
        path = Store(tmp_path).write_report_file("t.md", "| a |\n")
    finally:
        os.umask(old)
    assert (tmp_path / "runs" / res["run_id"]).stat().st_mode & 0o777 == 0o775
    assert path.stat().st_mode & 0o777 == 0o664 and path.read_text() == "| a |\n"


def test_report_files_are_replaced_whole_and_errors_name_the_path(tmp_path):
    store = Store(tmp_path)
    first = store.write_report_file("f.png", b"one")
    assert store.write_report_file("f.png", b"two") == first and first.read_bytes() == b"two"
    assert sorted(p.name for p in first.parent.iterdir()) == ["f.png"]
    with pytest.raises(ValueError, match="report file name '../x' is not allowed"):
        store.write_report_file("../x", b"")
    blocked = Store(tmp_path / "b")
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "report").write_text("a file, not a folder")
    with pytest.raises(StoreError, match=r"cannot write .*/b/report/f\.png"):
        blocked.write_report_file("f.png", b"x")


def test_check_readable_names_the_path(tmp_path):
    with pytest.raises(StoreError, match=r"results_dir='.*nope' does not exist"):
        Store(tmp_path / "nope").check_readable()
    (tmp_path / "f").write_text("")
    with pytest.raises(StoreError, match="is not a folder"):
        Store(tmp_path / "f").check_readable()
    Store(tmp_path).check_readable()
