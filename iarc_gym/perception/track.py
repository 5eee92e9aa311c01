"""Multi-target tracking: the thesis' memory block of constant-velocity Kalman filters.

Thesis chapter 5 (equation 5.1) and appendix C ("Multiple iRobot Detection and Memory
Block"): at most 10 tracks (one per target robot); a detection joins the nearest track
within a threshold, else starts a new one; each track's constant-velocity Kalman filter
(state x, y, vx, vy) filters its detections and predicts it while unseen; tracks unseen
for a while are dropped as false detections.

What this version does instead of the appendix's greedy nearest match: every frame all
tracks are predicted (their position uncertainty growing while unseen), detections are
assigned to tracks optimally (``scipy.optimize.linear_sum_assignment`` over Mahalanobis
distances, gated by a chi-square bound and a Euclidean cap), a track is born tentative
from an unassigned detection and confirmed after ``confirm_hits`` detections, and deleted
when a tentative track misses, when a confirmed one is predicted in view but missed for
longer than ``in_view_miss_s``, when it is unseen for ``max_unseen_s``, when its
position standard deviation exceeds ``max_pos_sigma``, or when it leaves the region.

The filter is a small vectorised one written here (one array of states for all tracks):
``filterpy`` has had no release since 2018 and ``cv2.KalmanFilter`` is one object per
track in float32; the tests check this one against ``cv2.KalmanFilter``. Units: m, m/s,
s; the frame is whatever the measurements are in (the world frame here).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

__all__ = ["TrackerParams", "TrackSet", "MultiTargetTracker", "cv_transition", "cv_process_noise"]

_BIG = 1e9


@dataclass(frozen=True)
class TrackerParams:
    """Numbers of the tracker (m, m/s, s)."""

    max_tracks: int = 10
    """Size of the memory block (thesis: 10, the number of target robots)."""
    accel_psd: float = 0.05
    """Spectral density of the white acceleration driving each axis, m^2/s^3 (the targets
    drive at 0.33 m/s and turn in place)."""
    meas_sigma_min: float = 0.005
    """Floor on a detection's position standard deviation, m."""
    init_vel_sigma: float = 0.4
    """Velocity standard deviation of a new track, m/s."""
    gate_chi2: float = 13.8
    """Squared Mahalanobis gate (99.9 % for 2 degrees of freedom)."""
    gate_min_m: float = 0.2
    """Any assignment this close is allowed, m, whatever the Mahalanobis distance (a target
    that stops to spin leaves a confident constant-velocity track behind; two targets are
    never closer than two radii, 0.34 m)."""
    gate_max_m: float = 0.6
    """No assignment farther than this, m, however uncertain the track."""
    confirm_hits: int = 2
    """Detections that confirm a tentative track."""
    tentative_max_misses: int = 1
    """A tentative track is dropped after this many missed frames in a row."""
    in_view_miss_s: float = 1.5
    """A confirmed track predicted in view but missed for longer than this is dropped, s
    (longer than a short occlusion, e.g. by a pole)."""
    max_unseen_s: float = 15.0
    """A track unseen this long is dropped, s."""
    max_pos_sigma: float = 2.5
    """A track whose position standard deviation exceeds this is dropped, m."""
    region_half: float | None = None
    """If set, a track predicted farther than this from the origin along x or y is dropped
    (a target out of the arena), m."""

    def __post_init__(self) -> None:
        if not isinstance(self.max_tracks, (int, np.integer)) or self.max_tracks < 1:
            raise ValueError(f"TrackerParams.max_tracks must be an int >= 1, got {self.max_tracks}")
        for name in (
            "accel_psd",
            "meas_sigma_min",
            "init_vel_sigma",
            "gate_chi2",
            "gate_min_m",
            "gate_max_m",
            "max_unseen_s",
            "max_pos_sigma",
            "in_view_miss_s",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"TrackerParams.{name} must be finite and > 0, got {v}")
        for name in ("confirm_hits", "tentative_max_misses"):
            if getattr(self, name) < 1:
                raise ValueError(f"TrackerParams.{name} must be >= 1")


def cv_transition(dt: float) -> np.ndarray:
    """The constant-velocity transition (4, 4) over ``dt`` s, state (x, y, vx, vy)."""
    F = np.eye(4)
    F[0, 2] = F[1, 3] = dt
    return F


def cv_process_noise(dt: float, q: float) -> np.ndarray:
    """Discrete white-acceleration process noise (4, 4) over ``dt`` s, density ``q``."""
    Q = np.zeros((4, 4))
    a, b, c = q * dt**3 / 3.0, q * dt**2 / 2.0, q * dt
    for i in range(2):
        Q[i, i], Q[i, i + 2], Q[i + 2, i], Q[i + 2, i + 2] = a, b, b, c
    return Q


