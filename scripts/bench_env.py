"""Benchmark of the Mission 7 envs (prints figures; asserts nothing).

    python scripts/bench_env.py                 # speed and memory, with anchors
    python scripts/bench_env.py --uav-model x8  # every row with the X8 model
    python scripts/bench_env.py --repeat 3      # each row 3 times: median and range
    python scripts/bench_env.py --exits         # exits per 10-minute run with no UAV

Speed mode: steps per second of Mission7a-v0 through ``gym.make`` (random actions, resets
included), of the native vector env at 1, 64, 1024 and 4096 worlds (env-steps per
second), and of Mission 7b matches (1 and 1024 at once, both UAVs acting; match-steps per
second), each in a fresh process whose peak resident memory is reported; two more rows
(single env and the largest vector env) use the other UAV model (``x8`` by default).
The limit probe ("bare tick") runs the vehicle's and the world's kernels alone on the
largest batch (no env: no rewards, observations, infos or checks; ended worlds reset), the
most the vector env could reach. Where installed, the same run measures the anchors of
``docs/ecosystem.md`` ("Reference speeds": mpe2 simple_tag, VMAS simple_tag on the CPU,
Gymnasium CartPole-v1) and prints the ratios. ``--repeat N`` runs every row N times and
prints the median and the range (the machine's load average is printed with them).

Exits mode: the mean number of targets that leave through the green line and through
the other edges in a 10-minute run with no UAV, over ``--seeds`` seeded worlds per preset.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np

ENV_ID = "iarc_gym/Mission7a-v0"


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _timed(step, seconds: float, min_steps: int) -> tuple[int, float]:
    n, t0 = 0, time.perf_counter()
    while True:
        step(n)
        n += 1
        el = time.perf_counter() - t0
        if n >= min_steps and el >= seconds:
            return n, el


def case_single(args) -> dict:
    import gymnasium as gym

    import iarc_gym  # noqa: F401

    env = gym.make(ENV_ID, uav_model=args.uav_model)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (4096, 3)).astype(np.float32)
    for i in range(200):  # compile and warm up
        _, _, te, tr, _ = env.step(actions[i])
        if te or tr:
            env.reset()
    base = _rss_mb()
    episodes = [0]

    def step(i):
        _, _, te, tr, _ = env.step(actions[i & 4095])
        if te or tr:
            episodes[0] += 1
            env.reset()

    n, el = _timed(step, args.seconds, 1000)
    return {
        "steps_per_s": n / el,
        "rss_mb": _rss_mb(),
        "base_rss_mb": base,
        "episodes": episodes[0],
    }


def case_vector(args) -> dict:
    import gymnasium as gym

    import iarc_gym  # noqa: F401

    venv = gym.make_vec(
        ENV_ID, num_envs=args.n, vectorization_mode="vector_entry_point", uav_model=args.uav_model
    )
    venv.reset(seed=0)
    bank = np.random.default_rng(0).uniform(-1, 1, (16, args.n, 3)).astype(np.float32)
    for i in range(20):
        venv.step(bank[i % 16])
    base = _rss_mb()
    n, el = _timed(lambda i: venv.step(bank[i & 15]), args.seconds, 20)
    return {"steps_per_s": n * args.n / el, "rss_mb": _rss_mb(), "base_rss_mb": base}


def case_matches(args) -> dict:
    from iarc_gym.multiagent import Mission7bMatches

    m = Mission7bMatches(args.n, uav_model=args.uav_model)
    for i in range(args.n):
        m.seed(i, i)
    m.reset()
    bank = np.random.default_rng(0).uniform(-1, 1, (16, 2, args.n, 3))

    def step(i):
        a = bank[i & 15]
        m.set_actions({"uav_0": a[0], "uav_1": a[1]})
        m.step()
        m.observe()
        done = m.terminated() | m.truncated()
        if done.any():
            m.reset(done)

    for i in range(20):
        step(i)
    base = _rss_mb()
    n, el = _timed(step, args.seconds, 20)
    return {"steps_per_s": n * args.n / el, "rss_mb": _rss_mb(), "base_rss_mb": base}


def case_tick(args) -> dict:
    from iarc_gym.sim import World
    from iarc_gym.vehicle import make_uav_model

    n, dt = args.n, 0.1
    uav = make_uav_model(args.uav_model)
    w = World(n, 1, uav_radius=uav.body_radius, extra_size=uav.extra_size)
    s, rngs = w.state, [np.random.default_rng(i) for i in range(n)]
    w.reset(rngs=rngs)
    uav.reset(np.ones(n, np.bool_), s.uav_pos, s.uav_vel, s.uav_extra)
    bank = np.random.default_rng(0).uniform(-1, 1, (16, n, 1, 3))
    cmds = [uav.command_from_action(a) for a in bank]
    active = np.ones(n, np.bool_)

    def step(i):
        uav.step(
            s.uav_pos, s.uav_vel, s.uav_extra, cmds[i & 15], floor=s.uav_floor, active=active, dt=dt
        )
        w.step(dt, active)
        done = w.done
        if done.any():
            w.reset(done, rngs=rngs)
            uav.reset(done, s.uav_pos, s.uav_vel, s.uav_extra)

    for i in range(20):
        step(i)
    base = _rss_mb()
    k, el = _timed(step, args.seconds, 20)
    return {"steps_per_s": k * n / el, "rss_mb": _rss_mb(), "base_rss_mb": base}


def case_cartpole(args) -> dict:
    import gymnasium as gym

    env = gym.make("CartPole-v1")
    env.reset(seed=0)

    def step(i):
        _, _, te, tr, _ = env.step(i & 1)
        if te or tr:
            env.reset()

    n, el = _timed(step, args.seconds, 1000)
    return {"steps_per_s": n / el, "rss_mb": _rss_mb()}


def case_mpe2(args) -> dict:
    try:
        from mpe2 import simple_tag_v4 as simple_tag
    except ImportError:
        from mpe2 import simple_tag_v3 as simple_tag

    env = simple_tag.parallel_env(max_cycles=10**9, continuous_actions=False)
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def step(i):
        env.step({a: int(rng.integers(5)) for a in env.agents})

    n, el = _timed(step, args.seconds, 200)
    return {"steps_per_s": n / el, "rss_mb": _rss_mb()}


def case_vmas(args) -> dict:
    import torch
    import vmas

    torch.set_num_threads(os.cpu_count() or 1)
    env = vmas.make_env(
        "simple_tag", num_envs=args.n, device="cpu", continuous_actions=True, seed=0
    )
    env.reset()

    def step(i):
        actions = [env.get_random_action(agent) for agent in env.agents]
        env.step(actions)

    n, el = _timed(step, args.seconds, 5)
    return {"steps_per_s": n * args.n / el, "rss_mb": _rss_mb()}


CASES = {
    "single": case_single,
    "vector": case_vector,
    "matches": case_matches,
    "tick": case_tick,
    "cartpole": case_cartpole,
    "mpe2": case_mpe2,
    "vmas": case_vmas,
}


def run_case(case: str, seconds: float, n: int = 1, uav_model: str = "kinematic"):
    """The median of ``REPEAT`` runs of a case, each in a fresh process (with ``runs``, the
    steps per second of each)."""
    runs = [_run_once(case, seconds, n, uav_model) for _ in range(REPEAT)]
    ok = [r for r in runs if "error" not in r]
    if not ok:
        return runs[0]
    ok.sort(key=lambda r: r["steps_per_s"])
    out = dict(ok[len(ok) // 2])
    out["runs"] = [r["steps_per_s"] for r in ok]
    return out


REPEAT = 1


def _run_once(
    case: str, seconds: float, n: int = 1, uav_model: str = "kinematic", env: dict | None = None
):
    cmd = [
        sys.executable,
        __file__,
        "--case",
        case,
        "--n",
        str(n),
        "--seconds",
        str(seconds),
        "--uav-model",
        uav_model,
    ]
    res = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if res.returncode != 0:
        tail = res.stderr.strip().splitlines()[-1:] or ["?"]
        return {"error": tail[0]}
    return json.loads(res.stdout.strip().splitlines()[-1])


def installed(module: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(module) is not None


BUSY_WORLDS = 32
"""Worlds of the vector env stepped beside busy cores (``--busy``)."""


def busy_rows(args) -> dict:
    """The vector env of :data:`BUSY_WORLDS` worlds (a parallel kernel) while a busy loop
    runs on every core, its threads waiting actively (``OMP_WAIT_POLICY=ACTIVE``) and as
    the package has them wait (passively: ``iarc_gym._jit``)."""
    loops = [
        subprocess.Popen([sys.executable, "-c", "while True: pass"])
        for _ in range(os.cpu_count() or 1)
    ]
    try:
        out = {}
        for policy in ("ACTIVE", "PASSIVE"):
            env = dict(os.environ, OMP_WAIT_POLICY=policy)
            runs = [
                _run_once("vector", args.seconds, BUSY_WORLDS, args.uav_model, env)
                for _ in range(REPEAT)
            ]
            ok = sorted((r for r in runs if "error" not in r), key=lambda r: r["steps_per_s"])
            row = dict(ok[len(ok) // 2], runs=[r["steps_per_s"] for r in ok]) if ok else runs[0]
            out[f"vector env, {BUSY_WORLDS} worlds, busy cores, {policy.lower()} wait"] = row
        return out
    finally:
        for p in loops:
            p.kill()
            p.wait()


def speed_mode(args) -> None:
    global REPEAT
    REPEAT = args.repeat
    print(
        f"Mission7a-v0 speed ({os.cpu_count()} cores, uav_model={args.uav_model}, "
        f"random actions, {args.seconds:g} s per row, median of {REPEAT}; load average "
        f"{' '.join(f'{x:.2f}' for x in os.getloadavg())})"
    )
    rows = []
    single = run_case("single", args.seconds, 1, args.uav_model)
    rows.append(("gym.make single env", single))
    vec = {}
    for n in args.worlds:
        vec[n] = run_case("vector", args.seconds, n, args.uav_model)
        rows.append((f"vector env, {n} worlds", vec[n]))
    other = "x8" if args.uav_model != "x8" else "kinematic"
    if not args.no_other_model:
        x8_single = run_case("single", args.seconds, 1, other)
        rows.append((f"gym.make single env, uav_model={other}", x8_single))
        x8_vec = run_case("vector", args.seconds, max(args.worlds), other)
        rows.append((f"vector env, {max(args.worlds)} worlds, uav_model={other}", x8_vec))
    tick = run_case("tick", args.seconds, max(args.worlds), args.uav_model)
    rows.append((f"limit probe: bare tick, {max(args.worlds)} worlds", tick))
    matches = {}
    for n in (1, 1024):
        matches[n] = run_case("matches", args.seconds, n, args.uav_model)
        rows.append((f"mission7b matches, {n} at once", matches[n]))
    busy = busy_rows(args) if args.busy else {}
    rows += list(busy.items())
    anchors = {"cartpole": run_case("cartpole", args.seconds)}
    rows.append(("anchor: CartPole-v1 single", anchors["cartpole"]))
    if installed("mpe2"):
        anchors["mpe2"] = run_case("mpe2", args.seconds)
        rows.append(("anchor: mpe2 simple_tag", anchors["mpe2"]))
    vmas = {}
    if installed("vmas"):
        for n in args.worlds:
            vmas[n] = run_case("vmas", args.seconds, n)
            rows.append((f"anchor: VMAS simple_tag CPU, {n} worlds", vmas[n]))
    print(
        f"{'case':42s} {'steps/s':>14s} {'peak RSS MB':>12s} {'after warm-up MB':>17s}"
        f"  {'range' if REPEAT > 1 else ''}"
    )
    for name, r in rows:
        if "error" in r:
            print(f"{name:42s} {'error: ' + r['error'][:60]}")
            continue
        base = r.get("base_rss_mb")
        spread = ""
        if len(r.get("runs", ())) > 1:
            spread = f"  {min(r['runs']):,.0f} - {max(r['runs']):,.0f}"
        print(
            f"{name:42s} {r['steps_per_s']:14,.0f} {r['rss_mb']:12.0f} "
            f"{'' if base is None else f'{base:.0f}':>17s}{spread}"
        )

    def ratio(a, b):
        if "steps_per_s" in a and "steps_per_s" in b:
            return a["steps_per_s"] / b["steps_per_s"]
        return float("nan")

    print("\nratios (same run)")
    if "mpe2" in anchors:
        print(
            f"  single env / mpe2 simple_tag:          {ratio(single, anchors['mpe2']):8.1f}x"
            "  (target >= 25x)"
        )
    print(
        f"  single env / CartPole-v1:              {ratio(single, anchors['cartpole']):8.2f}x"
        "  (target >= 0.5)"
    )
    for n in args.worlds:
        if n in vmas:
            print(f"  vector {n:5d} / VMAS simple_tag {n:5d}:  {ratio(vec[n], vmas[n]):8.1f}x")
    if busy:
        a, p = busy.values()
        print(
            f"  busy cores, {BUSY_WORLDS} worlds: passive / active wait: {ratio(p, a):8.1f}x"
            "  (the default against OpenMP's)"
        )
    top = max(args.worlds)
    print(
        f"  vector {top} / bare tick {top}:        {ratio(vec[top], tick):8.2f}x  (target >= 0.6)"
    )
    if 4096 in vec and "steps_per_s" in vec[4096]:
        print(
            f"  vector 4096: {vec[4096]['steps_per_s']:,.0f} env-steps/s in "
            f"{vec[4096]['rss_mb']:.0f} MB (target >= 1,000,000 and < 200 MB; x8: >= 200,000)"
        )


def exits_mode(args) -> None:
    from tqdm import tqdm

    from iarc_gym.rules import PRESETS
    from iarc_gym.sim import World

    print(f"Exits per 10-minute run with no UAV, {args.seeds} seeds per preset (dt 0.1 s)")
    print(f"{'preset':12s} {'green':>8s} {'other':>8s} {'green sd':>9s} {'other sd':>9s}")
    for name, rules in PRESETS.items():
        w = World(args.seeds, n_uavs=0, rules=rules)
        w.reset(rngs=[np.random.default_rng(s) for s in range(args.seeds)])
        steps = round(rules.time_limit / 0.1)
        for _ in tqdm(range(steps), desc=name, leave=False, disable=args.quiet):
            w.step(0.1)
        green = w.state.edge_exits[:, 0]
        other = w.state.edge_exits[:, 1:].sum(axis=1)
        print(
            f"{name:12s} {green.mean():8.2f} {other.mean():8.2f} {green.std():9.2f} "
            f"{other.std():9.2f}"
        )
    print(
        "reference (docs/rules.md, Reference figures): C simulator, firmware noise "
        "~0.3 green / ~0.8 other; "
        "+/-20 deg noise ~0.5 / ~1.5; other simulators 1.2 / 4.5"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--exits", action="store_true", help="exits mode")
    ap.add_argument(
        "--busy",
        action="store_true",
        help=f"add the rows of {BUSY_WORLDS} worlds beside a busy loop on every "
        "core, the threads waiting actively and passively",
    )
    ap.add_argument("--seeds", type=int, default=200, help="worlds per preset (exits mode)")
    ap.add_argument("--seconds", type=float, default=4.0, help="time per speed row")
    ap.add_argument("--worlds", type=int, nargs="+", default=[1, 64, 1024, 4096])
    ap.add_argument("--uav-model", default="kinematic")
    ap.add_argument(
        "--no-other-model",
        action="store_true",
        help="skip the rows of the other UAV model (x8 or kinematic)",
    )
    ap.add_argument("--repeat", type=int, default=1, help="runs per row (median and range)")
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--case", choices=sorted(CASES), help=argparse.SUPPRESS)
    ap.add_argument("--n", type=int, default=1, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.case:
        print(json.dumps(CASES[args.case](args)))
    elif args.exits:
        exits_mode(args)
    else:
        speed_mode(args)


if __name__ == "__main__":
    main()
