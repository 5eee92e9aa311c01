"""The ``iarc-gym`` command line.

iarc-gym demo [--policy pfpn] [--seed 0] [--rules firmware] [--out demo.mp4]
iarc-gym reproduce-thesis [--out baselines/thesis] [--target-speed 1.5] [--seed 0] [--quiet]
iarc-gym versus --blue POLICY --red POLICY --episodes N [--out versus]
iarc-gym league [--policies A,B,...] [--seed-set eval] [--seeds 20] [--out league]
iarc-gym benchmark --policies A,B --episodes N --seed-set eval --out DIR [--backend ray]
iarc-gym train --algo ppo --env iarc_gym/Intercept-v0 --out DIR
iarc-gym tune --algo ppo --env iarc_gym/Intercept-v0 --samples 8 --steps 200000 --out DIR
iarc-gym sim-vehicle --personality arducopter --port 14550
iarc-gym fly --connect URL --policy NAME --allow-actuation [--hil]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["main"]


class _VideoWriter:
    """Frames written to ``path`` as they come (mp4 through OpenCV, gif through imageio),
    so that a long episode holds one frame in memory at a time."""

    def __init__(self, path: Path, fps: int) -> None:
        self.path, self.fps, self.frames = path, fps, 0
        self._cv = self._gif = None
        if path.suffix.lower() == ".gif":
            try:
                import imageio.v2 as imageio
            except ImportError as e:
                raise SystemExit(
                    "writing a gif needs imageio (pip install imageio); use --out demo.mp4"
                ) from e
            self._gif = imageio.get_writer(path, mode="I", duration=1.0 / fps, loop=0)

    def write(self, frame) -> None:
        if self._gif is not None:
            self._gif.append_data(frame)
        else:
            if self._cv is None:
                import cv2

                h, w = frame.shape[:2]
                fourcc = cv2.VideoWriter_fourcc(*"mp4v")
                self._cv = cv2.VideoWriter(str(self.path), fourcc, self.fps, (w, h))
                if not self._cv.isOpened():
                    raise SystemExit(f"OpenCV could not open a video writer for {self.path}")
            self._cv.write(frame[:, :, ::-1])
        self.frames += 1

    def close(self) -> Path:
        if self._gif is not None:
            self._gif.close()
        if self._cv is not None:
            self._cv.release()
        return self.path


def cmd_demo(args: argparse.Namespace) -> int:
    import gymnasium as gym
    from tqdm import tqdm

    import iarc_gym  # noqa: F401  (registers the ids)
    from iarc_gym import agents
    from iarc_gym.checks import UsageError
    from iarc_gym.vehicle import uav_model_names

    if args.uav_model not in uav_model_names():
        raise UsageError(
            f"unknown --uav-model {args.uav_model}; valid: {', '.join(uav_model_names())}"
        )

    env = gym.make(
        "iarc_gym/Mission7a-v0",
        render_mode="rgb_array",
        rules=args.rules,
        uav_model=args.uav_model,
        render_size=args.size,
    )
    policy = agents.make(args.policy, env)
    obs, info = env.reset(seed=args.seed)
    dt = env.unwrapped.dt
    every = max(1, round(1.0 / (args.fps * dt) * args.speedup))
    video = _VideoWriter(Path(args.out), args.fps)
    video.write(env.render())
    steps = round(env.unwrapped.rules.time_limit / dt)
    done = False
    with tqdm(total=steps, desc="demo", unit="step", disable=args.quiet) as bar:
        for i in range(steps):
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            bar.update(1)
            if i % every == 0:
                video.write(env.render())
            if terminated or truncated:
                done = True
                break
    video.write(env.render())
    end = "terminated" if done and terminated else "time limit" if done else "stopped"
    print(
        f"score {info['score']:+.0f}  herded {info['herded']}  other edges {info['lost']}  "
        f"faults {info['faults']}  touches {info['touches']}  time {info['time']:.1f} s "
        f"({end})"
    )
    out = video.close()
    print(f"video: {out} ({video.frames} frames at {args.fps} fps)")
    env.close()
    return 0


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


class _Parser(argparse.ArgumentParser):
    """argparse with its errors on one line: ``iarc-gym CMD: error: ...``, exit status 2
    (argparse prints the usage first, which buries the message of a long command)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (--help lists the arguments)\n")


def build_parser() -> argparse.ArgumentParser:
    from iarc_gym import agents
    from iarc_gym.checks import SEED_MAX, arg_count, arg_file, arg_number, arg_out
    from iarc_gym.rules import preset_names

    ap = _Parser(prog="iarc-gym", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)
    d = sub.add_parser("demo", help="run one Mission 7a episode and write a video")
    d.add_argument("--policy", default="planner", choices=agents.names())
    d.add_argument("--seed", type=arg_count(SEED_MAX, low=0), default=0)
    d.add_argument("--rules", default="firmware", choices=preset_names())
    d.add_argument("--uav-model", default="kinematic", help="the vehicle: kinematic or x8")
    d.add_argument("--out", type=arg_file, default="demo.mp4", help="video file (.mp4 or .gif)")
    d.add_argument("--fps", type=arg_count(120), default=20, help="video frames per second")
    d.add_argument(
        "--speedup",
        type=arg_number(0.0, 1000.0, low_open=True),
        default=4.0,
        help="simulated seconds per video second",
    )
    d.add_argument("--size", type=arg_count(4096, low=16), default=512, help="frame side, px")
    d.add_argument("--quiet", action="store_true", help="no progress bar")
    d.set_defaults(func=cmd_demo)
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
    from iarc_gym.evaluation.cli import add_parser as add_benchmark
    from iarc_gym.evaluation.league import add_parser as add_league
    from iarc_gym.versus.cli import add_parser as add_versus

    add_versus(sub)
    add_league(sub)
    add_benchmark(sub)
    from iarc_gym.mavlink.cli import add_parsers as add_mavlink

    add_mavlink(sub)
    from iarc_gym.training.cli import add_parsers as add_training

    add_training(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    """Run the command of ``argv``: its exit status; a bad argument (argparse's own check,
    or a :class:`~iarc_gym.checks.UsageError` of the command) is one line and status 2."""
    from iarc_gym.checks import UsageError

    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:  # --help (0), or a bad argument argparse printed (2)
        return e.code if isinstance(e.code, int) else 2
    try:
        return args.func(args)
    except UsageError as e:
        print(f"iarc-gym {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
