"""The chapter 6 reproduction: failures counted as censored times, the paired comparison,
the Monte Carlo's worlds, and the batch driver against the vector env."""

from __future__ import annotations

import numpy as np
import pytest

from iarc_gym.agents.laws import GuidancePolicy
from iarc_gym.evaluation.thesis.experiments import (
    ThesisConfig,
    _Batch,
    _env,
    _mc_batch,
    _mc_worlds,
    _run,
    censored_times,
    compare,
    sweep_cells,
)
from iarc_gym.guidance import GuidanceParams
from iarc_gym.sim.intercept import Outcome


def test_every_failure_counts_as_the_time_limit():
    out = [Outcome.RENDEZVOUS, Outcome.CRASH, Outcome.OBSTACLE, Outcome.TIMEOUT]
    np.testing.assert_array_equal(
        censored_times(out, [10.0, 5.0, 3.0, 90.0], 200.0), [10.0, 200.0, 200.0, 200.0]
    )


def test_compare_hand_computed():
    ok, hit = Outcome.RENDEZVOUS, Outcome.OBSTACLE
    c = compare([ok, ok, hit], [10.0, 20.0, 5.0], [ok, hit, ok], [8.0, 4.0, 30.0], limit=100.0)
    # censored: a = 10, 20, 100; b = 8, 100, 30: (a - b) / a = 20%, -400%, 70%
    assert c["gain"] == pytest.approx((20.0 - 400.0 + 70.0) / 3)
    assert c["mean_ratio"] == pytest.approx(100.0 * (1.0 - 138.0 / 130.0))
    assert c["faster"] == pytest.approx(200.0 / 3)
    assert c["n_both"] == 1 and c["gain_both"] == pytest.approx(20.0)
    none = compare([hit], [1.0], [ok], [2.0], limit=100.0)
    assert none["n_both"] == 0 and np.isnan(none["gain_both"])


def test_the_sweep_flies_the_monte_carlo_s_own_worlds():
    cfg = ThesisConfig()
    full = _mc_worlds(cfg, np.arange(cfg.n_offsets))
    sub = _mc_worlds(cfg, np.arange(0, cfg.n_offsets, cfg.sweep_every))
    pick = np.isin(full["start_x"], sub["start_x"])
    for key in ("density", "start_x", "seeds"):
        np.testing.assert_array_equal(full[key][pick], sub[key])
    assert len(np.unique(full["seeds"])) == len(full["seeds"]) == 600
    dev = _mc_worlds(ThesisConfig(seed=50_000), np.arange(cfg.n_offsets))["seeds"]
    assert not set(dev) & set(full["seeds"])


def test_sweep_leaves_out_targets_as_fast_as_the_cap():
    cells = sweep_cells(ThesisConfig(sweep_speeds=(1.0, 2.0, 3.0), sweep_caps=(2.0, 3.0)))
    assert cells == [(2.0, 1.0), (3.0, 1.0), (3.0, 2.0)]


def test_batch_driver_equals_the_vector_env_bit_for_bit():
    cfg = ThesisConfig(densities=(0.006, 0.012), n_offsets=3, start_step=30.0, time_limit=40.0)
    gp = GuidanceParams()
    laws = ("pf", "pfpn_safe")
    worlds = _mc_worlds(cfg, np.arange(3))
    batch = _mc_batch(cfg, worlds, laws, gp, [1.0, 2.0])
    got = _run([batch])[0]
    again = _run([_mc_batch(cfg, worlds, laws, gp, [1.0, 2.0])])[0]
    for key in got:
        np.testing.assert_array_equal(got[key], again[key])
    # the same worlds in the Gymnasium vector env, reset after each episode, first ends kept
    env = _env(
        12,
        cfg,
        layout="random",
        density=np.tile(worlds["density"], 2),
        uav_start=np.tile(worlds["uav_start"], (2, 1)),
        target_speed=np.repeat([1.0, 2.0], 6),
        target_motion=cfg.mc_motion,
    )
    pols = [GuidancePolicy(env, law, gp) for law in laws]
    obs, _ = env.reset(seed=[int(s) for s in batch.seeds])
    first = np.zeros(12, np.int64)
    time = np.zeros(12)
    while (first == 0).any():
        act = np.concatenate([pols[0](obs[:6]), pols[1](obs[6:])])
        obs, _, te, tr, info = env.step(act)
        new = (te | tr) & (first == 0)
        first[new] = info["outcome"][new]
        time[new] = info["time"][new]
    np.testing.assert_array_equal(got["outcome"], first)
    np.testing.assert_array_equal(got["time"], time)
    assert (got["outcome"] != Outcome.RUNNING).all()


def test_batches_of_one_run_must_share_a_layout():
    cfg = ThesisConfig()
    from iarc_gym.envs.intercept import InterceptTaskParams

    a = _Batch(_env(1, cfg, layout="grid49"), ["pf"], [GuidanceParams()], [0])
    b = _Batch(
        _env(1, cfg, layout="grid49", task_params=InterceptTaskParams(n_observed=4)),
        ["pf"],
        [GuidanceParams()],
        [0],
    )
    with pytest.raises(ValueError, match="layout"):
        _run([a, b])


def test_bad_config():
    with pytest.raises(ValueError, match="n_offsets"):
        ThesisConfig(n_offsets=0)
    with pytest.raises(ValueError, match="threads"):
        ThesisConfig(threads=0)
    with pytest.raises(ValueError, match="mc_motion"):
        ThesisConfig(mc_motion="teleport")
    with pytest.raises(ValueError, match="densities"):
        ThesisConfig(densities=())
    with pytest.raises(TypeError, match="guidance"):
        ThesisConfig(guidance={"k_att": 1.0})
    with pytest.raises(TypeError, match="sweep_every"):
        ThesisConfig(sweep_every=2.5)
    with pytest.raises(ValueError, match="second_speed"):
        ThesisConfig(second_speed=-1.0)
    assert ThesisConfig(second_speed=None).second_speed is None
