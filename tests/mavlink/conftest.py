"""Fixtures for the MAVLink tests: simulated vehicles on free loopback ports and
adapters connected to them, all shut down after each test."""

from __future__ import annotations

import pytest

pytest.importorskip("pymavlink", reason="needs pymavlink: pip install 'iarc-gym[mavlink]'")

from mavlink_helpers import TIME_SCALE, Gcs, LossyRelay, wait_until  # noqa: E402

from iarc_gym.mavlink.safety import SafetyParams  # noqa: E402
from iarc_gym.mavlink.sim_vehicle import SimVehicle  # noqa: E402
from iarc_gym.mavlink.vehicle import LinkParams, MavlinkVehicle  # noqa: E402

LINK = LinkParams(
    connect_timeout_s=60.0,
    ack_timeout_s=1.0,
    param_timeout_s=2.0,
    mode_timeout_s=30.0,
    prearm_wait_s=10.0,
    takeoff_timeout_s=200.0,
    land_timeout_s=300.0,
)
"""Link parameters in vehicle seconds (scaled by the vehicle's time scale). The waits for a
condition (a connection, a mode, a takeoff, a landing, the pre-arm checks) are generous:
they only bound a wait that fails, and a loaded machine runs the simulated vehicle far
slower than its time scale. The ack and parameter timeouts are resend intervals (a resend
is harmless), long enough that a slow answer is seldom taken for a lost one."""

SAFETY = SafetyParams(watchdog_s=2.0, link_timeout_s=20.0)
"""The safety layer in vehicle seconds (scaled like LINK), its deadlines longer than the
adapter's defaults: at 5 simulated seconds per wall second the defaults are 0.1 s (the
watchdog) and 1 s (the link) of wall time, which a loaded machine's pauses exceed. The
tests of those rules ask for them explicitly."""


@pytest.fixture(autouse=True)
def no_threads_left():
    """Every simulated vehicle and adapter thread has ended when a test is done."""
    import threading

    yield
    names = ("sim-vehicle", "mavlink-reader", "udp-relay")
    left = [t.name for t in threading.enumerate() if t.name in names and t.is_alive()]
    assert not left, f"threads still running after the test: {left}"


@pytest.fixture(params=["arducopter", "px4"])
def personality(request):
    return request.param


@pytest.fixture
def make_sim():
    """make_sim(personality, ready=True, **kw) -> a running SimVehicle on a free loopback
    port; with ``ready`` once its simulated EKF and GPS are ready (``not_ready_s``)."""
    sims = []

    def make(personality="arducopter", time_scale=TIME_SCALE, ready=True, **kw):
        sim = SimVehicle("udpin:127.0.0.1:0", personality=personality, time_scale=time_scale, **kw)
        sims.append(sim)
        if ready:
            wait_until(lambda: sim.t >= sim.p.not_ready_s, what="the end of the boot")
        return sim

    yield make
    for s in sims:
        s.stop()


@pytest.fixture
def connect():
    """connect(sim, safety=None, link=None, port=None, **kw) -> a MavlinkVehicle on ``sim``
    (through ``port``, a relay's, when given)."""
    vehicles = []

    def make(sim, safety=None, link=None, allow_actuation=True, port=None, **kw):
        v = MavlinkVehicle(
            f"udpout:127.0.0.1:{port or sim.port}",
            allow_actuation=allow_actuation,
            link=(link or LINK).scaled(sim.time_scale),
            safety=(safety or SAFETY).scaled(sim.time_scale),
            **kw,
        )
        vehicles.append(v)
        return v

    yield make
    for v in vehicles:
        v.close()


@pytest.fixture
def gcs():
    """gcs(sim) -> a bare pymavlink ground station (mavlink_helpers.Gcs) on ``sim``, its
    heartbeat sent (so the vehicle knows where to send)."""
    made = []

    def make(sim):
        g = Gcs(sim)
        g.heartbeat()
        made.append(g)
        return g

    yield make
    for g in made:
        g.conn.close()


@pytest.fixture
def relay():
    """relay(sim, drop=0.0, dup=0.0, seed=0) -> a mavlink_helpers.LossyRelay to ``sim``."""
    made = []

    def make(sim, drop=0.0, dup=0.0, seed=0):
        r = LossyRelay(sim.port, drop, dup, seed)
        made.append(r)
        return r

    yield make
    for r in made:
        r.close()
