"""Contacts between the bodies of one world (thesis chapter 4, "Collision Detection Block";
docs/rules.md, "Target robot" and "UAV interactions").

All ground bodies are discs: targets (radius ``target_radius``), obstacle robots
(``obstacle_radius``) and every UAV whose underside is below a target's top plate
(``uav_radius``; a UAV standing on the floor blocks) and that has not left the world (7b:
:func:`~iarc_gym.sim.referee.left_mask`; it touches and blocks nothing). One step of
contacts:

1. Push apart (:func:`separate`): ``contact_iterations`` passes of pairwise projection.
   Two targets move half the overlap each; a target touching an obstacle or a low UAV
   moves the whole overlap (T = (r_a + r_b - |t - o|) (t - o) / |t - o|, the thesis'
   translation); two obstacles move half each; an obstacle touching a low UAV moves.
   The obstacles are settled first; a target is then moved clear of all obstacles and
   low UAVs at once (:func:`_project_out`), so a wedged target cannot stay in one.
2. Bumpers (:func:`bumpers`): a body within ``contact_tolerance`` of contact presses a
   target's front bumper when it lies within ``bumper_half_angle`` of the heading,
   i.e. cos(psi) > cos(bumper_half_angle) with cos(psi) = (o - t) . h / |o - t|
   (equation 4.2 without its absolute value, which would count the rear half too). A
   pressed target not already reversing starts a reversal; a pressed obstacle stops for
   the next step.
3. Top touches (:func:`top_touches`): UAV k touches target j while it is horizontally
   within the sum of their radii and its underside is within ``touch_tolerance`` above
   the top plate (the thesis: altitude equal to the target's height). A touch starts
   the 45 deg spin when it begins; the UAV must leave the plate before the next counts.
"""

from __future__ import annotations

import math

from numba import njit

from .targets import REVERSE, start_reverse, start_touch

LOW_EPS = 1e-6
"""A UAV whose underside is more than this below a top plate is a ground body, m."""


@njit(cache=True, inline="always")
def _dir(dx, dy, d):
    """Unit vector along (dx, dy) of length d; +x when the centres coincide."""
    if d < 1e-12:
        return 1.0, 0.0
    return dx / d, dy / d


@njit(cache=True, inline="always")
def _push(pa, a, pb, c, b, reach, share):
    """Move disc ``a`` of ``pa[b]`` (and, with ``share`` = 0.5, disc ``c`` of ``pb[b]``)
    apart along the line between centres until they are ``reach`` apart; ``share`` is
    the part of the overlap that ``a`` takes (1: only ``a`` moves). True if they
    overlapped."""
    dx = pa[b, a, 0] - pb[b, c, 0]
    dy = pa[b, a, 1] - pb[b, c, 1]
    d2 = dx * dx + dy * dy
    if d2 >= reach * reach:
        return False
    d = math.sqrt(d2)
    ux, uy = _dir(dx, dy, d)
    s = share * (reach - d)
    pa[b, a, 0] += s * ux
    pa[b, a, 1] += s * uy
    if share < 1.0:
        pb[b, c, 0] -= (reach - d - s) * ux
        pb[b, c, 1] -= (reach - d - s) * uy
    return True


FREE_EPS = 1e-9
"""A point this close to a disc's rim counts as outside it (absorbs float round-off), m."""


@njit(cache=True, inline="always")
def _solid(b, q, opos, upos, m, r_to, r_tu, low_z, gone):
    """Disc q of the bodies a target cannot move, inflated by the target's radius: the
    obstacles (q < m), then the UAVs standing below the top plates. Returns (x, y, R,
    present); a UAV above ``low_z``, or one that has left the world (bit k of ``gone``,
    :func:`~iarc_gym.sim.referee.left_mask`), is not present."""
    if q < m:
        return opos[b, q, 0], opos[b, q, 1], r_to, True
    k = q - m
    return upos[b, k, 0], upos[b, k, 1], r_tu, upos[b, k, 2] < low_z and not (gone >> k) & 1


@njit(cache=True, inline="always")
def _is_free(b, x, y, opos, upos, m, n_solid, r_to, r_tu, low_z, gone):
    """Whether (x, y) lies outside every solid disc (within ``FREE_EPS``)."""
    for q in range(n_solid):
        cx, cy, rr, on = _solid(b, q, opos, upos, m, r_to, r_tu, low_z, gone)
        if not on:
            continue
        dx = x - cx
        dy = y - cy
        lim = rr - FREE_EPS
        if dx * dx + dy * dy < lim * lim:
            return False
    return True


