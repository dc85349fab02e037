"""The catalog's edges: the racy-clean boundary, the journal line format, base.json's encoding and its checks, the
rows kept per run, when a reader reads the disk again and when it compacts.

Each test's docstring names the mutations of ``mpadapt/catalog.py`` it fails on (mutmut 3, see
``experiments/benchmarks/mutation.py --module store``).
"""

import fcntl
import hashlib
import json
import os
import zlib

import pytest

import mpadapt.catalog as catalog_mod
from mpadapt.catalog import FOLDER, RACY_NS, Catalog, signature, trusted
from mpadapt.store import Store
from tests.core.catalog_runs import write
from tests.core.test_catalog import age, fresh_process_view


def _row(rid="r", stat=(1, 10, 7), checked=None, **kw):
    """A catalog row of one file ``f`` with signature ``stat``, checked ``checked`` ns (default: long after)."""
    return {"run_id": rid, "files": ["f"], "stat": list(stat), "rows": [None],
            "checked_ns": stat[1] + 10 * RACY_NS if checked is None else checked, "reason": None, **kw}


@pytest.fixture
def runs(tmp_path):
    """An empty store's runs/ folder and a fresh Catalog of it."""
    (tmp_path / "runs").mkdir()
    return tmp_path / "runs", Catalog(tmp_path / "runs")


def test_signature_is_size_mtime_inode_per_file_and_none_for_a_missing_one(tmp_path):
    """Kills mutants of ``signature`` (the order of the fields, ``FOLDER`` for the folder, the three Nones)."""
    (tmp_path / "a").write_bytes(b"12345")
    st, dst = os.stat(tmp_path / "a"), os.stat(tmp_path)
    assert signature(str(tmp_path), ["a", "gone", FOLDER]) == [5, st.st_mtime_ns, st.st_ino, None, None, None,
                                                                 dst.st_size, dst.st_mtime_ns, dst.st_ino]
    assert signature(str(tmp_path), []) == []


def test_a_row_is_trusted_from_racy_ns_after_its_newest_file():
    """The boundary is inclusive and taken over the newest mtime of the files there (missing ones skipped).
    Kills ``>=`` -> ``>``, ``[1::3]`` -> ``[2::3]``, ``max`` -> ``min``, ``default=None`` and ``is not None``."""
    row = {"stat": [1, 100, 5, None, None, None, 2, 300, 6], "checked_ns": 300 + RACY_NS}
    assert trusted(row)
    assert not trusted(dict(row, checked_ns=300 + RACY_NS - 1))
    assert trusted(dict(row, stat=[1, 100, 10**15]))  # an inode is not a time
    assert not trusted(dict(row, stat=[None, None, None])) and not trusted(dict(row, stat=[]))
    assert RACY_NS == 2_000_000_000


def test_a_journal_line_is_its_crc_a_space_and_the_row():
    """The line written out by hand; a short, torn, unspaced, non-hex or mismatched line, and a row without a
    string run_id or a stat, are refused.  Kills mutants of ``_line`` and ``_parse_line``."""
    row = {"run_id": "r", "stat": [1]}
    text = '{"run_id":"r","stat":[1]}'
    line = f"{zlib.crc32(text.encode()):08x} {text}\n".encode()
    assert catalog_mod._line(row) == line
    assert catalog_mod._parse_line(line.rstrip(b"\n")) == row
    body = b'{"run_id":"r","stat":1}'
    crc = b"%08x" % zlib.crc32(body)
    ok = crc + b" " + body
    assert catalog_mod._parse_line(ok) == {"run_id": "r", "stat": 1}
    for bad in (ok[:9], crc + b"-" + body, b"zzzzzzzz " + body, crc + b" " + body[:-1], b"%08x {}" % zlib.crc32(b"{}"),
                b"%08x [1]" % zlib.crc32(b"[1]"), b'%08x {"run_id":1,"stat":1}' % zlib.crc32(b'{"run_id":1,"stat":1}'),
                b'%08x {"run_id":"r"}' % zlib.crc32(b'{"run_id":"r"}')):
        assert catalog_mod._parse_line(bad) is None, bad
    short = b'%08x 1' % zlib.crc32(b"1")  # ten bytes: a valid CRC of a non-row
    assert len(short) == 10 and catalog_mod._parse_line(short) is None


