"""mpadapt.store's read path at its edges: the readable check, what a check keeps in the catalog, table entries
without a file name or an eval table, the summary of a damaged run, the bulk read's schema merge and errors,
the compaction count, the policies of one run among several and the last iteration of a run that starts at 0.

Each test's docstring names the mutations of ``mpadapt/store.py`` it fails on (mutmut 3, see
``experiments/benchmarks/mutation.py --module store``).
"""

import hashlib
import json
import os
import pathlib
import shutil

import numpy as np
import pyarrow as pa
import pyarrow.dataset
import pyarrow.parquet as pq
import pytest

import mpadapt.catalog as catalog_mod
import mpadapt.store as store_mod
from mpadapt.catalog import Catalog, catalog_of
from mpadapt.gaussian import Gaussian
from mpadapt.store import Store, StoreError
from tests.core import test_store_edges as edges
from tests.core.catalog_runs import write
from tests.core.test_catalog import age
from tests.core.test_store_edges import RID, SUMMARY, _manifest, _restamped_flip

one = edges.one  # the fixture: a store with one aged three-iteration run RID (and its folder)

POLICY = {"o": Gaussian(np.zeros(1), np.eye(1))}


def _age_folder(folder, seconds=60):
    """The folder's own mtime ``seconds`` into the past too (a check of a run without hashes stats it)."""
    st = os.stat(folder)
    os.utime(folder, ns=(st.st_atime_ns, st.st_mtime_ns - seconds * 10**9))


def test_the_readable_check_names_a_file_given_as_the_folder(tmp_path):
    """Kills ``check_readable``'s ``str(self.root)`` -> ``str(None)`` in the "is not a folder" message."""
    path = tmp_path / "results.txt"
    path.write_text("")
    with pytest.raises(StoreError, match=rf"^results_dir='{path}' is not a folder$"):
        Store(path).check_readable()


def test_a_check_keeps_its_verdict_in_the_stores_catalog(one):
    """After ``check_run`` the store's catalog holds a trusted row whose files stat as now, also for a run
    written before manifests recorded hashes (the folder's own stat is part of it).  Kills ``check_run``'s
    ``catalog_of(self.runs)`` -> ``catalog_of(None)`` and ``_examine_files``'s ``signature(str(folder), [FOLDER])``
    -> ``signature(str(None), ...)`` (then the files seem changed while read and nothing is recorded)."""
    store, folder = one
    cat = catalog_of(store.runs)
    assert cat.match(RID, str(folder)) is None  # the writer's own row is never trusted
    assert store.check_run(RID) is None
    row = cat.match(RID, str(folder))
    assert row is not None and row["reason"] is None and row["files"][0] == "manifest.json"
    _manifest(folder, lambda m: m.pop("tables"))
    age(store)
    _age_folder(folder)
    assert cat.match(RID, str(folder)) is None
    assert Store(store.root).check_run(RID) is None
    row = cat.match(RID, str(folder))
    assert row is not None and row["reason"] is None and row["files"][:2] == ["manifest.json", catalog_mod.FOLDER]


def test_a_damaged_runs_catalog_row_names_its_config(one):
    """A run whose manifest is not complete: its row from ``catalog_rows`` carries the config's summary.  Kills
    ``_examine_files``'s ``brief = {"summary": ...}`` key -> ``"XXsummaryXX"`` / ``"SUMMARY"``."""
    store, folder = one
    _manifest(folder, lambda m: m.update(status="partial"))
    (row,) = Store(store.root).catalog_rows()
    assert row["reason"] == f"manifest.json is not the complete manifest of {RID}"
    assert row["summary"] == SUMMARY


def test_a_table_entry_without_a_file_name_is_read_as_name_parquet(one):
    """``tables.eval = {}``: the check reads ``eval.parquet`` (sound), and names it when it is missing.  Kills the
    ``entry.get("file", f"{name}.parquet")`` default -> ``None`` / dropped, in ``fname`` and in ``read(...)``."""
    store, folder = one
    _manifest(folder, lambda m: m["tables"].update(eval={}))
    assert Store(store.root).check_run(RID) is None
    (folder / "eval.parquet").unlink()
    assert Store(store.root).check_run(RID) == "eval.parquet is missing"