@njit(cache=True, inline="always")
def _project_out(b, i, tpos, opos, upos, r_to, r_tu, low_z, gone):
    """Move target i of world b to the nearest point outside every obstacle and low UAV.

    These bodies do not yield to a target, so the target alone is moved, by the shortest
    translation that clears all of them at once. Clearing them one after the other would
    push a target that touches two of them (a wedge) from one into the other, and a pass
    would leave it overlapping the first. The nearest free point is the radial
    projection out of an overlapped disc when that point is outside the others (the
    thesis' translation T, the only case with a single contact); otherwise it is a
    point where two inflated rims cross. True if the target moved."""
    m = opos.shape[1]
    n_solid = m + upos.shape[1]
    x = tpos[b, i, 0]
    y = tpos[b, i, 1]
    best = math.inf
    bx = x
    by = y
    deepest = -1.0
    fx = x
    fy = y
    inside = False
    for q in range(n_solid):
        cx, cy, rr, on = _solid(b, q, opos, upos, m, r_to, r_tu, low_z, gone)
        if not on:
            continue
        dx = x - cx
        dy = y - cy
        d2 = dx * dx + dy * dy
        if d2 >= rr * rr:
            continue
        inside = True
        d = math.sqrt(d2)
        ux, uy = _dir(dx, dy, d)
        s = rr - d
        px = x + s * ux
        py = y + s * uy
        if s > deepest:
            deepest = s
            fx = px
            fy = py
        if s < best and _is_free(b, px, py, opos, upos, m, n_solid, r_to, r_tu, low_z, gone):
            best = s
            bx = px
            by = py
    if not inside:
        return False
    if best == math.inf:
        # no single radial push clears every disc: the nearest free point is a crossing
        # of two rims
        for q in range(n_solid):
            ax, ay, ra, on_a = _solid(b, q, opos, upos, m, r_to, r_tu, low_z, gone)
            if not on_a:
                continue
            for q2 in range(q + 1, n_solid):
                cx, cy, rc, on_c = _solid(b, q2, opos, upos, m, r_to, r_tu, low_z, gone)
                if not on_c:
                    continue
                ex = cx - ax
                ey = cy - ay
                dd = math.sqrt(ex * ex + ey * ey)
                if dd < 1e-12 or dd > ra + rc or dd < abs(ra - rc):
                    continue
                ex /= dd
                ey /= dd
                a = (ra * ra - rc * rc + dd * dd) / (2.0 * dd)
                h = math.sqrt(max(ra * ra - a * a, 0.0))
                for sign in (-1.0, 1.0):
                    px = ax + a * ex - sign * h * ey
                    py = ay + a * ey + sign * h * ex
                    dist = math.hypot(px - x, py - y)
                    if dist < best and _is_free(
                        b, px, py, opos, upos, m, n_solid, r_to, r_tu, low_z, gone
                    ):
                        best = dist
                        bx = px
                        by = py
        if best == math.inf:  # enclosed on every side: leave the deepest overlap
            bx = fx
            by = fy
    tpos[b, i, 0] = bx
    tpos[b, i, 1] = by
    return True


@njit(cache=True, inline="always")
def separate(b, tpos, in_play, opos, upos, uav_radius, gone, p):
    """Push overlapping bodies of world b apart (step 1 of the module docstring).

    Targets move neither obstacles nor UAVs, so the obstacles are settled first (among
    themselves and against low UAVs) and the targets after, against bodies that no longer
    move: every target ends each pass clear of every obstacle and low UAV."""
    n = tpos.shape[1]
    m = opos.shape[1]
    k_uavs = upos.shape[1]
    r_tt = 2.0 * p.target_radius
    r_to = p.target_radius + p.obstacle_radius
    r_tu = p.target_radius + uav_radius
    r_oo = 2.0 * p.obstacle_radius
    r_ou = p.obstacle_radius + uav_radius
    low_z = p.target_height - LOW_EPS
    iterations = int(p.contact_iterations)
    for _ in range(iterations):
        moved = False
        for o in range(m):
            for q in range(o + 1, m):
                if _push(opos, o, opos, q, b, r_oo, 0.5):
                    moved = True
            for k in range(k_uavs):
                if (
                    upos[b, k, 2] < low_z
                    and not (gone >> k) & 1
                    and _push(opos, o, upos, k, b, r_ou, 1.0)
                ):
                    moved = True
        if not moved:
            break
    for _ in range(iterations):
        moved = False
        for i in range(n):
            if not in_play[b, i]:
                continue
            for j in range(i + 1, n):
                if in_play[b, j] and _push(tpos, i, tpos, j, b, r_tt, 0.5):
                    moved = True
            if _project_out(b, i, tpos, opos, upos, r_to, r_tu, low_z, gone):
                moved = True
        if not moved:
            break


