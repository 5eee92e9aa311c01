"""The benchmark's chunks and backends: the plan, the chunk files, resume, the same rows
bit for bit on every backend and worker count, Ray's address checks."""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from extras import needs

from iarc_gym.cli import main
from iarc_gym.evaluation.backends import (
    Chunk,
    ChunkStore,
    _parse_address,
    check_ray_address,
    plan_chunks,
    run_chunks,
)
from iarc_gym.evaluation.run import ROW_FIELDS, EpisodeJob

TIMED = {"latency_mean_ms", "latency_p99_ms"}  # wall-time measurements, not results


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def untimed(rows):
    return [{k: v for k, v in r.items() if k not in TIMED} for r in rows]


def untimed_summary(path):
    s = json.loads(path.read_text())
    for p in s["policies"].values():
        for k in TIMED:
            p.pop(k, None)
    for k in list(s.get("paired", {})):
        if any(t in k for t in TIMED):
            del s["paired"][k]
    return s


def test_plan_cuts_each_policy_on_a_fixed_grid_of_episode_indices():
    seeds = list(range(100, 110))
    chunks = plan_chunks(["a", "b"], seeds, 4)
    assert [(c.policy, c.first_index, c.seeds) for c in chunks] == [
        ("a", 0, (100, 101, 102, 103)),
        ("a", 4, (104, 105, 106, 107)),
        ("a", 8, (108, 109)),
        ("b", 0, (100, 101, 102, 103)),
        ("b", 4, (104, 105, 106, 107)),
        ("b", 8, (108, 109)),
    ]
    done = {("a", 101), ("a", 104), ("a", 105), ("a", 106), ("a", 107), ("b", 109)}
    left = plan_chunks(["a", "b"], seeds, 4, done)
    assert [(c.policy, c.first_index, c.seeds) for c in left] == [
        ("a", 0, (100,)),
        ("a", 2, (102, 103)),
        ("a", 8, (108, 109)),
        ("b", 0, (100, 101, 102, 103)),
        ("b", 4, (104, 105, 106, 107)),
        ("b", 8, (108,)),
    ]
    assert chunks[0].name == "000000-000003.csv"
    for bad in (0, -1, 2.0, True):
        with pytest.raises(ValueError, match="chunk size"):
            plan_chunks(["a"], seeds, bad)
    with pytest.raises(ValueError, match="consecutive"):
        plan_chunks(["a"], [1, 3], 4)


TYPES = {"policy": str, "seed": int, "x": float}


def test_chunk_files_are_whole_checked_and_read_back(tmp_path):
    store = ChunkStore(tmp_path / "chunks", ["policy", "seed", "x"], types=TYPES, base=10)
    c = Chunk("../odd/model.zip", 2, (12, 13))
    rows = [
        {"policy": c.policy, "seed": 12, "x": 0.1},
        {"policy": c.policy, "seed": 13, "x": 1e-300},
    ]
    path = store.write(c, rows)
    assert path.parent.parent == tmp_path / "chunks" and ".." not in path.parent.name
    assert sorted(p.name for p in path.parent.iterdir()) == [
        "000002-000003.csv",
        "000002-000003.json",
    ]  # no temp
    assert store.load([c.policy]) == (
        [
            {"policy": c.policy, "seed": "12", "x": "0.1"},
            {"policy": c.policy, "seed": "13", "x": "1e-300"},
        ],
        [],
    )
    with pytest.raises(ValueError, match="not its seeds"):
        store.write(Chunk("p", 0, (1, 2)), rows)
    with pytest.raises(ValueError, match="x 'fast' is not a float"):
        store.write(Chunk(c.policy, 2, (12,)), [{**rows[0], "x": "fast"}])
    store.write(Chunk(c.policy, 3, (13,)), rows[1:])
    with pytest.raises(ValueError, match="stored twice"):
        store.load([c.policy])
    (path.parent / "000003-000003.csv").unlink()
    other = ChunkStore(tmp_path / "chunks", ["policy", "seed"], base=10)  # other columns
    got, rejected = other.load([c.policy])
    assert got == [] and len(rejected) == 1 and "other columns" in rejected[0][1]
    moved = ChunkStore(tmp_path / "chunks", ["policy", "seed", "x"], types=TYPES, base=11)
    assert "other seeds" in moved.load([c.policy])[1][0][1]
    other = ChunkStore(
        tmp_path / "chunks",
        ["policy", "seed", "x"],
        types=TYPES,
        base=10,
        settings={"env": "Intercept-v0"},
    )
    assert "other settings" in other.load([c.policy])[1][0][1]


