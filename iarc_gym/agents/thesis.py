"""The thesis' chapter 6 experiments with the scripted guidance baselines, and the
questions they leave open.

:func:`run_experiments` runs, on Intercept-v0 worlds stepped in batches (each world until
its first episode ends; the batch kernels on ``threads`` threads):

- ``grid``: the grid scenario (grid49) with the thesis' four variants pf, pf_scaled,
  pfpn_unscaled and pfpn, the khatib and true_pn references and pfpn_safe (PF-PN with a
  safety filter, docs/guidance.md), recording paths and U_art over time;
- ``mc``: the Monte Carlo, 12 densities x ``n_offsets`` UAV starts 2 m apart along x, for
  each of :data:`MC_LAWS`; a (density, start) pair has one world seed for every law, so
  each pair of laws meets the same obstacles; ``mc2``: the same at ``second_speed``;
- ``sweep``: target speed x speed cap, the grid and a Monte Carlo on every
  ``sweep_every``-th start (the same worlds as the Monte Carlo's);
- ``slow``: the grid with every speed and gain scaled by ``slow_scale``, the thesis'
  order of absolute times;
- ``free``: obstacle-free runs against a constant-velocity target, each law's time to
  contact over the analytic intercept bound;
- ``failures``: each named weakness of potential fields with every law.

A run that ends without a rendezvous (a crash, an obstacle contact or the time limit)
counts, wherever times are compared, as taking the time limit (:func:`censored_times`):
a time it never achieved, so the figures understate how much a failing law loses.
:func:`write_report` turns the results into ``results.md`` and plots.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..checks import check_int, check_number
from ..envs.intercept import FAILURE_SCENARIOS, LAYOUTS, InterceptVectorEnv
from ..guidance import GuidanceParams, intercept_time_bound, u_art
from ..sim.intercept import InterceptParams, Outcome
from .laws import GuidancePolicy

__all__ = [
    "ThesisConfig",
    "run_experiments",
    "write_report",
    "censored_times",
    "compare",
    "THESIS_GRID_TIMES",
    "MC_LAWS",
    "PAIRS",
    "DEV_SEED",
]

THESIS_GRID_TIMES = {"pf": 191.7, "pf_scaled": 185.2, "pfpn_unscaled": 162.25, "pfpn": 160.75}
"""Times to rendezvous the thesis reports for the grid scenario, s (chapter 6)."""

THESIS_LAWS = ("pf", "pf_scaled", "pfpn_unscaled", "pfpn")
"""The thesis' four variants: pursuit or parallel navigation, unscaled or scaled."""

NEW_LAW = "pfpn_safe"
GRID_LAWS = (*THESIS_LAWS, "khatib", "true_pn", NEW_LAW)
ALL_LAWS = ("khatib", *THESIS_LAWS, "true_pn", NEW_LAW)
MC_LAWS = (*THESIS_LAWS, NEW_LAW)
"""The laws of the Monte Carlo and the sweep."""

PAIRS = (
    ("pf", "pfpn", "the thesis' comparison: unscaled pursuit against scaled PF-PN"),
    ("pf", "pfpn_unscaled", "like for like: neither scaled"),
    ("pf_scaled", "pfpn", "like for like: both scaled"),
    ("pf", NEW_LAW, "the new law against the baseline"),
)
"""(baseline, law, what the pair compares): the Monte Carlo's comparisons."""

DEV_SEED = 50_000
"""``ThesisConfig.seed`` of the development worlds on which pfpn_safe's settings were
chosen (world seeds 51,000 to 51,599); the reported figures use seed 0 (1,000 to 1,599)."""


