"""The Intercept world core: target motion, contacts and referee."""

from __future__ import annotations

import numpy as np
import pytest

from iarc_gym.envs.intercept import InterceptBatch
from iarc_gym.sim.intercept import InterceptParams, Outcome, TargetMotion


def _batch(n=1, layout="fast_crossing", **kw):
    b = InterceptBatch(n, layout=layout, **kw)
    for i in range(n):
        b.seed(i, 10 + i)
    b.reset()
    return b


def _place(b, uav, uav_vel, tgt, tgt_vel):
    s = b.state
    s.uav_pos[:, 0] = uav
    s.uav_vel[:, 0] = uav_vel
    s.target_pos[:, :2] = tgt
    s.target_vel[:, :2] = tgt_vel
    s.target_motion[:] = TargetMotion.CONSTANT


def _hold(b, vel):
    a = np.zeros((b.n_worlds, 3))
    a[:, 0] = vel[0] / b.uav.max_speed_xy
    a[:, 1] = vel[1] / b.uav.max_speed_xy
    a[:, 2] = vel[2] / b.uav.max_speed_z
    b.set_actions(a)


def test_slow_contact_on_the_plate_is_a_rendezvous():
    b = _batch()
    _place(b, (0.0, 0.0, 0.15), (1.0, 0.0, -0.1), (0.0, 0.0), (1.0, 0.0))
    _hold(b, (1.0, 0.0, -0.1))
    b.step()
    assert b.state.outcome[0] == Outcome.RENDEZVOUS
    assert b.info_arrays()["is_success"][0]
    assert b.state.contact_speed[0] < b.params.rendezvous_speed


def test_fast_contact_is_a_crash():
    b = _batch()
    _place(b, (-0.3, 0.0, 0.15), (5.0, 0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    _hold(b, (5.0, 0.0, 0.0))
    b.step()
    assert b.state.outcome[0] == Outcome.CRASH
    assert not b.info_arrays()["is_success"][0]
    assert b.state.contact_speed[0] >= b.params.rendezvous_speed


def test_no_contact_while_high_above_the_target():
    b = _batch()
    _place(b, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    _hold(b, (0.0, 0.0, 0.0))
    b.step()
    assert b.state.outcome[0] == Outcome.RUNNING


def test_obstacle_contact_ends_the_run():
    b = _batch(layout=[[3.0, 0.0, 1.0]])
    _place(b, (1.75, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 30.0), (0.0, 0.0))
    _hold(b, (2.0, 0.0, 0.0))
    for _ in range(5):
        b.step()
    assert b.state.outcome[0] == Outcome.OBSTACLE
    assert b.state.min_clearance[0] < 0


def test_time_limit_and_path_length():
    b = _batch(params=InterceptParams(time_limit=1.0))
    _place(b, (0.0, 0.0, 2.0), (2.0, 0.0, 0.0), (40.0, 40.0), (0.0, 0.0))
    _hold(b, (2.0, 0.0, 0.0))
    for _ in range(10):
        b.step()
    assert b.state.outcome[0] == Outcome.TIMEOUT
    assert b.state.path_length[0] == pytest.approx(2.0, rel=1e-9)


def test_random_target_is_speed_bounded_deterministic_and_differs_by_seed():
    def run(seed):
        b = InterceptBatch(2, layout="random", density=0.0, target_speed=1.0)
        b.seed(0, seed)
        b.seed(1, seed + 1)
        b.reset()
        b.set_actions(np.zeros((2, 3)))
        speeds = []
        for _ in range(300):
            b.step()
            speeds.append(np.linalg.norm(b.state.target_vel, axis=1))
        return b.state.target_pos.copy(), np.array(speeds)

    p1, s1 = run(3)
    p2, _ = run(3)
    p3, _ = run(5)
    np.testing.assert_array_equal(p1, p2)
    assert not np.array_equal(p1, p3)
    assert s1.max() <= 1.0 + 1e-12


def test_evasive_target_flees_and_is_reflected_in_its_field():
    b = _batch(layout="fast_crossing", target_motion="evasive", target_speed=2.0)
    s = b.state
    _place(b, (0.0, 0.0, 2.0), (0.0, 0.0, 0.0), (0.0, 10.0), (0.0, 0.0))
    s.target_motion[:] = TargetMotion.EVASIVE
    _hold(b, (0.0, 0.0, 0.0))
    b.step()
    np.testing.assert_allclose(s.target_vel[0, :2], [0.0, 2.0])
    for _ in range(400):
        b.step()
    assert s.target_pos[0, 1] <= b.scenario.field[3] + 1e-9
