"""The UAV camera's view of one world, drawn with OpenCV primitives after projection.

What is drawn (thesis chapter 5; docs/rules.md, "Arena and mission"): the floor with its 1 m
grid of white tape, the green (y = +10), red (y = -10) and white (x = +/-10) edge lines; each
target in play as a cylinder (a dark bumper ring around a white body, a red or green top
plate, a dark heading mark) at ``rules.target_height``; each obstacle robot as a dark
cylinder with a grey top and its white pole up to ``pole_height`` (body and pole radii
may be given per obstacle: a pole as wide as its body is a tall cylinder). UAVs are not
drawn (a UAV does not see itself; the other UAV of 7b is left out).

Everything is projected through :class:`~iarc_gym.perception.camera.Camera` and filled as
polygons with sub-pixel precision (no per-frame texture warp): the floor's outline and
each tape strip are clipped against the near plane; bodies are drawn far to near. Images
are RGB uint8 (H, W, 3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..rules import MissionRules
from .camera import Camera, CameraPose

__all__ = ["SceneParams", "SceneRenderer", "target_visibility"]

RGB = tuple[int, int, int]


@dataclass(frozen=True)
class SceneParams:
    """Appearance of the arena and robots (m, RGB colours)."""

    floor_rgb: RGB = (128, 118, 104)
    """Floor (a grey gym floor)."""
    sky_rgb: RGB = (30, 30, 36)
    """What a ray that misses the floor sees."""
    floor_extent: float = 60.0
    """Half size of the drawn floor square around the arena centre, m."""
    grid_rgb: RGB = (235, 235, 235)
    grid_width: float = 0.05
    """Width of the grid tape, m."""
    edge_width: float = 0.08
    """Width of the edge lines, m."""
    green_rgb: RGB = (30, 160, 60)
    red_rgb: RGB = (200, 40, 35)
    white_rgb: RGB = (245, 245, 245)
    bumper_rgb: RGB = (35, 35, 35)
    """The dark bumper ring and side of a target (the edge the detector finds)."""
    body_rgb: RGB = (240, 240, 240)
    body_fraction: float = 0.82
    """Radius of the white top over the robot radius (the rest is the bumper ring)."""
    plate_fraction: float = 0.42
    """Radius of the coloured top plate over the robot radius."""
    plate_rgb: tuple[RGB, RGB] = ((215, 30, 30), (30, 175, 50))
    """Plate colours, alternating over the targets (red, green)."""
    mark_rgb: RGB = (20, 20, 20)
    mark_span: tuple[float, float] = (0.5, 0.78)
    """Heading mark from / to these fractions of the radius along the heading."""
    mark_half_width: float = 0.08
    """Half width of the heading mark over the radius."""
    obstacle_body_rgb: RGB = (45, 45, 50)
    obstacle_top_rgb: RGB = (150, 150, 150)
    pole_rgb: RGB = (225, 225, 225)
    pole_radius: float = 0.025
    """Radius of an obstacle's pole, m."""
    cull_margin: float = 0.1
    """Robots farther than their radius plus this outside the floor footprint are skipped, m."""
    pole_reach: float = 2.0
    """An obstacle is drawn if within this many pole heights of the footprint (a tall pole
    near the camera sweeps across the view from outside it)."""
    circle_segments: int = 40
    """Vertices of a drawn circle."""
    antialias: bool = True
    """Anti-aliased polygon edges (``cv2.LINE_AA``)."""


_SHIFT = 4
_SCALE = float(1 << _SHIFT)


def _circle(segments: int) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    return np.stack([np.cos(a), np.sin(a)], -1)