@dataclass(frozen=True)
class ThesisConfig:
    """The choices the thesis leaves open (SI units).

    Attributes:
        guidance: gains of every law (:class:`~iarc_gym.guidance.GuidanceParams`).
        target_speed: speed of the target, m/s: half the commanded top speed, where the
            grid's four times fall near the thesis' proportions (the sweep shows how
            much that choice matters).
        mc_motion: target motion of the Monte Carlo ("constant": the target drives east
            along the north edge; "random": the chapter 4 model; "evasive").
        densities: the 12 obstacle densities of the Monte Carlo, obstacles per m^2.
        n_offsets: UAV starts per density; start_step: their spacing along x, m.
        time_limit: truncation of every run but the slow grid's, s; a failed run counts
            as this long.
        dt: env step, s.
        seed: base seed of the worlds (Monte Carlo world seeds seed + 1000 + i).
        sweep_speeds: target speeds of the sweep, m/s; sweep_caps: its speed caps
            (``GuidanceParams.speed_max``), m/s; a cell whose target is at least as fast
            as the cap is not run (no law catches a target driving away as fast).
        sweep_every: the sweep's Monte Carlo flies every this-th start (0: no sweep).
        second_speed: target speed of a second, whole Monte Carlo, m/s (None: none): 2 m/s,
            where pursuit loses most to the collision course.
        slow_scale: factor on every speed and gain of the slow grid (the vehicle stays
            as it is): about our pf grid time over the thesis' (23.4 s / 191.7 s).
        slow_time_limit: truncation of the slow grid, s.
        threads: threads of the batch kernels (numba); one by default, since on a
            shared machine the workers of a parallel kernel wait on each other.
    """

    guidance: GuidanceParams = field(default_factory=GuidanceParams)
    target_speed: float = 1.5
    mc_motion: str = "constant"
    densities: tuple = tuple(np.round(np.linspace(0.001, 0.012, 12), 4))
    n_offsets: int = 50
    start_step: float = 2.0
    time_limit: float = 200.0
    dt: float = 0.1
    seed: int = 0
    sweep_speeds: tuple = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
    sweep_caps: tuple = (2.0, 3.0, 4.0)
    sweep_every: int = 5
    second_speed: float | None = 2.0
    slow_scale: float = 0.122
    slow_time_limit: float = 400.0
    threads: int = 1

    def __post_init__(self) -> None:
        if not isinstance(self.guidance, GuidanceParams):
            raise TypeError(
                f"ThesisConfig.guidance must be GuidanceParams, got {type(self.guidance).__name__}"
            )
        check_number("ThesisConfig.target_speed", self.target_speed, 0.0, 100.0)
        if self.mc_motion not in ("constant", "random", "evasive"):
            raise ValueError(
                "ThesisConfig.mc_motion must be constant, random or evasive, "
                f"got {self.mc_motion!r}"
            )
        if len(self.densities) == 0:
            raise ValueError("ThesisConfig.densities must hold at least one density")
        for d in self.densities:
            check_number("ThesisConfig.densities", d, 0.0, 0.05)
        check_int("ThesisConfig.n_offsets", self.n_offsets, 1, 10_000)
        check_number("ThesisConfig.start_step", self.start_step, 0.0, 100.0)
        check_number("ThesisConfig.time_limit", self.time_limit, 0.0, 1e5, low_open=True)
        check_number("ThesisConfig.dt", self.dt, 0.0, 1.0, low_open=True)
        check_int("ThesisConfig.seed", self.seed, 0, 2**31)
        for v in self.sweep_speeds:
            check_number("ThesisConfig.sweep_speeds", v, 0.0, 100.0)
        for v in self.sweep_caps:
            check_number("ThesisConfig.sweep_caps", v, 0.0, 100.0, low_open=True)
        check_int("ThesisConfig.sweep_every", self.sweep_every, 0, 10_000)
        if self.second_speed is not None:
            check_number("ThesisConfig.second_speed", self.second_speed, 0.0, 100.0)
        check_number("ThesisConfig.slow_scale", self.slow_scale, 0.0, 10.0, low_open=True)
        check_number("ThesisConfig.slow_time_limit", self.slow_time_limit, 0.0, 1e5,
                     low_open=True)  # fmt: skip
        check_int("ThesisConfig.threads", self.threads, 1, 1024)


