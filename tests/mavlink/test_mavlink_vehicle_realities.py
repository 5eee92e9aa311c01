"""The adapter (MavlinkVehicle) against what real autopilots and links do: lost and
duplicated datagrams (a seeded lossy relay), COMMAND_ACK IN_PROGRESS before the final
result, STATUSTEXT, NaN parameters, resends with a rising confirmation."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import LINK
from mavlink_helpers import CONTROL_PERIOD, wait_until

from iarc_gym.mavlink.modes import MAV_PARAM_TYPE_REAL32
from iarc_gym.mavlink.sim_vehicle import SimVehicleParams
from iarc_gym.mavlink.vehicle import ArmingError

LOSSY = replace(LINK, ack_retries=6, param_retries=6)
"""More resends than over a clean link: a lossy link loses some of them too."""


def test_a_flight_over_a_lossy_duplicating_link(make_sim, connect, relay, personality):
    """10% of the datagrams lost and 10% doubled each way: mode, arm, takeoff, velocity
    commands, parameters and landing still work (commands and parameter requests are
    resent, duplicates are harmless)."""
    sim = make_sim(personality)
    r = relay(sim, drop=0.1, dup=0.1, seed=1)
    v = connect(sim, link=LOSSY, port=r.port)
    name, speed = ("WPNAV_SPEED", 400.0) if personality == "arducopter" else ("MPC_XY_CRUISE", 4.0)
    got = v.get_params([name, "RC1_MIN", "RC1_MAX"])
    assert got == {name: sim.param(name), "RC1_MIN": 1100.0, "RC1_MAX": 1900.0}
    assert v.set_param(name, speed) == speed and sim.param(name) == speed
    v.set_control_mode()
    v.arm()
    v.takeoff(1.5)
    assert sim.position_enu[2] == pytest.approx(1.5, abs=0.15)

    def east():
        v.command_velocity([0.5, 0.0, 0.0])
        return sim.position_enu[0] > 0.5

    wait_until(east, timeout=20.0, interval=CONTROL_PERIOD, what="flying east")
    v.land()
    assert not sim.armed
    assert r.dropped > 10 and r.duplicated > 10  # the link was lossy both ways


def test_a_lost_command_is_resent_with_a_rising_confirmation(make_sim, connect, relay):
    sim = make_sim("arducopter")
    r = relay(sim)
    v = connect(sim, port=r.port)
    n = len(sim.confirmations)
    r.drop_next_commands = 1  # the first send of the next command is lost
    assert v.command(176, 1, 4) == 0 and sim.mode == "GUIDED"
    assert sim.confirmations[n:] == [1]  # only the resend arrived: confirmation 1


def test_in_progress_then_accepted_is_waited_for_without_resending(make_sim, connect):
    """A takeoff answered IN_PROGRESS, then ACCEPTED when the climb ends (longer than
    the ack timeout): the adapter neither resends nor gives up."""
    sim = make_sim("arducopter", params=SimVehicleParams(takeoff_in_progress=True))
    link = replace(LINK, ack_timeout_s=1.5, ack_retries=2)  # gives up after 3 s without
    v = connect(sim, link=link)
    v.set_control_mode()
    v.arm()
    n = len(sim.commands)
    t0 = sim.t
    assert v.command(22, 0, 0, 0, 0, 0, 0, 2.5) == 0  # a climb of about 4 s
    assert sim.t - t0 > link.ack_timeout_s * link.ack_retries  # the final ack came late
    assert [c for c, _ in sim.commands[n:]] == [22]  # sent once
    assert sim.position_enu[2] == pytest.approx(2.5, abs=0.05)


def test_a_resend_of_a_running_command_gets_in_progress(make_sim, gcs):
    sim = make_sim("arducopter", params=SimVehicleParams(takeoff_in_progress=True))
    g = gcs(sim)
    assert g.command(176, 1, 4).result == 0 and g.command(400, 1).result == 0
    assert g.command(22, 0, 0, 0, 0, 0, 0, 1.5).result == 5  # IN_PROGRESS
    assert g.command(22, 0, 0, 0, 0, 0, 0, 1.5).result == 5
    final = g.recv("COMMAND_ACK", timeout=10.0, cond=lambda m: m.command == 22 and m.result != 5)
    assert final is not None and final.result == 0 and final.progress == 100
    assert sim.position_enu[2] > 1.4


def test_statustext_is_kept_and_explains_a_refusal(make_sim, connect):
    sim = make_sim("arducopter")
    v = connect(sim)
    v.set_mode("LAND")
    with pytest.raises(ArmingError, match="Mode not armable"):
        v.arm()
    assert any("Mode not armable" in text for _, _, text in v.statustext)
    assert v.statustext[-1][1] == 4  # MAV_SEVERITY_WARNING, as ArduPilot sends it


def test_nan_parameters_are_read_as_nan_and_never_written(make_sim, connect, personality):
    """A parameter whose value is NaN comes back as NaN (not as missing); writing NaN is
    refused before anything is sent (autopilots drop it and never echo)."""
    sim = make_sim(personality)
    with sim._lock:
        sim.param_table["X_NAN_PARAM"] = (math.nan, MAV_PARAM_TYPE_REAL32)
        sim._param_names.append("X_NAN_PARAM")
    v = connect(sim)
    got = v.get_params(["X_NAN_PARAM", "RC1_MIN"])
    assert math.isnan(got["X_NAN_PARAM"]) and got["RC1_MIN"] == 1100.0
    assert math.isnan(v.fetch_all_params()["X_NAN_PARAM"])
    before = sim.received_types.get("PARAM_SET", 0)
    with pytest.raises(ValueError, match="finite"):
        v.set_param("RC1_MIN", math.nan)
    assert sim.received_types.get("PARAM_SET", 0) == before
    assert np.isfinite(sim.param("RC1_MIN"))


def test_a_late_echo_of_the_old_value_does_not_end_set_param(make_sim, connect, personality):
    """Over a link that delays or duplicates datagrams, a PARAM_VALUE answering an
    earlier read can arrive after PARAM_SET: the old value must not be taken for the
    vehicle's echo. A vehicle that keeps its value is answered with that value."""
    sim = make_sim(personality)
    name, k = ("WPNAV_SPEED", 100.0) if personality == "arducopter" else ("MPC_XY_CRUISE", 1.0)
    write, sets = sim._on_PARAM_SET, []

    def stale_first(m):
        # the first PARAM_SET is lost, and a late answer to the read (the old value)
        # arrives in its place; the resend goes through
        sets.append(m)
        if len(sets) == 1:
            sim._send_param(sim._param_names.index(name))
        else:
            write(m)

    sim._on_PARAM_SET = stale_first
    v = connect(sim)
    old = v.get_params([name])[name]
    assert old != 4.0 * k
    assert v.set_param(name, 4.0 * k) == 4.0 * k and sim.param(name) == 4.0 * k
    assert len(sets) == 2

    # a vehicle that refuses the write echoes only its own value: that value comes back
    sim._on_PARAM_SET = lambda m: sim._send_param(sim._param_names.index(name))
    assert v.set_param(name, 5.0 * k) == 4.0 * k and sim.param(name) == 4.0 * k
    assert v.get_params([name])[name] == 4.0 * k

    # the simulated vehicle itself refuses a value outside the parameter's range
    sim._on_PARAM_SET = write
    assert v.set_param(name, 1e6) == 4.0 * k and sim.param(name) == 4.0 * k
    assert any(name in text and "refused" in text for _, _, text in v.statustext)