@njit(cache=True, inline="always")
def _in_front(px, py, hx, hy, qx, qy, reach, cos_half):
    """Whether point q lies within ``reach`` of p and inside p's bumper arc."""
    dx = qx - px
    dy = qy - py
    d2 = dx * dx + dy * dy
    if d2 >= reach * reach:
        return False
    d = math.sqrt(d2)
    if d < 1e-12:
        return True
    return dx * hx + dy * hy > cos_half * d


@njit(cache=True, inline="always")
def bumpers(
    b,
    tpos,
    theading,
    tdir,
    tmode,
    tleft,
    trate,
    in_play,
    opos,
    oheading,
    ostopped,
    upos,
    blocks,
    uav_radius,
    gone,
    p,
):
    """Front-bumper contacts of world b (step 2 of the module docstring); a reversal that
    a UAV's body started (nothing else in front of the bumper) counts a block of that UAV
    in ``blocks`` (B, K). A UAV that has left (bit k of ``gone``) presses no bumper."""
    n = tpos.shape[1]
    m = opos.shape[1]
    k_uavs = upos.shape[1]
    tol = p.contact_tolerance
    cos_half = math.cos(p.bumper_half_angle)
    r_tt = 2.0 * p.target_radius + tol
    r_to = p.target_radius + p.obstacle_radius + tol
    r_tu = p.target_radius + uav_radius + tol
    r_oo = 2.0 * p.obstacle_radius + tol
    r_ou = p.obstacle_radius + uav_radius + tol
    low_z = p.target_height - LOW_EPS
    for i in range(n):
        if not in_play[b, i] or tmode[b, i] == REVERSE:
            continue
        x, y = tpos[b, i, 0], tpos[b, i, 1]
        hx, hy = tdir[b, i, 0], tdir[b, i, 1]
        hit = False
        for j in range(n):
            if (
                j != i
                and in_play[b, j]
                and _in_front(x, y, hx, hy, tpos[b, j, 0], tpos[b, j, 1], r_tt, cos_half)
            ):
                hit = True
                break
        if not hit:
            for o in range(m):
                if _in_front(x, y, hx, hy, opos[b, o, 0], opos[b, o, 1], r_to, cos_half):
                    hit = True
                    break
        if not hit:
            for k in range(k_uavs):
                if (
                    upos[b, k, 2] < low_z
                    and not (gone >> k) & 1
                    and _in_front(x, y, hx, hy, upos[b, k, 0], upos[b, k, 1], r_tu, cos_half)
                ):
                    hit = True
                    blocks[b, k] += 1
                    break
        if hit:
            start_reverse(b, i, theading, tdir, tmode, tleft, trate, p)
    for o in range(m):
        x, y = opos[b, o, 0], opos[b, o, 1]
        hx, hy = math.cos(oheading[b, o]), math.sin(oheading[b, o])
        hit = False
        for j in range(n):
            if in_play[b, j] and _in_front(
                x, y, hx, hy, tpos[b, j, 0], tpos[b, j, 1], r_to, cos_half
            ):
                hit = True
                break
        if not hit:
            for q in range(m):
                if q != o and _in_front(x, y, hx, hy, opos[b, q, 0], opos[b, q, 1], r_oo, cos_half):
                    hit = True
                    break
        if not hit:
            for k in range(k_uavs):
                if (
                    upos[b, k, 2] < low_z
                    and not (gone >> k) & 1
                    and _in_front(x, y, hx, hy, upos[b, k, 0], upos[b, k, 1], r_ou, cos_half)
                ):
                    hit = True
                    break
        ostopped[b, o] = hit


@njit(cache=True, inline="always")
def top_touches(
    b, tpos, theading, tdir, tmode, tleft, trate, in_play, upos, latch, touches, uav_radius, gone, p
):
    """Top touches of world b (step 3 of the module docstring); a UAV that has left (bit k
    of ``gone``) touches nothing."""
    n = tpos.shape[1]
    k_uavs = upos.shape[1]
    reach = p.target_radius + uav_radius
    lo = p.target_height - LOW_EPS
    hi = p.target_height + p.touch_tolerance
    for k in range(k_uavs):
        if (gone >> k) & 1:
            continue
        z = upos[b, k, 2]
        for j in range(n):
            on = False
            if in_play[b, j] and lo <= z <= hi:
                dx = upos[b, k, 0] - tpos[b, j, 0]
                dy = upos[b, k, 1] - tpos[b, j, 1]
                on = dx * dx + dy * dy < reach * reach
            if on and not latch[b, k, j]:
                start_touch(b, j, theading, tdir, tmode, tleft, trate, p)
                touches[b, k] += 1
            latch[b, k, j] = on
