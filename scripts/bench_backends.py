"""Benchmark throughput on each backend: episodes/s against workers, and Ray's overhead.

    python scripts/bench_backends.py [--env Intercept-v0] [--policy pfpn] [--episodes 2000]
        [--chunk-size 32] [--workers 1,2] [--backends serial,processes,ray,ray_running]
        [--repeat 1] [--noop | --startup]

Runs the same ``--episodes`` seeds of the dev set through
:func:`iarc_gym.evaluation.backends.run_chunks` on each backend and worker count, the
pool's or Ray's start included (what a user waits for), checks that every run gives the
serial rows (the latency columns aside), and prints one line per run (wall time,
episodes/s, speed-up over serial) and, per worker count, the ratio of Ray's wall time to
the processes backend's. With ``--repeat R`` each figure is the best of R runs, made in R
rounds of every backend and worker count in turn (so that a machine whose speed drifts
slows every figure alike), and each round's times are printed, with the median and the
range of Ray's ratio to processes within a round.

Two Ray figures: ``ray`` starts a local Ray of ``workers`` CPUs in the call and stops it
at the end (``iarc-gym benchmark --backend ray`` on a machine without one), and
``ray_running`` runs on a local Ray of as many CPUs that was started before the clock
(as a cluster is used: ``ray start --head``, then ``--ray-address``), the first run on
it, so its workers' start is timed; Ray's start and stop are not.

``--noop`` replaces the episodes by a job that returns one empty row per seed at once:
what remains is each backend's cost per chunk (start, scheduling, moving the rows back),
printed as chunks/s, the figure that bounds how far a driver scales.

``--startup`` times a cold local Ray alone, per worker count: its start, a first task on
each CPU, its stop (medians of ``--repeat`` rounds), started as the ray backend starts
one (``lean``: without the autoscaler's monitor and the log monitor) and as a plain
``ray.init(num_cpus=N)`` starts one.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")

TIMED = ("latency_mean_ms", "latency_p99_ms")


def _untimed(rows):
    """The rows without their timings, each value as its repr (so NaN equals NaN and
    equal means the same bits, as in the CSV files)."""
    return [{k: repr(v) for k, v in r.items() if k not in TIMED} for r in rows]


def _noop(policy, seeds, first_index=0, progress=None):
    """A job that runs nothing: one row per seed (the size of a real row, 18 values)."""
    return [{"policy": policy, "seed": s, **{f"v{i}": 0.0 for i in range(16)}} for s in seeds]


RUNNING = "ray_running"


def _pid(_):
    return os.getpid()


def _startup(workers: list[int], repeat: int) -> None:
    """Print the medians of a cold local Ray's start, first tasks and stop (module
    docstring, ``--startup``)."""
    import ray

    from iarc_gym.evaluation.backends import _DRIVER, disconnect_ray, start_local_ray

    def plain(cpus):  # as the backend joins a Ray, with ray.init's own start
        ray.init(num_cpus=cpus, include_dashboard=False, **_DRIVER)

    starts = {"lean": start_local_ray, "ray.init": plain}
    for w in workers:
        took = {name: [] for name in starts}
        for _ in range(repeat):
            for name, start in starts.items():  # in turn, as the rounds of main()
                t0 = time.perf_counter()
                start(w)
                t1 = time.perf_counter()
                task = ray.remote(num_cpus=1)(_pid)
                ray.get([task.remote(i) for i in range(w)])
                t2 = time.perf_counter()
                disconnect_ray(ray)
                took[name].append((t1 - t0, t2 - t1, time.perf_counter() - t2))
        for name, runs in took.items():
            start_s, tasks_s, stop_s = (statistics.median(x) for x in zip(*runs, strict=True))
            print(
                f"{name:8s} workers {w:3d}: start {start_s:5.2f} s, first tasks "
                f"{tasks_s:5.2f} s, stop {stop_s:5.2f} s, in all "
                f"{statistics.median(sum(r) for r in runs):5.2f} s "
                f"(median of {repeat})"
            )


def main() -> None:
    from iarc_gym.evaluation.backends import (
        DEFAULT_CHUNK_SIZE,
        connect_ray,
        disconnect_ray,
        plan_chunks,
        run_chunks,
    )
    from iarc_gym.evaluation.run import EpisodeJob
    from iarc_gym.seeds import seed_set

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="Intercept-v0")
    ap.add_argument("--policy", default="pfpn")
    ap.add_argument("--episodes", type=int, default=2000)
    ap.add_argument("--chunk-size", type=int, default=DEFAULT_CHUNK_SIZE)
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    ap.add_argument("--backends", default="serial,processes,ray,ray_running")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--noop", action="store_true", help="time the backends' cost per chunk")
    ap.add_argument("--startup", action="store_true", help="time a cold local Ray alone")
    args = ap.parse_args()
    workers = [int(w) for w in args.workers.split(",")]
    if args.startup:
        return _startup(workers, args.repeat)
    backends = args.backends.split(",")
    unknown = set(backends) - {"serial", "processes", "ray", RUNNING}
    if unknown:
        ap.error(f"unknown backends {sorted(unknown)}; valid: serial, processes, ray, {RUNNING}")
    job = _noop if args.noop else EpisodeJob(env=args.env, batch=args.chunk_size)
    chunks = plan_chunks([args.policy], seed_set("dev", args.episodes), args.chunk_size)
    job(args.policy, list(chunks[0].seeds[:1]))  # compile (cached) before timing
    what = "no-op job" if args.noop else f"{args.env}, {args.policy}"
    print(
        f"{what}: {args.episodes} episodes in {len(chunks)} chunks of "
        f"{args.chunk_size}; {os.cpu_count()} CPUs, load average "
        f"{os.getloadavg()[0]:.1f}"
    )
    runs = [(b, w) for b in backends for w in ([None] if b == "serial" else workers)]
    reference, rounds = None, []  # rounds: {(backend, workers): wall time, s}
    for r in range(args.repeat):  # rounds of every run, so that a drift in speed hits all
        timed = {}
        for backend, w in runs:
            # ray_running: a local Ray of w CPUs, started as the backend starts one
            ray = connect_ray(w, None)[0] if backend == RUNNING else None
            kw = dict(backend="ray") if ray else dict(backend=backend, workers=w)
            t0 = time.perf_counter()
            out = sorted(
                ((c.first_index, rows) for c, rows in run_chunks(job, chunks, **kw)),
                key=lambda x: x[0],
            )
            timed[backend, w] = time.perf_counter() - t0
            if ray:
                disconnect_ray(ray)
            rows = _untimed([r for _, rs in out for r in rs])
            reference = reference or rows
            if rows != reference:
                raise SystemExit(f"{backend} with {w} workers gave other rows than serial")
        rounds.append(timed)
        if args.repeat > 1:
            each = ", ".join(f"{b} {w or 1}: {t:.2f} s" for (b, w), t in timed.items())
            print(f"round {r + 1}: {each}", flush=True)
    walls = {k: min(t[k] for t in rounds) for k in runs}
    for backend, w in runs:
        best = walls[backend, w]
        base = walls.get(("serial", None))
        speed = f", x{base / best:.2f} serial" if base else ""
        print(
            f"{backend:11s} workers {w or 1:3d}: {best:8.2f} s, "
            f"{args.episodes / best:8.1f} episodes/s, {len(chunks) / best:8.1f} "
            f"chunks/s{speed}"
        )
    for w in workers:
        for ray_backend in ("ray", RUNNING):
            if (ray_backend, w) in walls and ("processes", w) in walls:
                ratio = walls[ray_backend, w] / walls["processes", w]
                paired = sorted(t[ray_backend, w] / t["processes", w] for t in rounds)
                spread = ""
                if len(rounds) > 1:
                    spread = (
                        f"; round by round {100 * (statistics.median(paired) - 1):+.1f}% "
                        f"(median; {100 * (paired[0] - 1):+.1f}% to "
                        f"{100 * (paired[-1] - 1):+.1f}%)"
                    )
                print(
                    f"{ray_backend} / processes wall time, {w} workers: {ratio:.3f} "
                    f"({100 * (ratio - 1):+.1f}%, best against best){spread}"
                )
    print("every run gave the serial rows")


if __name__ == "__main__":
    main()
