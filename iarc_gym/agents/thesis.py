"""The thesis' chapter 6 experiments with the scripted guidance baselines.

:func:`run_experiments` runs, each in one batched
:class:`~iarc_gym.envs.intercept.InterceptVectorEnv`:

- the grid scenario (``grid49``) with the four variants pf, pf_scaled, pfpn_unscaled and
  pfpn (and the khatib and true_pn references), recording paths and U_art over time;
- the Monte Carlo: 12 densities x 50 UAV starts 2 m apart along x x 2 laws (pf, pfpn),
  1200 runs, world seeds shared by the two laws so each pair meets the same obstacles;
- obstacle-free runs against a constant-velocity target, each law's time to contact
  over the analytic intercept bound;
- each named failure scenario with every law.

:func:`write_report` turns the results into ``results.md`` and plots.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..envs.intercept import FAILURE_SCENARIOS, LAYOUTS, InterceptVectorEnv
from ..guidance import GuidanceParams, intercept_time_bound, u_art
from ..sim.intercept import InterceptParams, Outcome
from .laws import GuidancePolicy

__all__ = ["ThesisConfig", "run_experiments", "write_report", "THESIS_GRID_TIMES"]

THESIS_GRID_TIMES = {"pf": 191.7, "pf_scaled": 185.2, "pfpn_unscaled": 162.25, "pfpn": 160.75}
"""Times to rendezvous the thesis reports for the grid scenario, s (chapter 6)."""

GRID_LAWS = ("pf", "pf_scaled", "pfpn_unscaled", "pfpn", "khatib", "true_pn")
ALL_LAWS = ("khatib", "pf", "pf_scaled", "pfpn_unscaled", "pfpn", "true_pn")


@dataclass(frozen=True)
class ThesisConfig:
    """The choices the thesis leaves open (SI units).

    Attributes:
        guidance: gains of every law (:class:`~iarc_gym.guidance.GuidanceParams`).
        target_speed: speed of the target, m/s: half the commanded top speed, where the
            grid's four times fall in the thesis' proportions (at 1 m/s pursuit loses
            little to the collision course; at 2 m/s it tail-chases much longer).
        mc_motion: target motion of the Monte Carlo ("constant": the thesis' linear
            target driving east along the north edge; "random": the chapter 4 model).
        densities: the 12 obstacle densities of the Monte Carlo, obstacles per m^2.
        n_offsets: UAV starts per density; start_step: their spacing along x, m.
        time_limit: truncation of every run, s.
        dt: env step, s.
        seed: base seed of the worlds.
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


def _run(env, laws_per_world, gp, seeds, progress=None, record=False):
    """Step ``env`` until every world's first episode ends; world i flies law
    laws_per_world[i]. Returns first outcomes, times, path lengths, min clearances and,
    with ``record``, per-step UAV positions and U_art."""
    n = env.num_envs
    groups = {}
    for i, law in enumerate(laws_per_world):
        groups.setdefault(law, []).append(i)
    pols = {law: (np.array(idx), GuidancePolicy(env, law, gp)) for law, idx in groups.items()}
    obs, _ = env.reset(seed=list(seeds))
    first = np.zeros(n, np.int64)
    res = {k: np.zeros(n) for k in ("time", "path_length", "min_clearance", "contact_speed")}
    traj, energy, targ = [], [], []
    act = np.zeros((n, 3), np.float32)
    steps = int(round(env.params.time_limit / env.dt)) + 2
    for _ in range(steps):
        if record:
            s = env.task.state
            traj.append(s.uav_pos[:, 0].copy())
            targ.append(s.target_pos.copy())
            e = np.empty(n)
            for law, (idx, _p) in pols.items():
                m = s.n_obstacles[idx]
                mask = np.arange(s.obstacle_pos.shape[1]) < m[:, None]
                e[idx] = u_art(
                    s.uav_pos[idx, 0], s.uav_vel[idx, 0], s.target_pos[idx], s.target_vel[idx],
                    s.obstacle_pos[idx], s.obstacle_radius[idx] + env.uav_model.body_radius, mask,
                    gp, scaled=law in ("pf_scaled", "pfpn", "true_pn"),
                )  # fmt: skip
            energy.append(np.where(first == 0, e, np.nan))
        for idx, pol in pols.values():
            act[idx] = pol(obs[idx])
        obs, _, term, trunc, info = env.step(act)
        new = (term | trunc) & (first == 0)
        if new.any():
            first[new] = info["outcome"][new]
            for k in res:
                res[k][new] = info[k][new]
        if progress is not None:
            progress.update(1)
        if (first != 0).all():
            break
    out = dict(outcome=first, **res)
    if record:
        out["traj"] = np.array(traj)
        out["target"] = np.array(targ)
        out["energy"] = np.array(energy)
    return out


