"""The report of the chapter 6 experiments: ``results.md`` and the plots
(:func:`write_report` of :func:`~.experiments.run_experiments`' results).

Each section of ``results.md`` is written by one function of the facts every section
shares (:class:`_Facts`: the paired comparisons, obstacle contacts and solved scenarios).
"""

from __future__ import annotations

from ...sim.intercept import Outcome
from .experiments import (
    ALL_LAWS,
    MC_LAWS,
    NEW_LAW,
    PAIRS,
    ThesisConfig,
    censored_times,
    compare,
)
from .sections import (  # noqa: F401  (importable from here as before)
    _bound_lines,
    _closing_lines,
    _Facts,
    _failure_lines,
    _finding_lines,
    _fmt,
    _grid_lines,
    _intro_lines,
    _mc_lines,
    _mc_tables,
    _more_finding_lines,
    _name,
    _ratio_cell,
    _ratio_cells,
    _settings_lines,
    _slow_grid_lines,
    _sweep_lines,
    _sweep_new_law,
    _sweep_summary,
)

__all__ = ["write_report", "solved"]


def solved(res: dict) -> dict:
    """{law: the named failure scenarios it ends in a rendezvous}."""
    out = {law: [] for law in ALL_LAWS}
    for name, f in res["failures"].items():
        for law, o in zip(f["laws"], f["outcome"], strict=True):
            if o == Outcome.RENDEZVOUS:
                out[law].append(name)
    return out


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
