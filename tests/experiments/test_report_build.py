"""Building the report on the tiny store: files, index.html, the redraw cache, missing and failing entries.

The builds use a few cheap entries (``NAMES``) so the cache's behaviour is tested without drawing everything.
"""

import re

import matplotlib
import pytest

matplotlib.use("Agg")

from mpadapt.experiments import _REGISTRY, Entry, registry  # noqa: E402
from mpadapt.experiments.report import CACHE, build  # noqa: E402
from mpadapt.experiments.thesis_numbers import NUMBERS, claims, comparisons  # noqa: E402
from mpadapt.store import Store  # noqa: E402

NAMES = ["table3_3", "table3_1", "table2_1", "fig4_4"]


def _links(index):
    return set(re.findall(r"(?:href|src)='([^'#:]+)'", index.read_text()))


@pytest.mark.slow  # five report builds, 3.0-4.1 s
def test_report_files_index_and_cache(tiny, tmp_path):
    """PNG+PDF per figure, CSV+MD per table, an index linking every file that exists; a second build redraws
    nothing; an edited experiment file redraws the entries of that sweep only; --force redraws all."""
    store, conf = tiny
    out = tmp_path / "report"
    first = build(store, out=out, dpi=30, names=NAMES)
    assert [o.status for o in first] == ["drawn"] * 4
    made = {p.name for p in out.iterdir()}
    assert {"table3_3.csv", "table3_3.md", "fig4_4.png", "fig4_4.pdf", "index.html", CACHE} <= made
    files = {n for n in made if n.rsplit(".", 1)[-1] in ("png", "pdf", "csv", "md")}
    links = _links(out / "index.html")
    assert files <= links  # every figure and table file that exists is linked
    assert {link for link in links if not link.startswith("http")} <= made  # and every link exists
    html = (out / "index.html").read_text()
    assert "pi+ equals pi_d at the beginning and the end" in html  # Fig 2.1's claim, measured
    runs = next(o for o in first if o.name == "table3_3").runs
    assert len(runs) == 6 and {"run_id", "seed", "repeat", "gamma"} <= set(runs[0])

    second = build(store, out=out, dpi=30, names=NAMES)
    assert [o.status for o in second] == ["cached"] * 4

    path = conf / "experiment" / "fig3_3.yaml"
    text = path.read_text()
    try:
        path.write_text(text + "# touched\n")
        third = {o.name: o.status for o in build(store, out=out, dpi=30, names=NAMES)}
    finally:
        path.write_text(text)
    assert third == {"table3_3": "drawn", "table3_1": "cached", "table2_1": "cached", "fig4_4": "cached"}
    (out / "table3_1.md").unlink()  # an output that went missing is redrawn
    assert {o.name: o.status for o in build(store, out=out, dpi=30, names=NAMES)}["table3_1"] == "drawn"
    assert [o.status for o in build(store, out=out, dpi=30, names=NAMES, force=True)] == ["drawn"] * 4


def test_a_failing_entry_does_not_stop_the_others_and_sets_the_exit_code(tiny, tmp_path, capsys):
    from mpadapt.cli.errors import CliError
    from mpadapt.cli.report import main

    store, _ = tiny

    def broken(store):
        raise RuntimeError("drawing went wrong")

    _REGISTRY["zz_broken"] = Entry("zz_broken", "figure", broken, "mpadapt run -m +experiment=fig3_3", "broken")
    try:
        outcomes = build(store, out=tmp_path / "a", names=["zz_broken", "table3_3"])
        assert [(o.name, o.status) for o in outcomes] == [("zz_broken", "failed"), ("table3_3", "drawn")]
        assert "drawing went wrong" in outcomes[0].error
        with pytest.raises(CliError) as err:
            main(["--results-dir", str(store.root), "--out", str(tmp_path / "b"), "--only", "zz_broken", "table3_3"])
        assert err.value.code == 1 and "zz_broken" in str(err.value)
        assert (tmp_path / "b" / "table3_3.csv").is_file()
        assert str(err.value) == "1 of 2 entries failed: zz_broken (RuntimeError: drawing went wrong)"
        assert capsys.readouterr().out.startswith("report: drew table3_3 in ")
    finally:
        _REGISTRY.pop("zz_broken")


