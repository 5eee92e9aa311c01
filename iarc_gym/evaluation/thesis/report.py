"""The report of the chapter 6 experiments: ``results.md`` and the plots
(:func:`write_report` of :func:`~.experiments.run_experiments`' results).

Each section of ``results.md`` is written by one function of the facts every section
shares (:class:`_Facts`: the paired comparisons, obstacle contacts and solved scenarios).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...envs.intercept import LAYOUTS
from ...sim.intercept import Outcome
from .experiments import (
    ALL_LAWS,
    DEV_SEED,
    MC_LAWS,
    NEW_LAW,
    PAIRS,
    THESIS_GRID_TIMES,
    THESIS_LAWS,
    ThesisConfig,
    censored_times,
    compare,
)

__all__ = ["write_report", "solved"]


def _fmt(x, nd=1):
    return "-" if x is None or not np.isfinite(x) else f"{x:.{nd}f}"


def _name(o) -> str:
    return Outcome(int(o)).name.lower()


def _ratio_cells(sw: dict, c, v, laws) -> list[str]:
    """The ratio cells of ``laws`` against ``pf`` in the sweep's cell (c, v)."""
    ref = sw["grid"][(c, v, "pf")]
    return [
        _ratio_cell(
            sw["grid"][(c, v, x)]["outcome"],
            sw["grid"][(c, v, x)]["time"],
            ref["outcome"],
            ref["time"],
        )
        for x in laws
    ]


def _ratio_cell(o, t, o_ref, t_ref) -> str:
    """A grid time over pf's, or the outcome where one of them did not rendezvous."""
    if o != Outcome.RENDEZVOUS:
        return _name(o)
    if o_ref != Outcome.RENDEZVOUS:
        return f"{t:.1f} s (pf: {_name(o_ref)})"
    return f"{t / t_ref:.3f}"


def solved(res: dict) -> dict:
    """{law: the named failure scenarios it ends in a rendezvous}."""
    out = {law: [] for law in ALL_LAWS}
    for name, f in res["failures"].items():
        for law, o in zip(f["laws"], f["outcome"], strict=True):
            if o == Outcome.RENDEZVOUS:
                out[law].append(name)
    return out


@dataclass(frozen=True)
class _Facts:
    """What the report's sections share: the results ``res`` and what is derived from
    them once (the Monte Carlo's pairs ``cmp`` and obstacle contacts ``hits``, their
    second-speed twins ``cmp2`` / ``hits2`` (empty without that run), the solved scenarios
    ``ok``, the grid's law index ``gi`` and pf's time ``t_pf``, s)."""

    res: dict
    cfg: ThesisConfig
    gp: object
    lim: float
    g: dict
    mc: dict
    free: dict
    fails: dict
    runs: dict
    n: int
    cmp: dict
    hits: dict
    cmp2: dict
    hits2: dict
    ok: dict
    laws: list
    gi: dict
    t_pf: float
    new: dict
    sw: dict | None


def _facts(res: dict) -> _Facts:
    """The :class:`_Facts` of the results ``res``."""
    cfg: ThesisConfig = res["config"]
    gp, lim = cfg.guidance, cfg.time_limit
    g, mc, free, fails = res["grid"], res["mc"], res["free"], res["failures"]
    runs = mc["laws"]
    n = len(mc["seeds"])
    cmp = {
        (a, b): compare(
            runs[a]["outcome"], runs[a]["time"], runs[b]["outcome"], runs[b]["time"], limit=lim
        )
        for a, b, _ in PAIRS
    }
    hits = {law: int((runs[law]["outcome"] == Outcome.OBSTACLE).sum()) for law in MC_LAWS}
    cmp2 = {}
    hits2 = {}
    if "mc2" in res:
        r2 = res["mc2"]["laws"]
        cmp2 = {
            (a, b): compare(
                r2[a]["outcome"], r2[a]["time"], r2[b]["outcome"], r2[b]["time"], limit=lim
            )
            for a, b, _ in PAIRS
        }
        hits2 = {law: int((r2[law]["outcome"] == Outcome.OBSTACLE).sum()) for law in MC_LAWS}
    ok = solved(res)
    laws = list(g["laws"])
    gi = {law: i for i, law in enumerate(laws)}
    t_pf = g["time"][gi["pf"]]
    new = cmp[("pf", NEW_LAW)]
    sw = res.get("sweep")
    return _Facts(
        res,
        cfg,
        gp,
        lim,
        g,
        mc,
        free,
        fails,
        runs,
        n,
        cmp,
        hits,
        cmp2,
        hits2,
        ok,
        laws,
        gi,
        t_pf,
        new,
        sw,
    )


