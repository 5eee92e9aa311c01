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
