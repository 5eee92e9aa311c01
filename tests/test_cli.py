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


def test_unknown_command_exits():
    with pytest.raises(SystemExit):
        main(["fly-to-the-moon"])


def test_reproduce_thesis_writes_its_report(tmp_path, capsys):
    out = tmp_path / "thesis"
    assert main(["reproduce-thesis", "--out", str(out), "--offsets", "2", "--quiet"]) == 0
    report = (out / "results.md").read_text()
    for needle in ("Grid scenario", "Monte Carlo", "analytic intercept bound", "191.70",
                   "like for like", "failures counted", "Sensitivity: target speed x speed cap",
                   "thesis' scale", "| solved |", "pfpn_safe", "world seeds 51,000"):  # fmt: skip
        assert needle in report
    for png in ("grid_paths.png", "mc_improvement.png", "mc_density.png", "grid_energy.png"):
        assert (out / png).stat().st_size > 1000
    assert "wrote" in capsys.readouterr().out