def test_same_is_equality_of_the_same_json_type():
    """Kills mutants of ``_same`` (``is not`` -> ``is``, list lengths, ``all`` -> ``any``)."""
    same = catalog_mod._same
    assert same(1, 1) and same([1, [2.0]], [1, [2.0]]) and same("a", "a") and same(None, None)
    assert not same(0, 0.0) and not same(True, 1) and not same([1, 2], [1, 3]) and not same([1, 2], [1, 2, 3])
    assert not same([1, 2], [3, 2]) and not same("a", "b")


def test_configs_share_a_template_while_a_third_of_their_values_or_fewer_differ():
    """``_template``: the changes against the first template with the same keys, a new template when more than
    a third of the values differ or the keys differ.  Kills ``<= len // 3`` -> ``<``, ``// 2``, and the index
    arithmetic of ``_template`` and ``_index``."""
    header = {"keys": [], "files": [], "templates": []}
    base = {"a": 1, "b": 2, "c": 3, "d": 4, "e": 5, "f": 6}
    assert catalog_mod._template(header, base) == [0, []]
    assert catalog_mod._template(header, dict(base, a=0, b=0)) == [0, [[0, 0], [1, 0]]]  # 2 of 6 differ
    assert catalog_mod._template(header, dict(base, a=0, b=0, c=0)) == [1, []]  # 3 of 6: a template of its own
    assert catalog_mod._template(header, {"b": 2, "a": 1}) == [2, []]  # other keys (order counts)
    assert header["keys"] == [list(base), ["b", "a"]] and len(header["templates"]) == 3
    assert catalog_mod._template(header, dict(base, a=1.0)) == [0, [[0, 1.0]]]  # 1.0 is not 1
    assert catalog_mod._index(["x", "y"], "y") == 1 and catalog_mod._index(t := ["x"], "z") == 1 and t == ["x", "z"]


def test_a_base_round_trips_every_field_of_its_rows(runs, tmp_path):
    """compact writes a base that a fresh reader decodes to the same rows (config templates with changes, file
    and key indices, mappings, summary).  Kills mutants of ``_encode`` and ``_decode``."""
    path, cat = runs
    rows = {}
    for i in range(4):
        rows[f"r{i}"] = {"run_id": f"r{i}", "checked_ns": 10 + i, "reason": None if i else "bad", "summary": f"s{i}",
                         "files": ["manifest.json", "metrics.parquet"][: 1 + i % 2], "stat": [i, 2, 3],
                         "rows": [None, 3], "config": {"gamma": 0.1 * i, "seed": 0, "task.name": "t", "x": [1, 2]},
                         "status": "complete", "wall_s": 0.5 * i, "final": {"iteration": i, "kl_target": 1.0},
                         "eval": {} if i == 2 else {"success_rate": None}}
    assert cat.compact(rows)
    fresh = Catalog(path)
    fresh.refresh()
    assert fresh.base_state == "ok" and fresh.base_rows == 4
    assert {rid: fresh.rows_of(rid) for rid in rows} == {rid: [row] for rid, row in rows.items()}
    head, body = (tmp_path / ".catalog" / "base.json").read_bytes().split(b"\n", 1)
    header = json.loads(head)
    assert header["format"] == "mpadapt-catalog" and header["version"] == 2 and header["rows"] == 4
    assert header["sha256"] == hashlib.sha256(body).hexdigest() and body.startswith(b"[\n") and body.endswith(b"\n]\n")
    assert len(body.splitlines()) == 6  # one row per line


@pytest.mark.parametrize("edit", ["format", "version", "rows", "sha256", "nothing"])
def test_a_base_whose_header_does_not_hold_is_damaged(runs, tmp_path, edit):
    """Kills mutants of ``_read_base``'s checks (each ``and`` of the header, the row count, ``"damaged"``)."""
    path, cat = runs
    cat.compact({"r": _row()})
    base = tmp_path / ".catalog" / "base.json"
    head, body = base.read_bytes().split(b"\n", 1)
    header = json.loads(head)
    if edit == "rows":
        header["rows"] = 2
    elif edit != "nothing":
        header[edit] = {"format": "other", "version": 1, "sha256": "0" * 64}[edit]
    base.write_bytes(json.dumps(header).encode() + b"\n" + body)
    fresh = Catalog(path)
    fresh.refresh()
    assert (fresh.base_state, fresh.base_rows, fresh.run_ids()) == (("damaged", 0, []) if edit != "nothing" else
                                                                   ("ok", 1, ["r"]))


