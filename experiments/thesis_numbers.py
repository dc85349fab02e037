"""The thesis's numbers and claims, each with where it comes from, and how to measure ours from the report's tables.

Everything here reads the tables that ``mpadapt report`` writes (pandas DataFrames, e.g. read back from
``report/<name>.csv``); nothing is recomputed from runs.  :func:`comparisons` puts our numbers beside the
thesis's with the difference stated; :func:`claims` measures the thesis's qualitative claims.

Sources are quoted from ``../shared/thesis.txt`` (section and figure numbers of the thesis).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["CAPTIONS", "NUMBERS", "comparisons", "claims"]

#: thesis figure -> its caption, verbatim (LaTeX left as printed)
CAPTIONS = {
    "2.1": "The demonstrated policy pi_d(w) is represented as the blue shaded area with mean and two times standard "
           "deviation. In green, the optimized policy pi*(w) avoids the obstacle, while maintaining the shape of the "
           "distribution. In red, the combination of both policies pi+(w) avoids the obstacle, but also exactly "
           "matches pi_d(w) in the beginning and end. The corresponding activation function, shown in the second "
           "plot, is parametrized with a difference of sigmoid functions and learned accordingly as the sub-policy "
           "lambda(a).",
    "3.1": "Linear combination of two primitives, which move up and right respectively, to achieve new behavior.",
    "3.2": "Comparison between REPS (gamma=0 case) and our algorithm. Each image contains 50 red ellipses which "
           "denote gaussian distributions after optimization. N_i denotes the number of samples per iteration. I is "
           "the number of iterations. The black ellipse denotes the target distribution.",
    "3.3": "a) - f): Solutions of the sub-policy pi(w) in parameter space for six gamma variations. All red ellipses "
           "contain 90% of the probability mass. The black ellipses denote the target distribution pi_d(w). The red "
           "ellipses are the found solutions pi*(w) after 20 iterations. All experiments are initialized with a "
           "much larger variance than the solutions. g): KL-Divergence D(pi(w)||pi_d(w)) during the iterative "
           "optimization for different gamma.",
    "3.4": "Comparison of the effects of gamma on the optimal sub-policies pi*(w). The blue distribution is the "
           "target policy pi_d(w). Sub-Policy lambda(a) is independent of the reward function and neglected here. "
           "The gray rectangle is a restricted area with undesirable parameters.",
    "4.1": "Obstacle Avoidance in the Hole-Reaching task. The robot must reach the bottom of the hole without "
           "touching the obstacle or ground. b) and c): Mean trajectories of pi+(w).",
    "4.2": "Broken joint scenario in the Hole-Reaching task.",
    "4.3": "The five joint dimensions in the broken joint case of the Hole-Reaching task. The working joints are "
           "forced to change in order to compensate for the broken 5th joint. The corresponding solutions in task "
           "space are given in Figure 4.2.",
    "4.4": "KL-Divergence D(pi*(w)||pi_d(w)) during optimization in the broken joint case of the Hole-Reaching "
           "task. The KL-Divergence of the bounded policy case gamma=50 is lower than the one of the unbounded "
           "policy.",
    "4.5": "Obstacle Avoidance in the Table-Cleaning task.",
}

_S411 = ("4.1.1: 'Sampling 500 trajectories from the original distribution resulted in only 0.008% collision free "
         "ones. In the gamma=0 case 0.45% were collision free, whereas our approach succeeded in average 68% of the "
         "time'")
_READ = " (printed as {printed}; with 500 samples a rate moves in 0.2 % steps, so we read it as a fraction)"

#: (quantity, thesis value, unit, source, table, row selector {column: value}, our column)
NUMBERS = (
    ("4.1.1 pi_d replayed: collision-free rate", 0.8, "%", _S411 + _READ.format(printed="0.008 %"),
     "table4_1", {"policy": "pi_d"}, "collision_free_%_mean"),
    ("4.1.1 gamma = 0: collision-free rate of pi+", 45.0, "%", _S411 + _READ.format(printed="0.45 %"),
     "table4_1", {"policy": "gamma = 0"}, "collision_free_%_mean"),
    ("4.1.1 ours: collision-free rate of pi+", 68.0, "%", _S411, "table4_1", {"policy": "ours"},
     "collision_free_%_mean"),
    ("4.1.1 ours: success rate of pi+ (collision free and in the hole)", 68.0, "%", _S411 + " ('succeeded')",
     "table4_1", {"policy": "ours"}, "success_%_mean"),
    ("4.1.1 repeats per setting", 5, "runs", "4.1.1: 'We repeated the experiment five times with each 40 "
     "iterations and 250 samples per iteration'", "table4_1", {"policy": "ours"}, "runs"),
    ("3.2 runs per panel", 50, "runs", "Figure 3.2: 'Each image contains 50 red ellipses'", "table3_2",
     {"method": "ours"}, "runs"),
    ("4.1.1 ours' gamma (the reward scales differ; ours is picked by the rule in fig4_1_gamma.yaml)", 1e-7, "",
     "4.1.1: 'We compare the gamma=0 case with the best working gamma>=0 case (gamma=10^-7)'", "table4_1",
     {"policy": "ours"}, "gamma"),
    ("4.1.2 ours' gamma (the reward scales differ; ours is picked by the rule in fig4_2.yaml)", 50, "",
     "Figure 4.4: 'The KL-Divergence of the bounded policy case gamma=50 is lower'", "table4_2",
     {"ours": True}, "gamma"),
)


def _select(df, where):
    sel = df
    for col, value in where.items():
        if col not in sel.columns:
            return sel.iloc[0:0]
        sel = sel[sel[col].astype(str) == str(value)]
    return sel


def comparisons(tables):
    """Our numbers beside the thesis's.

    Parameters
    ----------
    tables : dict of str -> pandas.DataFrame
        The report's tables by name (missing ones are reported as missing).

    Returns
    -------
    list of dict
        quantity, thesis, ours (NaN if the table is missing), difference (ours - thesis), unit, source, table.
    """
    rows = []
    for quantity, thesis, unit, source, name, where, col in NUMBERS:
        ours = float("nan")
        df = tables.get(name)
        if df is not None and col in df.columns:
            sel = _select(df, where)
            if len(sel):
                ours = float(sel[col].iloc[0])
        rows.append({"quantity": quantity, "thesis": thesis, "ours": ours, "difference": ours - thesis,
                     "unit": unit, "source": source, "table": name})
    return rows


def _claim(figure, claim, table, measured, holds):
    return {"figure": figure, "claim": claim, "table": table, "measured": measured,
            "holds": None if holds is None else bool(holds)}


def _falls(values):
    v = np.asarray(values, float)
    return int(np.sum(np.diff(v) < 0)), len(v) - 1


def claims(tables):
    """The thesis's qualitative claims, measured on the report's tables.

    Returns
    -------
    list of dict
        figure, claim, table, measured (a sentence with the numbers), holds (True/False, None if not measurable).
    """
    out = []
    for fig, name, column, claim, what in (
            ("3.3", "table3_3", "kl_target", "the higher gamma, the lower the final KL(pi || pi_d)", "KL"),
            ("3.4", "table3_4", "kl_w_mean", "the higher gamma, the closer pi* stays to pi_d (final KL falls)",
             "mean KL (weights)")):
        t = tables.get(name)
        if t is not None:
            t = t.sort_values("gamma")
            k, n = _falls(t[column])
            out.append(_claim(fig, claim, name, f"{what} falls at {k} of {n} steps up in gamma: "
                              + ", ".join(f"gamma={g:g}: {v:.3g}" for g, v in zip(t["gamma"], t[column], strict=True)),
                              k == n))
    t = tables.get("table3_2")
    if t is not None and "nearer_than_reps" in t.columns:
        ours = t[t["method"] == "ours"]
        parts = [f"N_i={int(r.n_samples)}, I={int(r.n_iterations)}: {100 * r.nearer_than_reps:.0f} % of "
                 f"{int(r.runs)} seeds" for r in ours.itertuples()]
        share = ours["nearer_than_reps"].to_numpy(float)
        out.append(_claim("3.2", "ours ends nearer the target than REPS in most runs (same seed)", "table3_2",
                          "; ".join(parts), bool(len(share)) and bool(np.all(share > 0.5))))
        w1 = {m: t[t["method"] == m]["within_1sigma"].mean() for m in ("ours", "REPS")}
        w2 = {m: t[t["method"] == m]["within_2sigma"].mean() for m in ("ours", "REPS")}
        out.append(_claim("3.2", "ours stays near the target; REPS picks an option at random", "table3_2",
                          f"final mean within 2 sigma of the target: ours {100 * w2['ours']:.0f} %, REPS "
                          f"{100 * w2['REPS']:.0f} %; within 1 sigma (the removed optimum): ours "
                          f"{100 * w1['ours']:.0f} %, REPS {100 * w1['REPS']:.0f} % (means over the panels)",
                          w2["ours"] > w2["REPS"]))
    t = tables.get("table3_1")
    if t is not None:
        comb = t[t["method"] == "combine"]["corner_distance_min"]
        blend = t[t["method"] == "blend"]["corner_distance_min"]
        if len(comb) and len(blend):
            out.append(_claim("3.1", "blending misses the upper right corner that the combination reaches",
                              "table3_1", f"closest approach to the corner: combination {comb.min():.3f}, "
                              f"best blend {blend.min():.3f} (units of the reach)", blend.min() > comb.min() + 0.05))
    t = tables.get("table2_1")
    if t is not None:
        p = t[t["policy"] == "pi+"]
        s = t[t["policy"] == "pi*"]
        if len(p):
            start, end = float(p["start_deviation_max_m"].iloc[0]), float(p["end_deviation_max_m"].iloc[0])
            extra = (f"; pi* (free) deviates {float(s['start_deviation_max_m'].iloc[0]):.3g} m / "
                     f"{float(s['end_deviation_max_m'].iloc[0]):.3g} m") if len(s) else ""
            out.append(_claim("2.1", "pi+ equals pi_d at the beginning and the end", "table2_1",
                              f"largest |mean(pi+) - mean(pi_d)| over the repeats: {start:.2g} m at the start, "
                              f"{end:.2g} m at the end{extra}", max(start, end) < 1e-6))
    t = tables.get("table4_2")
    if t is not None and "ours" in t.columns:
        ours = t[t["ours"].astype(str) == "True"]
        reps = t[(t["algorithm"] == "reps") & np.isclose(t["gamma"].astype(float), 0.0)]
        if len(ours) and len(reps):
            o, r = ours.iloc[0], reps.iloc[0]
            out.append(_claim("4.4", "the KL of the bounded policy (ours) is lower than REPS's (gamma = 0)",
                              "table4_2", f"final KL(pi* || pi_d): ours (gamma = {o['gamma']:g}) {o['kl_mean']:.3g}, "
                              f"REPS {r['kl_mean']:.3g}", o["kl_mean"] < r["kl_mean"]))
            out.append(_claim("4.3", "ours still maintains the start position; REPS does not", "table4_2",
                              f"start deviation of the executed mean: ours {o['start_deviation_mean']:.3g} rad, "
                              f"REPS {r['start_deviation_mean']:.3g} rad; goal distance ours "
                              f"{o['goal_distance_mean']:.3g} m, REPS {r['goal_distance_mean']:.3g} m",
                              o["start_deviation_mean"] < r["start_deviation_mean"]))
    t = tables.get("table4_1")
    if t is not None:
        rates = {r.policy: r for r in t.itertuples()}
        if {"ours", "gamma = 0"} <= set(rates):
            o = rates["ours"]
            b = rates["gamma = 0"]
            ko, kb = getattr(o, "kl_w_mean", math.nan), getattr(b, "kl_w_mean", math.nan)
            out.append(_claim("4.1", "ours stays closer to pi_d than gamma = 0 (KL-bounded)", "table4_1",
                              f"final KL(pi* || pi_d): ours {ko:.3g}, gamma = 0 {kb:.3g}", ko < kb))
    out.extend(_hole_reach_localisation_claims(tables))
    out.extend(_table_wipe_claims(tables.get("table4_5")))
    return out


def thresholds(experiment):
    """dict: the claim thresholds of an experiment file (its ``report.claims`` block; empty if none)."""
    from .sweeps import load_sweep

    try:
        return dict(load_sweep(experiment).report.get("claims") or {})
    except FileNotFoundError:
        return {}


def _localised(row, limits):
    """(sentence, holds) of pi+'s localisation in a table row against ``activation_outside_max``,
    ``activation_inside_min`` (% ) of ``limits``; holds is None when a measure or a limit is missing."""
    inside, outside = float(row.get("activation_inside_mean", math.nan)), float(row.get("activation_outside_mean",
                                                                                              math.nan))
    lo_in, hi_out = limits.get("activation_inside_min"), limits.get("activation_outside_max")
    text = (f"activations on for {outside:.3g} % of the basis functions outside the region that needs adapting "
            f"(limit {hi_out} %), {inside:.3g} % of pi+'s activation inside it (limit >= {lo_in} %)")
    if hi_out is None or lo_in is None or not math.isfinite(outside):
        return text, None
    # nothing switched on (inside is NaN) is not "activated where necessary": it fails
    return text, bool(math.isfinite(inside) and outside <= float(hi_out) and inside >= float(lo_in))


def _matched(row, limits, what="pi+'s mean"):
    """(sentence, holds) of ``match_mean`` (%) against ``match_min`` of ``limits``."""
    match, lo = float(row.get("match_mean", math.nan)), limits.get("match_min")
    text = (f"{what} within the match tolerance of pi_d's (5 mm at the sponge, 0.01 rad per joint of the planar "
            f"arm) on {match:.3g} % of the steps outside that region (limit >= {lo} %)")
    return text, None if lo is None or not math.isfinite(match) else match >= float(lo)


def _localisation_claims(figure, table_name, row, limits, what):
    """The two localisation claims (switches only where needed; matches pi_d elsewhere) of one table row."""
    loc_text, loc_holds = _localised(row, limits)
    match_text, match_holds = _matched(row, limits)
    return [_claim(figure, f"{what}: pi* is switched on only where the context needs it", table_name, loc_text,
                   loc_holds),
            _claim(figure, f"{what}: pi+ matches pi_d where no adapting is needed", table_name, match_text,
                   match_holds)]


def _table_wipe_claims(t):
    """Figure 4.5's claims measured on table4_5 against the thresholds of ``conf/experiment/fig4_5.yaml``
    (``report.claims``): a) pi+ avoids the item locally (collision free, contact, pi_d collides) and matches pi_d
    elsewhere (``match``), with a KL below plain REPS'; b) pi* is switched on only in the region that needs it
    (``activation_outside``, ``activation_inside``)."""
    if t is None or "ours" not in t.columns:
        return []
    ours = t[t["ours"].astype(str) == "True"]
    demo = t[t["policy"].astype(str).str.startswith("pi_d")]
    if not len(ours) or not len(demo):
        return []
    o, d = ours.iloc[0], demo.iloc[0]
    lim = thresholds("fig4_5")
    cf, ct, dm = (float(lim.get(k, v)) for k, v in (("collision_free_min", 90), ("contact_min", 90),
                                                    ("demo_collision_free_max", 10)))
    out = [
        _claim("4.5", f"a) pi+ locally avoids the item (>= {cf:g} % of pi+'s samples collision free, <= {dm:g} % of "
                      f"pi_d's) and keeps contact (>= {ct:g} %)", "table4_5",
               f"collision free: pi+ {o['collision_free_mean']:.3g} % (+- {o['collision_free_std']:.2g} over "
               f"{int(o['runs'])} repeats), pi_d {d['collision_free_mean']:.3g} %; contact: pi+ "
               f"{o['contact_mean']:.3g} %", bool(o["collision_free_mean"] >= cf and d["collision_free_mean"] <= dm
                                                 and o["contact_mean"] >= ct)),
    ]
    match_text, match_holds = _matched(o, lim)
    out.append(_claim("4.5", "a) pi+ exactly matches pi_d when possible (outside the region that needs adapting)",
                      "table4_5", match_text, match_holds))
    reps = t[(t["policy"].astype(str).str.startswith("reps")) & np.isclose(t["gamma"].astype(float), 0.0)]
    if len(reps):
        r = reps.iloc[0]
        out.append(_claim("4.5", "a) ours stays closer to pi_d than plain REPS (KL of the executed policy to pi_d: "
                                 "pi+ for ours, pi* for REPS; weights)", "table4_5",
                          f"KL: ours {o['kl_w_mean']:.4g}, plain REPS (gamma = 0) {r['kl_w_mean']:.4g}",
                          bool(o["kl_w_mean"] < r["kl_w_mean"])))
    loc_text, loc_holds = _localised(o, lim)
    out.append(_claim("4.5", "b) pi* is only activated in regions where obstacle avoidance is necessary", "table4_5",
                      loc_text, loc_holds))
    return out


def _hole_reach_localisation_claims(tables):
    """The same localisation claims for the obstacle study (table4_1, ours) and the broken joint (table4_2, ours),
    against the thresholds of their experiment files."""
    out = []
    t = tables.get("table4_1")
    if t is not None and "activation_outside_%_mean" in t.columns:
        ours = t[t["policy"] == "ours"]
        if len(ours):
            row = {k.replace("_%", ""): v for k, v in ours.iloc[0].items()}
            out.extend(_localisation_claims("4.1", "table4_1", row, thresholds("fig4_1"), "obstacle"))
    t = tables.get("table4_2")
    if t is not None and "ours" in t.columns and "activation_outside_mean" in t.columns:
        ours = t[t["ours"].astype(str) == "True"]
        if len(ours):
            out.extend(_localisation_claims("4.2", "table4_2", ours.iloc[0], thresholds("fig4_2"), "broken joint"))
    return out
