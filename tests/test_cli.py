"""The iarc-gym command line."""

from __future__ import annotations

import pytest

from iarc_gym.cli import main


def test_demo_writes_a_video_and_prints_the_score(tmp_path, capsys):
    out = tmp_path / "demo.mp4"
    assert main(["demo", "--out", str(out), "--quiet", "--size", "128", "--speedup", "30"]) == 0
    text = capsys.readouterr().out
    assert "score" in text and "herded" in text
    assert out.exists() and out.stat().st_size > 1000


def test_unknown_command_exits_2_with_one_line(capsys):
    assert main(["fly-to-the-moon"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "invalid choice: 'fly-to-the-moon'" in err[0]
    assert main(["--help"]) == 0


def test_reproduce_thesis_writes_its_report(tmp_path, capsys):
    out = tmp_path / "thesis"
    assert main(["reproduce-thesis", "--out", str(out), "--offsets", "2", "--quiet"]) == 0
    report = (out / "results.md").read_text()
    for needle in (
        "Grid scenario",
        "Monte Carlo",
        "analytic intercept bound",
        "191.70",
        "like for like",
        "failures counted",
        "Sensitivity: target speed x speed cap",
        "thesis' scale",
        "| solved |",
        "pfpn_safe",
        "world seeds 51,000",
    ):
        assert needle in report
    for png in ("grid_paths.png", "mc_improvement.png", "mc_density.png", "grid_energy.png"):
        assert (out / png).stat().st_size > 1000
    assert "wrote" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, msg",
    [
        (["demo", "--seed", "-1"], "--seed"),
        (["demo", "--seed", "1e3"], "--seed"),
        (["demo", "--seed", "4294967296"], "--seed"),
        (["demo", "--fps", "0"], "--fps"),
        (["demo", "--fps", "1000"], "--fps"),
        (["demo", "--size", "0"], "--size"),
        (["demo", "--size", "100000"], "--size"),
        (["demo", "--speedup", "0"], "--speedup"),
        (["demo", "--speedup", "-4"], "--speedup"),
        (["demo", "--speedup", "inf"], "--speedup"),
        (["demo", "--speedup", "nan"], "--speedup"),
        (["demo", "--out", ""], "--out"),
        (["demo", "--out", "."], "is a folder"),
        (["demo", "--uav-model", "jet"], "unknown --uav-model jet"),
        (["reproduce-thesis", "--out", ""], "--out"),
        (["reproduce-thesis", "--seed", "-1"], "--seed"),
        (["reproduce-thesis", "--offsets", "0"], "--offsets"),
        (["reproduce-thesis", "--offsets", "1e9"], "--offsets"),
        (["reproduce-thesis", "--target-speed", "nan"], "--target-speed"),
        (["reproduce-thesis", "--target-speed", "-1"], "--target-speed"),
        (["reproduce-thesis", "--sweep-every", "-1"], "--sweep-every"),
        (["reproduce-thesis", "--threads", "0"], "--threads"),
    ],
)
def test_bad_arguments_are_one_line_and_status_2(argv, msg, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv + ["--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"iarc-gym {argv[0]}: error: ") and msg in err[0]
    assert list(tmp_path.iterdir()) == []  # nothing was written


def test_reproduce_thesis_refuses_an_out_that_is_a_file(tmp_path, capsys):
    blocker = tmp_path / "report"
    blocker.write_text("x")
    assert main(["reproduce-thesis", "--out", str(blocker), "--quiet"]) == 2
    assert "is a file" in capsys.readouterr().err and blocker.read_text() == "x"