def write_report(res: dict, out_dir) -> list:
    """Write ``results.md`` and the plots into ``out_dir``; returns the paths written.
    Adds to ``res`` the Monte Carlo's censored times (``res["mc"]["censored"]``), the
    obstacle-free time-to-bound ratios (``ratios``) and the pairs (``compare``)."""
    from pathlib import Path

    from ...render import plots

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    f = _facts(res)
    cfg, lim, mc, free, runs, cmp = f.cfg, f.lim, f.mc, f.free, f.runs, f.cmp
    lines = _intro_lines(f) + _finding_lines(f) + _more_finding_lines(f) + _settings_lines(f)
    lines += _grid_lines(f) + _slow_grid_lines(f) + _mc_lines(f)
    if f.sw:
        lines += _sweep_lines(cfg, f.sw)
    lines += _bound_lines(cfg, free)
    lines += _failure_lines(res, f.ok)
    lines += _closing_lines(f)
    paths = [out_dir / "results.md"]
    paths[0].write_text("\n".join(lines))
    mc["censored"] = {law: censored_times(r["outcome"], r["time"], lim) for law, r in runs.items()}
    paths += plots.thesis_figures(res, out_dir)
    done = free["outcome"] == Outcome.RENDEZVOUS
    res["ratios"] = {
        law: free["time"][done & (free["laws"] == law)]
        / free["bound"][done & (free["laws"] == law)]
        for law in ALL_LAWS
    }
    res["compare"] = cmp
    return paths


def _intro_lines(f: _Facts) -> list:
    """The title and what the run was."""
    cfg, lim = f.cfg, f.lim
    lines = ["# Thesis chapter 6 reproduced with the scripted guidance baselines", ""]
    lines += [
        "Generated by `scripts/reproduce_thesis.py` (`iarc-gym reproduce-thesis`). The UAV is",
        "the kinematic model (6 m/s, 4.06 m/s^2 horizontal, 0.4 s lag, 0.3 m radius); the",
        f"env is `iarc_gym/Intercept-v0`; the step is {cfg.dt} s; runs are truncated at "
        f"{lim:.0f} s. The laws are described in `docs/guidance.md`.",
        "",
        "## What the reproduction shows",
        "",
    ]
    return lines


