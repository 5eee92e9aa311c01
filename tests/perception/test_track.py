"""The memory block: Kalman filter parity with OpenCV, gating, optimal assignment, birth,
coasting, deletion, identities through an occlusion."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from iarc_gym.perception import MultiTargetTracker, TrackerParams
from iarc_gym.perception.track import cv_process_noise, cv_transition

DT = 0.1


def test_filter_matches_opencv_kalman():
    p = TrackerParams(confirm_hits=1)
    tr = MultiTargetTracker(p)
    sigma = 0.02
    rng = np.random.default_rng(0)
    z = np.cumsum(np.full((30, 2), [0.033, -0.01]), axis=0) + rng.normal(0, sigma, (30, 2))
    tr.update(z[:1], sigma)
    kf = cv2.KalmanFilter(4, 2)
    kf.transitionMatrix = cv_transition(DT).astype(np.float32)
    kf.measurementMatrix = np.eye(2, 4, dtype=np.float32)
    kf.processNoiseCov = cv_process_noise(DT, p.accel_psd).astype(np.float32)
    kf.measurementNoiseCov = (sigma**2 * np.eye(2)).astype(np.float32)
    kf.statePost = np.array([[z[0, 0]], [z[0, 1]], [0.0], [0.0]], np.float32)
    kf.errorCovPost = np.diag(
        [sigma**2, sigma**2, p.init_vel_sigma**2, p.init_vel_sigma**2]
    ).astype(np.float32)
    for k in range(1, 30):
        tr.predict(DT)
        kf.predict()
        tr.update(z[k : k + 1], sigma)
        kf.correct(z[k].reshape(2, 1).astype(np.float32))
        np.testing.assert_allclose(tr.x[0], kf.statePost.ravel(), atol=2e-4)
        np.testing.assert_allclose(tr.P[0], kf.errorCovPost, atol=1e-5, rtol=1e-3)
    assert tr.x[0, 2] == pytest.approx(0.33, abs=0.1)


def run(tr, truth_fn, frames, visible=lambda k: True, noise=0.01, seed=1, t0=0):
    rng = np.random.default_rng(seed)
    for k in range(t0, t0 + frames):
        tr.predict(DT)
        if visible(k):
            pts = truth_fn(k * DT)
            tr.update(pts + rng.normal(0, noise, pts.shape), noise, np.ones(tr.p.max_tracks, bool))
        else:
            tr.update(np.zeros((0, 2)), None, np.zeros(tr.p.max_tracks, bool))


def three_targets(t):
    start = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    vel = np.array([[0.33, 0.0], [0.0, 0.33], [-0.23, -0.23]])
    return start + t * vel


def ids_by_truth(tr, t):
    """Track id of the confirmed track nearest each truth target."""
    ts = tr.tracks()
    out = []
    for p in three_targets(t):
        d = np.where(ts.confirmed, np.hypot(*(ts.pos - p).T), np.inf)
        j = int(np.argmin(d))
        assert d[j] < 0.1
        out.append(int(ts.track_id[j]))
    return out


def test_birth_needs_repeated_detections():
    tr = MultiTargetTracker()
    tr.update([[1.0, 1.0]])
    assert tr.alive.sum() == 1 and not tr.confirmed.any()
    tr.predict(DT)
    tr.update(np.zeros((0, 2)))
    assert not tr.alive.any()  # a one-frame detection is dropped
    run(tr, three_targets, 3)
    assert tr.confirmed.sum() == 3


def test_identities_survive_a_one_second_occlusion():
    tr = MultiTargetTracker()
    run(tr, three_targets, 20)
    before = ids_by_truth(tr, 1.9)
    sig0 = tr.position_sigma()[tr.confirmed].copy()
    # 1 s unseen, predicted out of view (or hidden): the tracks coast with growing sigma
    run(tr, three_targets, 10, visible=lambda k: False, t0=20)
    assert tr.confirmed.sum() == 3
    assert np.all(tr.position_sigma()[tr.confirmed] > sig0)
    assert np.all(tr.tracks().unseen_s[tr.confirmed] == pytest.approx(1.0))
    run(tr, three_targets, 5, t0=30)
    assert ids_by_truth(tr, 3.4) == before
    assert tr.confirmed.sum() == 3


def test_occlusion_while_predicted_in_view_is_tolerated_then_deleted():
    tr = MultiTargetTracker(TrackerParams(in_view_miss_s=1.5))
    run(tr, three_targets, 10)
    for _ in range(10):  # 1 s in view without detection: kept
        tr.predict(DT)
        tr.update(np.zeros((0, 2)), None, np.ones(10, bool))
    assert tr.confirmed.sum() == 3
    for _ in range(6):  # past 1.5 s: deleted
        tr.predict(DT)
        tr.update(np.zeros((0, 2)), None, np.ones(10, bool))
    assert not tr.alive.any()


def test_assignment_is_optimal_not_greedy():
    tr = MultiTargetTracker(TrackerParams(confirm_hits=1, gate_chi2=1e6))
    tr.update([[0.0, 0.0], [1.0, 0.0]])
    ids = tr.track_id[:2].copy()
    tr.predict(0.0)
    # both detections are nearest to the first track; greedy nearest would merge them
    a = tr.update([[0.4, 0.0], [0.45, 0.0]])
    assert a.tolist() == [0, 1]  # the cheaper total: 0.4 to the first, 0.45 to the second
    assert tr.alive.sum() == 2 and np.array_equal(tr.track_id[:2], ids)
    assert 0.0 < tr.x[0, 0] < 0.4 and 0.45 < tr.x[1, 0] < 1.0


def test_gate_rejects_far_detections():
    tr = MultiTargetTracker(TrackerParams(confirm_hits=1))
    tr.update([[0.0, 0.0]], 0.01)
    tr.predict(DT)
    a = tr.update([[2.0, 0.0]], 0.01)
    assert a[0] != 0  # a new track, not a jump of the old one
    assert tr.alive.sum() == 2


def test_capacity_unseen_limit_and_region():
    p = TrackerParams(max_tracks=10, confirm_hits=1, max_unseen_s=2.0, region_half=10.5)
    tr = MultiTargetTracker(p)
    a = tr.update(np.stack([np.arange(12.0) * 2 - 10, np.zeros(12)], -1) * 0.8)
    assert tr.alive.sum() == 10 and np.sum(a < 0) == 2
    for _ in range(25):
        tr.predict(DT)
        tr.update(np.zeros((0, 2)))
    assert not tr.alive.any()
    tr.update([[10.3, 0.0]])
    tr.x[tr.alive, 2] = 1.0  # heading out at 1 m/s
    for _ in range(5):
        tr.predict(DT)
        tr.update(np.zeros((0, 2)))
    assert not tr.alive.any()


def test_bad_input_is_rejected():
    tr = MultiTargetTracker()
    with pytest.raises(ValueError, match="finite"):
        tr.update([[np.nan, 0.0]])
    with pytest.raises(ValueError, match="dt"):
        tr.predict(-0.1)
    with pytest.raises(ValueError, match="in_view"):
        tr.update([[0.0, 0.0]], None, np.ones(3, bool))
    with pytest.raises(ValueError, match="max_tracks"):
        TrackerParams(max_tracks=0)
