"""The X8Velocity-v0 view: the velocity the X8 flies against its setpoint; it never changes
the state.

The task is to track a velocity, so the view draws velocities, not positions
(docs/rendering.md, "X8Velocity-v0"): on the left the horizontal velocity plane (east to
the right, north up) with rings every 1 m/s and the disc the setpoints are drawn from,
the X8's horizontal velocity as a blue arrow and the setpoint as a green one; on the
right the vertical velocity, a blue bar against the setpoint's green tick. The header
gives the time, the altitude, the tracking error |v - v_ref| and the roll and pitch.
"""

from __future__ import annotations

import math

import numpy as np

from ..vehicle.x8 import X8State
from .topdown import _BG, _GREEN, _GRID, _TEXT, _UAV, _canvas, _draw_legend

__all__ = ["render_x8_velocity"]

_VEL = _UAV[0]


def _items() -> list[tuple[str, tuple, str]]:
    return [
        ("line", (_VEL,), "X8 velocity"),
        ("line", (_GREEN,), "setpoint v_ref"),
        ("line", (_GRID,), "rings: 1 m/s; disc: setpoints' range"),
    ]


def render_x8_velocity(state: dict, max_xy: float, max_z: float, size: int = 512) -> np.ndarray:
    """An RGB image (size, size, 3) uint8 of an X8Velocity world's state dict
    (``env.unwrapped.world_state()``); ``max_xy`` and ``max_z`` are the setpoint bounds,
    m/s (module docstring)."""
    items = _items()
    cv2, margin, fs, lfs, strip = _canvas(size, items)
    img = np.empty((size, size, 3), np.uint8)
    img[:] = _BG
    avail = size - 2 * margin - strip
    bar_w = int(0.12 * size)
    side = min(avail, size - 2 * margin - bar_w - margin)
    reach = 1.4 * max(max_xy, 1e-6)  # m/s at the plane's edge
    scale = 0.5 * side / reach
    cx, cy = int(margin + side / 2), int(margin + avail / 2)

    def px(vx, vy):
        return (int(round(cx + vx * scale)), int(round(cy - vy * scale)))

    cv2.circle(img, (cx, cy), int(round(max_xy * scale)), (225, 235, 225), -1, cv2.LINE_AA)
    for r in range(1, int(reach) + 1):
        cv2.circle(img, (cx, cy), int(round(r * scale)), _GRID, 1, cv2.LINE_AA)
    cv2.line(img, px(-reach, 0), px(reach, 0), _GRID, 1)
    cv2.line(img, px(0, -reach), px(0, reach), _GRID, 1)
    vel, ref = np.asarray(state["vel"], float), np.asarray(state["v_ref"], float)
    w = max(2, size // 200)

    def arrow(v, col, width):
        v = np.clip(v, -reach, reach)
        cv2.arrowedLine(img, (cx, cy), px(*v), col, width, cv2.LINE_AA, tipLength=0.12)

    arrow(ref[:2], _GREEN, 3 * w)  # wider, under the velocity: both show when they agree
    arrow(vel[:2], _VEL, w)
    # the vertical velocity bar: +/- 2 max_z
    zr = 2.0 * max(max_z, 1e-6)
    x0 = int(size - margin - bar_w)
    top, bot = int(margin), int(margin + avail)
    mid = (top + bot) // 2

    def pz(vz):
        return int(round(mid - np.clip(vz, -zr, zr) / zr * (bot - top) / 2))

    cv2.rectangle(img, (x0, top), (x0 + bar_w, bot), _GRID, 1)
    cv2.line(img, (x0, mid), (x0 + bar_w, mid), _GRID, 1)
    cv2.rectangle(
        img,
        (x0 + bar_w // 4, min(mid, pz(vel[2]))),
        (x0 + 3 * bar_w // 4, max(mid, pz(vel[2]))),
        _VEL,
        -1,
    )
    cv2.line(img, (x0, pz(ref[2])), (x0 + bar_w, pz(ref[2])), _GREEN, w)
    font = cv2.FONT_HERSHEY_SIMPLEX
    cv2.putText(img, "vz", (x0 + 2, bot - 4), font, fs, _TEXT, 1, cv2.LINE_AA)
    extra = np.asarray(state["extra"], float)
    roll, pitch = (math.degrees(extra[X8State.PHI]), math.degrees(extra[X8State.THETA]))
    err = float(np.linalg.norm(vel - ref))
    text = (
        f"t {float(state['time']):5.1f} s  alt {float(state['pos'][2]):5.1f} m  "
        f"|v - v_ref| {err:4.2f} m/s  roll {roll:+5.1f}  pitch {pitch:+5.1f} deg"
    )
    cv2.putText(img, text, (int(margin * 0.5), int(margin * 0.7)), font, fs, _TEXT, 1, cv2.LINE_AA)
    _draw_legend(img, items, size, margin, lfs)
    return img
