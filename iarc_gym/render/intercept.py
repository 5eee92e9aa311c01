"""A top-down view of one Intercept-v0 world, drawn with OpenCV; it never changes the state.

North is up. The view holds the target's field rectangle and the UAV. Under it a strip
names what is drawn (docs/rendering.md, "Intercept-v0"):

- the target: a red disc of its radius (drawn at least a few pixels wide), with an arrow
  along its velocity;
- obstacles: grey discs of their radii (vertical cylinders taller than any flight);
- the UAV: a blue ring with a cross, its altitude in metres beside it;
- the field: the thin rectangle the target is kept in (it reflects at its sides), with
  a 10 m grid (5 m on a field under 40 m).

The header gives the time, the distance from the UAV to the target and the outcome.
"""

from __future__ import annotations

import numpy as np

from ..sim.intercept import Outcome
from .topdown import _BG, _GRID, _TEXT, _UAV, _canvas, _draw_legend, _uav

__all__ = ["render_intercept"]

_TARGET = (210, 50, 40)
_OBSTACLE = (110, 110, 110)
_FIELD = (60, 60, 60)
_OUTCOMES = {
    Outcome.RUNNING: "running",
    Outcome.RENDEZVOUS: "rendezvous",
    Outcome.CRASH: "crash into the target",
    Outcome.OBSTACLE: "obstacle contact",
    Outcome.TIMEOUT: "time limit",
}
"""The header's words for each :class:`~iarc_gym.sim.intercept.Outcome`."""


def _items() -> list[tuple[str, tuple, str]]:
    return [
        ("target", (_TARGET,), "target"),
        ("arrow", (_TEXT,), "its velocity"),
        ("target", (_OBSTACLE,), "obstacle"),
        ("uav", (_UAV[0],), "UAV, altitude"),
        ("rect", (_FIELD,), "the target's field"),
    ]


def render_intercept(
    state: dict, size: int = 512, uav_radius: float = 0.3, target_radius: float = 0.17
) -> np.ndarray:
    """An RGB image (size, size, 3) uint8 of an Intercept world's state dict
    (``env.unwrapped.world_state()``), with its legend (module docstring)."""
    items = _items()
    cv2, margin, fs, lfs, strip = _canvas(size, items)
    lo = np.minimum(np.asarray(state["field_lo"], float), state["uav_pos"][:2]) - 2.0
    hi = np.maximum(np.asarray(state["field_hi"], float), state["uav_pos"][:2]) + 2.0
    span = float(max(hi - lo))
    scale = min((size - 2 * margin) / span, (size - 2 * margin - strip) / span)
    centre = 0.5 * (lo + hi)
    ox = size / 2
    oy = margin + 0.5 * (size - 2 * margin - strip)

    def px(x, y):
        return (int(round(ox + (x - centre[0]) * scale)), int(round(oy - (y - centre[1]) * scale)))

    img = np.empty((size, size, 3), np.uint8)
    img[:] = _BG
    step = 10.0 if span > 40 else 5.0  # a 10 m (or 5 m) grid over the field
    flo, fhi = state["field_lo"], state["field_hi"]
    for c in np.arange(np.ceil(flo[0] / step) * step, fhi[0] + 1e-9, step):
        cv2.line(img, px(c, flo[1]), px(c, fhi[1]), _GRID, 1)
    for c in np.arange(np.ceil(flo[1] / step) * step, fhi[1] + 1e-9, step):
        cv2.line(img, px(flo[0], c), px(fhi[0], c), _GRID, 1)
    cv2.rectangle(img, px(flo[0], fhi[1]), px(fhi[0], flo[1]), _FIELD, 1)
    n = int(state["n_obstacles"])
    for (x, y), r in zip(state["obstacle_pos"][:n], state["obstacle_radius"][:n], strict=True):
        cv2.circle(img, px(x, y), max(2, int(round(r * scale))), _OBSTACLE, -1, cv2.LINE_AA)
    tx, ty = state["target_pos"][:2]
    cv2.circle(img, px(tx, ty), max(3, int(round(target_radius * scale))), _TARGET, -1, cv2.LINE_AA)
    v = np.asarray(state["target_vel"][:2], float)
    if np.hypot(*v) > 1e-9:
        tip = np.array([tx, ty]) + 3.0 * v / np.hypot(*v)
        cv2.arrowedLine(img, px(tx, ty), px(*tip), _TEXT, 1, cv2.LINE_AA, tipLength=0.3)
    x, y, z = state["uav_pos"]
    r_u = max(3, int(round(uav_radius * scale)))
    c = px(x, y)
    _uav(img, c, r_u, _UAV[0], 1 + size // 400)
    font = cv2.FONT_HERSHEY_SIMPLEX
    cv2.putText(img, f"{z:.2f} m", (c[0] + r_u + 2, c[1] - r_u), font, fs, _UAV[0], 1, cv2.LINE_AA)
    dist = float(np.linalg.norm(np.asarray(state["uav_pos"], float) - state["target_pos"]))
    outcome = _OUTCOMES.get(int(state["outcome"]), str(int(state["outcome"])))
    text = f"t {float(state['time']):6.1f} s   to target {dist:5.1f} m   {outcome}"
    cv2.putText(img, text, (int(margin), int(margin * 0.7)), font, fs * 1.2, _TEXT, 1, cv2.LINE_AA)
    _draw_legend(img, items, size, margin, lfs)
    return img
