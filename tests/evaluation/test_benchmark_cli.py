"""``iarc-gym benchmark`` end to end: files, resume, refusals with exit status 2."""

from __future__ import annotations

import csv
import json
import shutil

import pytest

from iarc_gym.cli import main


def bench(command: str, out, *extra: str) -> int:
    """``iarc-gym benchmark COMMAND --out OUT EXTRA...`` (COMMAND split at spaces)."""
    return main(["benchmark", *command.split(), "--out", str(out), *extra])


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_benchmark_writes_rows_summary_and_plots_and_resumes(tmp_path, capsys):
    out = tmp_path / "b"
    args = [
        "benchmark",
        "--policies",
        "hover,greedy_touch",
        "--episodes",
        "2",
        "--seed-set",
        "dev",
        "--out",
        str(out),
        "--quiet",
        "--batch",
        "2",
    ]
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
    assert "is a file, so" in capsys.readouterr().err
    assert bench("--policies hover --episodes 1 --seed-set dev", out, "--quiet") == 0
    assert bench("--policies hover --episodes 1 --seed-set dev --rules thesis", out, "--quiet") == 2
    assert "other settings" in capsys.readouterr().err


def test_benchmark_on_intercept(tmp_path):
    out = tmp_path / "i"
    assert (
        bench("--env Intercept-v0 --policies pf,pfpn --episodes 2 --seed-set dev", out, "--quiet")
        == 0
    )
    rows = read(out / "episodes.csv")
    assert len(rows) == 4 and {"success", "time_to_contact"} <= set(rows[0])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["settings"]["layout"] == "random"
    assert "success" in summary["policies"]["pfpn"]
    assert (out / "time_to_contact.png").stat().st_size > 0
    assert bench("--env Intercept-v0 --policies pf --layout nope", tmp_path / "j") == 2


def test_benchmark_on_mission7b_plays_matches_against_the_opponent(tmp_path):
    out = tmp_path / "m"
    args = [
        "benchmark",
        "--env",
        "mission7b_v0",
        "--policies",
        "hover",
        "--opponent",
        "hover",
        "--episodes",
        "2",
        "--seed-set",
        "dev",
        "--out",
        str(out),
        "--quiet",
    ]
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
        bench(
            "--env X8Velocity-v0 --policies x8_pd,hover --episodes 2 --seed-set dev", out, "--quiet"
        )
        == 0
    )
    rows = {r["policy"]: r for r in read(out / "episodes.csv")}
    assert float(rows["x8_pd"]["hover_drift"]) < 0.05 < float(rows["hover"]["hover_drift"])
    assert float(rows["x8_pd"]["step_error"]) < 0.05 < float(rows["hover"]["step_error"])
    assert "hover drift, cm" in (out / "summary.md").read_text()
    assert (
        bench(
            "--env X8Velocity-v0 --policies pfpn --episodes 1 --seed-set dev",
            tmp_path / "y",
            "--quiet",
        )
        == 2
    )
    assert "pfpn" in capsys.readouterr().err
    assert (
        bench("--env X8Velocity-v0 --policies x8_pd --rules thesis", tmp_path / "z", "--quiet") == 2
    )


def test_a_model_file_is_benchmarked_only_with_trust_model(tmp_path, capsys, tiny_model):
    path = tiny_model
    args = [
        "benchmark",
        "--env",
        "Intercept-v0",
        "--policies",
        f"pfpn,{path}",
        "--episodes",
        "2",
        "--seed-set",
        "dev",
        "--out",
        str(tmp_path / "b"),
        "--quiet",
    ]
    assert main(args) == 2
    assert "arbitrary code" in capsys.readouterr().err
    assert main(args + ["--trust-model"]) == 0
    assert {r["policy"] for r in read(tmp_path / "b" / "episodes.csv")} == {"pfpn", str(path)}


def test_benchmark_on_the_macro_env_plays_the_same_arenas(tmp_path):
    out = tmp_path / "macro"
    assert (
        bench(
            "--env Mission7aMacro-v0 --policies planner_macro --episodes 1 --seed-set dev",
            out,
            "--quiet",
        )
        == 0
    )
    (row,) = read(out / "episodes.csv")
    assert row["policy"] == "planner_macro" and row["seed"] == "0" and float(row["time"]) > 0
    assert int(row["herded"]) > 0 and int(row["touches"]) > 0 and int(row["blocks"]) > 0
    assert (
        bench(
            "--env Mission7aMacro-v0 --policies random --obs-mode perception",
            tmp_path / "p",
            "--quiet",
        )
        == 2
    )