def _env(n, cfg, **kw):
    params = InterceptParams(time_limit=cfg.time_limit)
    return InterceptVectorEnv(n, dt=cfg.dt, params=params, target_speed=cfg.target_speed, **kw)


def run_experiments(cfg: ThesisConfig | None = None, progress: bool = True) -> dict:
    """All four experiments (module docstring) as a dict of numpy results."""
    from tqdm import tqdm

    cfg = cfg or ThesisConfig()
    gp = cfg.guidance
    steps = int(round(cfg.time_limit / cfg.dt)) + 2
    out: dict = {"config": cfg}

    def bar(desc):
        return tqdm(total=steps, desc=desc, unit="step", disable=not progress, leave=False)

    # grid
    env = _env(len(GRID_LAWS), cfg, layout="grid49")
    with bar("grid49") as b:
        out["grid"] = _run(env, GRID_LAWS, gp, [cfg.seed] * len(GRID_LAWS), b, record=True)
    out["grid"]["laws"] = GRID_LAWS
    out["grid"]["obstacles"] = np.asarray(LAYOUTS["grid49"].obstacles)

    # Monte Carlo: world index = law * (12 * 50) + density * 50 + offset
    nd, no = len(cfg.densities), cfg.n_offsets
    dens = np.repeat(np.asarray(cfg.densities, np.float64), no)
    xs = np.tile(np.arange(no) * cfg.start_step, nd)
    starts = np.column_stack([xs, np.zeros(nd * no), np.full(nd * no, 2.0)])
    laws = ["pf"] * (nd * no) + ["pfpn"] * (nd * no)
    seeds = [cfg.seed + 1000 + i for i in range(nd * no)] * 2
    env = _env(
        2 * nd * no, cfg, layout="random", density=np.tile(dens, 2),
        uav_start=np.tile(starts, (2, 1)), target_motion=cfg.mc_motion,
    )  # fmt: skip
    t0 = _time.perf_counter()
    with bar(f"Monte Carlo ({2 * nd * no} runs)") as b:
        mc = _run(env, laws, gp, seeds, b)
    mc["wall_s"] = _time.perf_counter() - t0
    mc["density"] = dens
    mc["start_x"] = xs
    out["mc"] = mc

    # obstacle-free, constant velocity: ratio to the analytic bound
    n = no * len(ALL_LAWS)
    xs_free = np.tile(np.arange(no) * cfg.start_step, len(ALL_LAWS))
    st = np.column_stack([xs_free, np.zeros(n), np.full(n, 2.0)])
    env = _env(
        n, cfg, layout="random", density=0.0,
        uav_start=st, target_motion="constant",
    )  # fmt: skip
    with bar("obstacle-free") as b:
        free_seeds = [cfg.seed + 5000 + (i % no) for i in range(n)]
        free = _run(env, np.repeat(ALL_LAWS, no).tolist(), gp, free_seeds, b)
    sc = LAYOUTS["random"]
    v0 = np.asarray(sc.target_velocity, np.float64)
    v0 = v0 / np.linalg.norm(v0) * cfg.target_speed
    free["bound"] = intercept_time_bound(st[:, :2], np.asarray(sc.target_start), v0, gp.speed_max)
    free["laws"] = np.repeat(ALL_LAWS, no)
    out["free"] = free

    # failure scenarios
    fails = {}
    for name in FAILURE_SCENARIOS:
        env = InterceptVectorEnv(
            len(ALL_LAWS), layout=name, dt=cfg.dt, params=InterceptParams(time_limit=120.0)
        )
        with bar(name) as b:
            fails[name] = _run(env, ALL_LAWS, gp, [cfg.seed] * len(ALL_LAWS), b, record=True)
        fails[name]["obstacles"] = np.asarray(LAYOUTS[name].obstacles).reshape(-1, 3)
    out["failures"] = fails
    return out