def test_a_hashed_table_is_decoded_only_in_the_columns_the_catalog_keeps(tmp_path):
    """A table whose SHA-256 matches its manifest is the writer's file: only the columns of ``_KEPT`` are decoded.
    A page of another column damaged (and the manifest's hash and size recomputed to match) therefore does not
    fail the check, though a full read of the file fails its page checksum.  Kills ``cols = None``, ``if hashed
    and False``, ``pf.read(columns=None)`` and ``pf.read()`` without ``columns``."""
    store = Store(tmp_path)
    metrics = [{"iteration": i, "reward_mean": -1.0 / i, "kl_target": 10.0 * i, "junk": 0.1 * i} for i in (1, 2, 3)]
    store.write_run(RID, {"config": {"n_iterations": 3}}, metrics, POLICY, [{"policy": "combined"}])
    folder = store.runs / RID
    path = folder / "metrics.parquet"
    data = bytearray(path.read_bytes())
    assert pq.ParquetFile(path).schema_arrow.names[4] == "junk"
    chunk = pq.ParquetFile(path).metadata.row_group(0).column(4)  # junk's: its dictionary page, then the data page
    data[chunk.data_page_offset - 5] ^= 0x01  # in the dictionary's 24 bytes of values, just before the data page
    path.write_bytes(bytes(data))
    with pytest.raises(OSError, match="CRC checksum verification failed"):
        pq.read_table(path, page_checksum_verification=True)
    assert pq.read_table(path, columns=["iteration", "reward_mean", "kl_target"],
                         page_checksum_verification=True).num_rows == 3

    def edit(man):
        man["tables"]["metrics"].update(sha256=hashlib.sha256(data).hexdigest(), size=len(data))

    _manifest(folder, edit)
    assert Store(tmp_path).check_run(RID) is None


def test_the_catalog_row_counts_each_files_own_rows(tmp_path):
    """Two iterations (eval has three rows, metrics two, policies one): the row's ``rows`` are each file's Parquet
    row count, in the order of ``files``.  Kills ``read_log[-1][2] = table.num_rows`` -> ``read_log[+1]``."""
    store = Store(tmp_path)
    write(store, RID, n_iter=2)
    age(store)
    (row,) = Store(tmp_path).catalog_rows()
    want = [None] + [pq.read_metadata(store.runs / RID / f).num_rows for f in row["files"][1:]]
    assert row["files"] == ["manifest.json", "eval.parquet", "metrics.parquet", "policies.parquet"]
    assert row["rows"] == want == [None, 3, 2, 1]


def test_a_run_whose_manifest_lists_no_eval_table_is_sound(one):
    """Kills ``if "eval" in tables`` -> ``or True`` in ``_examine_files`` (a KeyError)."""
    store, folder = one
    _manifest(folder, lambda m: m["tables"].pop("eval"))
    fresh = Store(store.root)
    (row,) = fresh.catalog_rows()
    assert row["reason"] is None and row["eval"] == {} and "eval.parquet" not in row["files"]
    assert row["final"] == {"iteration": 3, "reward_mean": -1 / 3, "kl_target": 30.0}


def test_summary_is_the_manifests_config_summary_or_empty(one):
    """``Store.summary``: the config summary of a readable manifest; ``""`` for a JSON list or a missing run.
    Kills ``man = None``, the ``"manifest.json"`` name mutants, ``isinstance(man, dict)`` -> ``and False`` /
    ``or True`` (an AttributeError on the list), ``config_summary(None)``, ``man.get(None / "XXconfigXX" /
    "CONFIG")`` and ``""`` -> ``"XXXX"``."""
    store, folder = one
    assert store.summary(RID) == SUMMARY == store_mod.config_summary(json.loads(
        (folder / "manifest.json").read_text())["config"])
    assert store.summary("run99999999") == ""
    (folder / "manifest.json").write_text("[1]")
    assert store.summary(RID) == ""


