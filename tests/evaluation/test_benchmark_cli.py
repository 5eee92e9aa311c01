"""``iarc-gym benchmark`` end to end: files, resume, refusals with exit status 2."""

from __future__ import annotations

import csv
import json

from iarc_gym.cli import main


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_benchmark_writes_rows_summary_and_plots_and_resumes(tmp_path, capsys):
    out = tmp_path / "b"
    args = ["benchmark", "--policies", "hover,greedy_touch", "--episodes", "2", "--seed-set",
            "dev", "--out", str(out), "--quiet", "--batch", "2"]  # fmt: skip
    assert main(args) == 0
    rows = read(out / "episodes.csv")
    assert sorted((r["policy"], r["seed"]) for r in rows) == [
        ("greedy_touch", "0"),
        ("greedy_touch", "1"),
        ("hover", "0"),
        ("hover", "1"),
    ]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["baseline"] == "hover" and summary["policies"]["hover"]["episodes"] == 2
    for name in ("summary.md", "score.png", "herded.png"):
        assert (out / name).stat().st_size > 0
    args[4] = "3"  # one more episode each: only those run
    assert main(args) == 0
    again = read(out / "episodes.csv")
    assert [(r["policy"], r["seed"]) for r in again] == [
        (p, s) for p in ("hover", "greedy_touch") for s in "012"
    ]  # by policy in --policies order, then by seed
    assert [r for r in again if r["seed"] != "2"] == rows  # kept verbatim, latencies too
    assert json.loads((out / "summary.json").read_text())["policies"]["hover"]["episodes"] == 3


def test_bad_arguments_exit_2_with_one_line_before_anything_runs(tmp_path, capsys):
    out = tmp_path / "b"
    assert main(["benchmark", "--policies", "nope", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown policy nope" in err[0]
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["benchmark", "--policies", "hover", "--out", str(blocker / "x")]) == 2
    assert "cannot write" in capsys.readouterr().err
    assert main(["benchmark", "--policies", "hover", "--episodes", "1", "--seed-set", "dev",
                 "--out", str(out), "--quiet"]) == 0  # fmt: skip
    assert main(["benchmark", "--policies", "hover", "--episodes", "1", "--seed-set", "dev",
                 "--rules", "thesis", "--out", str(out), "--quiet"]) == 2  # fmt: skip
    assert "other settings" in capsys.readouterr().err


def test_benchmark_on_intercept(tmp_path):
    out = tmp_path / "i"
    assert main(["benchmark", "--env", "Intercept-v0", "--policies", "pf,pfpn", "--episodes", "2",
                 "--seed-set", "dev", "--out", str(out), "--quiet"]) == 0  # fmt: skip
    rows = read(out / "episodes.csv")
    assert len(rows) == 4 and {"success", "time_to_contact"} <= set(rows[0])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["settings"]["layout"] == "random"
    assert "success" in summary["policies"]["pfpn"]
    assert (out / "time_to_contact.png").stat().st_size > 0
    assert main(["benchmark", "--env", "Intercept-v0", "--policies", "pf", "--layout", "nope",
                 "--out", str(tmp_path / "j")]) == 2  # fmt: skip


def test_benchmark_on_mission7b_plays_matches_against_the_opponent(tmp_path):
    out = tmp_path / "m"
    args = ["benchmark", "--env", "mission7b_v0", "--policies", "hover", "--opponent", "hover",
            "--episodes", "2", "--seed-set", "dev", "--out", str(out), "--quiet"]  # fmt: skip
    assert main(args) == 0
    rows = read(out / "episodes.csv")
    assert [(r["seed"], r["side"]) for r in rows] == [("0", "uav_0"), ("1", "uav_1")]
    assert all(r["opponent"] == "hover" and r["result"] in ("win", "loss", "draw") for r in rows)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["settings"]["opponent"] == "hover"
    assert main(args) == 0 and len(read(out / "episodes.csv")) == 2  # nothing to replay
    assert main(args[:5] + ["--opponent", "nope"] + args[7:]) == 2


def test_benchmark_on_x8_velocity_measures_the_hover_hold_and_a_step(tmp_path, capsys):
    out = tmp_path / "x8"
    assert (
        main(
            [
                "benchmark",
                "--env",
                "X8Velocity-v0",
                "--policies",
                "x8_pd,hover",
                "--episodes",
                "2",
                "--seed-set",
                "dev",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    rows = {r["policy"]: r for r in read(out / "episodes.csv")}
    assert float(rows["x8_pd"]["hover_drift"]) < 0.05 < float(rows["hover"]["hover_drift"])
    assert float(rows["x8_pd"]["step_error"]) < 0.05 < float(rows["hover"]["step_error"])
    assert "hover drift, cm" in (out / "summary.md").read_text()
    assert (
        main(
            [
                "benchmark",
                "--env",
                "X8Velocity-v0",
                "--policies",
                "pfpn",
                "--episodes",
                "1",
                "--seed-set",
                "dev",
                "--out",
                str(tmp_path / "y"),
                "--quiet",
            ]
        )
        == 2
    )
    assert "pfpn" in capsys.readouterr().err
    assert main(["benchmark", "--env", "X8Velocity-v0", "--policies", "x8_pd", "--rules",
                 "thesis", "--out", str(tmp_path / "z"), "--quiet"]) == 2  # fmt: skip


def test_a_model_file_is_benchmarked_only_with_trust_model(tmp_path, capsys, tiny_model):
    path = tiny_model
    args = ["benchmark", "--env", "Intercept-v0", "--policies", f"pfpn,{path}", "--episodes",
            "2", "--seed-set", "dev", "--out", str(tmp_path / "b"), "--quiet"]  # fmt: skip
    assert main(args) == 2
    assert "arbitrary code" in capsys.readouterr().err
    assert main(args + ["--trust-model"]) == 0
    assert {r["policy"] for r in read(tmp_path / "b" / "episodes.csv")} == {"pfpn", str(path)}


def test_benchmark_on_the_macro_env_plays_the_same_arenas(tmp_path):
    out = tmp_path / "macro"
    assert (
        main(
            [
                "benchmark",
                "--env",
                "Mission7aMacro-v0",
                "--policies",
                "planner_macro",
                "--episodes",
                "1",
                "--seed-set",
                "dev",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    (row,) = read(out / "episodes.csv")
    assert row["policy"] == "planner_macro" and row["seed"] == "0" and float(row["time"]) > 0
    assert int(row["herded"]) > 0 and int(row["touches"]) > 0 and int(row["blocks"]) > 0
    assert (
        main(
            [
                "benchmark",
                "--env",
                "Mission7aMacro-v0",
                "--policies",
                "random",
                "--obs-mode",
                "perception",
                "--out",
                str(tmp_path / "p"),
                "--quiet",
            ]
        )
        == 2
    )