def censored_times(outcome, time, limit: float) -> np.ndarray:
    """Time to rendezvous, s, with every other outcome (crash, obstacle, timeout) at
    ``limit``: the restricted time, a lower bound of what a failed run would have taken."""
    outcome = np.asarray(outcome)
    return np.where(outcome == Outcome.RENDEZVOUS, np.asarray(time, np.float64), float(limit))


def compare(out_a, t_a, out_b, t_b, limit: float) -> dict:
    """How much faster law b is than law a over paired runs (outcomes and times (n,)).

    Returns a dict: ``gain``, the thesis' percent difference (t_a - t_b) / t_a x 100
    averaged over every pair with failures at ``limit`` (:func:`censored_times`);
    ``mean_ratio``, 100 (1 - mean t_b / mean t_a) of those times; ``faster``, the share of
    pairs where b took less time, %; ``n_both``, the pairs where both rendezvous, and
    ``gain_both``, the percent difference averaged over them only (failures dropped, as
    the thesis' figure does; NaN without such pairs).
    """
    ca, cb = censored_times(out_a, t_a, limit), censored_times(out_b, t_b, limit)
    pct = (ca - cb) / ca * 100.0
    both = (np.asarray(out_a) == Outcome.RENDEZVOUS) & (np.asarray(out_b) == Outcome.RENDEZVOUS)
    return {
        "gain": float(np.mean(pct)),
        "mean_ratio": float(100.0 * (1.0 - cb.mean() / ca.mean())),
        "faster": float(np.mean(cb < ca) * 100.0),
        "n_both": int(both.sum()),
        "gain_both": float(np.mean(pct[both])) if both.any() else float("nan"),
    }


@dataclass
class _Batch:
    """Worlds of one env flown to their first episode's end: world i flies laws[i] with
    params[i] from seed seeds[i]; ``record`` keeps per-step positions, ``energy`` U_art."""

    env: InterceptVectorEnv
    laws: list
    params: list
    seeds: list
    record: bool = False
    energy: bool = False


def _run(batches: list[_Batch], progress=None) -> list[dict]:
    """Step every batch until each world's first episode ends, no world ever reset; the
    policies of one (law, params) read the observations of all batches at once. Returns
    per batch: outcomes, times, path lengths, min clearances, contact speeds and, with
    ``record``, per-step UAV and target positions and U_art (NaN after the end)."""
    tasks = [b.env.task for b in batches]
    offs = np.cumsum([0] + [t.n_worlds for t in tasks])
    size = tasks[0].layout.size
    if any(t.layout.size != size for t in tasks):
        raise ValueError("the batches of one run must share one observation layout")
    groups: dict = {}
    for k, (b, task) in enumerate(zip(batches, tasks, strict=True)):
        for i, s in enumerate(b.seeds):
            task.seed(i, int(s))
        task.reset(np.ones(task.n_worlds, np.bool_))
        for i, key in enumerate(zip(b.laws, b.params, strict=True)):
            groups.setdefault(key, []).append(offs[k] + i)
    env0 = batches[0].env
    pols = [(np.array(ix), GuidancePolicy(env0, law, p)) for (law, p), ix in groups.items()]
    obs = np.empty((int(offs[-1]), size), np.float32)
    act = np.zeros((int(offs[-1]), 3), np.float32)
    rec = {k: {"traj": [], "target": [], "energy": []} for k, b in enumerate(batches) if b.record}
    while True:
        running = np.concatenate([~t.done for t in tasks])
        if not running.any():
            break
        for k, r in rec.items():
            _record(batches[k], tasks[k], r)
        for k, t in enumerate(tasks):
            t.observe(obs[offs[k] : offs[k + 1]], running[offs[k] : offs[k + 1]])
        for ix, pol in pols:
            j = ix[running[ix]]
            if j.size:
                act[j] = pol(obs[j])
        for k, t in enumerate(tasks):
            t.set_actions(act[offs[k] : offs[k + 1]])
            t.step(running[offs[k] : offs[k + 1]])
        if progress is not None:
            progress.update(1)
    out = []
    for k, t in enumerate(tasks):
        s = t.state
        d = {f: getattr(s, f).copy() for f in ("outcome", "time", "path_length",
                                               "min_clearance", "contact_speed")}  # fmt: skip
        if k in rec:
            _record(batches[k], t, rec[k])
            d.update({f: np.array(v) for f, v in rec[k].items()})
        out.append(d)
    return out