def test_rows_of_a_run_keep_one_per_signature_newest_last_at_most_three(runs):
    """Kills mutants of ``_add`` (``[-2:]`` -> ``[-3:]`` / ``[2:]``, ``!=`` -> ``==``, the new row first)."""
    _, cat = runs
    for k in range(5):
        cat._add(_row(stat=(k, 10, 7)))
    assert [r["stat"][0] for r in cat.rows_of("r")] == [2, 3, 4]
    cat._add(_row(stat=(3, 10, 7), reason="again"))
    assert [(r["stat"][0], r["reason"]) for r in cat.rows_of("r")] == [(2, None), (4, None), (3, "again")]
    assert cat.rows_of("nope") == [] and cat.run_ids() == ["r"]


def test_match_takes_the_newest_trusted_row_whose_files_stat_the_same(runs):
    """With several rows: the newest one that matches the files now and is trusted; one row: it if it matches
    and is trusted.  Kills mutants of ``match`` (``reversed``, the ``taken`` cache, ``and`` -> ``or``)."""
    path, cat = runs
    folder = path / "r"
    folder.mkdir()
    (folder / "f").write_text("x")
    now = signature(str(folder), ["f"])
    assert cat.match("r", str(folder)) is None
    cat._add(_row(stat=now, checked=now[1]))  # matches, but racy
    assert cat.match("r", str(folder)) is None
    cat._rows["r"] = [_row(stat=now, tag=1)]
    assert cat.match("r", str(folder))["tag"] == 1
    cat._rows["r"] = [_row(stat=now, tag=1), _row(stat=now, tag=2), _row(stat=(9, 9, 9), tag=3)]
    assert cat.match("r", str(folder))["tag"] == 2
    cat._rows["r"] = [_row(stat=now, tag=1), _row(stat=now, checked=now[1], tag=2)]
    assert cat.match("r", str(folder))["tag"] == 1
    cat._rows["r"] = [_row(stat=(9, 9, 9), tag=1)]
    assert cat.match("r", str(folder)) is None


def test_lookup_reads_the_disk_again_only_after_a_second(runs, monkeypatch):
    """Kills mutants of ``lookup`` (``> 1.0``, ``row is None and`` -> ``or``, the second ``match``)."""
    path, cat = runs
    cat.refresh()
    calls = []
    monkeypatch.setattr(cat, "refresh", lambda: calls.append(1))
    assert cat.lookup("r", str(path / "r")) is None and calls == []
    cat._refreshed -= 1.5
    assert cat.lookup("r", str(path / "r")) is None and calls == [1]
    folder = path / "r"
    folder.mkdir()
    (folder / "f").write_text("x")
    cat._rows["r"] = [_row(stat=signature(str(folder), ["f"]))]
    assert cat.lookup("r", str(folder)) is cat._rows["r"][0] and calls == [1]


def test_a_segment_is_read_up_to_its_last_newline_and_on_from_there(runs, tmp_path):
    """A line still being written is read on the next refresh; own rows are not read twice; hidden files are
    skipped; a removed segment is forgotten.  Kills mutants of ``refresh`` and ``_read_segment`` (offsets,
    ``rfind + 1``, ``journal_lines``)."""
    path, cat = runs
    journal = tmp_path / ".catalog" / "journal"
    journal.mkdir(parents=True)
    a, b = catalog_mod._line(_row("a")), catalog_mod._line(_row("b"))
    seg = journal / "other-1-x.jsonl"
    seg.write_bytes(a + b[:20])
    (journal / ".hidden").write_bytes(catalog_mod._line(_row("h")))
    cat.refresh()
    assert cat.run_ids() == ["a"] and cat.journal_lines == 1 and cat._offsets == {seg.name: len(a)}
    with open(seg, "ab") as fh:
        fh.write(b[20:])
    cat.refresh()
    assert cat.run_ids() == ["a", "b"] and cat.journal_lines == 2 and cat._offsets[seg.name] == len(a) + len(b)
    cat.refresh()
    assert cat.journal_lines == 2
    cat.record(_row("c"))
    cat.refresh()
    assert cat.journal_lines == 2 and cat.own_lines == 1 and [r["run_id"] for r in cat.rows_of("c")] == ["c"]
    assert len(cat.rows_of("c")) == 1
    seg.unlink()
    cat.refresh()
    assert seg.name not in cat._offsets


