"""The ``mpadapt`` console script (:func:`mpadapt.cli.main.console`)."""

import gc


def test_the_console_script_is_main_then_a_frozen_exit(monkeypatch, capsys):
    """``mpadapt`` (pyproject's console script) runs ``main`` with the process's arguments and returns its exit
    code; it freezes the objects left alive, so the interpreter's last collection does not walk them."""
    import tomllib
    from pathlib import Path

    from mpadapt.cli.main import console

    scripts = tomllib.loads((Path(__file__).parents[2] / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"mpadapt": "mpadapt.cli.main:console"}
    monkeypatch.setattr("sys.argv", ["mpadapt", "ls", "--limit", "0"])
    try:
        assert console() == 2
        assert gc.get_freeze_count() > 0
    finally:
        gc.unfreeze()
    assert "--limit 0 is not allowed" in capsys.readouterr().err
