"""The benchmark's work in chunks, run serially, on local processes or on a Ray cluster.

A benchmark is ``len(policies) x n`` episodes. Each policy's episodes are cut on a fixed
grid of episode indices, ``[k * size, (k + 1) * size)``, into :class:`Chunk` s: a policy,
the seeds of those indices in the seed set and the index of the first one. A chunk is the
unit of work and of storage: it is run whole by one worker (one batched env), and its rows
are written to their own file under ``OUT/chunks/``, with its hash, as soon as it
returns, so that a rerun skips what is stored (resume), reruns a chunk that does not match
its hash (:class:`ChunkStore`), and an interrupted run loses at most the chunks in
flight. The grid does not depend on the backend or on the number of workers, and a
chunk's rows depend on its seeds only, so every backend and worker count gives the same
rows, bit for bit, as the serial run (the ``latency_*`` columns aside: they are wall-time
measurements). Learned policies run torch on one thread in every backend, since a matrix
product's rounding may depend on the thread count and on the batch: a rerun that fills
the gaps of a partly stored chunk runs a smaller batch, which for a learned policy may
move the last bits of those episodes (scripted policies decide world by world).

Backends (:data:`BACKENDS`):

- ``serial``: the chunks one after another in this process.
- ``processes``: a pool of ``workers`` local processes (spawned, one thread each).
- ``ray``: Ray tasks of one CPU each, on the cluster at ``address`` (default
  ``$RAY_ADDRESS``), or on a local Ray of ``workers`` CPUs (default all of them) started
  for the run and stopped at its end (:func:`start_local_ray`). Ray is imported only
  here; a dead address fails within :data:`CONNECT_TIMEOUT_S` seconds
  (:func:`check_ray_address`).

In every backend the driver, not the worker, writes the files: workers on other nodes
need no shared file system, only the installed package.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import logging
import os
import re
import socket
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "BACKENDS",
    "CHUNK_FORMAT",
    "CONNECT_TIMEOUT_S",
    "DEFAULT_CHUNK_SIZE",
    "Chunk",
    "ChunkStore",
    "RAY_HINT",
    "check_ray_address",
    "connect_ray",
    "disconnect_ray",
    "plan_chunks",
    "run_chunks",
    "start_local_ray",
]

BACKENDS = ("serial", "processes", "ray")
"""The engines that run chunks."""

DEFAULT_CHUNK_SIZE = 32
"""Episodes per chunk: enough to fill one batched env, few enough that 2,000 episodes make
dozens of chunks to share out."""

PROGRESS_POLL_S = 0.5
"""How often the local processes' shared count of episodes done is read, s."""

CONNECT_TIMEOUT_S = 5.0
"""How long the probe of a Ray address waits for its port to accept a connection, s."""

RAY_HINT = "the ray backend needs Ray: pip install 'iarc-gym[ray]'"


@dataclass(frozen=True)
class Chunk:
    """One piece of work: ``policy`` on ``seeds`` (consecutive seeds of one seed set), the
    first of which is episode ``first_index`` of the set."""

    policy: str
    first_index: int
    seeds: tuple[int, ...]

    @property
    def name(self) -> str:
        """The chunk's file name: its first and last episode indices."""
        return f"{self.first_index:06d}-{self.first_index + len(self.seeds) - 1:06d}.csv"