# --- every chunk carries its hash: a chunk that does not match is named and rerun ------

MATCHES = [
    "benchmark",
    "--env",
    "mission7b_v0",
    "--policies",
    "hover,random",
    "--opponent",
    "random",
    "--episodes",
    "4",
    "--seed-set",
    "dev",
    "--chunk-size",
    "2",
    "--quiet",
]
"""Mission 7b rows hold no wall-time measurements, so reruns compare bit for bit."""


@pytest.fixture(scope="module")
def clean_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("clean") / "b"
    assert main(MATCHES + ["--out", str(out)]) == 0
    return out


def _edit(path):
    rows = path.read_text().splitlines(keepends=True)
    cells = rows[1].split(",")
    head = rows[0].strip().split(",")
    cells[head.index("herded")], cells[head.index("score")] = "10", "999999.0"
    path.write_text(rows[0] + ",".join(cells) + "".join(rows[2:]))


def _swap(a, b):
    data = a.read_bytes()
    a.write_bytes(b.read_bytes())
    b.write_bytes(data)


TAMPER = {  # what is done to OUT/chunks, and the chunks named with why
    "edit": (lambda c: _edit(c / "hover" / "000000-000001.csv"),
             {"hover/000000-000001.csv": "does not match its hash (its rows were changed)"}),
    "truncate": (lambda c: (c / "random" / "000002-000003.csv").write_bytes(
                     (c / "random" / "000002-000003.csv").read_bytes()[:-7]),
                 {"random/000002-000003.csv": "does not match its hash (it is cut short)"}),
    "delete the hash": (lambda c: (c / "hover" / "000002-000003.json").unlink(),
                        {"hover/000002-000003.csv": "has no hash"}),
    "swap two chunks": (
        lambda c: _swap(c / "hover" / "000000-000001.csv", c / "hover" / "000002-000003.csv"),
        {f"hover/{n}.csv": "does not match its hash (it holds another chunk's rows)"
         for n in ("000000-000001", "000002-000003")}),
    "swap chunks with their hashes": (
        lambda c: [_swap(c / "hover" / f"000000-000001.{e}", c / "random" / f"000000-000001.{e}")
                   for e in ("csv", "json")],
        {f"{p}/000000-000001.csv": "does not match its hash (written for another policy)"
         for p in ("hover", "random")}),
    "other columns": (lambda c: (c / "random" / "000000-000001.csv").write_text(
                          (c / "random" / "000000-000001.csv").read_text()
                          .replace("opponent_faults", "their_faults")),
                      {"random/000000-000001.csv": "does not match its hash (its rows were "
                                                   "changed)"}),
    "unparsable value": (lambda c: (c / "hover" / "000002-000003.csv").write_text(
                             (c / "hover" / "000002-000003.csv").read_text()
                             .replace(",13.2", ",soon", 1)),
                         {"hover/000002-000003.csv": "does not match its hash (its rows were "
                                                     "changed)"}),
}  # fmt: skip


