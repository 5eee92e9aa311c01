"""What a herder with a camera remembers of the targets (``obs_mode="perception"``).

The camera sees a few metres of the arena and nothing of a target's mode or timer; its
tracker carries an unseen track on at constant velocity, which is wrong after each timed
reversal and after each touch. :class:`TargetMemory` keeps, per world and track slot, a
belief of the target's position and heading from the firmware model (docs/rules.md,
"Ground robots"): every target drives straight at ``target_speed``; all of them reverse
in place on the shared clock, every ``reverse_period`` s from the start, for
``reverse_duration`` s; a top touch spins one clockwise by ``touch_angle`` in
``touch_duration`` s; a bump into the UAV's landed body reverses it. Events it saw
itself (its own touches and blocks, the clock) turn the belief at once; a seen track
overwrites it once the tracker's velocity has had ``settle`` s to follow the turn. The
random noise turns (up to ``noise_angle`` every ``noise_period`` s) are not modelled:
the tracker measures them.

The beliefs have slots of their own: a track feeds its belief while it lives; a target
whose track ended is remembered (driven on by the same model) until a new track near it
takes it over, it is predicted out of the arena, the camera looks where it should be and
finds no track, or it has gone unseen too long (docs/perception.md, "The greedy planner
with the camera").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..sim import TargetMode

__all__ = ["MemoryParams", "TargetMemory"]


@dataclass(frozen=True)
class MemoryParams:
    """Constants of the memory (s, m)."""

    settle: float = 1.5
    """After an event, a seen track's heading is trusted only this long after the turn
    ends (the tracker's velocity lags a turn), s."""
    bump_reach: float = 0.55
    """A landed UAV within this of a track ahead of it has blocked it (the sum of the
    radii and a margin), m."""
    rejoin_m: float = 0.8
    """A new track takes over a remembered belief within this of it, m ..."""
    rejoin_speed: float = 0.1
    """... plus this times the time since the belief was last seen (its error grows with
    the random noise turns), m/s."""
    forget_s: float = 60.0
    """A belief without a track is forgotten after this long unseen, s."""
    view_tan: float = 0.6
    """Tangent of the half angle of the circle the camera surely sees (below the default
    camera's half vertical field of view, 32.5 deg; docs/perception.md, "Camera")."""
    view_fraction: float = 0.8
    """A remembered belief within this share of that circle's radius at the UAV's height
    above the plates is in view, ..."""
    view_min_height: float = 0.5
    """... when the UAV is at least this high above the plates, m ..."""
    view_miss_s: float = 1.0
    """... and is forgotten when no track takes it over within this long in view, s."""


class TargetMemory:
    """Beliefs of n worlds x S slots (module docstring). :meth:`update` folds in one
    observation step and returns the belief as the planner reads it."""

    def __init__(self, rules, uav_radius: float, params: MemoryParams | None = None) -> None:
        self.rules = rules
        self.reach = rules.target_radius + uav_radius
        self.p = params or MemoryParams()
        self._n = -1

    def _reset(self, n: int, s: int, rows: np.ndarray | None = None) -> None:
        if rows is None or self._n != n:
            self._n, self._s = n, s
            self.pos = np.zeros((n, s, 2))
            self.head = np.zeros((n, s, 2))
            self.known = np.zeros((n, s), bool)  # heading known
            self.settle_until = np.full((n, s), -np.inf)
            self.spin_until = np.full((n, s), -np.inf)
            self.on = np.zeros((n, s), bool)
            self.period = np.zeros(n, np.int64)
            self.time = np.zeros(n)
            self.alive = np.zeros((n, s), bool)
            self.link = np.full((n, s), -1, np.int64)  # tracker slot -> belief slot
            self.last_seen = np.full((n, s), -np.inf)
            self.unseen_in_view = np.zeros((n, s))
            self.age = np.full((n, s), np.inf)
            return
        self.known[rows] = False
        self.settle_until[rows] = -np.inf
        self.spin_until[rows] = -np.inf
        self.on[rows] = False
        self.period[rows] = 0
        self.alive[rows] = False
        self.link[rows] = -1
        self.last_seen[rows] = -np.inf
        self.unseen_in_view[rows] = 0.0
        self.age[rows] = np.inf

    def update(self, elapsed, uav, pos, head, *, play, seen, target=None):
        """Fold in one step.

        Args:
            elapsed: (n,) s since the start of each world's run.
            uav: (n, 3) UAV position, m (its underside's altitude).
            pos, head: (n, S, 2) the tracker's slots: positions, m, and unit headings (0:
                too slow to tell).
            play: (n, S) confirmed tracks. seen: (n, S) detected in this frame.
            target: (n,) the belief each world's UAV works on (-1 none), for its touches.

        Returns:
            (pos (n, S, 2), head (n, S, 2), known (n, S) bool, mode (n, S) TargetMode):
            per belief slot, the belief, whether its heading is known, and the mode the
            firmware model gives it now. ``self.alive`` (n, S) says which belief slots
            hold a target (a track, or one remembered after its track ended) and
            ``self.age`` (n, S) how long ago each was last seen, s.
        """
        ru, p = self.rules, self.p
        n, s = play.shape
        if self._n != n or self._s != s:
            self._reset(n, s)
        restart = elapsed < self.time - 1e-9  # a new episode in that world
        if restart.any():
            self._reset(n, s, restart)
        dt = np.maximum(elapsed - self.time, 0.0)
        self.time = elapsed.astype(np.float64)
        t = self.time[:, None]
        # carry every belief on: straight at target speed unless it is turning
        phase = np.mod(self.time, ru.reverse_period)
        reversing = (phase < ru.reverse_duration) & (self.time >= ru.reverse_period - 1e-9)
        drives = ~reversing[:, None] & (t >= self.spin_until)
        self.pos += np.where(
            (drives & self.known & self.alive)[..., None],
            ru.target_speed * dt[:, None, None] * self.head,
            0.0,
        )
        # the shared clock: every target reverses
        k = np.floor(self.time / ru.reverse_period).astype(np.int64)
        flip = k > self.period
        self.period = k
        if flip.any():
            self.head[flip] *= -1.0
            self.settle_until[flip] = np.maximum(
                self.settle_until[flip],
                (k[flip] * ru.reverse_period + ru.reverse_duration + p.settle)[:, None],
            )
        self._link(pos, play)
        # this UAV's own touch or block of its target
        if target is not None:
            self._own_events(uav, target, t)
        # what the camera says, through each track's belief
        b = self.link
        lk = b >= 0
        w, sl = np.nonzero(lk)
        bb = b[w, sl]
        fresh = np.zeros((n, s), bool)
        fresh[w, bb] = seen[w, sl]
        tpos = np.zeros((n, s, 2))
        thead = np.zeros((n, s, 2))
        tpos[w, bb] = pos[w, sl]
        thead[w, bb] = head[w, sl]
        tracked = np.zeros((n, s), bool)
        tracked[w, bb] = True
        trust = fresh & (t >= self.settle_until) & (np.abs(thead).sum(-1) > 0)
        self.pos = np.where(fresh[..., None], tpos, self.pos)
        self.head = np.where(trust[..., None], thead, self.head)
        self.known = (self.known | trust) & self.alive
        # a track the memory did not follow (heading never known) is taken from the tracker
        self.pos = np.where((tracked & ~self.known & ~fresh)[..., None], tpos, self.pos)
        self.last_seen = np.where(fresh, t, self.last_seen)
        h = ru.half_size
        np.clip(self.pos, -h, h, out=self.pos)
        self._forget(uav, t, tracked, dt)
        self.age = np.where(self.alive, t - self.last_seen, np.inf)
        mode = np.full((n, s), int(TargetMode.FORWARD))
        mode[np.broadcast_to(reversing[:, None], (n, s))] = int(TargetMode.REVERSE)
        mode[t < self.spin_until] = int(TargetMode.TOUCH)
        return self.pos.copy(), self.head.copy(), self.known & self.alive, mode

    def _link(self, pos, play) -> None:
        """Join the tracker's slots to belief slots: a track keeps its belief while it
        lives; a new one takes the nearest remembered belief (no live track) within
        ``rejoin_m`` plus ``rejoin_speed`` times its age, else a free slot, else the
        remembered belief seen longest ago. A belief whose track ends is remembered."""
        n, s = play.shape
        ended = (self.link >= 0) & ~play
        self.link[ended] = -1
        rows = np.arange(n)
        for j in range(s):  # track slots (a few), vectorised over worlds
            born = play[:, j] & (self.link[:, j] < 0)
            if not born.any():
                continue
            taken = np.zeros((n, s), bool)
            lw, ls = np.nonzero(self.link >= 0)
            taken[lw, self.link[lw, ls]] = True
            orphan = self.alive & ~taken
            d = np.linalg.norm(self.pos - pos[:, j, None], axis=-1)
            age = self.time[:, None] - self.last_seen
            gate = self.p.rejoin_m + self.p.rejoin_speed * np.minimum(age, 60.0)
            d = np.where(orphan & (d < gate), d, np.inf)
            near = np.argmin(d, axis=1)
            rejoin = born & np.isfinite(d[rows, near])
            free = ~self.alive & ~taken
            first_free = np.argmax(free, axis=1)
            stale = np.where(orphan, self.last_seen, np.inf)
            oldest = np.argmin(stale, axis=1)
            new = np.where(free.any(axis=1), first_free, oldest)
            slot = np.where(rejoin, near, new)
            fresh_slot = born & ~rejoin
            w = rows[born]
            self.link[w, j] = slot[born]
            # a new belief: nothing known of it yet
            wf, sf = rows[fresh_slot], slot[fresh_slot]
            self.known[wf, sf] = False
            self.settle_until[wf, sf] = -np.inf
            self.spin_until[wf, sf] = -np.inf
            self.on[wf, sf] = False
            self.pos[wf, sf] = pos[wf, j]
            self.last_seen[wf, sf] = self.time[wf]
            self.alive[w, slot[born]] = True

    def _forget(self, uav, t, tracked, dt) -> None:
        """Drop remembered beliefs (no live track) predicted out of the arena, unseen for
        ``forget_s``, or predicted inside the camera's view (a circle of ``view_fraction``
        times the smaller half footprint at the UAV's height) with no track there."""
        ru, p = self.rules, self.p
        orphan = self.alive & ~tracked
        h = ru.half_size
        out = (np.abs(self.pos) >= h - 0.05).any(axis=-1)
        old = (t - self.last_seen) > p.forget_s
        height = uav[:, 2] - ru.target_height
        radius = np.where(height > p.view_min_height, p.view_fraction * height * p.view_tan, 0.0)
        d = np.linalg.norm(self.pos - uav[:, None, :2], axis=-1)
        in_view = d < radius[:, None]
        self.unseen_in_view = np.where(orphan & in_view, self.unseen_in_view + dt[:, None], 0.0)
        gone = orphan & (out | old | (self.unseen_in_view > p.view_miss_s))
        self.alive &= ~gone
        self.known &= self.alive

    def _own_events(self, uav, target, t) -> None:
        """Touches (the referee's rule: the underside in the plate's band, within the sum
        of the radii, counted when contact begins; docs/rules.md, "Top touch") on any
        belief, and a block of the target worked on (landed ahead of it, within
        ``bump_reach``)."""
        ru, p = self.rules, self.p
        n = len(uav)
        z = uav[:, 2]
        d = np.linalg.norm(self.pos - uav[:, None, :2], axis=-1)
        band = (z >= ru.target_height - 0.01) & (z <= ru.target_height + ru.touch_tolerance)
        on = band[:, None] & (d < self.reach) & self.alive
        touched = on & ~self.on & (t >= self.spin_until)
        self.on = on
        if touched.any():
            w, sl = np.nonzero(touched)
            c, s_ = np.cos(-ru.touch_angle), np.sin(-ru.touch_angle)
            hx, hy = self.head[w, sl, 0].copy(), self.head[w, sl, 1].copy()
            self.head[w, sl, 0] = c * hx - s_ * hy
            self.head[w, sl, 1] = s_ * hx + c * hy
            self.spin_until[w, sl] = t[w, 0] + ru.touch_duration
            self.settle_until[w, sl] = t[w, 0] + ru.touch_duration + p.settle
        have = target >= 0
        j = np.where(have, target, 0)
        idx = np.arange(n)
        ahead = ((uav[:, :2] - self.pos[idx, j]) * self.head[idx, j]).sum(-1) > 0
        bumped = (
            have
            & (z < 0.05)
            & (d[idx, j] < p.bump_reach)
            & ahead
            & self.known[idx, j]
            & (t[:, 0] >= self.spin_until[idx, j])
        )
        if bumped.any():
            w, sl = idx[bumped], j[bumped]
            self.head[w, sl] *= -1.0
            self.spin_until[w, sl] = t[w, 0] + ru.reverse_duration
            self.settle_until[w, sl] = t[w, 0] + ru.reverse_duration + p.settle