def plan_chunks(
    policies: Sequence[str],
    seeds: Sequence[int],
    size: int = DEFAULT_CHUNK_SIZE,
    done: set[tuple[str, int]] | frozenset = frozenset(),
) -> list[Chunk]:
    """The chunks that run ``policies`` on ``seeds`` (the first ``len(seeds)`` seeds of a
    seed set, so seed ``seeds[i]`` is episode ``i``), leaving out the (policy, seed) pairs
    in ``done``: for each policy in order, each block ``[k * size, (k + 1) * size)`` of
    episode indices gives one chunk per run of consecutive seeds not yet done."""
    if isinstance(size, bool) or not isinstance(size, int) or size < 1:
        raise ValueError(f"the chunk size must be an int >= 1, got {size!r}")
    seeds = [int(s) for s in seeds]
    if seeds and seeds != list(range(seeds[0], seeds[0] + len(seeds))):
        raise ValueError("plan_chunks takes the consecutive seeds of a seed set")
    out: list[Chunk] = []
    for p in policies:
        for start in range(0, len(seeds), size):
            run: list[int] = []
            for i in range(start, min(start + size, len(seeds))):
                if (p, seeds[i]) in done:
                    if run:
                        out.append(Chunk(p, run[0], tuple(seeds[j] for j in run)))
                    run = []
                else:
                    run.append(i)
            if run:
                out.append(Chunk(p, run[0], tuple(seeds[j] for j in run)))
    return out


def _slug(policy: str) -> str:
    """A folder name for ``policy`` (a name, or a model file's path)."""
    s = re.sub(r"[^A-Za-z0-9_.-]", "_", policy)
    if s == policy and len(s) <= 64 and not s.startswith("."):
        return s
    return f"{s.strip('._')[-40:]}-{hashlib.sha256(policy.encode()).hexdigest()[:10]}"


CHUNK_FORMAT = 1
"""The version of the chunk files' layout, part of every chunk's hash."""

_CHUNK_NAME = re.compile(r"(\d{6,})-(\d{6,})\.csv")

_PARSE = {int: int, float: float, str: str}
"""How a column of each type is read back from its text (``int("3.0")`` is refused)."""


