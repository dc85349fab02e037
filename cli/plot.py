"""``mpadapt plot``: curves of any runs against iteration, selected by the filters of ``mpadapt ls``.

``mpadapt plot task=hole_reach gamma=0,0.01 --group gamma`` draws reward, KL(pi || pi_d), kl_traj and the
success and collision rates against iteration, one line per gamma (the mean over its runs) with a band of one
standard deviation, into ``<results>/report/plot_<name>.png`` and ``.pdf`` (listed on the report's
index.html).  The drawing is :func:`mpadapt.experiments.run_plots.draw_curves`.
"""

from __future__ import annotations

import argparse
import re

from .common import add_results_dir, check_folder_writable, open_store, split_results_dir, warn_damaged
from .errors import CliError


def _slug(filters, keys):
    """A file name from the filters and the group keys: ``task=hole_reach_gamma=0,0.01_by_gamma``."""
    text = "_".join(filters) or "all"
    if keys:
        text += "_by_" + ",".join(keys)
    return re.sub(r"[^A-Za-z0-9_.,=+-]", "-", text)[:120]


def _keys(text):
    return [k.strip() for k in text.split(",") if k.strip()] if text is not None else None


def main(argv):
    import matplotlib

    matplotlib.use("Agg")
    from mpadapt.experiments.run_plots import DEFAULT_Y, PlotError, draw_curves
    from mpadapt.filters import FilterError, select_runs
    from mpadapt.store import StoreError, write_atomic

    parser = argparse.ArgumentParser(
        prog="mpadapt plot", description="Draw runs against iteration: the mean over the runs of each group and "
                                         "a band of +- one standard deviation, as PNG and PDF.",
        epilog="Examples: mpadapt plot task=hole_reach gamma=0,0.01 --group gamma; "
               "mpadapt plot experiment=fig3_3 --y kl_target,reward_mean. The figures go to "
               "<results>/report/plot_<name>.png and .pdf (or --out DIR), and `mpadapt report` lists them on "
               "index.html.")
    parser.add_argument("filters", nargs="*", help="key=value filters as in mpadapt ls (e.g. task=hole_reach "
                                                   "gamma=0,0.01); results_dir=PATH selects the store")
    add_results_dir(parser)
    parser.add_argument("--group", default=None, metavar="KEY[,KEY]",
                        help="one line per value of these keys (default: the keys whose values differ between "
                             "the selected runs, other than seed and repeat)")
    parser.add_argument("--y", default=None, metavar="COL[,COL]",
                        help=f"metrics columns to draw, one panel each (default: {','.join(DEFAULT_Y)}, those "
                             "with values)")
    parser.add_argument("--out", default=None, metavar="DIR", help="write here (default: <results>/report)")
    parser.add_argument("--name", default=None, help="file name without extension (default: from the filters)")
    args = parser.parse_intermixed_args(argv)
    root, filters = split_results_dir(args, args.filters)
    store = open_store(root)
    if args.out is not None:
        check_folder_writable(args.out, "--out")
    try:
        runs = select_runs(store, filters)
    except FilterError as exc:
        raise CliError(str(exc)) from None
    except StoreError as exc:
        raise CliError(str(exc)) from None
    finally:
        warn_damaged(store)
    if runs.empty:
        hint = runs.attrs.get("hint")
        raise CliError(f"no runs in {root}" + (" match " + " ".join(filters) if filters else "")
                       + (f": {hint}" if hint else "") + "; nothing to plot")
    group, y = _keys(args.group), _keys(args.y)
    try:
        fig = draw_curves(store, runs, group=group, y=y, title=" ".join(filters) or "all runs")
    except PlotError as exc:
        raise CliError(str(exc)) from None
    name = "plot_" + (args.name or _slug(filters, group or []))
    paths = []
    import io

    for ext in ("png", "pdf"):
        buf = io.BytesIO()
        fig.savefig(buf, format=ext, dpi=100)
        try:
            paths.append(store.write_report_file(f"{name}.{ext}", buf.getvalue()) if args.out is None
                         else write_atomic(f"{args.out}/{name}.{ext}", buf.getvalue()))
        except StoreError as exc:
            raise CliError(str(exc), code=1) from None
    table = fig.mpadapt_curves
    groups = list(dict.fromkeys(table["group"]))
    print(f"plot: {len(runs)} runs in {len(groups)} group{'s' if len(groups) != 1 else ''} "
          f"({'; '.join(groups)}), {', '.join(dict.fromkeys(table['column']))} -> {paths[0]}, {paths[1]}")