def test_missing_runs_are_one_line_and_the_commands_come_with_verbose_or_on_the_page(tmp_path, capsys):
    """On an empty store every entry is missing: the report says the store is empty and, in one line, what makes
    the runs; the commands one per sweep only with --verbose, and at the end of index.html."""
    from mpadapt.cli.report import main

    root = tmp_path / "empty"
    root.mkdir()
    outcomes = build(Store(root), out=tmp_path / "r")
    assert {o.status for o in outcomes} == {"missing"}
    html = (tmp_path / "r" / "index.html").read_text()
    assert html.index("<h2>Contents</h2>") < html.index("<section id='not-drawn'>")
    for entry in registry().values():
        assert f"<li><code>{entry.command}</code> makes the runs of " in html
    main(["--results-dir", str(root), "--out", str(tmp_path / "r2"), "--only", "fig3_3", "fig4_2"])
    out, err = capsys.readouterr()
    assert out.splitlines() == [f"report: the store {root} is empty; nothing to draw",
                                "2 entries need runs: `mpadapt report --run-missing` (about 70 s), or "
                                "`mpadapt run -m +experiment=NAME` for one"] and not err  # 3 + 27 + 44 s
    main(["--results-dir", str(root), "--out", str(tmp_path / "r2"), "--only", "fig3_3", "fig4_2", "--verbose"])
    lines = capsys.readouterr().out.splitlines()
    assert lines[:2] == ["[1/2] fig3_3: missing runs; make them with: mpadapt run -m +experiment=fig3_3",
                         "[2/2] fig4_2: missing runs; make them with: mpadapt run -m +experiment=fig4_2"]
    assert lines[-2:] == ["  mpadapt run -m +experiment=fig3_3  # fig3_3",
                          "  mpadapt run -m +experiment=fig4_2  # fig4_2"]


def test_an_entry_this_install_cannot_draw_is_skipped_with_the_install_command(tiny, tmp_path, capsys, monkeypatch):
    """fig4_5_render without MuJoCo: listed as skipped with `pip install 'mpadapt[mujoco]'`, not drawn as a panel."""
    from mpadapt.cli.report import main
    from mpadapt.experiments import table_wipe_render

    def no_mujoco(task, configurations, **kw):
        raise table_wipe_render.RenderUnavailable("mujoco is not installed (No module named 'mujoco')",
                                                  "pip install 'mpadapt[mujoco]'")

    monkeypatch.setattr(table_wipe_render, "render_frames", no_mujoco)
    store, _ = tiny
    (outcome,) = build(store, out=tmp_path / "r", dpi=30, names=["fig4_5_render"])
    assert (outcome.status, outcome.install) == ("skipped", "pip install 'mpadapt[mujoco]'")
    assert not (tmp_path / "r" / "fig4_5_render.png").exists()
    assert ("<b>fig4_5_render</b>: skipped, this install cannot draw it: mujoco is not installed (No module named "
            "&#x27;mujoco&#x27;); <code>pip install &#x27;mpadapt[mujoco]&#x27;</code> enables it"
            in (tmp_path / "r" / "index.html").read_text())
    main(["--results-dir", str(store.root), "--out", str(tmp_path / "r2"), "--only", "fig4_5_render"])
    assert capsys.readouterr().out.splitlines()[-1] == (
        "fig4_5_render: skipped, this install cannot draw it: mujoco is not installed (No module named 'mujoco'); "
        "`pip install 'mpadapt[mujoco]'` enables it")


def test_run_missing_lists_the_incomplete_sweeps(tiny):
    """--run-missing runs a sweep when the store has fewer of its runs than jobs x repeats."""
    from mpadapt.cli.report import missing_experiments

    store, _ = tiny
    entries = registry()
    assert missing_experiments(store, entries, ["fig3_3", "table3_3", "fig2_1"]) == []
    empty = Store(store.root / "nothing-here")
    assert missing_experiments(empty, entries, ["fig3_3", "table3_3", "fig2_1"]) == [("fig3_3", 0, 6), ("fig2_1", 0, 2)]