class ChunkStore:
    """The chunk files of a benchmark: ``root/<policy>/<first>-<last>.csv`` (the header
    ``fields`` and the rows of one chunk) and beside it ``<first>-<last>.json``, its hash.

    The hash is the SHA-256 of the chunk's description (the policy, its first episode
    index and seeds, the columns, the benchmark's ``settings`` and :data:`CHUNK_FORMAT`)
    followed by the CSV file's bytes; the JSON file holds the description and the hash.
    :meth:`load` uses a chunk only when the hash computed from this run's description
    and the file's bytes equals the stored one and every row reads back as its seed's
    row with values of the columns' ``types``; any other chunk (edited, cut short,
    another chunk's file, other seeds, settings or columns, no hash) is returned as
    rejected, with the reason, and never used. Both files are written aside and renamed
    into place, the CSV first, so an interrupted write leaves no chunk whose hash
    matches half of its rows. ``base`` is the first seed of the seed set: a chunk's
    episode i has seed ``base + i``.
    """

    def __init__(
        self,
        root: Path | str,
        fields: Sequence[str],
        *,
        settings: dict | None = None,
        types: dict[str, type] | None = None,
        base: int = 0,
    ) -> None:
        self.root, self.fields = Path(root), list(fields)
        self.settings = dict(settings or {})
        self.types = {k: types.get(k, str) for k in self.fields} if types else {}
        self.base = int(base)
        self.ignored: list[str] = []

    def path(self, chunk: Chunk) -> Path:
        return self.root / _slug(chunk.policy) / chunk.name

    @staticmethod
    def hash_path(path: Path) -> Path:
        """The hash file of the chunk file ``path``."""
        return path.with_suffix(".json")

    def _description(self, chunk: Chunk) -> dict:
        return {
            "format": CHUNK_FORMAT,
            "policy": chunk.policy,
            "first_index": chunk.first_index,
            "seeds": [int(s) for s in chunk.seeds],
            "columns": self.fields,
            "settings": self.settings,
        }

    @staticmethod
    def _digest(description: dict, data: bytes) -> str:
        h = hashlib.sha256(json.dumps(description, sort_keys=True).encode())
        h.update(b"\n")
        h.update(data)
        return h.hexdigest()

    def _bad_value(self, row: dict) -> str | None:
        """The first column of ``row`` (as text) that does not read as its type."""
        for k, kind in self.types.items():
            v = row.get(k)
            try:
                if v is None:
                    raise ValueError
                _PARSE.get(kind, str)(v)
            except ValueError:
                return f"{k} {v!r} is not {'an' if kind is int else 'a'} {kind.__name__}"
        return None

    def write(self, chunk: Chunk, rows: Sequence[dict]) -> Path:
        """Store the rows of ``chunk`` with its hash (``ValueError`` when they are not
        its seeds', or hold a value that does not read back as its column's type)."""
        got = [(r["policy"], int(r["seed"])) for r in rows]
        if got != [(chunk.policy, s) for s in chunk.seeds]:
            raise ValueError(f"the rows of chunk {chunk.policy} {chunk.name} are not its seeds")
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=self.fields)
        writer.writeheader()
        writer.writerows(rows)
        data = buf.getvalue().encode("utf-8")
        if self.types:
            for r in csv.DictReader(io.StringIO(buf.getvalue(), newline="")):
                bad = self._bad_value(r)
                if bad:
                    raise ValueError(f"chunk {chunk.policy} {chunk.name}: {bad}")
        description = self._description(chunk)
        record = {**description, "rows": len(rows), "sha256": self._digest(description, data)}
        path = self.path(chunk)
        path.parent.mkdir(parents=True, exist_ok=True)
        tag = f".tmp{os.getpid()}"
        tmp, tmp_hash = path.with_suffix(tag), path.with_suffix(".json" + tag)
        tmp.write_bytes(data)
        tmp_hash.write_text(json.dumps(record) + "\n", encoding="utf-8")
        os.replace(tmp, path)
        os.replace(tmp_hash, self.hash_path(path))
        return path

    def _chunk_of(self, policy: str, name: str) -> Chunk | None:
        m = _CHUNK_NAME.fullmatch(name)
        if m is None:
            return None
        a, b = int(m[1]), int(m[2])
        c = Chunk(policy, a, tuple(range(self.base + a, self.base + b + 1)))
        return c if b >= a and c.name == name else None

    def _why(self, stored, description: dict, data: bytes) -> str:
        """Why a chunk file ``data`` with the hash file ``stored`` does not match this
        run's ``description``: what differs between them, else what its rows show."""
        if not isinstance(stored, dict) or "sha256" not in stored:
            return "an unreadable hash file"
        for key, what in (
            ("format", "written by another version"),
            ("policy", "written for another policy"),
            ("first_index", "written for other episodes"),
            ("seeds", "written for other seeds"),
            ("columns", "written with other columns"),
            ("settings", "written with other settings"),
        ):
            if stored.get(key) != description[key]:
                return what
        if not data.endswith(b"\n"):
            return "it is cut short"
        try:
            rows = list(csv.reader(io.StringIO(data.decode("utf-8"), newline="")))
        except (UnicodeDecodeError, csv.Error):
            return "it is not the CSV it was"
        want = [[description["policy"], str(s)] for s in description["seeds"]]
        if len(rows) - 1 < len(want):
            return "it has rows missing"
        pi, si = self.fields.index("policy"), self.fields.index("seed")
        if [[r[pi], r[si]] if len(r) > max(pi, si) else r for r in rows[1:]] != want:
            return "it holds another chunk's rows"
        return "its rows were changed"

    def _read(self, chunk: Chunk, path: Path) -> tuple[list[dict] | None, str]:
        """(rows, "") of a chunk file that matches its hash, else (None, why not)."""
        try:
            data = path.read_bytes()
        except OSError as e:
            return None, f"cannot be read ({e.strerror or e})"
        try:
            stored = json.loads(self.hash_path(path).read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None, "has no hash"
        except (OSError, ValueError):
            stored = None
        description = self._description(chunk)
        if not isinstance(stored, dict) or stored.get("sha256") != self._digest(description, data):
            return None, f"does not match its hash ({self._why(stored, description, data)})"
        try:
            reader = csv.DictReader(io.StringIO(data.decode("utf-8"), newline=""))
            rows = list(reader)
        except (UnicodeDecodeError, csv.Error) as e:
            return None, f"does not read as CSV ({e})"
        if reader.fieldnames != self.fields:
            return None, "has other columns than this benchmark's rows"
        if [(r["policy"], r["seed"]) for r in rows] != [
            (chunk.policy, str(s)) for s in chunk.seeds
        ]:
            return None, "holds other episodes than its name says"
        for r in rows:
            bad = "a row has more cells than columns" if None in r else self._bad_value(r)
            if bad:
                return None, f"holds a value that does not read back ({bad})"
        return rows, ""

    def load(self, policies: Sequence[str]) -> tuple[list[dict], list[tuple[str, str]]]:
        """The rows of ``policies``' chunks that match their hashes, as strings, and the
        chunks rejected: (name, why), name relative to ``root``. CSV files not named as
        chunks (``FIRST-LAST.csv``) are left alone and listed in :attr:`ignored`; files
        of an interrupted write (``*.tmp<pid>``) are removed. ``ValueError`` for a
        (policy, seed) stored in two valid chunks."""
        self.ignored: list[str] = []
        out: list[dict] = []
        rejected: list[tuple[str, str]] = []
        seen: dict[tuple[str, str], str] = {}
        for policy in dict.fromkeys(policies):
            folder = self.root / _slug(policy)
            if not folder.is_dir():
                continue
            for left in folder.glob("*.tmp*"):
                if re.fullmatch(r".*\.tmp\d+", left.name):
                    left.unlink(missing_ok=True)
            for path in sorted(folder.glob("*.csv")):
                name = f"{folder.name}/{path.name}"
                chunk = self._chunk_of(policy, path.name)
                if chunk is None:
                    self.ignored.append(name)
                    continue
                rows, why = self._read(chunk, path)
                if rows is None:
                    rejected.append((name, why))
                    continue
                for r in rows:
                    key = (r["policy"], r["seed"])
                    if key in seen:
                        raise ValueError(
                            f"{r['policy']} seed {r['seed']} is stored twice: in "
                            f"{seen[key]} and {name}"
                        )
                    seen[key] = name
                out += rows
        return out, rejected

    def discard(self, name: str) -> None:
        """Remove the chunk file ``name`` (as :meth:`load` names it) and its hash."""
        path = self.root / name
        path.unlink(missing_ok=True)
        self.hash_path(path).unlink(missing_ok=True)

    def rows(self, policies: Sequence[str] | None = None) -> list[dict]:
        """The rows of the valid chunks of ``policies`` (default: every policy folder
        whose name is its policy's), as strings; rejected chunks are left out."""
        if policies is None:
            policies = sorted(p.name for p in self.root.glob("*") if p.is_dir())
        return self.load(policies)[0]


def _one_torch_thread(policy: str) -> None:
    """Run torch on one thread when ``policy`` is a learned one (or torch is loaded): in
    every backend alike, since a matrix product's rounding may depend on the thread
    count, and the workers share the machine's cores."""
    import sys

    from .. import agents
    from .run import NO_UAV

    if "torch" not in sys.modules and policy in agents.registered_names() + [NO_UAV]:
        return
    try:
        import torch
    except ImportError:  # a learned policy will say it needs torch
        return
    torch.set_num_threads(1)


def _in_worker(job: Callable, chunk: Chunk) -> list[dict]:
    """Run ``chunk`` in a worker process: one thread for the compiled kernels (they run
    world by world, so the thread count changes no result) and for torch. In a local
    process the episodes it completes, in fractions, are added to the pool's shared
    counter (:func:`_init_process`)."""
    import numba

    numba.set_num_threads(1)
    _one_torch_thread(chunk.policy)
    if _DONE is None:
        return job(chunk.policy, list(chunk.seeds), chunk.first_index)
    return job(chunk.policy, list(chunk.seeds), chunk.first_index, progress=_add_done)


_DONE = None
"""In a local worker process: the pool's shared count of episodes done (a float)."""


def _add_done(episodes: float) -> None:
    with _DONE.get_lock():
        _DONE.value += episodes


def _init_process(done=None) -> None:
    global _DONE
    os.environ["OMP_NUM_THREADS"] = "1"
    os.environ["MKL_NUM_THREADS"] = "1"
    _DONE = done


def run_chunks(
    job: Callable,
    chunks: Sequence[Chunk],
    *,
    backend: str = "serial",
    workers: int | None = None,
    address: str | None = None,
    progress: Callable[[int], None] | None = None,
) -> Iterator[tuple[Chunk, list[dict]]]:
    """Run each chunk as ``job(policy, seeds, first_index)`` (rows as dicts) on
    ``backend``; yields (chunk, rows) in the order the chunks finish. ``workers`` is the
    number of processes (``processes``; default the CPU count) or of CPUs of a local Ray
    (default all); ``address`` a Ray cluster's (default ``$RAY_ADDRESS``). ``progress``
    gets episodes done, in fractions as the worlds fly (``serial`` and ``processes``;
    per chunk with ``ray``). A failing
    chunk raises its exception; the chunks yielded before it are complete."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; valid: {', '.join(BACKENDS)}")
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise ValueError(f"workers must be an int >= 1, got {workers!r}")
    if backend == "serial" and workers not in (None, 1):
        raise ValueError("the serial backend runs one worker; use --backend processes or ray")
    if address is not None and backend != "ray":
        raise ValueError("a Ray address is for the ray backend only")
    chunks = list(chunks)
    if not chunks:
        return
    if backend == "serial":
        for c in chunks:
            _one_torch_thread(c.policy)
            yield c, job(c.policy, list(c.seeds), c.first_index, progress=progress)
    elif backend == "processes":
        yield from _run_processes(job, chunks, workers or os.cpu_count() or 1, progress)
    else:
        yield from _run_ray(job, chunks, workers, address, progress)


def _run_processes(job, chunks, workers, progress):
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    ctx = mp.get_context("spawn")  # no inherited threads or compiled-code state
    counter = ctx.Value("d", 0.0)  # episodes done in the workers, in fractions
    pool = ProcessPoolExecutor(
        max_workers=min(workers, len(chunks)),
        mp_context=ctx,
        initializer=_init_process,
        initargs=(counter,),
    )
    told = 0.0

    def tell() -> None:
        nonlocal told
        if progress is not None:
            with counter.get_lock():
                now = counter.value
            if now > told:
                progress(now - told)
                told = now

    try:
        pending = {pool.submit(_in_worker, job, c): c for c in chunks}
        while pending:
            done, _ = wait(pending, timeout=PROGRESS_POLL_S, return_when=FIRST_COMPLETED)
            tell()
            for fut in done:
                c = pending.pop(fut)
                yield c, fut.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _parse_address(address: str) -> tuple[str, int]:
    """(host, port) of a Ray address ``[ray://]host[:port]`` (the GCS port 6379, or the Ray
    Client port 10001 after ``ray://``)."""
    client = address.startswith("ray://")
    rest = address[len("ray://") :] if client else address
    host, sep, port = rest.rpartition(":") if ":" in rest else (rest, "", "")
    host = host.strip("[]")
    if not host or (sep and not port.isdigit()) or "/" in rest:
        raise ValueError(f"a Ray address is host:port or ray://host:port, got {address!r}")
    return host, int(port) if port else (10001 if client else 6379)


def check_ray_address(address: str, timeout: float = CONNECT_TIMEOUT_S) -> None:
    """Raise ``ConnectionError`` unless a Ray cluster answers at ``address`` within
    ``timeout`` seconds, so that a dead address fails at once instead of after Ray's own
    minutes of retries: the port must accept a TCP connection (name lookup included) and
    answer over gRPC (Ray's own dependency) a call of the service it should run: the GCS's
    cluster id for ``host:port``, the Ray Client's cluster info for ``ray://``. ``"auto"``
    (the cluster this machine belongs to, which Ray looks up itself) is not probed."""
    if address == "auto":
        return
    host, port = _parse_address(address)
    t0 = time.monotonic()
    result: list = []

    def probe():
        try:
            socket.create_connection((host, port), timeout=timeout).close()
            result.append(None)
        except OSError as e:
            result.append(e)

    t = threading.Thread(target=probe, daemon=True)
    t.start()
    t.join(timeout)
    err = result[0] if result else TimeoutError("timed out")
    why = None
    if err is not None:
        why = getattr(err, "strerror", None) or str(err) or type(err).__name__
    else:
        method = CLIENT_PROBE if address.startswith("ray://") else GCS_PROBE
        why = _grpc_answer(f"{host}:{port}", method, max(0.5, timeout - (time.monotonic() - t0)))
    if why is not None:
        raise ConnectionError(
            f"no Ray cluster answers at {address} ({host}:{port}: {why}, "
            f"after {time.monotonic() - t0:.1f} s); start one with `ray start "
            "--head`, or leave --ray-address and $RAY_ADDRESS unset for a "
            "local Ray"
        )


GCS_PROBE = "/ray.rpc.NodeInfoGcsService/GetClusterId"
CLIENT_PROBE = "/ray.rpc.RayletDriver/ClusterInfo"


def _grpc_answer(target: str, method: str, timeout: float) -> str | None:
    """None when the gRPC server at ``target`` serves ``method`` (an empty request answered,
    or refused for want of a token or for its content), else why not; None without the
    ``grpcio`` package (then the TCP connection alone was checked)."""
    try:
        import grpc
    except ImportError:
        return None

    dead = (
        grpc.StatusCode.UNIMPLEMENTED,
        grpc.StatusCode.UNAVAILABLE,
        grpc.StatusCode.DEADLINE_EXCEEDED,
    )
    with grpc.insecure_channel(target) as channel:
        try:
            channel.unary_unary(method)(b"", timeout=timeout)
        except grpc.RpcError as e:
            code = e.code() if hasattr(e, "code") else None
            if code in dead or code is None:
                return f"it answers, but not as Ray ({getattr(code, 'name', code)})"
    return None


def connect_ray(workers: int | None, address: str | None):
    """The ray module, connected: to ``address`` (or ``$RAY_ADDRESS``), to the Ray this
    process already runs, or to a new local Ray of ``workers`` CPUs
    (:func:`start_local_ray`). Returns (ray, whether this call started the connection);
    a connection it started is closed by :func:`disconnect_ray`."""
    try:
        import ray
    except ImportError:
        raise ImportError(RAY_HINT) from None
    if ray.is_initialized():
        return ray, False
    address = address or os.environ.get("RAY_ADDRESS") or None
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    if address:
        check_ray_address(address)
        if workers is not None:
            raise ValueError("--workers sizes a local Ray; a cluster's size is its own")
        ray.init(address=address, include_dashboard=False, **_DRIVER)
    else:
        start_local_ray(workers or os.cpu_count() or 1)
    return ray, True


_DRIVER = dict(logging_level=logging.WARNING, log_to_driver=False)
"""How this process joins a Ray as its driver: Ray's own log lines from warnings up, and
no worker output sent back (the benchmark's workers print nothing it needs)."""

_LOCAL_NODES: list = []
"""The local Ray heads :func:`start_local_ray` started and :func:`disconnect_ray` stops."""


_LOCAL_CONFIG = {"worker_niceness": 0}
"""Ray's settings for the local head: its workers run at the driver's priority. Ray
starts them at niceness 15 (below the raylet's), so on a machine with other work they
got a sliver of a core, where the processes backend's workers get a fair share."""


def start_local_ray(cpus: int) -> None:
    """Start a Ray of ``cpus`` CPUs on this machine and connect this process to it, as
    ``ray.init(num_cpus=cpus)`` does, less two services that a fixed one-machine Ray
    whose driver takes no worker output has no use for: the autoscaler's monitor (there
    is nothing to scale) and the log monitor (it streams worker output to drivers). On 2
    cores they cost 1.6 s of CPU while the workers start and 0.9 s of the stop
    (docs/scaling.md).

    The head is always a new one: a ``ray start`` cluster running on this machine is
    left alone (``ray.init`` would join it and then refuse the CPU count; join it with
    ``--ray-address auto``). A Ray whose node API differs from this one's falls back to
    ``ray.init``. The head's processes die with this one if it is killed before
    :func:`disconnect_ray` (Ray's fate sharing)."""
    import ray

    try:
        from ray._private.node import Node
        from ray._private.parameter import RayParams

        params = RayParams(
            num_cpus=cpus,
            include_dashboard=False,
            no_monitor=True,
            include_log_monitor=False,
            _system_config=_LOCAL_CONFIG,
        )
    except (ImportError, AttributeError, TypeError):
        ray.init(num_cpus=cpus, include_dashboard=False, _system_config=_LOCAL_CONFIG, **_DRIVER)
        return
    _ensure_auth_token()
    node = Node(params, head=True, shutdown_at_exit=False, spawn_reaper=True, ray_init_cluster=True)
    try:
        ray.init(address=node.address, **_DRIVER)
    except BaseException:
        node.kill_all_processes(check_alive=False, allow_graceful=False, wait=True)
        raise
    _LOCAL_NODES.append(node)


def _ensure_auth_token() -> None:
    """Make the token of Ray's token authentication where that is on and no token exists
    yet (``~/.ray/auth_token``), as ``ray.init`` does before it starts a new cluster: a
    head started through the node API does not, and its GCS then exits at once on a
    machine where no Ray ran before. A Ray without token authentication has nothing to
    make."""
    try:
        from ray._private.authentication.authentication_token_setup import (
            ensure_token_if_auth_enabled,
        )
    except ImportError:
        return
    ensure_token_if_auth_enabled(None, create_token_if_missing=True)


def disconnect_ray(ray) -> None:
    """Close this process's Ray connection, and stop the local heads
    :func:`start_local_ray` started (their workers first, then the raylet and the
    GCS)."""
    ray.shutdown()
    while _LOCAL_NODES:
        _LOCAL_NODES.pop().kill_all_processes(check_alive=False, allow_graceful=True, wait=True)


def _run_ray(job, chunks, workers, address, progress):
    ray, started = connect_ray(workers, address)
    try:
        task = ray.remote(num_cpus=1, max_retries=1)(_in_worker)
        job_ref = ray.put(job)
        cpus = int(ray.cluster_resources().get("CPU", 1))
        window = max(2, 2 * cpus)  # tasks in flight: every CPU busy, one queued behind it
        todo = list(chunks)
        flight: dict = {}
        while todo or flight:
            while todo and len(flight) < window:
                c = todo.pop(0)
                flight[task.remote(job_ref, c)] = c
            ready, _ = ray.wait(list(flight), num_returns=1)
            for ref in ready:
                c = flight.pop(ref)
                try:
                    rows = ray.get(ref)
                except ray.exceptions.RayTaskError as e:
                    for r in flight:
                        ray.cancel(r)
                    cause = getattr(e, "cause", None)
                    raise (cause if isinstance(cause, Exception) else e) from None
                if progress is not None:
                    progress(len(rows))
                yield c, rows
    finally:
        if started:
            disconnect_ray(ray)
