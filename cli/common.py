"""What ls and report share: the result store from ``--results-dir X`` or ``results_dir=X``."""

from __future__ import annotations

import os

from mpadapt.store import Store, StoreError

from .errors import CliError


def add_results_dir(parser):
    parser.add_argument("--results-dir", default=None,
                        help="result store (also results_dir=PATH; default: $MPADAPT_RESULTS or ./results)")


def split_results_dir(args, words):
    """(results_dir, the other words): ``results_dir=X`` among ``words`` wins over the default, as in run."""
    rest, given = [], args.results_dir
    for word in words:
        if word.startswith("results_dir="):
            given = word.split("=", 1)[1]
        else:
            rest.append(word)
    return given or os.environ.get("MPADAPT_RESULTS", "results"), rest


def pop_results_dir(argv):
    """(argv without its ``results_dir=X`` words, X or None): the run spelling, wherever it stands."""
    rest = [a for a in argv if not a.startswith("results_dir=")]
    given = [a.split("=", 1)[1] for a in argv if a.startswith("results_dir=")]
    return rest, (given[-1] if given else None)


def open_store(root):
    """Store of an existing folder, or a CliError (exit 2) naming the path."""
    store = Store(root)
    try:
        store.check_readable()
    except StoreError as exc:
        raise CliError(str(exc)) from None
    return store


def warn_damaged(store):
    """One warning line on stderr per damaged run that the store's readers skipped."""
    import sys

    for rid, err in sorted(store.damaged.items()):
        summary = f" ({err.summary})" if err.summary else ""
        print(f"mpadapt: warning: run {rid}{summary} is damaged and skipped: {err.reason}; "
              f"check the store with `mpadapt verify`", file=sys.stderr)


def check_folder_writable(folder, option):
    """Create ``folder`` if needed and check that a file can be written there; a one-line CliError (exit 2)
    naming ``option`` and the path otherwise."""
    import tempfile
    from pathlib import Path

    from .errors import CliError

    if Path(folder).exists() and not Path(folder).is_dir():
        raise CliError(f"{option} {folder}: is a file, not a folder")
    try:
        Path(folder).mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".mpadapt-probe-"):
            pass
    except OSError as exc:
        raise CliError(f"{option} {folder}: cannot write there ({exc.strerror or exc})") from None
