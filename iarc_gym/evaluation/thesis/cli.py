"""``iarc-gym reproduce-thesis``: the thesis' chapter 6 experiments (docs/guidance.md),
their report written to ``--out`` and a summary printed.

iarc-gym reproduce-thesis [--out baselines/thesis] [--target-speed 1.5] [--seed 0] [--quiet]
"""

from __future__ import annotations

import argparse

__all__ = ["add_parser", "cmd_reproduce_thesis"]


def cmd_reproduce_thesis(args: argparse.Namespace) -> int:
    import time

    from iarc_gym.evaluation.thesis import (
        ALL_LAWS,
        MC_LAWS,
        PAIRS,
        ThesisConfig,
        run_experiments,
        solved,
        write_report,
    )

    cfg = ThesisConfig(
        target_speed=args.target_speed,
        mc_motion=args.mc_motion,
        n_offsets=args.offsets,
        seed=args.seed,
        sweep_every=args.sweep_every,
        threads=args.threads,
    )
    t0 = time.perf_counter()
    res = run_experiments(cfg, progress=not args.quiet)
    paths = write_report(res, args.out)
    g, mc = res["grid"], res["mc"]
    print(f"target speed {cfg.target_speed} m/s; gains {cfg.guidance}")
    print("grid49 time to contact (s):")
    for law, o, t in zip(g["laws"], g["outcome"], g["time"], strict=True):
        print(f"  {law:14s} {t:7.1f}  ({'rendezvous' if o == 1 else 'outcome ' + str(int(o))})")
    n = len(mc["seeds"])
    print(f"Monte Carlo: {n} worlds x {len(MC_LAWS)} laws; failures counted at the time limit")
    for law in MC_LAWS:
        o = mc["laws"][law]["outcome"]
        print(f"  {law:14s} rendezvous {(o == 1).mean() * 100:5.1f}%, obstacle {(o == 3).sum()}")
    for a, b, _ in PAIRS:
        c = res["compare"][(a, b)]
        print(f"  {b} over {a}: {c['gain']:.1f}% (both rendezvous: {c['gain_both']:.1f}%)")
    print("obstacle-free time / analytic bound (mean):")
    for law, r in res["ratios"].items():
        print(f"  {law:14s} {r.mean() if r.size else float('nan'):.3f}")
    print("failure scenarios solved:")
    ok = solved(res)
    for law in ALL_LAWS:
        print(f"  {law:14s} {len(ok[law])} of {len(res['failures'])}: {', '.join(ok[law])}")
    print(f"wrote {len(paths)} files to {args.out} in {time.perf_counter() - t0:.1f} s")
    return 0


def add_parser(sub) -> argparse.ArgumentParser:
    """Register ``reproduce-thesis`` on the subcommands ``sub`` of the ``iarc-gym`` parser."""
    from iarc_gym.checks import arg_count, arg_number, arg_out

    r = sub.add_parser(
        "reproduce-thesis", help="run the thesis' chapter 6 experiments and write a report"
    )
    r.add_argument("--out", type=arg_out, default="baselines/thesis", help="output folder")
    r.add_argument("--target-speed", type=arg_number(0.0, 100.0), default=1.5, help="m/s")
    r.add_argument("--mc-motion", default="constant", choices=["constant", "random", "evasive"])
    r.add_argument("--offsets", type=arg_count(10_000), default=50, help="UAV starts per density")
    r.add_argument(
        "--seed", type=arg_count(2**31, low=0), default=0, help="base seed of the worlds"
    )
    r.add_argument(
        "--sweep-every",
        type=arg_count(10_000, low=0),
        default=5,
        help="the sensitivity sweep flies every N-th start (0: no sweep)",
    )
    r.add_argument(
        "--threads", type=arg_count(1024), default=1, help="threads of the batch kernels"
    )
    r.add_argument("--quiet", action="store_true", help="no progress bars")
    r.set_defaults(func=cmd_reproduce_thesis)
    return r