def test_record_appends_a_line_to_this_process_segment(runs, tmp_path):
    """Kills mutants of ``record`` and ``_segment_name`` (``O_APPEND``, ``own_lines``, the name's parts), and
    ``isdir`` -> not: a store without runs/ gets no catalog."""
    import socket

    path, cat = runs
    cat.record(_row("a"))
    cat.record(_row("b"))
    seg = tmp_path / ".catalog" / "journal" / f"{socket.gethostname()}-{os.getpid()}-{catalog_mod._TOKEN}.jsonl"
    assert seg.read_bytes() == catalog_mod._line(_row("a")) + catalog_mod._line(_row("b")) and cat.own_lines == 2
    other = Catalog(tmp_path / "elsewhere" / "runs")
    other.record(_row("a"))
    assert other.run_ids() == ["a"] and not (tmp_path / "elsewhere").exists() and other.own_lines == 0


def test_when_a_full_pass_compacts(runs):
    """Kills mutants of ``needs_compaction`` (``!= "ok"``, the sum, ``>=``, ``max``, ``// 10``, the segments)."""
    _, cat = runs
    assert cat.needs_compaction(0)  # no base
    cat.base_state, cat.base_rows = "ok", 5000
    assert not cat.needs_compaction(0) and not cat.needs_compaction(499)
    assert cat.needs_compaction(500)
    cat.journal_lines, cat.own_lines = 200, 100
    assert not cat.needs_compaction(199) and cat.needs_compaction(200)
    cat.base_rows, cat.journal_lines, cat.own_lines = 10, 0, 0
    assert not cat.needs_compaction(255) and cat.needs_compaction(256)
    cat.journal_lines, cat.own_lines = 255, 1
    assert cat.needs_compaction(0)
    cat.journal_lines, cat.own_lines = 0, 0
    cat._offsets = {str(i): 0 for i in range(7)}
    assert not cat.needs_compaction(0)
    cat._offsets["7"] = 0
    assert cat.needs_compaction(0)


def test_compact_removes_the_segments_it_folded_keeps_those_that_grew_and_yields_to_a_lock(runs, tmp_path):
    """Kills mutants of ``compact``: the segments removed (read ones, grown ones kept, our own), the state after,
    ``LOCK_NB`` (a held lock is not waited for), and ``not (rows or base)`` on an empty store."""
    path, cat = runs
    journal = tmp_path / ".catalog" / "journal"
    journal.mkdir(parents=True)
    (journal / "a-1-x.jsonl").write_bytes(catalog_mod._line(_row("a")))
    (journal / "b-1-x.jsonl").write_bytes(catalog_mod._line(_row("b")))
    cat.refresh()
    with open(journal / "b-1-x.jsonl", "ab") as fh:
        fh.write(catalog_mod._line(_row("b2")))
    cat.record(_row("c"))
    assert cat.compact({"a": _row("a"), "c": _row("c")})
    assert sorted(os.listdir(journal)) == ["b-1-x.jsonl"]
    assert (cat.base_state, cat.base_rows, cat.journal_lines, cat.own_lines, cat._offsets) == ("ok", 2, 0, 0, {})
    assert sorted(cat.run_ids()) == ["a", "c"] and not [n for n in os.listdir(tmp_path / ".catalog") if ".tmp" in n]
    st = os.stat(tmp_path / ".catalog" / "base.json")
    assert cat._base_stamp == (st.st_size, st.st_mtime_ns, st.st_ino)
    fd = os.open(tmp_path / ".catalog" / "lock", os.O_RDWR)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        assert cat.compact({"a": _row("a")}) is False and cat.base_rows == 2
    finally:
        os.close(fd)
    empty = Catalog(tmp_path / "e" / "runs")
    (tmp_path / "e" / "runs").mkdir(parents=True)
    assert empty.compact({}) is False and not (tmp_path / "e" / ".catalog").exists()
    assert Catalog(tmp_path / "none" / "runs").compact({"a": _row("a")}) is False