def _record(batch: _Batch, task, r: dict) -> None:
    s = task.state
    r["traj"].append(s.uav_pos[:, 0].copy())
    r["target"].append(s.target_pos.copy())
    e = np.full(task.n_worlds, np.nan)
    radius = task.uav.body_radius
    for i, (law, p) in enumerate(zip(batch.laws, batch.params, strict=True)):
        if not batch.energy:
            break
        if law in THESIS_LAWS and s.outcome[i] == Outcome.RUNNING:
            m = int(s.n_obstacles[i])
            e[i] = u_art(s.uav_pos[i, 0], s.uav_vel[i, 0], s.target_pos[i], s.target_vel[i],
                         s.obstacle_pos[i, :m], s.obstacle_radius[i, :m] + radius, None, p,
                         scaled=law in ("pf_scaled", "pfpn"))  # fmt: skip
    r["energy"].append(e)


def _env(n, cfg: ThesisConfig, time_limit=None, **kw) -> InterceptVectorEnv:
    params = InterceptParams(time_limit=cfg.time_limit if time_limit is None else time_limit)
    return InterceptVectorEnv(n, dt=cfg.dt, params=params, **kw)


def _mc_worlds(cfg: ThesisConfig, starts) -> dict:
    """The Monte Carlo's (density, start) worlds for the start indices ``starts``: density
    (n,), start positions (n, 3), seeds (n,) (the same world, whichever starts are run)."""
    starts = np.asarray(starts, np.int64)
    dens = np.repeat(np.asarray(cfg.densities, np.float64), len(starts))
    j = np.tile(starts, len(cfg.densities))
    d = np.repeat(np.arange(len(cfg.densities)), len(starts))
    xs = j * cfg.start_step
    return {
        "density": dens,
        "start_x": xs,
        "uav_start": np.column_stack([xs, np.zeros(len(xs)), np.full(len(xs), 2.0)]),
        "seeds": cfg.seed + 1000 + d * cfg.n_offsets + j,
    }


def _mc_batch(cfg, worlds, laws, params, target_speed) -> _Batch:
    """One batch with every law of ``laws`` on every world of ``worlds``; ``params`` and
    ``target_speed`` are per law (or one for all)."""
    n, k = len(worlds["seeds"]), len(laws)
    ts = np.repeat(np.broadcast_to(np.asarray(target_speed, np.float64), (k,)), n)
    env = _env(n * k, cfg, layout="random", density=np.tile(worlds["density"], k),
               uav_start=np.tile(worlds["uav_start"], (k, 1)), target_speed=ts,
               target_motion=cfg.mc_motion)  # fmt: skip
    plist = params if isinstance(params, list) else [params] * k
    return _Batch(env, [law for law in laws for _ in range(n)],
                  [p for p in plist for _ in range(n)], list(worlds["seeds"]) * k)  # fmt: skip


def _split(res: dict, n: int, names) -> dict:
    """{name: {field: (n,)}} from a batch result holding len(names) blocks of n worlds."""
    return {nm: {f: v[i * n : (i + 1) * n] for f, v in res.items()} for i, nm in enumerate(names)}