def _finding_lines(f: _Facts) -> list:
    """The findings on the grid, the Monte Carlo gain and correlation scaling."""
    cfg, lim, g, n, cmp = f.cfg, f.lim, f.g, f.n, f.cmp
    hits, cmp2, hits2, gi, t_pf = f.hits, f.cmp2, f.hits2, f.gi, f.t_pf
    sw = f.sw
    return [
        f"- **The grid ratios hang on one chosen target speed.** At {cfg.target_speed} m/s "
        "the grid's ratios to pf are "
        + " / ".join(
            _ratio_cell(g["outcome"][gi[x]], g["time"][gi[x]], g["outcome"][gi["pf"]], t_pf)
            for x in THESIS_LAWS[1:]
        )
        + " (pf_scaled / pfpn_unscaled / pfpn; the thesis: 0.966 / 0.846 / 0.839). The thesis "
        "gives no target speed, and the ratios move with it" + _sweep_summary(cfg, sw) + ".",
        f"- **The Monte Carlo gain the thesis reports is not like for like.** Over the "
        f"{cmp[('pf', 'pfpn')]['n_both']} pairs where both rendezvous, pfpn (scaled) is "
        f"{cmp[('pf', 'pfpn')]['gain_both']:.1f}% faster than pf (unscaled); like for like it "
        f"is {cmp[('pf_scaled', 'pfpn')]['gain_both']:.1f}% (pf_scaled against pfpn) and "
        f"{cmp[('pf', 'pfpn_unscaled')]['gain_both']:.1f}% (pf against pfpn_unscaled). Those "
        f"figures drop pfpn's {hits['pfpn']} obstacle contacts; counted as runs that took the "
        f"full {lim:.0f} s, pfpn's gain over pf is {cmp[('pf', 'pfpn')]['gain']:.1f}%"
        + (
            f". With a {cfg.second_speed:g} m/s target the thesis-style gain is "
            f"{cmp2[('pf', 'pfpn')]['gain_both']:.1f}%, but pfpn hits obstacles in "
            f"{hits2['pfpn']} of {n} runs ({cmp2[('pf', 'pfpn')]['gain']:.1f}% with failures "
            "counted)"
            if cmp2
            else ""
        )
        + ".",
        f"- **Correlation scaling (3.31, 3.32) causes obstacle contacts**: pf_scaled "
        f"{hits['pf_scaled']} and pfpn {hits['pfpn']} of {n} runs, against pf {hits['pf']} and "
        f"pfpn_unscaled {hits['pfpn_unscaled']}. The thesis reports none. A scaled law stops "
        "repelling an obstacle beside its path until it already closes on it, and the "
        "lagging vehicle then cannot turn away in time.",
    ]


def _more_finding_lines(f: _Facts) -> list:
    """The findings on the speed cap, absolute times and the new law."""
    res, cfg, gp, fails, runs = f.res, f.cfg, f.gp, f.fails, f.runs
    n, hits, cmp2, hits2, ok = f.n, f.hits, f.cmp2, f.hits2, f.ok
    new, sw = f.new, f.sw
    return [
        "- **PF-PN's gain comes through the speed cap.** With k_vel = 1 and no cap, the "
        "parallel navigation of 3.30 is the very vector of 3.28 (docs/guidance.md, "
        f"pinned by a test); the laws differ because the attraction is shortened to "
        f"{gp.speed_max} m/s before it is split along and across the line of sight.",
        f"- **The thesis' absolute times depend on speeds and gains it never states.** With "
        f"every speed and gain scaled by {cfg.slow_scale} (the vehicle unchanged) the grid "
        "takes "
        + " / ".join(_fmt(t) for t in res["slow"]["time"][:4])
        + " s (pf / pf_scaled / pfpn_unscaled / pfpn; the thesis: 191.7 / 185.2 / 162.25 / "
        "160.75 s): its order of magnitude.",
        f"- **A law beyond the thesis, `{NEW_LAW}`** (PF-PN's attraction through a "
        "velocity-obstacle turn and a braking barrier instead of the repulsive field), is "
        f"{new['gain']:.1f}% faster than pf over all {n} pairs with every failure counted "
        f"(ratio of mean times {new['mean_ratio']:.1f}%), with {hits[NEW_LAW]} obstacle "
        f"contacts and {int((runs[NEW_LAW]['outcome'] != Outcome.RENDEZVOUS).sum())} failed "
        f"runs, and meets the target in {len(ok[NEW_LAW])} of the {len(fails)} named "
        f"weaknesses (pfpn: {len(ok['pfpn'])})"
        + (
            f"; with a {cfg.second_speed:g} m/s target it is "
            f"{cmp2[('pf', NEW_LAW)]['gain']:.1f}% faster, with {hits2[NEW_LAW]} contacts"
            if cmp2
            else ""
        )
        + _sweep_new_law(cfg, sw)
        + ".",
    ]


