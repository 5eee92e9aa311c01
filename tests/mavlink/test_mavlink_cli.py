"""The ``fly`` and ``sim-vehicle`` subcommands."""

from __future__ import annotations

import pytest

from iarc_gym.cli import main


def usage_error(capsys, argv, *words):
    """``argv`` exits with status 2 and one line on stderr naming ``words`` (argparse's
    own type checks and the commands' alike); nothing on stdout (nothing was started)."""
    assert main(argv) == 2
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert out == "", out
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


SIM = ["sim-vehicle", "--listen", "--port", "0", "--duration", "0.1"]


@pytest.mark.parametrize(
    "args, words",
    [
        (["--time-scale", "nan"], ["--time-scale", "nan"]),
        (["--time-scale", "inf"], ["--time-scale"]),
        (["--time-scale", "0"], ["--time-scale"]),
        (["--time-scale", "-2"], ["--time-scale"]),
        (["--time-scale", "1e9"], ["--time-scale"]),
        (["--time-scale", "fast"], ["--time-scale"]),
        (["--duration", "nan"], ["--duration"]),
        (["--duration", "-1"], ["--duration"]),
        (["--duration", "1e300"], ["--duration"]),
        (["--port", "65536"], ["--port", "65535"]),
        (["--port", "-1"], ["--port"]),
        (["--port", "14550.5"], ["--port"]),
        (["--host", "not a host"], ["--host"]),
        (["--host", "256.1.1.1:9"], ["--host"]),
        (["--personality", "inav"], ["--personality"]),
    ],
)
def test_sim_vehicle_bad_arguments(capsys, args, words):
    usage_error(capsys, SIM + args, "sim-vehicle", *words)


def test_sim_vehicle_port_0_needs_listen(capsys):
    usage_error(
        capsys,
        ["sim-vehicle", "--port", "0", "--duration", "0.1"],
        "iarc-gym sim-vehicle: error:",
        "--listen",
    )


def test_sim_vehicle_runs_and_stops(capsys):
    assert main(["sim-vehicle", "--personality", "px4", *SIM[1:], "--time-scale", "2"]) == 0
    out = capsys.readouterr().out
    assert "px4" in out and "127.0.0.1:0 " not in out  # the free port it took is printed


FLY = ["fly", "--connect", "udpin:127.0.0.1:14550", "--hil", "--allow-actuation"]


@pytest.mark.parametrize(
    "args, words",
    [
        (["--time-scale", "nan"], ["--time-scale"]),
        (["--time-scale", "0"], ["--time-scale"]),
        (["--duration", "inf"], ["--duration"]),
        (["--duration", "0"], ["--duration"]),
        (["--takeoff-altitude", "nan"], ["--takeoff-altitude"]),
        (["--takeoff-altitude", "-1"], ["--takeoff-altitude"]),
        (["--takeoff-altitude", "50"], ["--takeoff-altitude"]),
        (["--max-speed", "1e38"], ["--max-speed"]),
        (["--max-speed", "0"], ["--max-speed"]),
        (["--connect-timeout", "-inf"], ["--connect-timeout"]),
        (["--baud", "12.5"], ["--baud"]),
        (["--baud", "0"], ["--baud"]),
        (["--seed", "-1"], ["--seed"]),
        (["--connect", "udpin:127.0.0.1:99999"], ["--connect"]),
        (["--connect", "udpin:127.0.0.1"], ["--connect"]),
        (["--connect", "http://example.com"], ["--connect"]),
        (["--connect", "udpin:bad host:14550"], ["--connect"]),
        (["--connect", ""], ["--connect"]),
    ],
)
def test_fly_bad_arguments(capsys, args, words):
    usage_error(capsys, FLY + args, "fly", *words)


def test_fly_needs_its_flags(capsys):
    base = ["fly", "--connect", "udpin:127.0.0.1:1"]
    usage_error(capsys, base + ["--policy", "hover"], "iarc-gym fly: error:", "--hil")
    usage_error(capsys, base + ["--hil"], "--allow-actuation")
    usage_error(
        capsys,
        ["fly", "--connect", "/dev/ttyUSB0", "--hil", "--allow-actuation"],
        "allow_non_loopback",
    )
    # the ceiling of the rules: a takeoff at 3 m would be a fault
    usage_error(capsys, FLY + ["--takeoff-altitude", "3"], "--takeoff-altitude", "ceiling")


@pytest.mark.parametrize("personality", ["arducopter"])
def test_fly_against_the_simulated_vehicle(make_sim, personality, capsys):
    # In real time, as a user flies: `fly` keeps the real vehicle's safety deadlines (its
    # 0.5 s watchdog), which a faster simulated vehicle would shorten below the pauses of a
    # loaded machine
    sim = make_sim(personality, time_scale=1.0)
    argv = [
        "fly",
        "--connect",
        f"udpout:127.0.0.1:{sim.port}",
        "--policy",
        "greedy_touch",
        "--hil",
        "--allow-actuation",
        "--duration",
        "3",
    ]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "airborne" in out and "safety None" in out
    assert not sim.armed
