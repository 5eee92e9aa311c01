"""``iarc-gym demo``: one Mission 7a episode flown by a policy, written as a video with
its legend (docs/rendering.md), and the run's score, herded targets, other edges and
faults printed at the end.

iarc-gym demo [--policy planner] [--seed 0] [--rules firmware] [--uav-model kinematic]
              [--out demo.mp4]
"""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["add_parser", "cmd_demo"]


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


def add_parser(sub) -> argparse.ArgumentParser:
    """Register ``demo`` on the subcommands ``sub`` of the ``iarc-gym`` parser."""
    from iarc_gym import agents
    from iarc_gym.checks import SEED_MAX, arg_count, arg_file, arg_number
    from iarc_gym.rules import preset_names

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
    return d