def _settings_lines(f: _Facts) -> list:
    """The target speed and gains chosen, and the seeds of development."""
    cfg, gp, n = f.cfg, f.gp, f.n
    return [
        "",
        "## Chosen target speed and gains (the thesis gives none)",
        "",
        f"- target speed {cfg.target_speed} m/s; Monte Carlo target motion: {cfg.mc_motion}",
        f"- k_att {gp.k_att} 1/s, k_vel {gp.k_vel}, k_rep {gp.k_rep} m^3/s, "
        f"rho {gp.rho} m (from the obstacle's surface, grown by the UAV radius), "
        f"d_min {gp.d_min} m",
        f"- top commanded speed {gp.speed_max} m/s, t_alt {gp.t_alt} m, t_rho {gp.t_rho} m, "
        f"true-PN gain N = {gp.nav_gain}",
        f"- `{NEW_LAW}`: `SafetyParams()` (margin {gp.safety.margin} m, stopping distance "
        f"with the {gp.safety.lag} s lag and {gp.safety.brake_accel} m/s^2, barrier margin "
        f"{gp.safety.barrier_margin} m at {gp.safety.barrier_accel} m/s^2 and "
        f"{gp.safety.gap_gain} 1/s). Its design and settings were chosen on development "
        f"worlds only, this Monte Carlo with `--seed {DEV_SEED}` (world seeds "
        f"{DEV_SEED + 1000:,} to {DEV_SEED + 1000 + n - 1:,}), never on the worlds reported "
        f"here (`--seed {cfg.seed}`: world seeds {cfg.seed + 1000:,} to "
        f"{cfg.seed + 1000 + n - 1:,}); the grid and the named scenarios have no seed and "
        "were flown during development too. What was tried is in docs/guidance.md.",
    ]


