"""The ``fly`` and ``sim-vehicle`` subcommands."""

from __future__ import annotations

import argparse

import pytest
from mavlink_helpers import TIME_SCALE

from iarc_gym.mavlink.cli import add_parsers


def parser():
    ap = argparse.ArgumentParser(prog="iarc-gym")
    add_parsers(ap.add_subparsers(dest="command", required=True))
    return ap


def run(argv):
    args = parser().parse_args(argv)
    return args.func(args)


def test_fly_needs_its_flags(capsys):
    assert run(["fly", "--connect", "udpin:127.0.0.1:1", "--policy", "hover"]) == 2
    assert "--hil" in capsys.readouterr().out
    assert run(["fly", "--connect", "udpin:127.0.0.1:1", "--hil"]) == 2
    assert "--allow-actuation" in capsys.readouterr().out
    argv = ["fly", "--connect", "/dev/ttyUSB0", "--hil", "--allow-actuation"]
    assert run(argv) == 2
    assert "allow_non_loopback" in capsys.readouterr().out


def test_sim_vehicle_runs_and_stops(capsys):
    argv = ["sim-vehicle", "--personality", "px4", "--port", "0", "--listen", "--duration", "0.3"]
    assert run(argv) == 0
    assert "px4" in capsys.readouterr().out


@pytest.mark.parametrize("personality", ["arducopter"])
def test_fly_against_the_simulated_vehicle(make_sim, personality, capsys):
    sim = make_sim(personality)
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
        "--time-scale",
        str(TIME_SCALE),
    ]
    assert run(argv) == 0
    out = capsys.readouterr().out
    assert "airborne" in out and "safety None" in out
    assert not sim.armed