def sweep_cells(cfg: ThesisConfig) -> list[tuple[float, float]]:
    """The (speed cap, target speed) cells of the sweep that are run, m/s."""
    return [(c, v) for c in cfg.sweep_caps for v in cfg.sweep_speeds if v < c]


def run_experiments(cfg: ThesisConfig | None = None, progress: bool = True) -> dict:
    """All experiments (module docstring) as a dict of numpy results; ``wall`` holds the
    seconds each took."""
    import numba
    from tqdm import tqdm

    cfg = cfg or ThesisConfig()
    if not isinstance(cfg, ThesisConfig):
        raise TypeError(f"cfg must be ThesisConfig, got {type(cfg).__name__}")
    threads = numba.get_num_threads()
    numba.set_num_threads(min(cfg.threads, numba.config.NUMBA_NUM_THREADS))
    try:
        return _experiments(cfg, progress, tqdm)
    finally:
        numba.set_num_threads(threads)


def _experiments(cfg: ThesisConfig, progress: bool, tqdm) -> dict:
    gp = cfg.guidance
    out: dict = {"config": cfg, "wall": {}}

    def timed(name, batches, limit):
        steps = int(round(limit / cfg.dt)) + 2
        t0 = _time.perf_counter()
        with tqdm(total=steps, desc=name, unit="step", disable=not progress, leave=False) as b:
            res = _run(batches, b)
        out["wall"][name] = _time.perf_counter() - t0
        return res

    # grid
    n = len(GRID_LAWS)
    env = _env(n, cfg, layout="grid49", target_speed=cfg.target_speed)
    (g,) = timed("grid", [_Batch(env, list(GRID_LAWS), [gp] * n, [cfg.seed] * n, True, True)],
                 cfg.time_limit)  # fmt: skip
    g["laws"] = GRID_LAWS
    g["obstacles"] = np.asarray(LAYOUTS["grid49"].obstacles)
    out["grid"] = g

    # the grid with every speed and gain scaled: the thesis' order of absolute times
    k = cfg.slow_scale
    slow_p = gp.replace(k_att=gp.k_att * k, k_rep=gp.k_rep * k, speed_max=gp.speed_max * k)
    laws = (*THESIS_LAWS, NEW_LAW)
    env = _env(len(laws), cfg, cfg.slow_time_limit, layout="grid49",
               target_speed=cfg.target_speed * k)  # fmt: skip
    (slow,) = timed("slow grid", [_Batch(env, list(laws), [slow_p] * len(laws),
                                         [cfg.seed] * len(laws))], cfg.slow_time_limit)  # fmt: skip
    slow.update(laws=laws, params=slow_p)
    out["slow"] = slow

    # Monte Carlo
    worlds = _mc_worlds(cfg, np.arange(cfg.n_offsets))
    (mc,) = timed("Monte Carlo", [_mc_batch(cfg, worlds, MC_LAWS, gp, cfg.target_speed)],
                  cfg.time_limit)  # fmt: skip
    out["mc"] = {"laws": _split(mc, len(worlds["seeds"]), MC_LAWS), **worlds}
    if cfg.second_speed is not None:
        (mc2,) = timed(f"Monte Carlo at {cfg.second_speed:g} m/s",
                       [_mc_batch(cfg, worlds, MC_LAWS, gp, cfg.second_speed)],
                       cfg.time_limit)  # fmt: skip
        out["mc2"] = {"laws": _split(mc2, len(worlds["seeds"]), MC_LAWS), **worlds}

    # sweep: target speed x speed cap, grid and Monte Carlo in one run
    cells = sweep_cells(cfg) if cfg.sweep_every else []
    if cells:
        sub = _mc_worlds(cfg, np.arange(0, cfg.n_offsets, cfg.sweep_every))
        keys = [(c, v, law) for c, v in cells for law in MC_LAWS]
        params = [gp.replace(speed_max=c) for c, v, law in keys]
        genv = _env(len(keys), cfg, layout="grid49", target_speed=[v for _, v, _ in keys])
        gb = _Batch(genv, [law for *_, law in keys], params, [cfg.seed] * len(keys))
        mb = _mc_batch(cfg, sub, [law for *_, law in keys], params, [v for _, v, _ in keys])
        sg, sm = timed(f"sweep ({len(cells)} cells)", [gb, mb], cfg.time_limit)
        m = len(sub["seeds"])
        out["sweep"] = {
            "cells": cells,
            "grid": {key: {f: sg[f][i] for f in ("outcome", "time")} for i, key in enumerate(keys)},
            "mc": _split(sm, m, keys),
            "n_worlds": m,
        }

    # obstacle-free, constant velocity: ratio to the analytic bound
    no = cfg.n_offsets
    xs = np.tile(np.arange(no) * cfg.start_step, len(ALL_LAWS))
    st = np.column_stack([xs, np.zeros(len(xs)), np.full(len(xs), 2.0)])
    env = _env(len(xs), cfg, layout="random", density=0.0, uav_start=st,
               target_motion="constant", target_speed=cfg.target_speed)  # fmt: skip
    laws = np.repeat(ALL_LAWS, no).tolist()
    seeds = [cfg.seed + 5000 + (i % no) for i in range(len(xs))]
    (free,) = timed("obstacle-free", [_Batch(env, laws, [gp] * len(laws), seeds)],
                    cfg.time_limit)  # fmt: skip
    sc = LAYOUTS["random"]
    v0 = np.asarray(sc.target_velocity, np.float64)
    v0 = v0 / np.linalg.norm(v0) * cfg.target_speed
    free["bound"] = intercept_time_bound(st[:, :2], np.asarray(sc.target_start), v0, gp.speed_max)
    free["laws"] = np.repeat(ALL_LAWS, no)
    out["free"] = free

    # failure scenarios, all in one run
    limit = 120.0
    batches = [_Batch(_env(len(ALL_LAWS), cfg, limit, layout=name), list(ALL_LAWS),
                      [gp] * len(ALL_LAWS), [cfg.seed] * len(ALL_LAWS), True)
               for name in FAILURE_SCENARIOS]  # fmt: skip
    fres = timed("failure scenarios", batches, limit)
    out["failures"] = {}
    for name, f in zip(FAILURE_SCENARIOS, fres, strict=True):
        f["obstacles"] = np.asarray(LAYOUTS[name].obstacles).reshape(-1, 3)
        f["laws"] = ALL_LAWS
        out["failures"][name] = f
    return out