def _grid_lines(f: _Facts) -> list:
    """The grid scenario's table."""
    g, laws, t_pf = f.g, f.laws, f.t_pf
    lines = [
        "",
        "## Grid scenario (49 obstacles, 7 x 7, 5 m spacing)",
        "",
        "| law | thesis time (s) | thesis ratio to pf | our outcome | our time (s) "
        "| our ratio to pf | path (m) | min clearance (m) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for i, law in enumerate(laws):
        th = THESIS_GRID_TIMES.get(law, np.nan)
        okg = g["outcome"][i] == Outcome.RENDEZVOUS
        lines.append(
            f"| {law} | {_fmt(th, 2)} | {_fmt(th / THESIS_GRID_TIMES['pf'], 3)} | "
            f"{_name(g['outcome'][i])} | {_fmt(g['time'][i])} | "
            f"{_fmt(g['time'][i] / t_pf, 3) if okg else '-'} | {_fmt(g['path_length'][i])} | "
            f"{_fmt(g['min_clearance'][i], 2)} |"
        )
    return lines


def _slow_grid_lines(f: _Facts) -> list:
    """The grid at the thesis' scale."""
    res, cfg, t_pf = f.res, f.cfg, f.t_pf
    lines: list = []
    s = res["slow"]
    sp = s["params"]
    lines += [
        "",
        f"### The grid at the thesis' scale: every speed and gain x {cfg.slow_scale}",
        "",
        f"Target {cfg.target_speed * cfg.slow_scale:.3f} m/s, top commanded speed "
        f"{sp.speed_max:.3f} m/s, k_att {sp.k_att:.3f} 1/s, k_rep {sp.k_rep:.3f} m^3/s; the "
        f"vehicle as above; truncated at {cfg.slow_time_limit:.0f} s. The factor is about "
        f"our pf time over the thesis' ({t_pf:.1f} s / 191.7 s = {t_pf / 191.7:.3f}).",
        "",
        "| law | thesis time (s) | our outcome | our time (s) | our ratio to pf |",
        "| --- | --- | --- | --- | --- |",
    ]
    for i, law in enumerate(s["laws"]):
        lines.append(
            f"| {law} | {_fmt(THESIS_GRID_TIMES.get(law, np.nan), 2)} | {_name(s['outcome'][i])} "
            f"| {_fmt(s['time'][i])} | {_fmt(s['time'][i] / s['time'][0], 3)} |"
        )
    return lines


def _mc_lines(f: _Facts) -> list:
    """The Monte Carlo: per law, its pairs, by density, and at the second speed."""
    res, cfg, lim, mc, runs = f.res, f.cfg, f.lim, f.mc, f.runs
    n, cmp, cmp2, new = f.n, f.cmp, f.cmp2, f.new
    lines: list = []
    lines += [
        "",
        f"## Monte Carlo ({n * len(MC_LAWS)} runs: {len(cfg.densities)} densities x "
        f"{cfg.n_offsets} starts x {len(MC_LAWS)} laws)",
        "",
        "Thesis: the combined law is 15-25% faster than PF alone, about 20% at every "
        "density; the mean time rises with density. Every law flies the same "
        f"{n} worlds (one seed per density and start). Times are times to rendezvous; a "
        f"run that ends otherwise counts as {lim:.0f} s (censored: it never got there).",
    ]
    lines += _mc_tables(runs, cmp, n, lim)
    lines += [
        "",
        "By density: mean time with failures counted (s) and obstacle contacts, per law.",
        "",
        "| density (1/m^2) | obstacles | " + " | ".join(MC_LAWS) + " |",
        "| --- | --- |" + " --- |" * len(MC_LAWS),
    ]
    x0, y0, x1, y1 = LAYOUTS["random"].random_region
    for d in cfg.densities:
        m = mc["density"] == d
        cells = []
        for law in MC_LAWS:
            o, t = runs[law]["outcome"][m], runs[law]["time"][m]
            cells.append(
                f"{censored_times(o, t, lim).mean():.1f} / {int((o == Outcome.OBSTACLE).sum())}"
            )
        lines.append(
            f"| {d:.4f} | {int(round(d * (x1 - x0) * (y1 - y0)))} | " + " | ".join(cells) + " |"
        )
    if new["gain"] < 15.0:
        lines += [
            "",
            f"**Target missed**: `{NEW_LAW}` is {new['gain']:.1f}% faster than pf with failures "
            f"counted, {15.0 - new['gain']:.1f} points short of 15%.",
        ]
    if cmp2:
        lines += [
            "",
            f"### The same Monte Carlo with the target at {cfg.second_speed:g} m/s",
            "",
            "The same worlds and starts; only the target's speed differs.",
            "",
        ]
        lines += _mc_tables(res["mc2"]["laws"], cmp2, n, lim)[1:]
    return lines


def _closing_lines(f: _Facts) -> list:
    """The figures written and the run time."""
    res, cfg = f.res, f.cfg
    lines: list = []
    lines += [
        "",
        "## Figures",
        "",
        "- `grid_paths.png`: the four variants' paths in the grid, and pfpn_safe's "
        "(figures 6.1-6.5)",
        "- `grid_energy.png`: U_art over time (figures 6.6, 6.7)",
        "- `mc_scatter.png`: time to contact, pf against pfpn and pfpn_safe, failures at the "
        "limit (figure 6.9)",
        "- `mc_improvement.png`: histograms of the percentage improvement over pf, failures "
        "counted (figure 6.10)",
        "- `mc_density.png`: mean time to contact against density, failures counted (figure 6.11)",
        "- `failure_paths.png`: every law in each failure scenario",
        "",
        "## Run time",
        "",
        f"Batch kernels on {cfg.threads} thread(s): "
        + ", ".join(f"{k} {v:.1f} s" for k, v in res["wall"].items())
        + f"; {sum(res['wall'].values()):.1f} s in all, before the report and the plots.",
        "",
    ]
    return lines


def _sweep_summary(cfg: ThesisConfig, sw: dict | None) -> str:
    """The grid ratios at the other target speeds of the default cap, as a clause."""
    if not sw:
        return ""
    cap = cfg.guidance.speed_max
    parts = []
    for c, v in sw["cells"]:
        if c != cap or v == cfg.target_speed:
            continue
        cells = _ratio_cells(sw, c, v, THESIS_LAWS[1:])
        parts.append(f"at {v:g} m/s " + " / ".join(cells))
    return (": " + "; ".join(parts) + " (the sweep below)") if parts else ""


def _mc_tables(runs: dict, cmp: dict, n: int, lim: float) -> list:
    """The Monte Carlo's per-law outcomes and its pairs, as markdown lines."""
    lines = [
        "",
        "| law | rendezvous | crash | obstacle | timeout | mean time, failures at "
        f"{lim:.0f} s | mean time of its rendezvous |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for law in MC_LAWS:
        o, t = runs[law]["outcome"], runs[law]["time"]
        okm = o == Outcome.RENDEZVOUS
        lines.append(
            f"| {law} | {okm.mean() * 100:.1f}% | {int((o == Outcome.CRASH).sum())} | "
            f"{int((o == Outcome.OBSTACLE).sum())} | {int((o == Outcome.TIMEOUT).sum())} | "
            f"{censored_times(o, t, lim).mean():.1f} | "
            f"{_fmt(t[okm].mean() if okm.any() else np.nan)} |"
        )
    lines += [
        "",
        "Pairs (b against a, same worlds): the thesis' percent difference (a - b) / a x 100 "
        f"averaged over all {n} pairs with failures counted; the same from the mean times; "
        "the share of pairs where b is faster; and the thesis' way, over the pairs where both "
        "rendezvous (failures dropped).",
        "",
        "| a | b | compares | gain, failures counted (%) | from mean times (%) | b faster "
        "| pairs both rendezvous | gain over those (%) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for a, b, what in PAIRS:
        c = cmp[(a, b)]
        lines.append(
            f"| {a} | {b} | {what} | {c['gain']:.1f} | {c['mean_ratio']:.1f} | "
            f"{c['faster']:.0f}% | {c['n_both']} | {_fmt(c['gain_both'])} |"
        )
    return lines


def _sweep_new_law(cfg: ThesisConfig, sw: dict | None) -> str:
    """The new law's gain over pf across the sweep and its obstacle contacts, as a clause."""
    if not sw:
        return ""
    lim, gains, hits = cfg.time_limit, {}, 0
    for c, v in sw["cells"]:
        a, b = sw["mc"][(c, v, "pf")], sw["mc"][(c, v, NEW_LAW)]
        gains[(c, v)] = compare(a["outcome"], a["time"], b["outcome"], b["time"], limit=lim)["gain"]
        hits += int((b["outcome"] == Outcome.OBSTACLE).sum())
    low = [
        f"{g:.1f}% at a {v:g} m/s target and a {c:g} m/s cap"
        for (c, v), g in gains.items()
        if g < 15.0
    ]
    text = (
        f"; over the sweep's {len(gains)} cells its gain is {min(gains.values()):.1f} to "
        f"{max(gains.values()):.1f}%, with {hits} obstacle contacts in all"
    )
    return text + (" (under 15%: " + ", ".join(low) + ")" if low else "")


def _sweep_lines(cfg: ThesisConfig, sw: dict) -> list:
    lim = cfg.time_limit
    m = sw["n_worlds"]
    lines = [
        "",
        "## Sensitivity: target speed x speed cap",
        "",
        "The grid and a Monte Carlo on every "
        f"{cfg.sweep_every}th start ({m} worlds per law: the Monte Carlo's own worlds), for "
        "each speed cap (`speed_max`) and target speed; cells where the target is at least "
        "as fast as the cap are not run. Grid: each law's time over pf's (or its outcome).",
        "",
        "| cap (m/s) | target (m/s) | " + " | ".join(f"grid {x}" for x in MC_LAWS[1:]) + " |",
        "| --- | --- |" + " --- |" * (len(MC_LAWS) - 1),
    ]
    for c, v in sw["cells"]:
        cells = _ratio_cells(sw, c, v, MC_LAWS[1:])
        lines.append(f"| {c:g} | {v:g} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Monte Carlo: gain of each pair, failures counted (%), and obstacle contacts per law "
        "(" + " / ".join(MC_LAWS) + f", of {m}).",
        "",
        "| cap (m/s) | target (m/s) | "
        + " | ".join(f"{a} -> {b}" for a, b, _ in PAIRS)
        + " | pf -> pfpn, both rendezvous | obstacle contacts |",
        "| --- | --- |" + " --- |" * (len(PAIRS) + 2),
    ]
    for c, v in sw["cells"]:
        r = {law: sw["mc"][(c, v, law)] for law in MC_LAWS}
        cmp = [
            compare(r[a]["outcome"], r[a]["time"], r[b]["outcome"], r[b]["time"], limit=lim)
            for a, b, _ in PAIRS
        ]
        hits = " / ".join(str(int((r[x]["outcome"] == Outcome.OBSTACLE).sum())) for x in MC_LAWS)
        lines.append(
            f"| {c:g} | {v:g} | "
            + " | ".join(f"{x['gain']:.1f}" for x in cmp)
            + f" | {_fmt(cmp[0]['gain_both'])} | {hits} |"
        )
    return lines


def _bound_lines(cfg: ThesisConfig, free: dict) -> list:
    gp = cfg.guidance
    lines = [
        "",
        "## Obstacle-free runs against the analytic intercept bound",
        "",
        f"Constant-velocity target, {cfg.n_offsets} starts; the bound is the earliest "
        f"intercept at the top commanded speed {gp.speed_max} m/s (centre on centre; the "
        "runs end at contact, including the descent from t_alt onto the plate).",
        "",
        "| law | success | mean time (s) | mean bound (s) | mean ratio | max ratio |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for law in ALL_LAWS:
        m = free["laws"] == law
        okf = m & (free["outcome"] == Outcome.RENDEZVOUS)
        r = free["time"][okf] / free["bound"][okf]
        lines.append(
            f"| {law} | {np.mean(free['outcome'][m] == 1) * 100:.0f}% | "
            f"{_fmt(np.mean(free['time'][okf]) if okf.any() else np.nan)} | "
            f"{_fmt(np.mean(free['bound'][m]))} | "
            f"{_fmt(np.mean(r) if r.size else np.nan, 3)} | "
            f"{_fmt(np.max(r) if r.size else np.nan, 3)} |"
        )
    return lines


def _failure_lines(res: dict, ok: dict) -> list:
    fails = res["failures"]
    lines = [
        "",
        "## Named failure scenarios (120 s limit)",
        "",
        "Outcome and time (s) of each law; `timeout` means the UAV never reached the target.",
        "",
        "| scenario | " + " | ".join(ALL_LAWS) + " |",
        "| --- |" + " --- |" * len(ALL_LAWS),
    ]
    for name, f in fails.items():
        cells = [f"{_name(o)} {t:.1f}" for o, t in zip(f["outcome"], f["time"], strict=True)]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines.append(
        "| solved | " + " | ".join(f"{len(ok[x])} of {len(fails)}" for x in ALL_LAWS) + " |"
    )
    lines += ["", "Scenarios:", ""]
    lines += [f"- `{name}`: {LAYOUTS[name].doc}" for name in fails]
    lines += [
        "",
        "`fast_crossing` has no solution for any law: a rendezvous needs a relative speed "
        "below 1 m/s, and a 6 m/s UAV cannot come within 2 m/s of an 8 m/s target. "
        f"`u_trap` is a local minimum for every law without memory, `{NEW_LAW}` included "
        "(docs/guidance.md).",
    ]
    return lines