class SceneRenderer:
    """Draws a camera view of a world (see the module docstring).

    Args:
        rules: the mission's geometry (arena size, grid spacing, robot radii and heights).
        camera: the :class:`Camera`.
        params: :class:`SceneParams`.
    """

    def __init__(
        self, rules: MissionRules, camera: Camera | None = None, params: SceneParams | None = None
    ) -> None:
        self.rules = rules
        self.camera = camera or Camera()
        self.p = params or SceneParams()
        self._unit = _circle(self.p.circle_segments)
        self._line = cv2.LINE_AA if self.p.antialias else cv2.LINE_8
        strips = self._floor_strips()
        self._strip_rects = [rect for rect, _ in strips]
        self._strip_colors = [color for _, color in strips]
        self._strip_boxes = np.array(
            [
                [r[:, 0].min(), r[:, 0].max(), r[:, 1].min(), r[:, 1].max()]
                for r in self._strip_rects
            ]
        )
        shape = (self.camera.height, self.camera.width, 3)
        self._sky = np.empty(shape, np.uint8)
        self._sky[:] = self.p.sky_rgb
        self._floor = np.empty(shape, np.uint8)
        self._floor[:] = self.p.floor_rgb

    # ------------------------------------------------------------------ geometry
    def _floor_strips(self) -> list[tuple[np.ndarray, RGB]]:
        """The floor tape as (4, 3) world rectangles with their colours, grid then edges."""
        r, p = self.rules, self.p
        h = r.half_size
        n = int(round(r.arena_size / r.grid_spacing))
        out = []
        g = 0.5 * p.grid_width
        for i in range(1, n):
            c = -h + i * r.grid_spacing
            out.append((_rect(c - g, c + g, -h, h), p.grid_rgb))
            out.append((_rect(-h, h, c - g, c + g), p.grid_rgb))
        e = 0.5 * p.edge_width
        out.append((_rect(-h - e, -h + e, -h - e, h + e), p.white_rgb))
        out.append((_rect(h - e, h + e, -h - e, h + e), p.white_rgb))
        out.append((_rect(-h - e, h + e, h - e, h + e), p.green_rgb))
        out.append((_rect(-h - e, h + e, -h - e, -h + e), p.red_rgb))
        return out

    def _fill_world_polygon(self, img, pose: CameraPose, poly_world, color) -> None:
        """Fill a planar world polygon (n, 3), clipped against the near plane."""
        pc = pose.to_camera(poly_world)
        if np.any(pc[:, 2] <= self.camera.near):
            pc = _clip_near(pc, self.camera.near)
            if pc.shape[0] < 3:
                return
        self._fill_cam(img, pc, color)

    def _fill_cam(self, img, pc, color, convex=True) -> None:
        cam = self.camera
        u = cam.f * pc[:, 0] / pc[:, 2] + cam.cx
        v = cam.f * pc[:, 1] / pc[:, 2] + cam.cy
        pts = np.stack([u, v], -1)
        # keep the integer coordinates in range for OpenCV; far points are clamped
        pts = np.clip(pts, -1e5, 1e5)
        pts = np.round(pts * _SCALE).astype(np.int32)
        if convex:
            cv2.fillConvexPoly(img, pts, color, self._line, _SHIFT)
        else:
            cv2.fillPoly(img, [pts], color, self._line, _SHIFT)

    def _fill_hull(self, img, pc, color) -> None:
        """Fill the convex hull of camera points (n, 3) in front of the near plane."""
        pc = pc[pc[:, 2] > self.camera.near]
        if pc.shape[0] < 3:
            return
        cam = self.camera
        uv = np.stack(
            [cam.f * pc[:, 0] / pc[:, 2] + cam.cx, cam.f * pc[:, 1] / pc[:, 2] + cam.cy], -1
        )
        uv = np.round(np.clip(uv, -1e5, 1e5) * _SCALE).astype(np.int32)
        hull = cv2.convexHull(uv)
        cv2.fillConvexPoly(img, hull, color, self._line, _SHIFT)

    def _footprint(self, pose: CameraPose):
        """(World (xmin, xmax, ymin, ymax) seen on the floor or None if no pixel sees it,
        whether the floor fills the whole image)."""
        cam = self.camera
        pts = cam.backproject_to_plane(pose, cam.corner_pixels(), 0.0)
        hit = np.all(np.isfinite(pts), axis=-1)
        ext = self.p.floor_extent
        if not hit.all():
            zmin, _ = cam.depth_range_on_plane(pose, 0.0)
            if not math.isfinite(zmin):
                return None, False
            return (-ext, ext, -ext, ext), False
        inside = np.all(np.abs(pts[:, :2]) < ext)
        fp = (pts[:, 0].min(), pts[:, 0].max(), pts[:, 1].min(), pts[:, 1].max())
        return fp, bool(inside)

    # ------------------------------------------------------------------ drawing
    def render(
        self,
        pose: CameraPose,
        target_pos,
        target_dir,
        target_in_play,
        *,
        obstacle_pos,
        pole_height,
        out: np.ndarray | None = None,
        obstacle_radius=None,
        pole_radius=None,
    ) -> np.ndarray:
        """The camera image (H, W, 3) uint8 RGB.

        Args:
            pose: the camera's pose.
            target_pos: (N, 2) m world; ``target_dir`` (N, 2) unit heading vectors;
                ``target_in_play`` (N,) bool (only those are drawn).
            obstacle_pos: (M, 2) m world; ``pole_height`` (M,) m above the floor.
            out: optional (H, W, 3) uint8 buffer to draw into.
            obstacle_radius: (M,) body radii, m, or None for ``rules.obstacle_radius``.
            pole_radius: (M,) pole radii, m, or None for ``SceneParams.pole_radius`` (a
                pole as wide as its body draws a tall cylindrical obstacle).
        """
        cam, p = self.camera, self.p
        shape = (cam.height, cam.width, 3)
        if out is None:
            out = np.empty(shape, np.uint8)
        elif out.shape != shape or out.dtype != np.uint8:
            raise ValueError(f"out must be a uint8 array of shape {shape}")
        fp, full_floor = self._footprint(pose)
        if fp is None:
            np.copyto(out, self._sky)
            return out
        if full_floor:
            np.copyto(out, self._floor)
        else:
            np.copyto(out, self._sky)
            ext = p.floor_extent
            self._fill_world_polygon(out, pose, _rect(-ext, ext, -ext, ext), p.floor_rgb)
        x0, x1, y0, y1 = fp
        bb = self._strip_boxes
        vis = (bb[:, 1] >= x0) & (bb[:, 0] <= x1) & (bb[:, 3] >= y0) & (bb[:, 2] <= y1)
        for i in np.flatnonzero(vis):
            rect = self._strip_rects[i].copy()
            rect[:, 0] = np.clip(rect[:, 0], x0 - 1.0, x1 + 1.0)
            rect[:, 1] = np.clip(rect[:, 1], y0 - 1.0, y1 + 1.0)
            self._fill_world_polygon(out, pose, rect, self._strip_colors[i])
        self._draw_robots(
            out,
            pose,
            fp,
            target_pos,
            target_dir,
            target_in_play,
            obstacle_pos,
            pole_height,
            obstacle_radius,
            pole_radius,
        )
        return out

    def _draw_robots(
        self, img, pose, fp, tpos, tdir, in_play, opos, pole_h, orad=None, prad=None
    ) -> None:
        r = self.rules
        tpos = np.asarray(tpos, float).reshape(-1, 2)
        tdir = np.asarray(tdir, float).reshape(-1, 2)
        in_play = np.asarray(in_play, bool).reshape(-1)
        opos = np.asarray(opos, float).reshape(-1, 2)
        pole_h = np.asarray(pole_h, float).reshape(-1)
        m = len(opos)
        if not (len(tdir) == len(tpos) == len(in_play)) or len(pole_h) != m:
            raise ValueError(
                "target_pos, target_dir, target_in_play (and obstacle_pos, "
                "pole_height) must have matching lengths"
            )
        orad = None if orad is None else np.broadcast_to(np.asarray(orad, float), (m,))
        prad = None if prad is None else np.broadcast_to(np.asarray(prad, float), (m,))
        x0, x1, y0, y1 = fp
        reach = max(r.target_radius, r.obstacle_radius) + self.p.cull_margin
        oreach = reach
        if orad is not None:
            oreach = np.maximum(r.target_radius, orad) + self.p.cull_margin
        with np.errstate(invalid="ignore"):
            tv = (
                in_play
                & (tpos[:, 0] > x0 - reach)
                & (tpos[:, 0] < x1 + reach)
                & (tpos[:, 1] > y0 - reach)
                & (tpos[:, 1] < y1 + reach)
            )
            pad = oreach + self.p.pole_reach * np.maximum(np.nan_to_num(pole_h), 0.0)
            ov = (
                (opos[:, 0] > x0 - pad)
                & (opos[:, 0] < x1 + pad)
                & (opos[:, 1] > y0 - pad)
                & (opos[:, 1] < y1 + pad)
            )
        tj = np.flatnonzero(tv)
        oj = np.flatnonzero(ov)
        if tj.size == 0 and oj.size == 0:
            return
        g = pose.R_world_cam[:, 2]
        h = r.target_height
        # depth of each body's nearest top point, to draw far to near
        td = (tpos[tj, 0] - pose.position[0]) * g[0] + (tpos[tj, 1] - pose.position[1]) * g[1]
        td = td + (h - pose.position[2]) * g[2]
        od = (opos[oj, 0] - pose.position[0]) * g[0] + (opos[oj, 1] - pose.position[1]) * g[1]
        top = np.where(np.isfinite(pole_h[oj]), np.maximum(pole_h[oj], h), h)
        od = od + np.minimum((h - pose.position[2]) * g[2], (top - pose.position[2]) * g[2])
        order = sorted(
            [(d, 0, j) for d, j in zip(td, tj, strict=True)]
            + [(d, 1, j) for d, j in zip(od, oj, strict=True)],
            key=lambda t: -t[0],
        )
        tgt_px = self._target_pixels(pose, tpos[tj], tdir[tj]) if tj.size else None
        slot = {int(j): i for i, j in enumerate(tj)}
        for _, kind, j in order:
            if kind == 0:
                pts = None if tgt_px is None else tgt_px[slot[int(j)]]
                if pts is None:
                    self._draw_target(img, pose, tpos[j], tdir[j], j)
                else:
                    self._draw_target_px(img, pts, j)
            else:
                self._draw_obstacle(
                    img,
                    pose,
                    opos[j],
                    pole_h[j],
                    None if orad is None else float(orad[j]),
                    None if prad is None else float(prad[j]),
                )

    def _target_pixels(self, pose, xy, d):
        """Fixed-point pixels (T, P, 2) of every drawn vertex of targets ``xy`` (T, 2), or
        None for a target with a vertex at or behind the near plane (drawn the slow way)."""
        pts = self._target_template(xy, d)
        pc = pose.to_camera(pts)
        cam = self.camera
        z = pc[..., 2]
        ok = np.all(z > cam.near, axis=1)
        zs = np.where(ok[:, None], z, 1.0)
        u = cam.f * pc[..., 0] / zs + cam.cx
        v = cam.f * pc[..., 1] / zs + cam.cy
        uv = np.stack([u, v], -1)
        uv = np.round(np.clip(uv, -1e5, 1e5) * _SCALE).astype(np.int32)
        return [uv[i] if ok[i] else None for i in range(uv.shape[0])]

    def _target_template(self, xy, d) -> np.ndarray:
        """World vertices (T, P, 3): bottom rim, top rim, body rim, plate rim, mark quad."""
        p, r = self.p, self.rules
        R, h = r.target_radius, r.target_height
        n = self._unit.shape[0]
        t = xy.shape[0]
        pts = np.empty((t, 4 * n + 4, 3))
        for i, (rad, z) in enumerate(
            ((R, 0.0), (R, h), (p.body_fraction * R, h), (p.plate_fraction * R, h))
        ):
            pts[:, i * n : (i + 1) * n, :2] = xy[:, None, :] + rad * self._unit[None]
            pts[:, i * n : (i + 1) * n, 2] = z
        nrm = np.hypot(d[:, 0], d[:, 1])
        fwd = np.where(nrm[:, None] > 0, d / np.where(nrm > 0, nrm, 1.0)[:, None], [1.0, 0.0])
        left = np.stack([-fwd[:, 1], fwd[:, 0]], -1)
        a, b = p.mark_span[0] * R, p.mark_span[1] * R
        w = p.mark_half_width * R
        q = 4 * n
        pts[:, q + 0, :2] = xy + a * fwd + w * left
        pts[:, q + 1, :2] = xy + b * fwd + w * left
        pts[:, q + 2, :2] = xy + b * fwd - w * left
        pts[:, q + 3, :2] = xy + a * fwd - w * left
        pts[:, q:, 2] = h
        return pts

    def _draw_target_px(self, img, uv, j) -> None:
        p = self.p
        n = self._unit.shape[0]
        line = self._line
        hull = cv2.convexHull(uv[: 2 * n])
        cv2.fillConvexPoly(img, hull, p.bumper_rgb, line, _SHIFT)
        cv2.fillConvexPoly(img, uv[2 * n : 3 * n], p.body_rgb, line, _SHIFT)
        cv2.fillConvexPoly(img, uv[3 * n : 4 * n], p.plate_rgb[j % len(p.plate_rgb)], line, _SHIFT)
        cv2.fillConvexPoly(img, uv[4 * n :], p.mark_rgb, line, _SHIFT)

    def _cylinder_points(self, pose, xy, radius, z0, z1, unit=None):
        unit = self._unit if unit is None else unit
        ring = xy + radius * unit
        n = ring.shape[0]
        pts = np.empty((2 * n, 3))
        pts[:n, :2] = ring
        pts[n:, :2] = ring
        pts[:n, 2] = z0
        pts[n:, 2] = z1
        return pose.to_camera(pts)

    def _disc(self, img, pose, xy, radius, z, color) -> None:
        pts = np.empty((self._unit.shape[0], 3))
        pts[:, :2] = xy + radius * self._unit
        pts[:, 2] = z
        pc = pose.to_camera(pts)
        if np.any(pc[:, 2] <= self.camera.near):
            pc = _clip_near(pc, self.camera.near)
            if pc.shape[0] < 3:
                return
        self._fill_cam(img, pc, color)

    def _draw_target(self, img, pose, xy, d, j) -> None:
        p, r = self.p, self.rules
        R, h = r.target_radius, r.target_height
        self._fill_hull(img, self._cylinder_points(pose, xy, R, 0.0, h), p.bumper_rgb)
        self._disc(img, pose, xy, p.body_fraction * R, h, p.body_rgb)
        self._disc(img, pose, xy, p.plate_fraction * R, h, p.plate_rgb[j % len(p.plate_rgb)])
        n = np.hypot(d[0], d[1])
        if n > 0:
            fwd = np.asarray(d) / n
            left = np.array([-fwd[1], fwd[0]])
            a, b = p.mark_span[0] * R, p.mark_span[1] * R
            w = p.mark_half_width * R
            quad = np.empty((4, 3))
            quad[:, 2] = h
            quad[0, :2] = xy + a * fwd + w * left
            quad[1, :2] = xy + b * fwd + w * left
            quad[2, :2] = xy + b * fwd - w * left
            quad[3, :2] = xy + a * fwd - w * left
            self._fill_world_polygon(img, pose, quad, p.mark_rgb)

    def _draw_obstacle(self, img, pose, xy, pole_height, radius=None, pole_radius=None) -> None:
        p, r = self.p, self.rules
        R = r.obstacle_radius if radius is None else radius
        h = r.target_height
        self._fill_hull(img, self._cylinder_points(pose, xy, R, 0.0, h), p.obstacle_body_rgb)
        self._disc(img, pose, xy, p.body_fraction * R, h, p.obstacle_top_rgb)
        top = float(pole_height)
        if not math.isfinite(top) or top <= h:
            return
        # clip the pole's axis where it passes the camera's near plane
        g = pose.R_world_cam[2, 2]
        d_base = pose.to_camera(np.array([xy[0], xy[1], h]))[2]
        if pole_radius is None:
            pr = p.pole_radius
            lim = 2.0 * self.camera.near + pr
        else:
            # the rim's depth spreads by the pole radius times the optical axis' horizontal part
            pr = pole_radius
            lim = 2.0 * self.camera.near + pr * math.sqrt(max(0.0, 1.0 - g * g))
        if d_base <= lim and (g >= 0 or d_base + g * (top - h) <= lim):
            return
        d_top = d_base + g * (top - h)
        z0, z1 = h, top
        if d_base <= lim:
            z0 = h + (lim - d_base) / g
        if d_top <= lim:
            z1 = h + (lim - d_base) / g
        if z1 <= z0:
            return
        self._fill_hull(img, self._cylinder_points(pose, xy, pr, z0, z1), p.pole_rgb)