def _fmt(x, nd=1):
    return "-" if not np.isfinite(x) else f"{x:.{nd}f}"


def write_report(res: dict, out_dir) -> list:
    """Write ``results.md`` and the plots into ``out_dir``; returns the paths written."""
    from pathlib import Path

    from ..render import plots

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cfg: ThesisConfig = res["config"]
    gp = cfg.guidance
    g, mc, free, fails = res["grid"], res["mc"], res["free"], res["failures"]
    lines = ["# Thesis chapter 6 reproduced with the scripted guidance baselines", ""]
    lines += [
        "Generated by `scripts/reproduce_thesis.py` (`iarc-gym reproduce-thesis`). The UAV is",
        "the kinematic model (6 m/s, 4.06 m/s^2 horizontal, 0.4 s lag, 0.3 m radius); the",
        "env is `iarc_gym/Intercept-v0`; the step is "
        f"{cfg.dt} s; runs are truncated at {cfg.time_limit:.0f} s.",
        "",
        "## Chosen target speed and gains (the thesis gives none)",
        "",
        f"- target speed {cfg.target_speed} m/s; Monte Carlo target motion: {cfg.mc_motion}",
        f"- k_att {gp.k_att} 1/s, k_vel {gp.k_vel}, k_rep {gp.k_rep} m^3/s, "
        f"rho {gp.rho} m (from the obstacle's surface, grown by the UAV radius), "
        f"d_min {gp.d_min} m",
        f"- top commanded speed {gp.speed_max} m/s, t_alt {gp.t_alt} m, t_rho {gp.t_rho} m, "
        f"true-PN gain N = {gp.nav_gain}",
        "",
        "## Grid scenario (49 obstacles, 7 x 7, 5 m spacing)",
        "",
        "| law | thesis time (s) | thesis ratio to pf | our outcome | our time (s) "
        "| our ratio to pf | path (m) | min clearance (m) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    laws = list(g["laws"])
    t_pf = g["time"][laws.index("pf")]
    for i, law in enumerate(laws):
        th = THESIS_GRID_TIMES.get(law, np.nan)
        ok = g["outcome"][i] == Outcome.RENDEZVOUS
        t = g["time"][i]
        lines.append(
            f"| {law} | {_fmt(th, 2)} | {_fmt(th / THESIS_GRID_TIMES['pf'], 3)} | "
            f"{Outcome(g['outcome'][i]).name.lower()} | {_fmt(t)} | "
            f"{_fmt(t / t_pf, 3) if ok else '-'} | {_fmt(g['path_length'][i])} | "
            f"{_fmt(g['min_clearance'][i], 2)} |"
        )
    # Monte Carlo
    n = len(mc["density"])
    o_pf, o_pn = mc["outcome"][:n], mc["outcome"][n:]
    t_pf, t_pn = mc["time"][:n], mc["time"][n:]
    both = (o_pf == Outcome.RENDEZVOUS) & (o_pn == Outcome.RENDEZVOUS)
    imp = (t_pf - t_pn) / t_pf * 100.0
    lines += [
        "",
        f"## Monte Carlo ({2 * n} runs: {len(cfg.densities)} densities x {cfg.n_offsets} "
        f"starts x 2 laws) in {mc['wall_s']:.1f} s",
        "",
        "Thesis: the combined law is 15-25% faster than PF alone, about 20% at every "
        "density; the mean time rises with density.",
        "",
        f"Over the {int(both.sum())} pairs where both laws rendezvous: improvement "
        f"(pf - pfpn) / pf: mean {np.mean(imp[both]):.1f}%, median "
        f"{np.median(imp[both]):.1f}%, 10-90% range {np.percentile(imp[both], 10):.1f} to "
        f"{np.percentile(imp[both], 90):.1f}%; pfpn faster in "
        f"{np.mean(imp[both] > 0) * 100:.0f}% of them.",
        "",
        "| density (1/m^2) | obstacles | pf success | pfpn success | pf mean time (s) "
        "| pfpn mean time (s) | mean improvement (%) | pf obstacle / crash "
        "| pfpn obstacle / crash |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    sc = LAYOUTS["random"]
    x0, y0, x1, y1 = sc.random_region
    for d in cfg.densities:
        m = mc["density"] == d
        mb = m & both
        lines.append(
            f"| {d:.4f} | {int(round(d * (x1 - x0) * (y1 - y0)))} | "
            f"{np.mean(o_pf[m] == 1) * 100:.0f}% | {np.mean(o_pn[m] == 1) * 100:.0f}% | "
            f"{_fmt(np.mean(t_pf[mb]) if mb.any() else np.nan)} | "
            f"{_fmt(np.mean(t_pn[mb]) if mb.any() else np.nan)} | "
            f"{_fmt(np.mean(imp[mb]) if mb.any() else np.nan)} | "
            f"{int((o_pf[m] == 3).sum())} / {int((o_pf[m] == 2).sum())} | "
            f"{int((o_pn[m] == 3).sum())} / {int((o_pn[m] == 2).sum())} |"
        )
    # bound
    lines += [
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
    ratios = {}
    for law in ALL_LAWS:
        m = free["laws"] == law
        ok = m & (free["outcome"] == Outcome.RENDEZVOUS)
        r = free["time"][ok] / free["bound"][ok]
        ratios[law] = r
        lines.append(
            f"| {law} | {np.mean(free['outcome'][m] == 1) * 100:.0f}% | "
            f"{_fmt(np.mean(free['time'][ok]) if ok.any() else np.nan)} | "
            f"{_fmt(np.mean(free['bound'][m]))} | "
            f"{_fmt(np.mean(r) if r.size else np.nan, 3)} | "
            f"{_fmt(np.max(r) if r.size else np.nan, 3)} |"
        )
    # failures
    lines += [
        "",
        "## Named failure scenarios (120 s limit)",
        "",
        "Outcome and time (s) of each law; `timeout` means the UAV never reached the target.",
        "",
        "| scenario | " + " | ".join(ALL_LAWS) + " |",
        "| --- |" + " --- |" * len(ALL_LAWS),
    ]
    for name, f in fails.items():
        cells = [
            f"{Outcome(o).name.lower()} {t:.1f}"
            for o, t in zip(f["outcome"], f["time"], strict=True)
        ]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += ["", "Scenarios:", ""]
    lines += [f"- `{name}`: {LAYOUTS[name].doc}" for name in fails]
    lines += [
        "",
        "## Figures",
        "",
        "- `grid_paths.png`: the four variants' paths in the grid (figures 6.1-6.5)",
        "- `grid_energy.png`: U_art over time (figures 6.6, 6.7)",
        "- `mc_scatter.png`: time to contact, pf against pfpn (figure 6.9)",
        "- `mc_improvement.png`: histogram of the percentage improvement (figure 6.10)",
        "- `mc_density.png`: mean time to contact against density (figure 6.11)",
        "- `failure_paths.png`: every law in each failure scenario",
        "",
    ]
    paths = [out_dir / "results.md"]
    paths[0].write_text("\n".join(lines))
    paths += plots.thesis_figures(res, out_dir)
    res["ratios"] = ratios
    res["improvement"] = imp[both]
    return paths
