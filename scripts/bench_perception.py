"""Benchmark of the perception pipeline of thesis chapter 5 (prints figures; asserts nothing).

    python scripts/bench_perception.py            # everything
    python scripts/bench_perception.py --quick    # fewer frames, seeds and steps
    python scripts/bench_perception.py --only detect speed

Sections:

- ``detect``: detection precision, recall and F1 by altitude (0.5-3 m) on clean frames and
  for each degradation at severities 1, 3 and 5 (all altitudes pooled). Random scenes of
  ten targets and four obstacles (one near) under a UAV with a random yaw and a 2 m/s
  velocity (which sets the motion blur). Detections are assigned optimally to the targets
  within ``--det-gate`` m: one assigned to a target whose centre is in the image is a true
  positive, one assigned to a target cut by the border is ignored, an unassigned one is a
  false positive; recall counts the targets wholly in the image.
- ``track``: tracking in the simulator (Mission7a-v0, ``obs_mode="perception"``) while the
  UAV flies a circle of 2.5 m radius at 2.5 m altitude over the arena centre: MOTA, MOTP
  (mean matched distance, m), IDF1 and identity switches (``motmetrics``, world frame,
  0.3 m gate) and the position RMSE of matched tracks. Per frame the objects are the
  targets whose centre is in the image, the hypotheses the confirmed tracks predicted
  there.
- ``speed``: milliseconds per frame of render, detect and track at 640 x 480 on one core
  and the frames per second of the three together, at 0.5, 1.5 and 3 m.
- ``score``: the scripted policies' Mission 7a score (``pfpn`` if registered, and
  ``greedy_touch``) over 600 s runs with the ground-truth observation and with
  ``obs_mode="perception"`` (same seeds).

Needs ``motmetrics`` for the tracking section (``pip install motmetrics``).
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np
from scipy.optimize import linear_sum_assignment

from iarc_gym.perception import (
    DEGRADATIONS,
    Degrader,
    MultiTargetTracker,
    PerceptionObserver,
    target_visibility,
)
from iarc_gym.rules import get_rules

ENV_ID = "iarc_gym/Mission7a-v0"
ALTITUDES = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
SEVERITIES = (1, 3, 5)


# ---------------------------------------------------------------------- scenes
def random_scene(rng, rules, z):
    """(uav_pos (3,), uav_vel (3,), yaw, target_pos (10, 2), target_dir (10, 2),
    obstacle_pos (4, 2), pole_height (4,)) around a UAV at altitude z."""
    c = rng.uniform(-6.0, 6.0, 2)
    half = 1.2 * z + 0.4
    # the first target somewhere in the middle of the view, the rest anywhere around it
    pts: list[np.ndarray] = [c + rng.uniform(-0.3, 0.3, 2) * (z - rules.target_height)]
    while len(pts) < rules.n_targets:
        p = c + rng.uniform(-half, half, 2)
        if all(np.hypot(*(p - q)) > 2.2 * rules.target_radius for q in pts):
            pts.append(p)
    tpos = np.array(pts)
    a = rng.uniform(-math.pi, math.pi, rules.n_targets)
    tdir = np.stack([np.cos(a), np.sin(a)], -1)
    clear = rules.target_radius + rules.obstacle_radius + 0.05
    opos = np.empty((rules.n_obstacles, 2))
    for o in range(rules.n_obstacles):  # the first near the view, all clear of the targets
        spread = half if o == 0 else 3 * half
        while True:
            q = c + rng.uniform(-spread, spread, 2)
            if np.min(np.hypot(*(tpos - q).T)) > clear and np.all(
                np.hypot(*(opos[:o] - q).T) > 2 * rules.obstacle_radius + 0.05
            ):
                opos[o] = q
                break
    poles = rng.uniform(rules.pole_height_min, rules.pole_height_max, rules.n_obstacles)
    b = rng.uniform(-math.pi, math.pi)
    vel = np.array([2.0 * math.cos(b), 2.0 * math.sin(b), 0.0])
    return np.array([c[0], c[1], z]), vel, rng.uniform(-math.pi, math.pi), tpos, tdir, opos, poles


def match(a, b, gate):
    """Pairs (i, j) of an optimal assignment of points a (n, 2) to b (m, 2) within gate m."""
    if len(a) == 0 or len(b) == 0:
        return []
    d = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    r, c = linear_sum_assignment(np.where(d <= gate, d, 1e9))
    return [(i, j, d[i, j]) for i, j in zip(r, c, strict=True) if d[i, j] <= gate]


# ---------------------------------------------------------------------- detection
def bench_detect(args, rules) -> dict:
    obs = PerceptionObserver(rules)
    cam, ren, det = obs.camera, obs.renderer, obs.detector
    conds = [("clean", 0)] + [(n, s) for n in DEGRADATIONS for s in SEVERITIES]
    degraders = {c: Degrader({c[0]: c[1]} if c[1] else None) for c in conds}
    rows = {}
    noise_rng = np.random.default_rng(args.seed + 1)
    for z in ALTITUDES:
        rng = np.random.default_rng([args.seed, int(z * 10)])
        scenes = [random_scene(rng, rules, z) for _ in range(args.frames)]
        for cond in conds:
            tp = fp = full_hit = n_full = 0
            for uav, vel, yaw, tpos, tdir, opos, poles in scenes:
                pose = cam.pose(uav, (0.0, 0.0, yaw))
                img = ren.render(
                    pose, tpos, tdir, np.ones(len(tpos), bool), obstacle_pos=opos, pole_height=poles
                )
                d = degraders[cond]
                if d:
                    img = d.apply(img, noise_rng, obs.image_velocity(pose, vel))
                found = det.detect(img, pose)
                full, centre = target_visibility(
                    cam, pose, tpos, np.ones(len(tpos), bool), rules=rules
                )
                pairs = match(found.world, tpos, args.det_gate)
                tp += sum(1 for _, j, _ in pairs if centre[j])
                fp += len(found) - len(pairs)
                matched = {int(j) for _, j, _ in pairs}
                n_full += int(full.sum())
                full_hit += sum(1 for j in np.flatnonzero(full) if int(j) in matched)
            rows[(cond, z)] = (tp, fp, full_hit, n_full)

    def prf(tp, fp, hit, n):
        p = tp / (tp + fp) if tp + fp else 1.0
        r = hit / n if n else 1.0
        return p, r, (2 * p * r / (p + r) if p + r else 0.0)

    out = {"by_altitude": {}, "by_degradation": {}}
    print(f"\nDetection, clean frames ({args.frames} scenes per altitude, gate {args.det_gate} m)")
    print(f"{'altitude m':>10} {'visible':>8} {'precision':>10} {'recall':>8} {'F1':>6}")
    for z in ALTITUDES:
        tp, fp, hit, n = rows[(("clean", 0), z)]
        p, r, f = prf(tp, fp, hit, n)
        out["by_altitude"][z] = dict(precision=p, recall=r, f1=f, visible=n)
        print(f"{z:10.1f} {n:8d} {p:10.3f} {r:8.3f} {f:6.3f}")
    print("\nDetection by degradation (altitudes 0.5-3 m pooled; 2 m/s UAV for motion blur)")
    print(f"{'degradation':>12} {'sev':>4} {'precision':>10} {'recall':>8} {'F1':>6}")
    for cond in conds:
        tot = np.sum([rows[(cond, z)] for z in ALTITUDES], axis=0)
        p, r, f = prf(*tot)
        out["by_degradation"][f"{cond[0]}:{cond[1]}"] = dict(precision=p, recall=r, f1=f)
        print(f"{cond[0]:>12} {cond[1]:4d} {p:10.3f} {r:8.3f} {f:6.3f}")
    return out


# ---------------------------------------------------------------------- tracking
def circle_action(env, t, radius=2.5, altitude=2.5, period=40.0):
    """Velocity action that flies the UAV on a circle about the centre."""
    u = env.unwrapped
    pos = u.task.state.uav_pos[0, 0]
    w = 2 * math.pi / period
    goal = np.array([radius * math.cos(w * t), radius * math.sin(w * t), altitude])
    ff = radius * w * np.array([-math.sin(w * t), math.cos(w * t), 0.0])
    v = ff + 1.5 * (goal - pos)
    a = np.empty(3, np.float32)
    a[:2] = v[:2] / u.task.uav.max_speed_xy
    a[2] = v[2] / u.task.uav.max_speed_z
    return np.clip(a, -1, 1)


def bench_track(args, rules) -> dict:
    import gymnasium as gym

    import iarc_gym  # noqa: F401

    try:
        import motmetrics as mm
    except ImportError:  # pragma: no cover
        print("\nTracking: needs motmetrics (pip install motmetrics); skipped")
        return {}
    out = {}
    metrics = [
        "mota",
        "motp",
        "idf1",
        "num_switches",
        "num_objects",
        "num_misses",
        "num_false_positives",
    ]
    for label, degr in (("clean", None), ("noise2+blur2", {"noise": 2, "motion_blur": 2})):
        accs = {v: mm.MOTAccumulator(auto_id=True) for v in ("centre", "whole")}
        sq: dict[str, list[float]] = {v: [] for v in accs}
        for s in range(args.seeds):
            env = gym.make(ENV_ID, obs_mode="perception", degradations=degr)
            env.reset(seed=args.seed + s)
            u = env.unwrapped
            ob = u.perception.observers[0]
            for k in range(args.track_steps):
                _, _, te, tr, _ = env.step(circle_action(env, k * u.task.dt))
                if te or tr:
                    break
                if k < 30:  # reaching the circle
                    continue
                ws = u.world_state()
                frame = ob.last
                ts = frame.tracks
                g_whole, g_centre = target_visibility(
                    ob.camera, frame.pose, ws["target_pos"], ws["target_in_play"], rules=rules
                )
                h_whole, h_centre = target_visibility(
                    ob.camera, frame.pose, ts.pos, ts.confirmed, rules=rules
                )
                for view, gmask, hmask in (
                    ("centre", g_centre, h_centre),
                    ("whole", g_whole, h_whole),
                ):
                    gi, hi = np.flatnonzero(gmask), np.flatnonzero(hmask)
                    g, h = ws["target_pos"][gi], ts.pos[hi]
                    d = np.hypot(g[:, None, 0] - h[None, :, 0], g[:, None, 1] - h[None, :, 1])
                    d = np.where(d <= 0.3, d, np.nan)
                    # identities unique over the seeds (track ids restart every episode)
                    accs[view].update(
                        [1000 * s + int(j) for j in gi],
                        [1_000_000 * s + int(ts.track_id[j]) for j in hi],
                        d,
                    )
                    sq[view] += [dd**2 for _, _, dd in match(g, h, 0.3)]
        mh = mm.metrics.create()
        for view, acc in accs.items():
            sm = mh.compute(acc, metrics=metrics, name=label)
            row = {k: float(sm[k].iloc[0]) for k in sm.columns}
            row["rmse"] = float(math.sqrt(np.mean(sq[view]))) if sq[view] else math.nan
            out[f"{label}/{view}"] = row
    print(
        f"\nTracking in Mission7a-v0 ({args.seeds} seeds x {args.track_steps} steps at 10 Hz, "
        "circle r 2.5 m at 2.5 m; world frame, 0.3 m gate). Objects: targets whose centre "
        "is in the image (centre) or which are wholly in it (whole); hypotheses: confirmed "
        "tracks predicted there by the same rule."
    )
    print(
        f"{'condition':>20} {'objects':>8} {'MOTA':>7} {'MOTP m':>7} {'IDF1':>6} {'IDsw':>5} "
        f"{'miss':>5} {'FP':>5} {'RMSE m':>7}"
    )
    for label, r in out.items():
        print(
            f"{label:>20} {int(r['num_objects']):8d} {r['mota']:7.3f} {r['motp']:7.4f} "
            f"{r['idf1']:6.3f} {int(r['num_switches']):5d} {int(r['num_misses']):5d} "
            f"{int(r['num_false_positives']):5d} {r['rmse']:7.4f}"
        )
    return out


# ---------------------------------------------------------------------- speed
def bench_speed(args, rules) -> dict:
    import cv2

    cv2.setNumThreads(1)
    obs = PerceptionObserver(rules)
    cam, ren, det = obs.camera, obs.renderer, obs.detector
    out = {}
    print(f"\nSpeed at {cam.width} x {cam.height}, one thread ({args.speed_frames} frames)")
    print(f"{'altitude m':>10} {'render ms':>10} {'detect ms':>10} {'track ms':>9} {'fps':>7}")
    for z in (0.5, 1.5, 3.0):
        rng = np.random.default_rng([args.seed, 99, int(z * 10)])
        scenes = [random_scene(rng, rules, z) for _ in range(20)]
        tr = MultiTargetTracker(obs.tracker.p)
        t_r = t_d = t_t = 0.0
        buf = np.empty((cam.height, cam.width, 3), np.uint8)
        for k in range(args.speed_frames):
            uav, vel, yaw, tpos, tdir, opos, poles = scenes[k % len(scenes)]
            # drift the scene slowly so the tracker sees motion
            tpos = tpos + 0.033 * (k // len(scenes)) * tdir
            t0 = time.perf_counter()
            pose = cam.pose(uav, (0.0, 0.0, yaw))
            img = ren.render(
                pose,
                tpos,
                tdir,
                np.ones(len(tpos), bool),
                obstacle_pos=opos,
                pole_height=poles,
                out=buf,
            )
            t1 = time.perf_counter()
            d = det.detect(img, pose)
            t2 = time.perf_counter()
            tr.predict(0.1)
            tr.update(d.world, d.sigma)
            tr.tracks()
            t3 = time.perf_counter()
            t_r, t_d, t_t = t_r + t1 - t0, t_d + t2 - t1, t_t + t3 - t2
        n = args.speed_frames
        fps = n / (t_r + t_d + t_t)
        out[z] = dict(
            render_ms=1e3 * t_r / n, detect_ms=1e3 * t_d / n, track_ms=1e3 * t_t / n, fps=fps
        )
        print(
            f"{z:10.1f} {1e3 * t_r / n:10.2f} {1e3 * t_d / n:10.2f} {1e3 * t_t / n:9.3f} {fps:7.0f}"
        )
    return out


# ---------------------------------------------------------------------- score
def bench_score(args, rules) -> dict:
    import gymnasium as gym

    import iarc_gym  # noqa: F401
    from iarc_gym import agents

    names = agents.names()
    policies = (["pfpn"] if "pfpn" in names else []) + ["greedy_touch"]
    out = {}
    print(
        f"\nMission 7a score, ground truth against perception ({args.seeds} seeds, "
        f"{args.score_steps} steps at 10 Hz)"
    )
    print(
        f"{'policy':>13} {'observation':>12} {'score':>9} {'herded':>7} {'lost':>5} "
        f"{'faults':>7} {'steps/s':>8}"
    )
    for policy in policies:
        for mode in ("truth", "perception"):
            res = []
            t0, steps = time.perf_counter(), 0
            for s in range(args.seeds):
                env = gym.make(ENV_ID, obs_mode=mode)
                pol = agents.make(policy, env)
                obs, info = env.reset(seed=args.seed + s)
                for _ in range(args.score_steps):
                    obs, _, te, tr, info = env.step(pol(obs))
                    steps += 1
                    if te or tr:
                        break
                res.append((info["score"], info["herded"], info["lost"], info["faults"]))
            r = np.mean(res, axis=0)
            sps = steps / (time.perf_counter() - t0)
            out[f"{policy}/{mode}"] = dict(
                score=r[0], herded=r[1], lost=r[2], faults=r[3], runs=res
            )
            print(
                f"{policy:>13} {mode:>12} {r[0]:9.1f} {r[1]:7.2f} {r[2]:5.2f} {r[3]:7.2f} "
                f"{sps:8.0f}"
            )
    return out


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--only",
        nargs="*",
        default=["detect", "track", "speed", "score"],
        choices=["detect", "track", "speed", "score"],
    )
    ap.add_argument("--frames", type=int, default=40, help="detection scenes per altitude")
    ap.add_argument("--det-gate", type=float, default=0.1, help="detection match gate, m")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--track-steps", type=int, default=600)
    ap.add_argument("--speed-frames", type=int, default=400)
    ap.add_argument("--score-steps", type=int, default=6000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="fewer frames, seeds and steps")
    ap.add_argument("--json", help="also write the figures to this file")
    args = ap.parse_args(argv)
    if args.quick:
        args.frames, args.seeds, args.track_steps = 10, 1, 200
        args.speed_frames, args.score_steps = 100, 600
    rules = get_rules("firmware")
    res = {}
    for name in args.only:
        res[name] = {
            "detect": bench_detect,
            "track": bench_track,
            "speed": bench_speed,
            "score": bench_score,
        }[name](args, rules)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=1, default=str)
    return res


if __name__ == "__main__":
    main()
