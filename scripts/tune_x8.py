"""Tune the X8 attitude gains by particle swarm optimisation on a step-response cost.

The thesis (chapter 6) found its attitude gains by particle swarm optimisation; this
script does the same for :class:`iarc_gym.vehicle.x8.X8Gains`. A particle is a gain
pair (kp, kd) for the roll/pitch loop, then for the yaw loop. Its cost is the
integral of time times absolute error (ITAE, rad s^2) of a step of the reference on the
full nonlinear plant with motor lag, plus a penalty of 10 per unit of overshoot beyond
2% and a penalty of 2 per unit fraction of the time the mixer spends at a rotor-speed limit;
the roll/pitch cost adds 100 per rad by which roll or pitch exceeds the pi/8 limit during a
full-speed velocity reversal (+6 m/s, then -6 m/s), so the gains it finds keep the limit.
The gains it prints are the committed defaults of ``X8Gains``.

Run ``python scripts/tune_x8.py [--particles 24] [--iters 30] [--seed 0]
[--plot baselines/x8/step_responses.png]``. It prints the best gains; copy them into
``X8Gains``. With matplotlib installed it also writes the attitude and velocity step
responses of the tuned gains to the PNG; without it, it says so and skips the plot.
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np

from iarc_gym.vehicle.x8 import X8Model, X8Params, X8State

DT = 0.01
"""s, logging step of the step responses (two 200 Hz substeps)."""


def attitude_step(params: X8Params, axis: str, size: float, duration: float):
    """Times (s) and the angle (rad) after a step of ``size`` rad in the roll or yaw
    reference, from hover, thrust held at the weight. Also the fraction of time a
    rotor speed sat at a limit."""
    m = X8Model(params)
    pos, vel, extra = m.initial_state(1, 10.0)
    floor = np.zeros(1)
    cmd = np.array([[0.0, 0.0, 0.0, params.mass * params.gravity]])
    col = X8State.PHI
    if axis == "roll":
        cmd[0, 0] = size
    else:
        extra[0, X8State.PSI_TARGET] = size
        col = X8State.PSI
    n = int(round(duration / DT))
    y = np.empty(n)
    sat = 0
    w = slice(int(X8State.W1), int(X8State.W1) + 4)
    for i in range(n):
        m.step_attitude(pos, vel, extra, cmd, floor=floor, dt=DT)
        y[i] = extra[0, col]
        ws = extra[0, w]
        if ws.max() > 0.999 * params.rotor_speed_max or ws.min() < 1.001 * params.rotor_speed_min:
            sat += 1
    return DT * np.arange(1, n + 1), y, sat / n


def velocity_step(params: X8Params, vx: float, duration: float):
    """Times (s), vx (m/s) and pitch (rad) after a step of ``vx`` m/s from hover."""
    m = X8Model(params)
    pos, vel, extra = m.initial_state(1, 10.0)
    floor = np.zeros(1)
    cmd = np.array([[vx, 0.0, 0.0]])
    n = int(round(duration / DT))
    v = np.empty(n)
    th = np.empty(n)
    for i in range(n):
        m.step(pos, vel, extra, cmd, floor=floor, active=None, dt=DT)
        v[i] = vel[0, 0]
        th[i] = extra[0, X8State.THETA]
    return DT * np.arange(1, n + 1), v, th


def tilt_excess(params: X8Params) -> float:
    """rad by which |roll| or |pitch| exceeds ``tilt_max`` while the velocity command
    reverses from +max_speed_xy to -max_speed_xy (2 s each), from hover."""
    m = X8Model(params)
    pos, vel, extra = m.initial_state(1, 10.0)
    floor = np.zeros(1)
    worst = 0.0
    for vx in (params.max_speed_xy, -params.max_speed_xy):
        cmd = np.array([[vx, 0.0, 0.0]])
        for _ in range(int(round(2.0 / DT))):
            m.step(pos, vel, extra, cmd, floor=floor, active=None, dt=DT)
            worst = max(worst, abs(extra[0, X8State.PHI]), abs(extra[0, X8State.THETA]))
    return max(0.0, worst - params.tilt_max) if np.isfinite(worst) else 1e3


def step_cost(params: X8Params, axis: str) -> float:
    """ITAE plus overshoot and saturation penalties of one attitude step (see module)."""
    size, duration = (0.3, 1.5) if axis == "roll" else (1.0, 3.0)
    t, y, sat = attitude_step(params, axis, size, duration)
    if not np.isfinite(y).all():
        return 1e9
    itae = float(np.sum(t * np.abs(y - size)) * DT) / size
    over = max(0.0, y.max() / size - 1.02)
    return itae + 10.0 * over + 2.0 * sat


def pso(cost, lo, hi, particles: int, iters: int, rng: np.random.Generator):
    """Minimise ``cost(x)`` over the box [lo, hi] with a standard global-best swarm
    (inertia 0.7, cognitive and social weights 1.5). Returns (best x, best cost)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    x = rng.uniform(lo, hi, (particles, lo.size))
    v = np.zeros_like(x)
    pbest = x.copy()
    pcost = np.array([cost(xi) for xi in x])
    g = pbest[np.argmin(pcost)].copy()
    for _ in range(iters):
        r1, r2 = rng.random(x.shape), rng.random(x.shape)
        v = 0.7 * v + 1.5 * r1 * (pbest - x) + 1.5 * r2 * (g - x)
        x = np.clip(x + v, lo, hi)
        c = np.array([cost(xi) for xi in x])
        better = c < pcost
        pbest[better], pcost[better] = x[better], c[better]
        g = pbest[np.argmin(pcost)].copy()
    return g, float(pcost.min())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", type=int, default=24)
    ap.add_argument("--iters", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--plot", default="baselines/x8/step_responses.png")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    base = X8Params()

    def with_gains(p: X8Params, **gains: float) -> X8Params:
        return X8Params(p.plant, dataclasses.replace(p.gains, **gains))

    def roll_cost(x):
        p = with_gains(base, kp_roll_pitch=x[0], kd_roll_pitch=x[1])
        return step_cost(p, "roll") + 100.0 * tilt_excess(p)

    g_rp, c_rp = pso(roll_cost, [50, 10], [1500, 300], args.particles, args.iters, rng)
    tuned = with_gains(base, kp_roll_pitch=g_rp[0], kd_roll_pitch=g_rp[1])

    def yaw_cost(x):
        return step_cost(with_gains(tuned, kp_yaw=x[0], kd_yaw=x[1]), "yaw")

    g_y, c_y = pso(yaw_cost, [50, 10], [1500, 1000], args.particles, args.iters, rng)
    tuned = with_gains(tuned, kp_yaw=g_y[0], kd_yaw=g_y[1])
    print(f"roll/pitch: kp={g_rp[0]:.1f} kd={g_rp[1]:.1f} (cost {c_rp:.4f})")
    print(f"yaw:        kp={g_y[0]:.1f} kd={g_y[1]:.1f} (cost {c_y:.4f})")
    print(f"defaults:   roll cost {step_cost(base, 'roll'):.4f}, yaw {step_cost(base, 'yaw'):.4f}")

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed; skipping the plot")
        return
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.5))
    t, y, _ = attitude_step(tuned, "roll", 0.3, 1.5)
    ax[0].plot(t, y)
    ax[0].axhline(0.3, ls="--", c="k")
    ax[0].set(title="roll step 0.3 rad", xlabel="t (s)", ylabel="phi (rad)")
    t, y, _ = attitude_step(tuned, "yaw", 1.0, 3.0)
    ax[1].plot(t, y)
    ax[1].axhline(1.0, ls="--", c="k")
    ax[1].set(title="yaw step 1 rad", xlabel="t (s)", ylabel="psi (rad)")
    t, v, th = velocity_step(tuned, tuned.max_speed_xy, 5.0)
    ax[2].plot(t, v, label="vx (m/s)")
    ax[2].plot(t, th * 10, label="pitch x 10 (rad)")
    ax[2].axhline(tuned.max_speed_xy, ls="--", c="k")
    ax[2].axhline(10 * math.pi / 8, ls=":", c="r")
    ax[2].set(title="velocity step", xlabel="t (s)")
    ax[2].legend()
    fig.tight_layout()
    from pathlib import Path

    Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.plot, dpi=120)
    print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
