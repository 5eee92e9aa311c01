"""A top-down view of one world, drawn with OpenCV. It reads a state; it never changes one.

North (y = +10, side 0's green line) is up. Targets are drawn with a heading arrow and
coloured by behaviour mode, obstacles with a ring whose thickness grows with their
pole's height, each UAV as a cross with its altitude. With ``legend=True`` (the envs'
``render()``, so the demo video too) a strip under the arena names every colour in the
words of the docs' tables (docs/rendering.md):

- targets: red driving forward, orange in a noise turn, purple reversing (the 180 deg
  turn), blue in a top-touch spin (45 deg); the arrow is the heading;
- the green line (green, north; a target out through it is herded, +2000), the other
  edges (-1000 each: red, south, which is UAV 1's green line in Mission 7b, and white,
  east and west);
- obstacles: black discs whose outer ring is thicker the taller the pole;
- UAVs: a ring with a cross (UAV 0 blue, UAV 1 magenta) and the altitude in metres.

The header gives the time, the score and the targets herded and out through the other
edges.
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

            warnings.warn(
                "render_mode='human' needs OpenCV with a GUI (opencv-python); "
                "this OpenCV is headless, so nothing is shown",
                stacklevel=3,
            )
            _WARNED[0] = True
        return False


_BG = (235, 235, 235)
_GRID = (200, 200, 200)
_GREEN = (40, 170, 60)
_RED = (210, 50, 40)
_WHITE = (255, 255, 255)
_EDGE = (120, 120, 120)
_TARGET = {0: (200, 60, 60), 1: (230, 130, 40), 2: (120, 60, 200), 3: (40, 120, 220)}
"""Target colour by ``TargetMode``: FORWARD, NOISE, REVERSE, TOUCH."""
_TARGET_WORDS = {0: "forward", 1: "noise turn", 2: "reversing", 3: "top-touch spin"}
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
    state: dict,
    rules: MissionRules,
    uav_radius: float = 0.3,
    *,
    size: int = 512,
    legend: bool = False,
) -> np.ndarray:
    """An RGB image (size, size, 3) uint8 of one world's state dict (``world_state()``).

    With ``legend`` the arena is drawn smaller, above a strip that names the colours
    (module docstring); without, it fills the image.
    """
    _cv2()  # without OpenCV, its ImportError comes first
    if size < 64:
        raise ValueError(f"size must be >= 64 px, got {size}")
    h = rules.half_size
    margin = 0.06 * size
    fs = size / 1100.0
    n_uav = np.asarray(state["uav_pos"]).reshape(-1, 3).shape[0]
    items = _legend_items(n_uav) if legend else []
    lfs = max(fs, 0.3)  # legible at the sizes of the docs' animations
    strip = _legend_layout(items, size, margin, lfs)[1] if legend else 0
    scale = (size - 2 * margin - strip) / rules.arena_size
    left = margin + 0.5 * (size - 2 * margin - rules.arena_size * scale)
    header = 0

    def px(x, y):
        return (int(round(left + (x + h) * scale)), int(round(header + margin + (h - y) * scale)))

    img = np.empty((size, size, 3), np.uint8)
    img[:] = _BG
    _draw_arena(img, px, rules, size)
    _draw_targets(img, px, state, rules, scale)
    _draw_obstacles(img, px, state, rules, scale)
    _draw_uavs(img, px, state, max(3, int(round(uav_radius * scale))), size, fs)
    _draw_header(img, state, margin, fs)
    if legend:
        _draw_legend(img, items, size, margin, lfs)
    return img


def _draw_arena(img, px, rules: MissionRules, size: int) -> None:
    """The grid lines and the edges: green (north), red (south), white (east, west);
    ``px(x, y)`` is the pixel of a point of the arena, m."""
    cv2 = _cv2()
    h = rules.half_size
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


def _draw_targets(img, px, state: dict, rules: MissionRules, scale: float) -> None:
    """Each target in play, coloured by its mode, with an arrow along its heading
    (``scale`` px/m)."""
    cv2 = _cv2()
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


def _draw_obstacles(img, px, state: dict, rules: MissionRules, scale: float) -> None:
    """Each obstacle, its ring's width growing with its pole's height."""
    r_o = max(2, int(round(rules.obstacle_radius * scale)))
    for o in range(len(state["obstacle_pos"])):
        x, y = state["obstacle_pos"][o]
        pole = float(state["pole_height"][o])
        ring = 1 + int(round(3 * pole / max(rules.pole_height_max, 1e-9)))
        _obstacle(img, px(x, y), r_o, ring)


def _draw_uavs(img, px, state: dict, r_u: int, size: int, fs: float) -> None:
    """Each UAV (``r_u`` px) in its side's colour, with its altitude, m, beside it."""
    cv2 = _cv2()
    font = cv2.FONT_HERSHEY_SIMPLEX
    upos = np.asarray(state["uav_pos"]).reshape(-1, 3)
    for k in range(upos.shape[0]):
        x, y, z = upos[k]
        col = _UAV[k % 2]
        c = px(x, y)
        _uav(img, c, r_u, col, 1 + size // 400)
        cv2.putText(img, f"{z:.2f} m", (c[0] + r_u + 2, c[1] - r_u), font, fs, col, 1, cv2.LINE_AA)


def _draw_header(img, state: dict, margin: float, fs: float) -> None:
    """The header: the time, the score, the targets herded and out through the other
    edges (one per side in Mission 7b)."""
    cv2 = _cv2()
    font = cv2.FONT_HERSHEY_SIMPLEX
    score = state["score"]
    score_txt = (
        f"{float(score):+.0f}"
        if np.ndim(score) == 0
        else " / ".join(f"{float(v):+.0f}" for v in np.ravel(score))
    )
    herded = " / ".join(str(int(v)) for v in np.ravel(state["herded"]))
    lost = " / ".join(str(int(v)) for v in np.ravel(state["lost"]))
    text = (
        f"t {float(state['time']):6.1f} s   score {score_txt}   herded {herded}  other edges {lost}"
    )
    cv2.putText(img, text, (int(margin), int(margin * 0.7)), font, fs * 1.2, _TEXT, 1, cv2.LINE_AA)


def _obstacle(img, c, r, ring) -> None:
    cv2 = _cv2()
    cv2.circle(img, c, r, _OBSTACLE, -1, cv2.LINE_AA)
    cv2.circle(img, c, r + 3, _OBSTACLE, ring, cv2.LINE_AA)


def _uav(img, c, r, col, width) -> None:
    cv2 = _cv2()
    cv2.circle(img, c, r, col, width, cv2.LINE_AA)
    d = int(r * 0.7)
    cv2.line(img, (c[0] - d, c[1] - d), (c[0] + d, c[1] + d), col, 1, cv2.LINE_AA)
    cv2.line(img, (c[0] - d, c[1] + d), (c[0] + d, c[1] - d), col, 1, cv2.LINE_AA)


def _legend_items(n_uav: int) -> list[tuple[str, tuple, str]]:
    """(kind, colours, words) of each legend entry, in reading order."""
    items: list[tuple[str, tuple, str]] = [
        ("target", (_TARGET[m],), _TARGET_WORDS[m]) for m in sorted(_TARGET)
    ]
    items.append(("arrow", (_TEXT,), "heading"))
    if n_uav > 1:
        items += [
            ("line", (_GREEN,), "UAV 0's green line"),
            ("line", (_RED,), "UAV 1's green line"),
            ("line", (_WHITE,), "other edges"),
        ]
    else:
        items += [("line", (_GREEN,), "green line"), ("line", (_RED, _WHITE), "other edges")]
    items.append(("obstacle", (_OBSTACLE,), "obstacle, ring: pole height"))
    for k in range(n_uav):
        name = "UAV, altitude" if n_uav == 1 else f"UAV {k}"
        items.append(("uav", (_UAV[k % 2],), name))
    return items


def _canvas(size: int, items) -> tuple:
    """What a view with a legend strip starts from: ``(cv2, margin, font scale, legend
    font scale, legend strip height)`` for a ``size`` px square image (>= 64 px)."""
    cv2 = _cv2()
    if size < 64:
        raise ValueError(f"size must be >= 64 px, got {size}")
    margin = 0.06 * size
    fs = size / 1100.0
    lfs = max(fs, 0.3)
    return cv2, margin, fs, lfs, _legend_layout(items, size, margin, lfs)[1]


def _legend_layout(items, size, margin, fs):
    """Each item's (x, row) and the strip's height: items flow left to right in rows."""
    cv2 = _cv2()
    (_, th), _ = cv2.getTextSize("Ag", cv2.FONT_HERSHEY_SIMPLEX, fs, 1)
    sw = int(round(2.2 * th))  # swatch width
    row_h = int(round(2.0 * th))
    x, row, out = margin, 0, []
    for _kind, cols, words in items:
        (tw, _), _ = cv2.getTextSize(words, cv2.FONT_HERSHEY_SIMPLEX, fs, 1)
        w = sw * len(cols) + 4 + tw + int(1.5 * th)
        if x + w > size - margin and x > margin:
            x, row = margin, row + 1
        out.append((int(x), row))
        x += w
    return out, (row + 1) * row_h + int(0.5 * th), (sw, row_h, th)


def _draw_legend(img, items, size, margin, fs) -> None:
    cv2 = _cv2()
    places, strip, (sw, row_h, th) = _legend_layout(items, size, margin, fs)
    top = size - strip - int(0.5 * margin)
    cv2.line(img, (int(margin), top), (int(size - margin), top), _GRID, 1)
    r = max(2, th // 2)
    for (kind, cols, words), (x, row) in zip(items, places, strict=True):
        cy = top + int(0.5 * th) + row * row_h + row_h // 2
        for i, col in enumerate(cols):
            cx = x + i * sw + sw // 2
            if kind == "target":
                cv2.circle(img, (cx, cy), r + 1, col, -1, cv2.LINE_AA)
            elif kind == "arrow":
                cv2.arrowedLine(
                    img,
                    (cx - sw // 2 + 1, cy),
                    (cx + sw // 2 - 1, cy),
                    col,
                    1,
                    cv2.LINE_AA,
                    tipLength=0.4,
                )
            elif kind == "line":
                cv2.line(
                    img, (cx - sw // 2 + 1, cy), (cx + sw // 2 - 1, cy), col, max(2, size // 150)
                )
            elif kind == "obstacle":
                _obstacle(img, (cx, cy), max(2, r - 1), 2)
            elif kind == "rect":
                cv2.rectangle(img, (cx - sw // 2 + 1, cy - r), (cx + sw // 2 - 1, cy + r), col, 1)
            else:
                _uav(img, (cx, cy), r + 1, col, 1)
        tx = x + sw * len(cols) + 4
        cv2.putText(
            img, words, (tx, cy + th // 2), cv2.FONT_HERSHEY_SIMPLEX, fs, _TEXT, 1, cv2.LINE_AA
        )