def test_a_replaced_base_is_read_again_and_an_unchanged_one_not(runs, tmp_path):
    """Kills mutants of ``refresh``'s base stamp (``!=`` -> ``==``, the reset of rows and offsets)."""
    path, cat = runs
    writer = Catalog(path)
    writer.compact({"a": _row("a")})
    cat.refresh()
    assert cat.run_ids() == ["a"] and cat.base_state == "ok"
    cat._rows["z"] = [_row("z")]
    cat.refresh()
    assert sorted(cat.run_ids()) == ["a", "z"]  # the same base: not read again
    writer.compact({"b": _row("b")})
    cat.refresh()
    assert cat.run_ids() == ["b"]
    os.unlink(tmp_path / ".catalog" / "base.json")
    cat.refresh()
    assert (cat.base_state, cat.base_rows, cat.run_ids()) == ("missing", 0, [])


def test_views_are_per_folder_and_at_most_64(tmp_path):
    """Kills mutants of ``catalog_of`` (the key, ``>= 64``, the oldest dropped, the new view read)."""
    catalog_mod._VIEWS.clear()
    first = catalog_of = catalog_mod.catalog_of
    views = [catalog_of(tmp_path / f"s{i}" / "runs") for i in range(64)]
    assert len(catalog_mod._VIEWS) == 64 and catalog_of(str(tmp_path / "s0" / "runs")) is views[0]
    assert first(tmp_path / "s0" / "x" / ".." / "runs") is views[0]
    extra = catalog_of(tmp_path / "t" / "runs")
    assert len(catalog_mod._VIEWS) == 64 and str(tmp_path / "s0" / "runs") not in catalog_mod._VIEWS
    assert catalog_of(tmp_path / "t" / "runs") is extra and extra._refreshed > float("-inf")
    catalog_mod._VIEWS.clear()


def test_a_store_pass_writes_a_base_that_the_next_process_trusts(tmp_path, monkeypatch):
    """End to end: a full listing compacts the writers' rows into base.json; a new process lists every run from
    it without reading a run.  Kills ``cat.compact(...)`` not called or given only some rows."""
    store = Store(tmp_path)
    for i in range(3):
        write(store, f"run{i:08d}")
    age(store)
    fresh_process_view(store)
    assert [r["reason"] for r in Store(tmp_path).catalog_rows()] == [None] * 3
    assert (tmp_path / ".catalog" / "base.json").is_file()
    fresh_process_view(store)
    reads = []
    monkeypatch.setattr(Store, "_examine", lambda self, rid: reads.append(rid))
    assert [r["run_id"] for r in Store(tmp_path).catalog_rows()] == [f"run{i:08d}" for i in range(3)] and not reads


# ------------------------------------------------------------------ the survivors of a full mutmut run of store
def test_signature_of_a_file_given_as_the_folder_is_the_file_itself(tmp_path):
    """``FOLDER`` stats ``folder`` itself, not ``folder/.`` (which a file does not have).  Kills ``name == FOLDER``
    -> ``(name == FOLDER) and False``."""
    (tmp_path / "a").write_bytes(b"123")
    st = os.stat(tmp_path / "a")
    assert signature(str(tmp_path / "a"), [FOLDER]) == [3, st.st_mtime_ns, st.st_ino]


def test_values_json_cannot_hold_are_written_as_their_text(runs, tmp_path):
    """A journal line and base.json write a value JSON has no type for (a path) as its ``str``, as the reader
    then reads it.  Kills ``default=str`` -> ``None`` or dropped, in ``_line`` and in ``compact``."""
    path, cat = runs
    odd = _row("a", summary=tmp_path / "x")
    cat.record(odd)
    journal = tmp_path / ".catalog" / "journal"
    (seg,) = os.listdir(journal)
    (line,) = (journal / seg).read_bytes().splitlines()
    assert catalog_mod._parse_line(line) == dict(odd, summary=str(tmp_path / "x"))
    assert cat.compact({"a": odd})
    fresh = Catalog(path)
    fresh.refresh()
    assert fresh.base_state == "ok" and fresh.rows_of("a")[0]["summary"] == str(tmp_path / "x")


def test_a_fresh_catalog_reads_the_rows_this_process_journalled_before_any_base(runs):
    """A second Catalog of the same folder in this process (a view dropped from ``catalog_of``'s 64 and made
    again) reads this process's own segment: its rows are not in that object's memory.  Before the fix, a
    fresh Catalog of a store without base.json skipped it (``_base_stamp = None`` equal to the missing
    base's stamp).  Kills ``_base_stamp = False`` -> ``None``."""
    path, cat = runs
    cat.record(_row("a"))
    again = Catalog(path)
    again.refresh()
    assert again.rows_of("a") == [_row("a")] and again.journal_lines == 1 and again.base_state == "missing"
    again.refresh()
    assert again.journal_lines == 1  # own segment read once