def _store(tmp_path):
    store = ChunkStore(
        tmp_path / "chunks",
        ["policy", "seed", "x"],
        types=TYPES,
        settings={"env": "Mission7a-v0", "seed_set": "dev"},
    )
    chunks = [Chunk("p", 0, (0, 1)), Chunk("p", 2, (2, 3))]
    for c in chunks:
        store.write(c, [{"policy": "p", "seed": s, "x": s / 10} for s in c.seeds])
    return store, [store.path(c) for c in chunks]


def test_a_chunk_that_does_not_match_its_hash_is_rejected_and_named(tmp_path):
    store, (a, b) = _store(tmp_path)
    good = a.read_bytes()
    cases = {
        "its rows were changed": good.replace(b"p,1,0.1", b"p,1,999999"),
        "it is cut short": good[:-5],
        "it has rows missing": good.rsplit(b"p,1", 1)[0],
        "it holds another chunk's rows": b.read_bytes(),
    }
    for why, data in cases.items():
        a.write_bytes(data)
        rows, rejected = store.load(["p"])
        assert rejected == [("p/000000-000001.csv", f"does not match its hash ({why})")]
        assert [r["seed"] for r in rows] == ["2", "3"]  # never the rejected chunk's rows
    a.write_bytes(good)
    store.hash_path(a).unlink()
    assert store.load(["p"])[1] == [("p/000000-000001.csv", "has no hash")]
    store.hash_path(a).write_text("{not json")
    assert "unreadable hash file" in store.load(["p"])[1][0][1]
    store.discard("p/000000-000001.csv")
    assert not a.exists() and not store.hash_path(a).exists()
    assert store.load(["p"]) == (
        [{"policy": "p", "seed": s, "x": x} for s, x in (("2", "0.2"), ("3", "0.3"))],
        [],
    )


def test_a_chunk_with_a_forged_hash_is_still_read_back_value_by_value(tmp_path):
    import json as js

    store, (a, _) = _store(tmp_path)
    data = a.read_bytes().replace(b"p,1,0.1", b"p,1,fast")
    record = js.loads(store.hash_path(a).read_text())
    description = {
        k: record[k] for k in ("format", "policy", "first_index", "seeds", "columns", "settings")
    }
    record["sha256"] = store._digest(description, data)  # a hash that matches the edit
    a.write_bytes(data)
    store.hash_path(a).write_text(js.dumps(record))
    assert store.load(["p"])[1] == [
        ("p/000000-000001.csv", "holds a value that does not read back (x 'fast' is not a float)")
    ]


def test_an_interrupted_write_leaves_no_chunk_that_looks_whole(tmp_path, monkeypatch):
    store, (a, _) = _store(tmp_path)
    real = os.replace

    def cut(src, dst):  # the process dies between the two renames
        if str(dst).endswith(".json"):
            raise KeyboardInterrupt
        real(src, dst)

    monkeypatch.setattr(os, "replace", cut)
    with pytest.raises(KeyboardInterrupt):
        store.write(Chunk("p", 0, (0, 1)), [{"policy": "p", "seed": s, "x": 7.0} for s in (0, 1)])
    monkeypatch.setattr(os, "replace", real)
    rows, rejected = store.load(["p"])  # the new rows under the old hash: not used
    assert rejected == [("p/000000-000001.csv", "does not match its hash (its rows were changed)")]
    assert not [p for p in a.parent.iterdir() if ".tmp" in p.name]  # leftovers removed
    (a.parent / "notes.csv").write_text("policy,seed,x\n")
    assert store.load(["p"])[1][0][0] == "p/000000-000001.csv" and store.ignored == ["p/notes.csv"]


def test_run_chunks_refuses_bad_settings():
    job = EpisodeJob()
    c = [Chunk("hover", 0, (0,))]
    for kw, msg in [
        (dict(backend="dask"), "unknown backend"),
        (dict(backend="serial", workers=2), "serial backend"),
        (dict(backend="processes", workers=0), "workers"),
        (dict(backend="processes", address="h:1"), "ray backend only"),
    ]:
        with pytest.raises(ValueError, match=msg):
            list(run_chunks(job, c, **kw))
    with pytest.raises(ValueError, match="unknown env"):
        EpisodeJob(env="CartPole-v1")
    with pytest.raises(ValueError, match="batch"):
        EpisodeJob(batch=0)


def test_a_failing_chunk_raises_after_the_chunks_before_it_are_yielded():
    def job(policy, seeds, first_index, progress=None):
        if first_index == 4:
            raise ValueError("boom")
        return [{"policy": policy, "seed": s} for s in seeds]

    got = []
    with pytest.raises(ValueError, match="boom"):
        for c, rows in run_chunks(job, plan_chunks(["p"], range(10), 4)):
            got.append((c.first_index, [r["seed"] for r in rows]))
    assert got == [(0, [0, 1, 2, 3])]