def _fmt(x, nd=1):
    return "-" if x is None or not np.isfinite(x) else f"{x:.{nd}f}"


def _name(o) -> str:
    return Outcome(int(o)).name.lower()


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


def write_report(res: dict, out_dir) -> list:
    """Write ``results.md`` and the plots into ``out_dir``; returns the paths written."""
    from pathlib import Path

    from ..render import plots

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cfg: ThesisConfig = res["config"]
    gp, lim = cfg.guidance, cfg.time_limit
    g, mc, free, fails = res["grid"], res["mc"], res["free"], res["failures"]
    runs = mc["laws"]
    n = len(mc["seeds"])
    cmp = {(a, b): compare(runs[a]["outcome"], runs[a]["time"], runs[b]["outcome"],
                           runs[b]["time"], lim) for a, b, _ in PAIRS}  # fmt: skip
    hits = {law: int((runs[law]["outcome"] == Outcome.OBSTACLE).sum()) for law in MC_LAWS}
    cmp2 = {}
    if "mc2" in res:
        r2 = res["mc2"]["laws"]
        cmp2 = {(a, b): compare(r2[a]["outcome"], r2[a]["time"], r2[b]["outcome"],
                                r2[b]["time"], lim) for a, b, _ in PAIRS}  # fmt: skip
        hits2 = {law: int((r2[law]["outcome"] == Outcome.OBSTACLE).sum()) for law in MC_LAWS}
    ok = solved(res)
    laws = list(g["laws"])
    gi = {law: i for i, law in enumerate(laws)}
    t_pf = g["time"][gi["pf"]]
    new = cmp[("pf", NEW_LAW)]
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
    sw = res.get("sweep")
    lines += [
        f"- **The grid ratios hang on one chosen target speed.** At {cfg.target_speed} m/s "
        "the grid's ratios to pf are "
        + " / ".join(
            _ratio_cell(g["outcome"][gi[x]], g["time"][gi[x]], g["outcome"][gi["pf"]], t_pf)
            for x in THESIS_LAWS[1:]
        )  # fmt: skip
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
    # Monte Carlo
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
            cells.append(f"{censored_times(o, t, lim).mean():.1f} / "
                         f"{int((o == Outcome.OBSTACLE).sum())}")  # fmt: skip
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
    if sw:
        lines += _sweep_lines(cfg, sw)
    lines += _bound_lines(cfg, free)
    lines += _failure_lines(res, ok)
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
    paths = [out_dir / "results.md"]
    paths[0].write_text("\n".join(lines))
    mc["censored"] = {law: censored_times(r["outcome"], r["time"], lim) for law, r in runs.items()}
    paths += plots.thesis_figures(res, out_dir)
    done = free["outcome"] == Outcome.RENDEZVOUS
    res["ratios"] = {law: free["time"][done & (free["laws"] == law)]
                     / free["bound"][done & (free["laws"] == law)] for law in ALL_LAWS}  # fmt: skip
    res["compare"] = cmp
    return paths


def _sweep_summary(cfg: ThesisConfig, sw: dict | None) -> str:
    """The grid ratios at the other target speeds of the default cap, as a clause."""
    if not sw:
        return ""
    cap = cfg.guidance.speed_max
    parts = []
    for c, v in sw["cells"]:
        if c != cap or v == cfg.target_speed:
            continue
        ref = sw["grid"][(c, v, "pf")]
        cells = [_ratio_cell(sw["grid"][(c, v, x)]["outcome"], sw["grid"][(c, v, x)]["time"],
                             ref["outcome"], ref["time"]) for x in THESIS_LAWS[1:]]  # fmt: skip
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
        gains[(c, v)] = compare(a["outcome"], a["time"], b["outcome"], b["time"], lim)["gain"]
        hits += int((b["outcome"] == Outcome.OBSTACLE).sum())
    low = [f"{g:.1f}% at a {v:g} m/s target and a {c:g} m/s cap"
           for (c, v), g in gains.items() if g < 15.0]  # fmt: skip
    text = (f"; over the sweep's {len(gains)} cells its gain is {min(gains.values()):.1f} to "
            f"{max(gains.values()):.1f}%, with {hits} obstacle contacts in all")  # fmt: skip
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
        ref = sw["grid"][(c, v, "pf")]
        cells = [_ratio_cell(sw["grid"][(c, v, x)]["outcome"], sw["grid"][(c, v, x)]["time"],
                             ref["outcome"], ref["time"]) for x in MC_LAWS[1:]]  # fmt: skip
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
        cmp = [compare(r[a]["outcome"], r[a]["time"], r[b]["outcome"], r[b]["time"], lim)
               for a, b, _ in PAIRS]  # fmt: skip
        hits = " / ".join(str(int((r[x]["outcome"] == Outcome.OBSTACLE).sum())) for x in MC_LAWS)
        lines.append(f"| {c:g} | {v:g} | " + " | ".join(f"{x['gain']:.1f}" for x in cmp)
                     + f" | {_fmt(cmp[0]['gain_both'])} | {hits} |")  # fmt: skip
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
    lines.append("| solved | " + " | ".join(f"{len(ok[x])} of {len(fails)}" for x in ALL_LAWS)
                 + " |")  # fmt: skip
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