def test_numbers_and_claims_read_the_tables(drawn):
    """Each thesis number has a source and our value from its table; the claims are measured on the tiny tables."""
    rows = comparisons(drawn)
    assert len(rows) == len(NUMBERS)
    for row in rows:
        assert row["source"] and row["ours"] == row["ours"], row  # not NaN: the table has the row
        assert row["difference"] == pytest.approx(row["ours"] - row["thesis"])
    ours = next(r for r in rows if r["quantity"].startswith("4.1.1 ours: collision"))
    assert ours["ours"] == pytest.approx(drawn["table4_1"].set_index("policy").loc["ours", "collision_free_%_mean"])
    measured = {(c["figure"], c["claim"][:20]): c["holds"] for c in claims(drawn)}
    assert {"2.1", "3.1", "3.2", "3.3", "3.4", "4.5"} <= {f for f, _ in measured}
    assert measured[("2.1", "pi+ equals pi_d at t")] is True  # pinned ends hold at any size
    assert measured[("3.1", "blending misses the ")] is True


@pytest.mark.slow
def test_run_missing_runs_the_sweep_at_thesis_scale_then_reports(tmp_path, capsys):
    """`report --run-missing --only fig3_3 table3_3` on an empty store runs the fig3_3 sweep (6 runs, the
    repository's experiment file) through mpadapt run's code, then draws both; a second call runs nothing."""
    import os

    from mpadapt.cli.report import main

    if os.environ.get("MPADAPT_CONF"):
        pytest.skip("runs the repository's conf/: unset MPADAPT_CONF")
    root = tmp_path / "results"
    main(["--results-dir", str(root), "--run-missing", "--only", "fig3_3", "table3_3"])
    out, err = capsys.readouterr()
    assert "[1/1] mpadapt run -m +experiment=fig3_3 (0 of 6 runs in the store" in err
    assert out.startswith(f"report: drew fig3_3, table3_3 in {root}/report/ (")
    assert len(Store(root).run_ids()) == 6 and (root / "report" / "fig3_3.png").is_file()
    main(["--results-dir", str(root), "--run-missing", "--only", "fig3_3", "table3_3"])
    out, err = capsys.readouterr()
    assert "mpadapt run -m" not in err and out.startswith("report: nothing changed; fig3_3, table3_3 kept in")


def test_an_entry_reads_its_extra_sweeps_when_they_exist(tiny, tmp_path):
    """``also``: table4_1 also reads fig4_1_cmaes (its CMA-ES row).  --run-missing lists that sweep after
    fig4_1's, and the extra runs are inputs of the cache: a table drawn before them is drawn again after."""
    from mpadapt.cli.report import missing_experiments
    from mpadapt.experiments.report import _selected as selected
    from mpadapt.experiments.report import entry_key

    store, _ = tiny
    entries = registry()
    assert entries["table4_1"].experiments == ("fig4_1", "fig4_1_cmaes")
    empty = Store(store.root / "nothing-here")
    assert [e for e, _, _ in missing_experiments(empty, entries, ["table4_1"])] == ["fig4_1", "fig4_1_cmaes"]
    probe = Entry("zz_probe", "table", lambda s: None, "mpadapt run -m +experiment=fig3_3")
    with_extra = Entry("zz_probe", "table", lambda s: None, "mpadapt run -m +experiment=fig3_3",
                       also=("fig2_1",))
    runs, extra = selected(store, probe), selected(store, with_extra)
    assert set(runs) < set(extra)  # the fig2_1 runs of the tiny store join
    assert entry_key(store, probe, runs) != entry_key(store, with_extra, extra)


def test_an_entry_that_went_missing_shows_no_stale_files_or_numbers(tiny, tmp_path):
    """Drawn once, then built from a store without its runs: the index links none of its old files and measures
    no claim on its old table (the files stay on disk, the page does not use them)."""
    store, _ = tiny
    out = tmp_path / "report"
    build(store, out=out, dpi=30, names=["table2_1"])
    assert "table2_1.csv" in _links(out / "index.html") and "pi+ equals pi_d" in (out / "index.html").read_text()
    empty = tmp_path / "empty"
    empty.mkdir()
    assert [o.status for o in build(Store(empty), out=out, dpi=30, names=["table2_1"])] == ["missing"]
    assert (out / "table2_1.csv").is_file()
    html = (out / "index.html").read_text()
    assert "table2_1.csv" not in _links(out / "index.html") and "pi+ equals pi_d at the beginning" not in html