def test_a_run_the_bulk_read_finds_damaged_is_named_with_its_config(tmp_path):
    """The only run's metrics fail their page checksum on the scan (their stat restored: the catalog trusts its
    verdict): the damage names the run with its config summary, and the read is a frame without columns.  Kills
    ``_damage``'s ``summary is None`` -> ``and False`` / ``is not None`` (no summary) and ``_scan_each``'s ``if
    good`` -> ``or True`` (a frame with a ``run_id`` column)."""
    store = Store(tmp_path)
    write(store, RID)
    age(store)
    Store(tmp_path).sound_run_ids()
    _restamped_flip(store, RID)
    fresh = Store(tmp_path)
    got = fresh.read_table("metrics")
    assert got.empty and list(got.columns) == []
    err = fresh.damaged[RID]
    assert err.summary == SUMMARY
    assert str(err).startswith(f"run {RID} ({SUMMARY}) is damaged: metrics.parquet is not a readable Parquet file (")


def test_a_listing_compacts_when_folders_were_removed(tmp_path, monkeypatch):
    """Three runs compacted into base.json, two folders removed: the next listing counts two rows gone, which
    reach the (lowered) threshold of two, and rewrites the base with one row.  Kills ``rid not in present`` ->
    ``rid in present`` (one present run counted, no compaction)."""
    monkeypatch.setattr(catalog_mod, "COMPACT_LINES", 2)
    store = Store(tmp_path)
    for i in range(3):
        write(store, f"run{i:08d}")
    age(store)
    assert len(Store(tmp_path).catalog_rows()) == 3
    base = Catalog(store.runs)
    base.refresh()
    assert (base.base_state, base.base_rows, base.journal_lines) == ("ok", 3, 0)
    for i in (0, 1):
        shutil.rmtree(store.runs / f"run{i:08d}")
    assert [r["run_id"] for r in Store(tmp_path).catalog_rows()] == ["run00000002"]
    base = Catalog(store.runs)
    base.refresh()
    assert (base.base_state, base.base_rows) == ("ok", 1)


def test_a_run_that_changes_while_it_is_checked_is_left_out_of_the_read(one, monkeypatch):
    """A file touched while the check reads it (another process): the check's row records no files, so the run
    is not read this time (no error, nothing damaged).  Kills ``r.get("files", ())`` -> ``None`` / no default in
    ``read_table`` (``fname in None``: a TypeError)."""
    store, folder = one
    real = pathlib.Path.read_bytes

    def read_bytes(self):
        data = real(self)
        if self.name == "metrics.parquet":
            st = self.stat()
            os.utime(self, ns=(st.st_atime_ns, st.st_mtime_ns + 1000))
        return data

    monkeypatch.setattr(pathlib.Path, "read_bytes", read_bytes)
    fresh = Store(store.root)
    got = fresh.read_table("metrics", [RID])
    assert got.empty and fresh.damaged == {}


def test_whole_numbers_and_floats_of_one_column_concatenate_as_floats(tmp_path):
    """A metric that one run holds as integers and another as floats is one float column of both.  Kills
    ``inspect(promote_options="permissive")`` dropped and ``finish(schema)`` -> ``finish(None)`` (a StoreError,
    or the floats cast to the first run's integers)."""
    store = Store(tmp_path)
    store.write_run("run00000000", {"config": {}}, [{"iteration": 1, "x": 2}, {"iteration": 2, "x": 3}], POLICY,
                    [{"policy": "combined"}])
    store.write_run("run00000001", {"config": {}}, [{"iteration": 1, "x": 0.5}], POLICY, [{"policy": "combined"}])
    got = store.read_table("metrics", columns=["x"])
    assert got["run_id"].tolist() == ["run00000000"] * 2 + ["run00000001"]
    assert got["x"].dtype == np.float64 and got["x"].tolist() == [2.0, 3.0, 0.5]


