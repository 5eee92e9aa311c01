"""The thesis' chapter 6 experiments (:func:`run_experiments`; the package docstring
lists them): Intercept-v0 worlds stepped in batches, each world until its first episode
ends, every law of a comparison on the same worlds.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from ...agents.laws import GuidancePolicy
from ...checks import check_int, check_number
from ...envs.intercept import FAILURE_SCENARIOS, LAYOUTS, InterceptVectorEnv
from ...guidance import GuidanceParams, intercept_time_bound, u_art
from ...sim.intercept import InterceptParams, Outcome

__all__ = [
    "ThesisConfig",
    "run_experiments",
    "censored_times",
    "compare",
    "sweep_cells",
    "THESIS_GRID_TIMES",
    "THESIS_LAWS",
    "GRID_LAWS",
    "ALL_LAWS",
    "NEW_LAW",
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
        check_number("ThesisConfig.slow_time_limit", self.slow_time_limit, 0.0, 1e5, low_open=True)
        check_int("ThesisConfig.threads", self.threads, 1, 1024)


def censored_times(outcome, time, limit: float) -> np.ndarray:
    """Time to rendezvous, s, with every other outcome (crash, obstacle, timeout) at
    ``limit``: the restricted time, a lower bound of what a failed run would have taken."""
    outcome = np.asarray(outcome)
    return np.where(outcome == Outcome.RENDEZVOUS, np.asarray(time, np.float64), float(limit))


def compare(out_a, t_a, out_b, t_b, *, limit: float) -> dict:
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
        d = {
            f: getattr(s, f).copy()
            for f in ("outcome", "time", "path_length", "min_clearance", "contact_speed")
        }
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
            e[i] = u_art(
                s.uav_pos[i, 0],
                s.uav_vel[i, 0],
                s.target_pos[i],
                s.target_vel[i],
                obstacles=s.obstacle_pos[i, :m],
                radii=s.obstacle_radius[i, :m] + radius,
                mask=None,
                params=p,
                scaled=law in ("pf_scaled", "pfpn"),
            )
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
    env = _env(
        n * k,
        cfg,
        layout="random",
        density=np.tile(worlds["density"], k),
        uav_start=np.tile(worlds["uav_start"], (k, 1)),
        target_speed=ts,
        target_motion=cfg.mc_motion,
    )
    plist = params if isinstance(params, list) else [params] * k
    return _Batch(
        env,
        [law for law in laws for _ in range(n)],
        [p for p in plist for _ in range(n)],
        list(worlds["seeds"]) * k,
    )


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
    """Every experiment in turn, each timed into ``out["wall"]`` (s)."""
    out: dict = {"config": cfg, "wall": {}}

    def timed(name, batches, limit):
        steps = int(round(limit / cfg.dt)) + 2
        t0 = _time.perf_counter()
        with tqdm(total=steps, desc=name, unit="step", disable=not progress, leave=False) as b:
            res = _run(batches, b)
        out["wall"][name] = _time.perf_counter() - t0
        return res

    out["grid"] = _grid(cfg, timed)
    out["slow"] = _slow_grid(cfg, timed)
    worlds = _mc_worlds(cfg, np.arange(cfg.n_offsets))
    out["mc"] = _monte_carlo(cfg, timed, worlds, cfg.target_speed, "Monte Carlo")
    if cfg.second_speed is not None:
        name = f"Monte Carlo at {cfg.second_speed:g} m/s"
        out["mc2"] = _monte_carlo(cfg, timed, worlds, cfg.second_speed, name)
    cells = sweep_cells(cfg) if cfg.sweep_every else []
    if cells:
        out["sweep"] = _sweep(cfg, timed, cells)
    out["free"] = _obstacle_free(cfg, timed)
    out["failures"] = _failures(cfg, timed)
    return out


def _grid(cfg: ThesisConfig, timed) -> dict:
    """The grid scenario (grid49) with every law of :data:`GRID_LAWS`, paths and U_art
    recorded."""
    gp, n = cfg.guidance, len(GRID_LAWS)
    env = _env(n, cfg, layout="grid49", target_speed=cfg.target_speed)
    batch = _Batch(env, list(GRID_LAWS), [gp] * n, [cfg.seed] * n, True, True)
    (g,) = timed("grid", [batch], cfg.time_limit)
    g["laws"] = GRID_LAWS
    g["obstacles"] = np.asarray(LAYOUTS["grid49"].obstacles)
    return g


def _slow_grid(cfg: ThesisConfig, timed) -> dict:
    """The grid with every speed and gain scaled by ``slow_scale``: the thesis' order of
    absolute times."""
    gp, k = cfg.guidance, cfg.slow_scale
    slow_p = gp.replace(k_att=gp.k_att * k, k_rep=gp.k_rep * k, speed_max=gp.speed_max * k)
    laws = (*THESIS_LAWS, NEW_LAW)
    env = _env(
        len(laws), cfg, cfg.slow_time_limit, layout="grid49", target_speed=cfg.target_speed * k
    )
    batch = _Batch(env, list(laws), [slow_p] * len(laws), [cfg.seed] * len(laws))
    (slow,) = timed("slow grid", [batch], cfg.slow_time_limit)
    slow.update(laws=laws, params=slow_p)
    return slow


def _monte_carlo(cfg: ThesisConfig, timed, worlds: dict, target_speed: float, name: str) -> dict:
    """The Monte Carlo of :data:`MC_LAWS` on ``worlds`` at ``target_speed`` (m/s)."""
    batch = _mc_batch(cfg, worlds, MC_LAWS, cfg.guidance, target_speed)
    (mc,) = timed(name, [batch], cfg.time_limit)
    return {"laws": _split(mc, len(worlds["seeds"]), MC_LAWS), **worlds}


def _sweep(cfg: ThesisConfig, timed, cells) -> dict:
    """Target speed x speed cap: the grid and a Monte Carlo on every ``sweep_every``-th
    start, in one run."""
    gp = cfg.guidance
    sub = _mc_worlds(cfg, np.arange(0, cfg.n_offsets, cfg.sweep_every))
    keys = [(c, v, law) for c, v in cells for law in MC_LAWS]
    params = [gp.replace(speed_max=c) for c, v, law in keys]
    genv = _env(len(keys), cfg, layout="grid49", target_speed=[v for _, v, _ in keys])
    gb = _Batch(genv, [law for *_, law in keys], params, [cfg.seed] * len(keys))
    mb = _mc_batch(cfg, sub, [law for *_, law in keys], params, [v for _, v, _ in keys])
    sg, sm = timed(f"sweep ({len(cells)} cells)", [gb, mb], cfg.time_limit)
    m = len(sub["seeds"])
    return {
        "cells": cells,
        "grid": {key: {f: sg[f][i] for f in ("outcome", "time")} for i, key in enumerate(keys)},
        "mc": _split(sm, m, keys),
        "n_worlds": m,
    }


def _obstacle_free(cfg: ThesisConfig, timed) -> dict:
    """Obstacle-free runs against a constant-velocity target, with the analytic intercept
    bound (s) of each start."""
    gp, no = cfg.guidance, cfg.n_offsets
    xs = np.tile(np.arange(no) * cfg.start_step, len(ALL_LAWS))
    st = np.column_stack([xs, np.zeros(len(xs)), np.full(len(xs), 2.0)])
    env = _env(
        len(xs),
        cfg,
        layout="random",
        density=0.0,
        uav_start=st,
        target_motion="constant",
        target_speed=cfg.target_speed,
    )
    laws = np.repeat(ALL_LAWS, no).tolist()
    seeds = [cfg.seed + 5000 + (i % no) for i in range(len(xs))]
    (free,) = timed("obstacle-free", [_Batch(env, laws, [gp] * len(laws), seeds)], cfg.time_limit)
    sc = LAYOUTS["random"]
    v0 = np.asarray(sc.target_velocity, np.float64)
    v0 = v0 / np.linalg.norm(v0) * cfg.target_speed
    free["bound"] = intercept_time_bound(st[:, :2], np.asarray(sc.target_start), v0, gp.speed_max)
    free["laws"] = np.repeat(ALL_LAWS, no)
    return free


def _failures(cfg: ThesisConfig, timed) -> dict:
    """Every named failure scenario with every law, all in one run (120 s limit)."""
    gp, limit, n = cfg.guidance, 120.0, len(ALL_LAWS)
    batches = [
        _Batch(_env(n, cfg, limit, layout=name), list(ALL_LAWS), [gp] * n, [cfg.seed] * n, True)
        for name in FAILURE_SCENARIOS
    ]
    fres = timed("failure scenarios", batches, limit)
    out = {}
    for name, f in zip(FAILURE_SCENARIOS, fres, strict=True):
        f["obstacles"] = np.asarray(LAYOUTS[name].obstacles).reshape(-1, 3)
        f["laws"] = ALL_LAWS
        out[name] = f
    return out