def test_a_catalog_not_yet_refreshed_has_read_nothing(runs, tmp_path):
    """Before its first refresh a Catalog reports a missing base with no rows, and ``lookup`` reads the disk (the
    last read is infinitely old).  Kills ``base_state = "missing"`` -> None / other text, ``base_rows = 0`` ->
    None / 1 and ``_refreshed = float("-inf")`` -> None."""
    path, cat = runs
    assert (cat.base_state, cat.base_rows, cat.journal_lines, cat.own_lines) == ("missing", 0, 0, 0)
    folder = path / "r"
    folder.mkdir()
    (folder / "f").write_text("x")
    Catalog(path).compact({"r": _row(stat=signature(str(folder), ["f"]))})
    assert cat.lookup("r", str(folder))["run_id"] == "r" and cat.base_rows == 1


def test_a_reload_counts_no_journal_or_own_lines(runs, tmp_path):
    """A catalog that reads a new base starts counting journal and own lines from zero.  Kills the reset
    ``journal_lines, own_lines = 0, 0`` -> 1."""
    path, cat = runs
    cat.record(_row("a"))
    assert cat.own_lines == 1
    Catalog(path).compact({"b": _row("b")})
    cat.refresh()
    assert (cat.base_state, cat.base_rows, cat.journal_lines, cat.own_lines) == ("ok", 1, 0, 0)


def test_a_base_that_appears_after_its_stat_is_read_on_the_next_refresh(runs, tmp_path, monkeypatch):
    """A base renamed into place by another process between the stat that found none and the open: the refresh
    goes by its stat (missing, no rows, no stamp) and the next one reads it.  Kills the ``except OSError`` stamp
    ``None`` -> ``""`` and ``("missing", 0) if stamp is None`` -> ``if (stamp is None) and False``."""
    path, cat = runs
    real = os.stat
    base = os.path.join(str(tmp_path), ".catalog", "base.json")

    def stat(p, *a, **kw):
        if str(p) == base and not os.access(base, os.F_OK):
            try:
                return real(p, *a, **kw)
            finally:
                Catalog(path).compact({"a": _row("a")})  # just after the stat found nothing
        return real(p, *a, **kw)

    monkeypatch.setattr(os, "stat", stat)
    cat.refresh()
    assert (cat.base_state, cat.base_rows, cat.run_ids()) == ("missing", 0, [])
    cat.refresh()
    assert (cat.base_state, cat.base_rows, cat.run_ids()) == ("ok", 1, ["a"])


def test_a_base_that_goes_between_its_stat_and_its_open_is_missing(runs, tmp_path, monkeypatch):
    """base.json removed between the refresh's stat and ``_read_base``'s open: "missing", no rows.  Kills
    ``return "missing", 0`` -> other text or ``1`` in ``_read_base``."""
    path, cat = runs
    Catalog(path).compact({"a": _row("a")})
    real = os.stat
    base = os.path.join(str(tmp_path), ".catalog", "base.json")

    def stat(p, *a, **kw):
        out = real(p, *a, **kw)
        if str(p) == base:
            os.unlink(base)
        return out

    monkeypatch.setattr(os, "stat", stat)
    cat.refresh()
    assert (cat.base_state, cat.base_rows, cat.run_ids()) == ("missing", 0, [])


def test_a_damaged_base_body_is_not_parsed(runs, tmp_path):
    """A base whose checksum does not hold is refused before its body is parsed: a body nested too deep for
    Python's JSON parser is only "damaged".  Kills ``if ok else []`` -> ``if (ok) or True``."""
    path, cat = runs
    cat.compact({"a": _row("a")})
    base = tmp_path / ".catalog" / "base.json"
    head = base.read_bytes().split(b"\n", 1)[0]
    base.write_bytes(head + b"\n" + b"[" * 100_000)
    fresh = Catalog(path)
    fresh.refresh()
    assert (fresh.base_state, fresh.base_rows) == ("damaged", 0)