def test_a_column_selection_keeps_the_tables_own_run_id(one):
    """A run folder copied to a new name (its manifest's run_id edited, the tables byte for byte the old run's):
    the metrics' ``run_id`` column is the table's, with or without a column selection.  Kills ``c == "run_id"``
    -> ``"XXrun_idXX"`` / ``"RUN_ID"`` in ``_scan`` (the selection then drops it and puts the folder's name)."""
    store, folder = one
    copy = store.runs / "run00000002"
    shutil.copytree(folder, copy)
    _manifest(copy, lambda m: m.update(run_id="run00000002"))
    fresh = Store(store.root)
    whole = fresh.read_table("metrics", ["run00000002"])
    some = fresh.read_table("metrics", ["run00000002"], columns=["kl_target"])
    assert list(some.columns) == ["run_id", "kl_target"]
    assert some["run_id"].tolist() == whole["run_id"].tolist() == [RID] * 3
    assert some["kl_target"].tolist() == whole["kl_target"].tolist() == [10.0, 20.0, 30.0]


def test_a_bulk_read_error_is_cut_to_the_first_line_of_the_scans_error(tmp_path, monkeypatch):
    """The scan's error (a made-up two-line one) is cut at its first newline.  Kills ``partition("\\n")`` ->
    ``partition("XX\\nXX")``."""
    store = Store(tmp_path)
    write(store, "run00000000")
    write(store, "run00000001")

    def factory(*args):
        raise pa.ArrowInvalid("first line\nsecond line")

    monkeypatch.setattr(pyarrow.dataset, "FileSystemDatasetFactory", factory)
    with pytest.raises(StoreError, match=r"^metrics\.parquet of 2 runs cannot be read as one table \(first line\)$"):
        store.read_table("metrics")


def test_a_bulk_read_error_is_cut_to_200_characters(tmp_path):
    """A metric of a 200-character name that holds numbers in one run and text in the other: pyarrow's message
    (one line) is cut to 200 characters.  Kills ``[:200]`` -> ``[:201]`` in ``_scan_each``."""
    name = "m" * 200
    store = Store(tmp_path)
    store.write_run("run00000000", {"config": {}}, [{"iteration": 1, name: 1.0}], POLICY, [{"policy": "combined"}])
    store.write_run("run00000001", {"config": {}}, [{"iteration": 1, name: "text"}], POLICY, [{"policy": "combined"}])
    first = ("Unable to merge: Field " + name + " has incompatible types: double vs large_string")[:200]
    with pytest.raises(StoreError) as info:
        store.read_table("metrics")
    assert str(info.value) == f"metrics.parquet of 2 runs cannot be read as one table ({first})"


def test_the_policies_of_one_run_among_several_are_its_own(tmp_path):
    """Two runs with different policies of the same name: ``policies(run)`` gives that run's.  Kills
    ``read_table("policies", [run_id])`` -> ``None`` / no run ids (the last run's policy)."""
    store = Store(tmp_path)
    for k, rid in enumerate(("run00000000", "run00000001")):
        store.write_run(rid, {"config": {}}, [{"iteration": 1}],
                        {"o": Gaussian(np.full(2, k + 1.0), (k + 1.0) * np.eye(2))}, [{"policy": "combined"}])
    got = store.policies("run00000000")
    assert list(got) == ["o"]
    np.testing.assert_array_equal(got["o"].mean, [1.0, 1.0])
    np.testing.assert_array_equal(got["o"].cov, np.eye(2))


def test_the_last_iteration_beats_an_iteration_0(tmp_path):
    """Iterations 0 and 1 (no ``n_iterations`` to check them against): the final numbers are iteration 1's, in
    the catalog row and from ``_final_of`` itself.  Kills ``r.get("iteration") or 0`` -> ``or 1`` (iteration 0
    then ties with 1 and, being first, wins)."""
    records = [{"iteration": 0, "reward_mean": -5.0, "kl_target": 1.0},
               {"iteration": 1, "reward_mean": -2.0, "kl_target": 3.0}]
    assert store_mod._final_of(records) == records[1]
    store = Store(tmp_path)
    store.write_run(RID, {"config": {}}, records, POLICY, [{"policy": "combined"}])
    age(store)
    (row,) = Store(tmp_path).catalog_rows()
    assert row["reason"] is None and row["final"] == records[1]