@dataclass(frozen=True)
class TrackSet:
    """A snapshot of the memory block; arrays over its S = ``max_tracks`` slots.

    ``alive`` (S,) bool, ``confirmed`` (S,) bool, ``track_id`` (S,) int (-1 when free;
    unique over a tracker's life), ``pos`` (S, 2) m, ``vel`` (S, 2) m/s, ``pos_sigma`` (S,) m
    (square root of the mean position variance), ``seen`` (S,) bool (detected in the last
    update), ``unseen_s`` (S,) s since the last detection, ``hits`` (S,) detections so far.
    """

    alive: np.ndarray
    confirmed: np.ndarray
    track_id: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    pos_sigma: np.ndarray
    seen: np.ndarray
    unseen_s: np.ndarray
    hits: np.ndarray


class MultiTargetTracker:
    """The memory block (module docstring): :meth:`predict` then :meth:`update` each frame."""

    def __init__(self, params: TrackerParams | None = None) -> None:
        if params is not None and not isinstance(params, TrackerParams):
            raise TypeError(f"params must be a TrackerParams, got {type(params).__name__}")
        self.p = params or TrackerParams()
        s = self.p.max_tracks
        self.x = np.zeros((s, 4))  # (S, 4) x, y m; vx, vy m/s
        self.P = np.zeros((s, 4, 4))  # (S, 4, 4) covariance
        self.alive = np.zeros(s, bool)
        self.confirmed = np.zeros(s, bool)
        self.track_id = np.full(s, -1, np.int64)
        self.hits = np.zeros(s, np.int64)
        self.misses = np.zeros(s, np.int64)  # consecutive missed updates
        self.view_miss_s = np.zeros(s)  # s missed in a row while predicted in view
        self.unseen_s = np.zeros(s)
        self.seen = np.zeros(s, bool)
        self._next_id = 0
        self._dt = 0.0  # s, of the last predict
        self._F_cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def reset(self) -> None:
        """Forget every track (identities restart at 0)."""
        self.__init__(self.p)

    # ------------------------------------------------------------------ filter
    def predict(self, dt: float) -> None:
        """Advance every live track by ``dt`` s (>= 0); uncertainty grows."""
        dt = float(dt)
        if not (math.isfinite(dt) and dt >= 0):
            raise ValueError(f"dt must be finite and >= 0 s, got {dt}")
        self._dt = dt
        if dt == 0 or not self.alive.any():
            self.unseen_s[self.alive] += dt
            return
        if dt not in self._F_cache:
            self._F_cache = {dt: (cv_transition(dt), cv_process_noise(dt, self.p.accel_psd))}
        F, Q = self._F_cache[dt]
        a = self.alive
        self.x[a] = self.x[a] @ F.T
        self.P[a] = F @ self.P[a] @ F.T + Q
        self.unseen_s[a] += dt

    def position_sigma(self) -> np.ndarray:
        """(S,) m: square root of the mean of each track's x and y variances."""
        return np.sqrt(0.5 * (self.P[:, 0, 0] + self.P[:, 1, 1]))

    def update(self, z, sigma=None, in_view=None) -> np.ndarray:
        """Assign measurements and update, birth and delete tracks.

        Args:
            z: (M, 2) measured positions, m.
            sigma: (M,) or scalar standard deviation of each, m (``meas_sigma_min`` if None).
            in_view: optional (S,) bool: whether each slot's predicted position is where the
                sensor would see it this frame (enables the in-view miss deletion).

        Returns:
            (M,) int: the slot each measurement went to, -1 where none (gated out and no
            free slot).
        """
        p = self.p
        z = np.asarray(z, float).reshape(-1, 2)
        m = z.shape[0]
        if not np.all(np.isfinite(z)):
            raise ValueError("measurements must be finite")
        if sigma is None:
            sig = np.full(m, p.meas_sigma_min)
        else:
            sig = np.broadcast_to(np.asarray(sigma, float), (m,)).copy()
            if not np.all(np.isfinite(sig)):
                raise ValueError("measurement sigma must be finite")
            sig = np.maximum(sig, p.meas_sigma_min)
        r2 = sig**2
        slots = np.flatnonzero(self.alive)
        assign = np.full(m, -1, np.int64)
        self.seen[:] = False
        if slots.size and m:
            pp = self.P[slots][:, :2, :2]  # (T, 2, 2)
            y = z[None, :, :] - self.x[slots][:, None, :2]  # (T, M, 2)
            s00 = pp[:, None, 0, 0] + r2[None, :]
            s11 = pp[:, None, 1, 1] + r2[None, :]
            s01 = np.broadcast_to(pp[:, None, 0, 1], s00.shape)
            det = s00 * s11 - s01 * s01
            d2 = (
                s11 * y[..., 0] ** 2 - 2 * s01 * y[..., 0] * y[..., 1] + s00 * y[..., 1] ** 2
            ) / det
            eu = np.hypot(y[..., 0], y[..., 1])
            ok = ((d2 <= p.gate_chi2) | (eu <= p.gate_min_m)) & (eu <= p.gate_max_m)
            cost = np.where(ok, d2, _BIG)
            rows, cols = linear_sum_assignment(cost)
            good = ok[rows, cols]
            rows, cols = rows[good], cols[good]
            if rows.size:
                self._kf_update(slots[rows], z[cols], r2[cols])
                assign[cols] = slots[rows]
        hit = np.zeros(p.max_tracks, bool)
        hit[assign[assign >= 0]] = True
        self._after_assignment(hit, in_view)
        # births from unassigned measurements, in the free slots
        for j in np.flatnonzero(assign < 0):
            free = np.flatnonzero(~self.alive)
            if free.size == 0:
                break
            k = int(free[0])
            self._birth(k, z[j], r2[j])
            assign[j] = k
        return assign

    def _kf_update(self, k: np.ndarray, z: np.ndarray, r2: np.ndarray) -> None:
        P = self.P[k]  # (n, 4, 4)
        S = P[:, :2, :2] + r2[:, None, None] * np.eye(2)
        Sinv = np.linalg.inv(S)
        K = P[:, :, :2] @ Sinv  # (n, 4, 2)
        y = z - self.x[k, :2]
        self.x[k] += np.einsum("nij,nj->ni", K, y)
        IKH = np.eye(4)[None] - K @ np.eye(2, 4)[None]
        # Joseph form keeps P symmetric and positive
        R = r2[:, None, None] * np.eye(2)
        self.P[k] = IKH @ P @ IKH.transpose(0, 2, 1) + K @ R @ K.transpose(0, 2, 1)

    def _after_assignment(self, hit: np.ndarray, in_view) -> None:
        p = self.p
        a = self.alive
        self.seen[:] = hit
        self.hits[hit] += 1
        self.misses[hit] = 0
        self.view_miss_s[hit] = 0.0
        self.unseen_s[hit] = 0.0
        miss = a & ~hit
        self.misses[miss] += 1
        if in_view is not None:
            iv = np.asarray(in_view, bool).reshape(-1)
            if iv.shape != (p.max_tracks,):
                raise ValueError(f"in_view must have shape ({p.max_tracks},), got {iv.shape}")
            self.view_miss_s[miss & iv] += self._dt
            self.view_miss_s[miss & ~iv] = 0.0
        self.confirmed |= a & (self.hits >= p.confirm_hits)
        drop = a & ~self.confirmed & (self.misses >= p.tentative_max_misses)
        drop |= a & self.confirmed & (self.view_miss_s > p.in_view_miss_s)
        drop |= a & (self.unseen_s > p.max_unseen_s)
        drop |= a & (self.position_sigma() > p.max_pos_sigma)
        if p.region_half is not None:
            drop |= a & np.any(np.abs(self.x[:, :2]) > p.region_half, axis=1)
        self._free(drop)

    def _free(self, mask: np.ndarray) -> None:
        self.alive[mask] = False
        self.confirmed[mask] = False
        self.track_id[mask] = -1
        self.hits[mask] = 0
        self.misses[mask] = 0
        self.view_miss_s[mask] = 0.0
        self.unseen_s[mask] = 0.0
        self.seen[mask] = False

    def _birth(self, k: int, z: np.ndarray, r2: float) -> None:
        p = self.p
        self.x[k] = (z[0], z[1], 0.0, 0.0)
        self.P[k] = np.diag([r2, r2, p.init_vel_sigma**2, p.init_vel_sigma**2])
        self.alive[k] = True
        self.confirmed[k] = p.confirm_hits <= 1
        self.track_id[k] = self._next_id
        self._next_id += 1
        self.hits[k] = 1
        self.misses[k] = 0
        self.view_miss_s[k] = 0.0
        self.unseen_s[k] = 0.0
        self.seen[k] = True

    def tracks(self) -> TrackSet:
        """A copy of the memory block (:class:`TrackSet`)."""
        return TrackSet(
            self.alive.copy(),
            self.confirmed.copy(),
            self.track_id.copy(),
            self.x[:, :2].copy(),
            self.x[:, 2:].copy(),
            self.position_sigma(),
            self.seen.copy(),
            self.unseen_s.copy(),
            self.hits.copy(),
        )