def test_lookup_reads_again_only_when_the_last_read_is_over_a_second_old(runs, tmp_path, monkeypatch):
    """With a clock under the test's control: at exactly 1 s no new read, just after it a read that finds the
    row another process journalled, which lookup then returns.  Kills ``> 1.0`` -> ``>= 1.0`` and the second
    ``match`` -> ``None``, ``match(None, ...)``, ``match(run_id, None)``."""
    path, cat = runs
    now = [100.0]
    monkeypatch.setattr(catalog_mod, "time", type("Clock", (), {"monotonic": staticmethod(lambda: now[0])}))
    cat.refresh()
    folder = path / "r"
    folder.mkdir()
    (folder / "f").write_text("x")
    journal = tmp_path / ".catalog" / "journal"
    journal.mkdir(parents=True)
    row = _row(stat=signature(str(folder), ["f"]))
    (journal / "other-1-x.jsonl").write_bytes(catalog_mod._line(row))
    now[0] = 101.0
    assert cat.lookup("r", str(folder)) is None and cat.journal_lines == 0
    now[0] = 101.0 + 2**-20
    assert cat.lookup("r", str(folder)) == row and cat.journal_lines == 1


def test_journal_segment_and_lock_are_made_readable_and_writable_by_all_within_the_umask(runs, tmp_path):
    """Files of a store shared by a group: mode 0o666 less the umask.  Kills the modes of ``record``'s and
    ``compact``'s ``os.open`` dropped (0o777) or 0o667."""
    path, cat = runs
    old = os.umask(0o002)
    try:
        cat.record(_row("a"))
        (seg,) = (tmp_path / ".catalog" / "journal").iterdir()
        segment_mode = os.stat(seg).st_mode & 0o777
        assert cat.compact({"a": _row("a")})
    finally:
        os.umask(old)
    assert segment_mode == 0o664 and os.stat(tmp_path / ".catalog" / "lock").st_mode & 0o777 == 0o664


def test_a_large_base_compacts_at_a_tenth_rounded_down(runs):
    """A base of 2575 rows compacts once 257 rows changed (``2575 // 10``).  Kills ``// 10`` -> ``/ 10``."""
    _, cat = runs
    cat.base_state, cat.base_rows = "ok", 2575
    assert cat.needs_compaction(257) and not cat.needs_compaction(256)


def test_compact_fails_cleanly_where_it_cannot_write(runs, tmp_path, monkeypatch):
    """No compaction, and False, when .catalog cannot be made (a file is there) or base.json cannot be replaced
    (a folder is there; no temporary file left); the temporary file is made in .catalog, not in the working
    directory (here a removed one).  Kills ``return False`` -> ``True`` (both), ``os.unlink(tmp)`` ->
    ``os.unlink(None)`` and ``tmp`` without ``self.dir``."""
    path, cat = runs
    (tmp_path / ".catalog").write_text("not a folder")
    assert cat.compact({"a": _row("a")}) is False
    os.unlink(tmp_path / ".catalog")
    (tmp_path / ".catalog" / "base.json" / "x").mkdir(parents=True)
    assert cat.compact({"a": _row("a")}) is False
    assert sorted(os.listdir(tmp_path / ".catalog")) == ["base.json", "lock"]
    (tmp_path / ".catalog" / "base.json" / "x").rmdir()
    (tmp_path / ".catalog" / "base.json").rmdir()
    gone = tmp_path / "gone"
    gone.mkdir()
    monkeypatch.chdir(gone)
    gone.rmdir()
    assert cat.compact({"a": _row("a")}) is True and (tmp_path / ".catalog" / "base.json").is_file()


def test_base_json_keeps_a_dict_value_and_says_when_it_was_written(runs, tmp_path):
    """A row's value that is a mapping (here the summary) survives the base; the header records the local time
    it was written as ISO 8601 with the UTC offset.  Kills ``separators=(",", "XX:XX")`` and every mutant of
    ``written=time.strftime("%Y-%m-%dT%H:%M:%S%z")`` (None, dropped, other formats)."""
    import datetime

    path, cat = runs
    row = _row("a", summary={"n": 1, "x": [1.5]})
    assert cat.compact({"a": row})
    fresh = Catalog(path)
    fresh.refresh()
    assert fresh.base_state == "ok" and fresh.rows_of("a")[0]["summary"] == {"n": 1, "x": [1.5]}
    header = json.loads((tmp_path / ".catalog" / "base.json").read_bytes().split(b"\n", 1)[0])
    written = datetime.datetime.strptime(header["written"], "%Y-%m-%dT%H:%M:%S%z")
    assert abs(written - datetime.datetime.now(datetime.UTC)).total_seconds() < 60