@pytest.mark.parametrize("case", list(TAMPER))
def test_a_chunk_that_does_not_match_its_hash_is_named_and_rerun(case, clean_run, tmp_path, capsys):
    out = tmp_path / "b"
    shutil.copytree(clean_run, out)
    (out / "episodes.csv").unlink()  # it must come back from the chunks alone
    tamper, named = TAMPER[case]
    kept = {
        p: p.read_bytes()
        for p in (out / "chunks").glob("*/*.csv")
        if p.relative_to(out / "chunks").as_posix() not in named
    }
    tamper(out / "chunks")
    assert main(MATCHES + ["--out", str(out)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert sorted(err) == sorted(
        f"iarc-gym benchmark: chunk {n} {why}: rerunning" for n, why in named.items()
    )
    assert (out / "episodes.csv").read_bytes() == (clean_run / "episodes.csv").read_bytes()
    assert (out / "summary.json").read_bytes() == (clean_run / "summary.json").read_bytes()
    assert "999999" not in (out / "summary.md").read_text()
    assert all(p.read_bytes() == b for p, b in kept.items())  # the others were not rerun
    for n in named:  # rewritten with their hashes
        p = out / "chunks" / n
        assert p.read_bytes() == (clean_run / "chunks" / n).read_bytes()
        assert (
            p.with_suffix(".json").read_bytes()
            == (clean_run / "chunks" / n).with_suffix(".json").read_bytes()
        )
    assert main(MATCHES + ["--out", str(out)]) == 0  # now every chunk matches
    assert capsys.readouterr().err == ""


def test_chunks_of_an_earlier_version_without_hashes_are_rerun(clean_run, tmp_path, capsys):
    out = tmp_path / "b"
    shutil.copytree(clean_run, out)
    for p in (out / "chunks").glob("*/*.json"):
        p.unlink()
    for p in (out / "chunks").glob("*/*.csv"):
        _edit(p)  # whatever they hold is not used
    assert main(MATCHES + ["--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert err.count("has no hash: rerunning") == 4
    assert (out / "episodes.csv").read_bytes() == (clean_run / "episodes.csv").read_bytes()


def test_an_edited_mission7a_chunk_is_rerun_and_the_others_kept(tmp_path, capsys):
    args = [
        "benchmark",
        "--policies",
        "hover,random",
        "--episodes",
        "4",
        "--seed-set",
        "dev",
        "--chunk-size",
        "2",
        "--quiet",
        "--out",
        str(tmp_path / "b"),
    ]
    assert main(args) == 0
    clean = read(tmp_path / "b" / "episodes.csv")
    chunk = tmp_path / "b" / "chunks" / "hover" / "000000-000001.csv"
    _edit(chunk)
    kept = {p: p.read_bytes() for p in (tmp_path / "b" / "chunks").glob("*/*.csv") if p != chunk}
    assert main(args) == 0
    assert "chunk hover/000000-000001.csv does not match its hash" in capsys.readouterr().err
    rows = read(tmp_path / "b" / "episodes.csv")
    timed = ("latency_mean_ms", "latency_p99_ms")  # wall-time measurements
    assert [{k: v for k, v in r.items() if k not in timed} for r in rows] == [
        {k: v for k, v in r.items() if k not in timed} for r in clean
    ]
    assert rows[2:] == clean[2:]  # the kept chunks' rows, latencies too
    assert all(p.read_bytes() == b for p, b in kept.items())
    assert "999999" not in (tmp_path / "b" / "summary.json").read_text()


# --- seed sets -------------------------------------------------------------------------


def test_a_seed_range_runs_its_seeds_says_so_and_resumes(tmp_path, capsys):
    out = tmp_path / "r"
    args = [
        "benchmark",
        "--policies",
        "hover",
        "--seed-set",
        "5:3",
        "--chunk-size",
        "2",
        "--out",
        str(out),
    ]
    assert main(args) == 0  # not --quiet: the summary is printed, after the progress bar
    printed = capsys.readouterr()
    assert "rows 3/3" in printed.err and "episodes/s" in printed.err  # the progress bar
    assert "ran 3 episodes in" in printed.out
    assert [r["seed"] for r in read(out / "episodes.csv")] == ["5", "6", "7"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seeds"] == {
        "name": "5:3",
        "first": 5,
        "last": 7,
        "count": 3,
        "evaluation": False,
        "text": "5:3 (a range): seeds 5 to 7, 3 per policy",
    }
    assert summary["settings"]["seed_set"] == "range" and summary["settings"]["first_seed"] == 5
    line = "Seed set 5:3 (a range): seeds 5 to 7, 3 per policy."
    assert line in (out / "summary.md").read_text() and line in printed.out
    kept = {p: p.read_bytes() for p in (out / "chunks").glob("*/*.csv")}
    assert main(args[:4] + ["5:5", "--quiet"] + args[5:]) == 0  # the longer range resumes
    assert [r["seed"] for r in read(out / "episodes.csv")] == ["5", "6", "7", "8", "9"]
    assert all(p.read_bytes() == b for p, b in kept.items() if p.name != "000002-000002.csv")
    assert "seeds 5 to 9, 5 per policy" in capsys.readouterr().out
    assert main(args[:4] + ["dev", "--quiet"] + args[5:]) == 2  # other seeds, same OUT
    assert "other settings" in capsys.readouterr().err
    assert main(args + ["--episodes", "4"]) == 2
    assert "more than the 3 seeds" in capsys.readouterr().err


def test_the_evaluation_set_is_the_default_and_named(tmp_path, capsys):
    out = tmp_path / "e"
    assert (
        main(["benchmark", "--policies", "hover", "--episodes", "1", "--out", str(out), "--quiet"])
        == 0
    )
    assert read(out / "episodes.csv")[0]["seed"] == "1000000"
    seeds = json.loads((out / "summary.json").read_text())["seeds"]
    assert seeds["name"] == "eval" and seeds["evaluation"] and seeds["first"] == 1_000_000
    assert "eval (the held-out evaluation set)" in capsys.readouterr().out


# --- bad arguments: one line, exit status 2, nothing written ---------------------------

BAD = [
    (["--episodes", "0"], "--episodes"), (["--episodes", "-1"], "--episodes"),
    (["--episodes", "1e11"], "--episodes"), (["--episodes", "100001"], "--episodes"),
    (["--batch", "0"], "--batch"), (["--batch", "4097"], "--batch"),
    (["--batch", "2.5"], "--batch"),
    (["--workers", "0"], "--workers"), (["--workers", "1e9"], "--workers"),
    (["--chunk-size", "0"], "--chunk-size"), (["--chunk-size", "100001"], "--chunk-size"),
    (["--seed-set", "train"], "unknown seed set"), (["--seed-set=-1:5"], "START must be >= 0"),
    (["--seed-set", "5:0"], "COUNT must be in"), (["--seed-set", "5:100001"], "COUNT must be in"),
    (["--seed-set", "1e3:5"], "unknown seed set"), (["--seed-set", "4294967295:2"], "32-bit"),
    (["--seed-set", "5:3", "--episodes", "4"], "more than the 3 seeds"),
    (["--policies", "hover,hover"], "more than once"),
]  # fmt: skip


@pytest.mark.parametrize("extra, msg", BAD)
def test_bad_benchmark_arguments_are_one_line_and_status_2(extra, msg, tmp_path, capsys):
    out = tmp_path / "b"
    argv = ["benchmark", "--policies", "hover", "--out", str(out), "--quiet"]
    assert main(argv + extra) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("iarc-gym benchmark: error: ") and msg in err[0]
    assert not out.exists()


def test_out_must_name_a_folder(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for out, msg in (("", "empty"), ("  ", "empty"), (str(blocker), "is a file")):
        assert main(["benchmark", "--policies", "hover", "--out", out]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and msg in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]  # nothing written here
    assert blocker.read_text() == "x"


def test_the_default_batch_is_a_whole_chunk():
    from iarc_gym.evaluation.cli import batch_size

    assert batch_size(None, 32) == 32 and batch_size(None, 7) == 7
    assert batch_size(8, 32) == 8 and batch_size(64, 32) == 32  # never above the chunk


def test_quiet_still_says_how_many_episodes_ran_and_how_fast(tmp_path, capsys):
    out = tmp_path / "q"
    args = ["benchmark", "--policies", "hover", "--seed-set", "5:2", "--out", str(out), "--quiet"]
    assert main(args) == 0
    printed = capsys.readouterr()
    assert printed.err == ""  # no bar
    line = next(x for x in printed.out.splitlines() if x.startswith("ran "))
    assert line.startswith("ran 2 episodes in ") and "episodes/s); 0 rows were stored" in line
    assert main(args) == 0  # a rerun has nothing to run
    assert "ran 0 episodes in" in capsys.readouterr().out


def test_benchmark_takes_the_ladders_ids(tmp_path, capsys):
    """A rung of the ladder (iarc_gym/envs/ladder.py) runs its level: one target on
    Mission7a-Herd1-v0, 120 s at most; the macro rungs refuse the camera."""
    out = tmp_path / "b"
    args = [
        "benchmark",
        "--env",
        "Mission7a-Herd1-v0",
        "--policies",
        "planner,no_uav",
        "--episodes",
        "2",
        "--seed-set",
        "dev",
        "--out",
        str(out),
        "--quiet",
    ]
    assert main(args) == 0
    rows = read(out / "episodes.csv")
    assert [(r["policy"], r["seed"]) for r in rows] == [
        ("planner", "0"),
        ("planner", "1"),
        ("no_uav", "0"),
        ("no_uav", "1"),
    ]
    assert all(int(r["herded"]) + int(r["lost"]) <= 1 and float(r["time"]) <= 120.0 for r in rows)
    assert [r["herded"] for r in rows[:2]] == ["1", "1"]
    assert json.loads((out / "config.json").read_text())["env"] == "Mission7a-Herd1-v0"
    assert (
        bench(
            "--env Mission7aMacro-Herd1-v0 --policies planner_macro --obs-mode perception",
            tmp_path / "m",
        )
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == (
        "iarc-gym benchmark: error: Mission7aMacro-Herd1-v0 is benchmarked with obs_mode truth"
    )
    assert bench("--env Mission7aMacro-Herd1-v0 --policies no_uav", tmp_path / "n") == 2
    assert "unknown policy no_uav" in capsys.readouterr().err