def _rect(x0, x1, y0, y1) -> np.ndarray:
    return np.array([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]])


def _clip_near(pc: np.ndarray, near: float) -> np.ndarray:
    """Sutherland-Hodgman: the part of the camera-frame polygon (n, 3) with z >= near."""
    out = []
    n = pc.shape[0]
    for i in range(n):
        a, b = pc[i], pc[(i + 1) % n]
        ina, inb = a[2] >= near, b[2] >= near
        if ina:
            out.append(a)
        if ina != inb:
            t = (near - a[2]) / (b[2] - a[2])
            out.append(a + t * (b - a))
    return np.array(out) if out else np.empty((0, 3))


def target_visibility(
    camera: Camera, pose: CameraPose, target_pos, target_in_play, *, rules: MissionRules
) -> tuple[np.ndarray, np.ndarray]:
    """Which targets the camera sees: (full, centre), (N,) bool each.

    ``full``: in play and its whole top rim (radius ``target_radius`` at ``target_height``)
    projects inside the image; ``centre``: in play and its plate centre projects inside the
    image. Occlusion by poles is ignored.
    """
    tpos = np.asarray(target_pos, float).reshape(-1, 2)
    play = np.asarray(target_in_play, bool).reshape(-1)
    n = tpos.shape[0]
    c = np.empty((n, 3))
    c[:, :2] = tpos
    c[:, 2] = rules.target_height
    uv, _ = camera.project(pose, c)
    centre = play & camera.in_image(uv)
    ring = np.empty((n, 16, 3))
    ring[..., :2] = tpos[:, None, :] + rules.target_radius * _circle(16)[None]
    ring[..., 2] = rules.target_height
    uvr, _ = camera.project(pose, ring)
    full = play & np.all(camera.in_image(uvr), axis=-1)
    return full, centre
