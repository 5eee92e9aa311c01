"""A top-down view of one world, drawn with OpenCV. It reads a state; it never changes one.

North (y = +10, side 0's green line) is up. Targets are drawn with a heading arrow and
coloured by behaviour mode, obstacles with a ring whose thickness grows with their
pole's height, each UAV as a cross with its altitude.
"""

from __future__ import annotations

import numpy as np

from ..rules import MissionRules

__all__ = ["render_topdown", "show"]

_WARNED = [False]


def show(img: np.ndarray, title: str, wait_ms: int = 1) -> bool:
    """Show an RGB image in an OpenCV window; False (with one warning) where OpenCV has
    no GUI (the headless build)."""
    cv2 = _cv2()
    try:
        cv2.imshow(title, img[:, :, ::-1])
        cv2.waitKey(max(1, int(wait_ms)))
        return True
    except cv2.error:
        if not _WARNED[0]:
            import warnings

            warnings.warn("render_mode='human' needs OpenCV with a GUI (opencv-python); "
                          "this OpenCV is headless, so nothing is shown", stacklevel=3)  # fmt: skip
            _WARNED[0] = True
        return False


_BG = (235, 235, 235)
_GRID = (200, 200, 200)
_GREEN = (40, 170, 60)
_RED = (210, 50, 40)
_WHITE = (255, 255, 255)
_EDGE = (120, 120, 120)
_TARGET = {0: (200, 60, 60), 1: (230, 130, 40), 2: (120, 60, 200), 3: (40, 120, 220)}
_OBSTACLE = (40, 40, 40)
_UAV = ((20, 90, 220), (220, 30, 140))
_TEXT = (20, 20, 20)


def _cv2():
    try:
        import cv2
    except ImportError as e:  # pragma: no cover - cv2 is a core dependency
        raise ImportError("rendering needs OpenCV: pip install opencv-python-headless") from e
    return cv2


def render_topdown(
    state: dict, rules: MissionRules, uav_radius: float = 0.3, size: int = 512
) -> np.ndarray:
    """An RGB image (size, size, 3) uint8 of one world's state dict (``world_state()``)."""
    cv2 = _cv2()
    if size < 64:
        raise ValueError(f"size must be >= 64 px, got {size}")
    h = rules.half_size
    margin = 0.06 * size
    scale = (size - 2 * margin) / rules.arena_size
    header = 0

    def px(x, y):
        return (int(round(margin + (x + h) * scale)), int(round(header + margin + (h - y) * scale)))

    img = np.empty((size, size, 3), np.uint8)
    img[:] = _BG
    lines = int(round(rules.arena_size / rules.grid_spacing))
    for i in range(lines + 1):
        c = -h + i * rules.grid_spacing
        cv2.line(img, px(c, -h), px(c, h), _GRID, 1)
        cv2.line(img, px(-h, c), px(h, c), _GRID, 1)
    thick = max(2, size // 150)
    cv2.line(img, px(-h, h), px(h, h), _GREEN, thick)
    cv2.line(img, px(-h, -h), px(h, -h), _RED, thick)
    cv2.line(img, px(-h, -h), px(-h, h), _WHITE, thick)
    cv2.line(img, px(h, -h), px(h, h), _WHITE, thick)

    r_t = max(2, int(round(rules.target_radius * scale)))
    for j in range(len(state["target_pos"])):
        if not state["target_in_play"][j]:
            continue
        x, y = state["target_pos"][j]
        hd = state["target_heading"][j]
        col = _TARGET.get(int(state["target_mode"][j]), _TARGET[0])
        cv2.circle(img, px(x, y), r_t, col, -1, cv2.LINE_AA)
        tip = (x + 0.45 * np.cos(hd), y + 0.45 * np.sin(hd))
        cv2.arrowedLine(img, px(x, y), px(*tip), _TEXT, 1, cv2.LINE_AA, tipLength=0.35)

    r_o = max(2, int(round(rules.obstacle_radius * scale)))
    for o in range(len(state["obstacle_pos"])):
        x, y = state["obstacle_pos"][o]
        cv2.circle(img, px(x, y), r_o, _OBSTACLE, -1, cv2.LINE_AA)
        pole = float(state["pole_height"][o])
        ring = 1 + int(round(3 * pole / max(rules.pole_height_max, 1e-9)))
        cv2.circle(img, px(x, y), r_o + 3, _OBSTACLE, ring, cv2.LINE_AA)

    upos = np.asarray(state["uav_pos"]).reshape(-1, 3)
    r_u = max(3, int(round(uav_radius * scale)))
    font = cv2.FONT_HERSHEY_SIMPLEX
    fs = size / 1100.0
    for k in range(upos.shape[0]):
        x, y, z = upos[k]
        col = _UAV[k % 2]
        c = px(x, y)
        cv2.circle(img, c, r_u, col, 1 + size // 400, cv2.LINE_AA)
        d = int(r_u * 0.7)
        cv2.line(img, (c[0] - d, c[1] - d), (c[0] + d, c[1] + d), col, 1, cv2.LINE_AA)
        cv2.line(img, (c[0] - d, c[1] + d), (c[0] + d, c[1] - d), col, 1, cv2.LINE_AA)
        cv2.putText(img, f"{z:.2f} m", (c[0] + r_u + 2, c[1] - r_u), font, fs, col, 1, cv2.LINE_AA)

    score = state["score"]
    score_txt = (
        f"{float(score):+.0f}"
        if np.ndim(score) == 0
        else " / ".join(f"{float(v):+.0f}" for v in np.ravel(score))
    )
    herded = np.ravel(state["herded"])
    lost = np.ravel(state["lost"])
    text = (
        f"t {float(state['time']):6.1f} s   score {score_txt}   "
        f"herded {int(herded[0])}  lost {int(lost[0])}"
    )
    cv2.putText(img, text, (int(margin), int(margin * 0.7)), font, fs * 1.2, _TEXT, 1, cv2.LINE_AA)
    return img
