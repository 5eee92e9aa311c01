"""The target ground robot: the firmware's state machine (docs/rules.md, "Target robot").

One compiled function advances one target of one world by ``dt``, splitting the step at
every event, so timings are exact for any ``dt``:

- FORWARD: drive straight at ``target_speed``. Only here are the timers checked: when
  the reversal timer (``reverse_period``) is due, start a REVERSE; else when the noise
  timer (``noise_period``, start to start) is due, start a NOISE. A timer is reset only
  when it fires; both run in every mode. If both are due, the reversal wins.
- NOISE: drive for ``noise_duration`` along an arc whose total turn is drawn uniformly
  from ``MissionRules.noise_turn_range`` (wheel speeds v +/- offset).
- REVERSE: spin clockwise in place by ``reverse_angle`` in ``reverse_duration``.
- TOUCH: spin clockwise in place by ``touch_angle`` in ``touch_duration``.

Bumper reversals and top touches are started by the contact pass
(:func:`start_reverse`, :func:`start_touch`). With ``instant_turns`` (the thesis'
chapter 4 model, equation 4.1) every turn is applied at once and the mode stays FORWARD.
"""

from __future__ import annotations

import math

from numba import njit

from .rng import uniform01

FORWARD = 0
NOISE = 1
REVERSE = 2
TOUCH = 3

EVENT_EPS = 1e-9
"""Timers within this many seconds of their period are due (absorbs float round-off)."""
_MAX_EVENTS = 16
_TWO_PI = 2.0 * math.pi


@njit(cache=True, inline="always")
def wrap_angle(a):
    """``a`` wrapped to [-pi, pi), rad."""
    if a >= math.pi or a < -math.pi:
        a = (a + math.pi) % _TWO_PI - math.pi
    return a


@njit(cache=True, inline="always")
def _arc(x, y, h, speed, rate, t):
    """Exact motion along an arc: speed m/s, yaw rate rad/s, for t s. Returns (x, y, h)."""
    if abs(rate) < 1e-12:
        return x + speed * t * math.cos(h), y + speed * t * math.sin(h), h
    h1 = h + rate * t
    if speed != 0.0:
        r = speed / rate
        x += r * (math.sin(h1) - math.sin(h))
        y -= r * (math.cos(h1) - math.cos(h))
    return x, y, h1


@njit(cache=True, inline="always")
def set_heading(b, j, heading, tdir, h):
    """Set target j's heading to ``h`` (wrapped) and its unit direction to match."""
    h = wrap_angle(h)
    heading[b, j] = h
    tdir[b, j, 0] = math.cos(h)
    tdir[b, j, 1] = math.sin(h)


@njit(cache=True)
def start_reverse(b, j, heading, tdir, mode, left, rate, p):
    """Begin a clockwise reversal of target j of world b (timed or bumper)."""
    if p.instant_turns != 0.0:
        set_heading(b, j, heading, tdir, heading[b, j] - p.reverse_angle)
        mode[b, j] = FORWARD
        left[b, j] = 0.0
        rate[b, j] = 0.0
    else:
        mode[b, j] = REVERSE
        left[b, j] = p.reverse_duration
        rate[b, j] = -p.reverse_angle / p.reverse_duration


@njit(cache=True)
def start_touch(b, j, heading, tdir, mode, left, rate, p):
    """Begin the clockwise top-touch spin of target j of world b (cuts a reversal short)."""
    if p.instant_turns != 0.0:
        set_heading(b, j, heading, tdir, heading[b, j] - p.touch_angle)
        mode[b, j] = FORWARD
        left[b, j] = 0.0
        rate[b, j] = 0.0
    else:
        mode[b, j] = TOUCH
        left[b, j] = p.touch_duration
        rate[b, j] = -p.touch_angle / p.touch_duration


@njit(cache=True, inline="always")
def advance_target(
    b, j, pos, heading, tdir, mode, left, rate, noise_el, rev_el, noise_count, key, dt, p
):
    """Advance target j of world b by ``dt`` seconds through its state machine.

    ``tdir`` (B, N, 2) holds each heading's unit vector; it is recomputed only when the
    heading changes, so a target driving straight costs no trigonometry."""
    x = pos[b, j, 0]
    y = pos[b, j, 1]
    h = heading[b, j]
    cx = tdir[b, j, 0]
    cy = tdir[b, j, 1]
    turned = False
    tau = dt
    for _ in range(_MAX_EVENTS):
        if tau <= EVENT_EPS:
            break
        m = mode[b, j]
        if m == FORWARD:
            if rev_el[b, j] >= p.reverse_period - EVENT_EPS:
                rev_el[b, j] = 0.0
                set_heading(b, j, heading, tdir, h)
                start_reverse(b, j, heading, tdir, mode, left, rate, p)
                h = heading[b, j]
                cx = tdir[b, j, 0]
                cy = tdir[b, j, 1]
                continue
            if noise_el[b, j] >= p.noise_period - EVENT_EPS:
                noise_el[b, j] = 0.0
                u = uniform01(key, j, noise_count[b, j])
                noise_count[b, j] += 1
                turn = p.noise_turn_lo + (p.noise_turn_hi - p.noise_turn_lo) * u
                if p.instant_turns != 0.0 or p.noise_duration <= 0.0:
                    h = wrap_angle(h + turn)
                    cx = math.cos(h)
                    cy = math.sin(h)
                    turned = True
                else:
                    mode[b, j] = NOISE
                    left[b, j] = p.noise_duration
                    rate[b, j] = turn / p.noise_duration
                continue
            step = min(tau, p.reverse_period - rev_el[b, j], p.noise_period - noise_el[b, j])
            step = max(step, 0.0)
            x += p.target_speed * step * cx
            y += p.target_speed * step * cy
        else:
            step = min(tau, left[b, j])
            speed = p.target_speed if m == NOISE else 0.0
            x, y, h = _arc(x, y, h, speed, rate[b, j], step)
            h = wrap_angle(h)
            cx = math.cos(h)
            cy = math.sin(h)
            turned = True
            left[b, j] -= step
            if left[b, j] <= EVENT_EPS:
                mode[b, j] = FORWARD
                left[b, j] = 0.0
                rate[b, j] = 0.0
        rev_el[b, j] += step
        noise_el[b, j] += step
        tau -= step
    pos[b, j, 0] = x
    pos[b, j, 1] = y
    if turned:
        heading[b, j] = h
        tdir[b, j, 0] = cx
        tdir[b, j, 1] = cy