def test_serial_runs_without_ray_and_the_ray_backend_names_its_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray fails
    chunks = plan_chunks(["hover"], [0, 1], 1)
    rows = [r for _, rs in run_chunks(EpisodeJob(), chunks) for r in rs]
    assert [r["seed"] for r in rows] == [0, 1]
    with pytest.raises(ImportError, match=r"pip install 'iarc-gym\[ray\]'"):
        list(run_chunks(EpisodeJob(), chunks, backend="ray"))


def test_the_ray_backend_without_ray_is_a_usage_error(tmp_path, capsys, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda n, *a: None if n == "ray" else real(n, *a)
    )
    assert (
        main(["benchmark", "--policies", "hover", "--out", str(tmp_path / "b"), "--backend", "ray"])
        == 2
    )
    assert "pip install 'iarc-gym[ray]'" in capsys.readouterr().err


def test_backend_arguments_are_checked_before_anything_runs(tmp_path, capsys):
    out = str(tmp_path / "b")
    for extra, msg in [
        (["--workers", "2"], "--workers needs"),
        (["--backend", "processes", "--workers", "0"], "argument --workers"),
        (["--ray-address", "h:1"], "--ray-address needs"),
        (["--chunk-size", "0"], "argument --chunk-size"),
    ]:
        assert main(["benchmark", "--policies", "hover", "--out", out, *extra]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and msg in err[0]
    assert not (tmp_path / "b").exists()


def test_ray_addresses_are_parsed_and_a_dead_one_fails_fast():
    assert _parse_address("head:6380") == ("head", 6380)
    assert _parse_address("head") == ("head", 6379)
    assert _parse_address("ray://head") == ("head", 10001)
    for bad in ("", "head:port", "http://head:1/x", ":1"):
        with pytest.raises(ValueError, match="host:port"):
            _parse_address(bad)
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    t0 = time.monotonic()
    with pytest.raises(ConnectionError, match=f"no Ray cluster answers at 127.0.0.1:{port}"):
        check_ray_address(f"127.0.0.1:{port}")
    # Ray's own retries take minutes; the check gives up after its timeout (a minute is
    # far above it, so a loaded machine passes)
    assert time.monotonic() - t0 < 60


def test_a_port_that_speaks_no_grpc_is_no_ray_cluster():
    needs("grpc")
    listener = socket.socket()  # a port that accepts, but speaks no gRPC
    listener.bind(("127.0.0.1", 0))
    listener.listen()
    try:
        with pytest.raises(ConnectionError, match="no Ray cluster answers"):
            check_ray_address(f"127.0.0.1:{listener.getsockname()[1]}", timeout=2.0)
    finally:
        listener.close()


def test_without_grpc_the_address_check_is_the_tcp_connection(monkeypatch):
    monkeypatch.setitem(sys.modules, "grpc", None)
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen()
    try:
        check_ray_address(f"127.0.0.1:{listener.getsockname()[1]}", timeout=2.0)  # no raise
    finally:
        listener.close()


BENCH = [
    "benchmark",
    "--policies",
    "hover,greedy_touch",
    "--episodes",
    "12",
    "--seed-set",
    "dev",
    "--chunk-size",
    "4",
    "--quiet",
]


@pytest.fixture(scope="module")
def serial_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "b"
    assert main(BENCH + ["--out", str(out)]) == 0
    return out


def assert_same_results(a, b):
    """The two benchmark folders hold the same rows and summary, bit for bit, apart
    from the measured latencies."""
    ra, rb = read(a / "episodes.csv"), read(b / "episodes.csv")
    assert list(ra[0]) == ROW_FIELDS and len(ra) == 24
    assert untimed(ra) == untimed(rb)
    assert all(float(r["latency_p99_ms"]) > 0 for r in ra + rb)
    assert untimed_summary(a / "summary.json") == untimed_summary(b / "summary.json")


def test_serial_rows_are_ordered_by_policy_then_seed_with_one_file_per_chunk(serial_run):
    rows = read(serial_run / "episodes.csv")
    assert [(r["policy"], int(r["seed"])) for r in rows] == [
        (p, s) for p in ("hover", "greedy_touch") for s in range(12)
    ]
    files = sorted(p.relative_to(serial_run) for p in (serial_run / "chunks").glob("*/*"))
    want = [
        f"chunks/{p}/{a:06d}-{a + 3:06d}.{ext}"
        for p in ("greedy_touch", "hover")
        for a in (0, 4, 8)
        for ext in ("csv", "json")
    ]
    assert [str(f) for f in files] == want


def test_processes_give_the_serial_results_bit_for_bit(serial_run, tmp_path):
    out = tmp_path / "p"
    assert main(BENCH + ["--out", str(out), "--backend", "processes", "--workers", "2"]) == 0
    assert_same_results(serial_run, out)


def test_a_rerun_runs_only_the_missing_chunks(serial_run, tmp_path):
    import shutil

    out = tmp_path / "r"
    shutil.copytree(serial_run, out)
    lost = out / "chunks" / "greedy_touch" / "000004-000007.csv"
    lost.unlink()
    kept = {p: p.read_bytes() for p in (out / "chunks").glob("*/*.csv")}
    assert main(BENCH + ["--out", str(out), "--backend", "processes", "--workers", "2"]) == 0
    assert all(p.read_bytes() == b for p, b in kept.items())  # latencies too: not rerun
    assert lost.exists()
    assert_same_results(serial_run, out)


def test_an_old_episodes_csv_without_hashes_is_rerun_not_trusted(serial_run, tmp_path, capsys):
    import shutil

    out = tmp_path / "old"
    out.mkdir()
    shutil.copy(serial_run / "config.json", out)
    rows = read(serial_run / "episodes.csv")
    with open(out / "episodes.csv", "w", newline="") as f:  # as earlier versions left it
        w = csv.DictWriter(f, fieldnames=ROW_FIELDS)
        w.writeheader()
        w.writerows({**r, "herded": "10", "score": "999999"} for r in rows if int(r["seed"]) < 5)
    assert main(BENCH + ["--out", str(out)]) == 0
    assert "episodes.csv has no chunk hashes" in capsys.readouterr().err
    again = read(out / "episodes.csv")
    assert untimed(again) == untimed(rows)  # the edited rows were run again, not kept


def test_mission7b_sides_go_by_match_index_across_chunks(tmp_path):
    out = {}
    for size in ("1", "4"):
        out[size] = tmp_path / size
        assert (
            main(
                [
                    "benchmark",
                    "--env",
                    "mission7b_v0",
                    "--policies",
                    "hover",
                    "--opponent",
                    "hover",
                    "--episodes",
                    "4",
                    "--seed-set",
                    "dev",
                    "--chunk-size",
                    size,
                    "--out",
                    str(out[size]),
                    "--quiet",
                ]
            )
            == 0
        )
    rows = read(out["1"] / "episodes.csv")
    assert [r["side"] for r in rows] == ["uav_0", "uav_1", "uav_0", "uav_1"]
    assert rows == read(out["4"] / "episodes.csv")  # match rows hold no timing


def test_ray_gives_the_serial_results_bit_for_bit(serial_run, tmp_path, ray_session):
    out = tmp_path / "ray"
    assert main(BENCH + ["--out", str(out), "--backend", "ray"]) == 0
    assert_same_results(serial_run, out)


def test_ray_checks_a_live_cluster_address(ray_session):
    check_ray_address(ray_session.get_runtime_context().gcs_address)  # answers: no raise


def test_a_learned_policy_gives_the_same_rows_in_processes(tmp_path, tiny_model):
    path = tiny_model
    args = [
        "benchmark",
        "--env",
        "Intercept-v0",
        "--policies",
        f"pfpn,{path}",
        "--episodes",
        "6",
        "--chunk-size",
        "3",
        "--seed-set",
        "dev",
        "--trust-model",
        "--quiet",
    ]
    assert main(args + ["--out", str(tmp_path / "s")]) == 0
    assert (
        main(args + ["--out", str(tmp_path / "p"), "--backend", "processes", "--workers", "2"]) == 0
    )
    a, b = read(tmp_path / "s" / "episodes.csv"), read(tmp_path / "p" / "episodes.csv")
    assert len(a) == 12 and {r["policy"] for r in a} == {"pfpn", str(path)}
    assert untimed(a) == untimed(b)


LOCAL_RAY_RUN = r"""
import json, os, sys
import ray
from ray._private import ray_constants
from iarc_gym.evaluation import backends

def job(policy, seeds, first_index=0, progress=None):
    return [{"policy": policy, "seed": s, "index": first_index + i} for i, s in enumerate(seeds)]

rows, seen = [], None
for c, r in backends.run_chunks(job, backends.plan_chunks(["p"], list(range(10, 22)), 4),
                                backend="ray", workers=2):
    rows += r
    if seen is None:
        node = backends._LOCAL_NODES[0]
        seen = dict(cpus=ray.cluster_resources()["CPU"],
                    gcs=ray.get_runtime_context().gcs_address,
                    services=sorted(node.all_processes),
                    skipped=[ray_constants.PROCESS_TYPE_MONITOR,
                             ray_constants.PROCESS_TYPE_LOG_MONITOR],
                    pids=[p.process.pid for ps in node.all_processes.values() for p in ps])
alive = []
for pid in seen["pids"]:
    try:
        os.kill(pid, 0)
        alive.append(pid)
    except ProcessLookupError:
        pass
after = dict(connected=ray.is_initialized(), heads=len(backends._LOCAL_NODES))
joined = []  # --ray-address auto: the Ray that `ray start` left, as it recorded it
for c, r in backends.run_chunks(job, backends.plan_chunks(["p"], [7], 4), backend="ray",
                                address="auto"):
    joined.append(ray.get_runtime_context().gcs_address)
print(json.dumps(dict(seen, rows=sorted(rows, key=lambda r: r["index"]), alive=alive,
                      joined=joined, **after)))
"""


def test_the_ray_backend_starts_its_own_lean_local_ray_and_stops_it_or_joins_auto(ray_session):
    # Ray's temporary folder, where `ray start` leaves the address of the cluster it
    # started: here the session's Ray of 2 CPUs, which a plain ray.init(num_cpus=2) joins
    # and then refuses ("num_cpus ... must not be provided").
    tmp = tempfile.mkdtemp(prefix="ray")  # not pytest's: Ray's socket paths are limited
    try:
        (Path(tmp) / "ray").mkdir()
        session = ray_session.get_runtime_context().gcs_address
        (Path(tmp) / "ray" / "ray_current_cluster").write_text(session)
        env = dict(os.environ, RAY_TMPDIR=tmp, RAY_USAGE_STATS_ENABLED="0")
        env.pop("RAY_ADDRESS", None)
        done = subprocess.run(
            [sys.executable, "-c", LOCAL_RAY_RUN],
            env=env,
            text=True,
            capture_output=True,
            timeout=240,
        )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    assert done.returncode == 0, done.stderr[-3000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert out["rows"] == [{"policy": "p", "seed": 10 + i, "index": i} for i in range(12)]
    assert out["cpus"] == 2.0
    assert out["gcs"] != session  # a new head
    assert {"gcs_server", "raylet"} <= set(out["services"])
    assert not set(out["skipped"]) & set(out["services"])  # no autoscaler, no log monitor
    assert out["alive"] == [] and not out["connected"] and out["heads"] == 0
    assert out["joined"] == [session]


def test_a_ray_without_the_node_api_gets_a_plain_ray_init(monkeypatch):
    ray = pytest.importorskip("ray")
    parameter = pytest.importorskip("ray._private.parameter")

    from iarc_gym.evaluation import backends

    def changed(**kw):
        raise TypeError("RayParams() got an unexpected keyword argument 'no_monitor'")

    calls, heads = [], list(backends._LOCAL_NODES)  # the session's Ray may be one
    monkeypatch.setattr(parameter, "RayParams", changed)
    monkeypatch.setattr(ray, "init", lambda **kw: calls.append(kw))
    backends.start_local_ray(3)
    assert len(calls) == 1 and calls[0]["num_cpus"] == 3 and not calls[0]["log_to_driver"]
    assert backends._LOCAL_NODES == heads  # no head of its own to stop


def test_the_local_rays_workers_run_at_the_drivers_priority(ray_session):
    """Ray's default starts workers at niceness 15, which a machine with other work
    starves; the local head's run at the driver's (docs/scaling.md)."""
    niceness = ray_session.remote(num_cpus=1)(lambda: os.nice(0))
    assert ray_session.get(niceness.remote(), timeout=600) == os.nice(0)


def halves(policy, seeds, first_index=0, progress=None):
    """A job that reports each of its episodes in two halves."""
    for _ in seeds:
        for _ in range(2):
            if progress is not None:
                progress(0.5)
    return [{"policy": policy, "seed": s, "index": first_index + i} for i, s in enumerate(seeds)]


@pytest.mark.parametrize("backend", ["serial", "processes"])
def test_local_backends_pass_on_the_fractions_of_episodes_their_jobs_report(backend):
    got = []
    chunks = plan_chunks(["p"], list(range(10)), 4)
    rows = [
        r
        for _, rs in run_chunks(
            halves,
            chunks,
            backend=backend,
            workers=2 if backend == "processes" else None,
            progress=got.append,
        )
        for r in rs
    ]
    assert len(rows) == 10 and math.isclose(sum(got), 10.0, abs_tol=1e-9)
    if backend == "serial":
        assert got == [0.5] * 20
