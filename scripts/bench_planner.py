"""Benchmark of the greedy planner: the compiled kernel against the numpy reference
(prints figures; asserts nothing).

    python scripts/bench_planner.py               # batch 1, 64 and 1024
    python scripts/bench_planner.py --repeat 3    # each row 3 times: median and range

Both forms decide on the same recorded Mission7a-v0 observations in the same run
(``GreedyPlanner.command``, one compiled call, and ``GreedyPlanner.reference_command``,
numpy): the observations of a run flown by the planner, replayed in order so that its
memory (the target it works on) sees them as in flight. Batch 1: the time of each call,
median and 99th percentile. Batch 64 and 1024: the time per world of a call (its median
over the recorded steps), with the kernel the planner picks (serial below
``GreedyPlanner.parallel_threshold`` worlds, else a thread per core) and, for the kernel,
both forms. The ratios are the reference's time over the kernel's. Last, the look-ahead planner
(``planner_lookahead``, its copies flown by the compiled planner and the compiled world)
with a 20 s horizon (one reversal cycle) spread over the calls of its 2 s replan
(``LookaheadParams(horizon=20, spread=True)``): the time of each of its decisions on one
Mission7a-v0 run, median and 99th percentile. The machine's load average is printed
before and after.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from iarc_gym.checks import arg_count

ENV_ID = "iarc_gym/Mission7a-v0"


def _record(n: int, steps: int) -> tuple[object, list[np.ndarray]]:
    """A vector env of n worlds flown by the planner for ``steps`` steps: (the env, the
    observations it saw, float32 (n, size) each)."""
    import gymnasium as gym

    import iarc_gym  # noqa: F401
    from iarc_gym.planning import GreedyPlanner

    venv = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point")
    pol = GreedyPlanner(venv)
    obs, _ = venv.reset(seed=list(range(n)))
    seen = []
    for _ in range(steps):
        obs = pol.view.check(obs)
        seen.append(obs.copy())
        obs, *_ = venv.step(pol(obs))
    return venv, seen


def _per_call(fn, seen: list[np.ndarray]) -> np.ndarray:
    """Seconds of each call of ``fn`` on the recorded observations, in order."""
    out = np.empty(len(seen))
    for i, o in enumerate(seen):
        t0 = time.perf_counter()
        fn(o)
        out[i] = time.perf_counter() - t0
    return out


def _lookahead(calls: int) -> np.ndarray:
    """Seconds of each of ``calls`` decisions of the look-ahead planner (20 s horizon,
    spread) flying one Mission7a-v0 run (after 30 calls to warm up)."""
    import gymnasium as gym

    from iarc_gym import agents
    from iarc_gym.planning import LookaheadParams

    env = gym.make(ENV_ID)
    pol = agents.make("planner_lookahead", env, params=LookaheadParams(horizon=20.0, spread=True))
    obs, _ = env.reset(seed=0)
    out = np.empty(calls)
    for i in range(-30, calls):
        t0 = time.perf_counter()
        act = pol(obs)
        if i >= 0:
            out[i] = time.perf_counter() - t0
        obs, _, te, tr, _ = env.step(act)
        if te or tr:
            obs, _ = env.reset()
    return out


def _planners(venv, threshold: int | None = None):
    from iarc_gym.planning import GreedyPlanner

    pol = GreedyPlanner(venv)
    if threshold is not None:
        pol.parallel_threshold = threshold
    return pol


def bench(repeat: int) -> None:
    rows: dict[str, list[float]] = {}

    def add(name: str, value: float) -> None:
        rows.setdefault(name, []).append(value)

    venv1, seen1 = _record(1, 600)
    big = {n: _record(n, 30 if n <= 64 else 8) for n in (64, 1024)}
    for _ in range(repeat):
        for form in ("kernel", "reference"):
            pol = _planners(venv1)
            fn = pol.command if form == "kernel" else pol.reference_command
            _per_call(fn, seen1[:20])  # compile and warm up
            pol = _planners(venv1)
            fn = pol.command if form == "kernel" else pol.reference_command
            t = _per_call(fn, seen1)
            add(f"batch 1 {form} median us/call", 1e6 * float(np.median(t)))
            add(f"batch 1 {form} p99 us/call", 1e6 * float(np.quantile(t, 0.99)))
        for n, (venv, seen) in big.items():
            for form, threshold in (
                ("kernel", None),
                ("kernel serial", 1 << 62),
                ("kernel parallel", 1),
                ("reference", None),
            ):
                pol = _planners(venv, threshold)
                fn = pol.reference_command if form == "reference" else pol.command
                fn(seen[0])
                t = _per_call(fn, seen)
                add(f"batch {n} {form} us/world", 1e6 * float(np.median(t)) / n)

        la = _lookahead(400)
        add("lookahead 20 s spread median ms/call", 1e3 * float(np.median(la)))
        add("lookahead 20 s spread p99 ms/call", 1e3 * float(np.quantile(la, 0.99)))

    def fig(name: str) -> str:
        v = np.array(rows[name])
        if len(v) == 1:
            return f"{v[0]:10.2f}"
        return f"{np.median(v):10.2f} [{v.min():.2f}, {v.max():.2f}]"

    def ratio(ref: str, ker: str) -> str:
        return f"{np.median(rows[ref]) / np.median(rows[ker]):8.1f}x"

    print(f"{'row':44s} {'figure':>10s}   (median [range] over {repeat} repeats)")
    for name in rows:
        print(f"{name:44s} {fig(name)}")
    print("ratios (reference / kernel):")
    for stat in ("median us/call", "p99 us/call"):
        r = ratio(f"batch 1 reference {stat}", f"batch 1 kernel {stat}")
        print(f"  batch 1 {stat:34s} {r}")
    for n in big:
        r = ratio(f"batch {n} reference us/world", f"batch {n} kernel us/world")
        print(f"  batch {n} us/world{'':{27 - len(str(n))}s} {r}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--repeat", type=arg_count(100), default=1, help="runs of every row (median and range)"
    )
    args = ap.parse_args(argv)
    print(
        f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}; "
        f"{os.cpu_count()} CPUs"
    )
    bench(args.repeat)
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
