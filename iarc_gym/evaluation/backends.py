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

import os
from collections.abc import Callable, Iterator, Sequence

from .chunks import (  # noqa: F401  (importable from here as before)
    _CHUNK_NAME,
    _PARSE,
    CHUNK_FORMAT,
    DEFAULT_CHUNK_SIZE,
    Chunk,
    ChunkStore,
    _slug,
    plan_chunks,
)
from .ray_cluster import (  # noqa: F401  (importable from here as before)
    _DRIVER,
    _LOCAL_CONFIG,
    _LOCAL_NODES,
    CLIENT_PROBE,
    CONNECT_TIMEOUT_S,
    GCS_PROBE,
    RAY_HINT,
    _ensure_auth_token,
    _grpc_answer,
    _parse_address,
    check_ray_address,
    connect_ray,
    disconnect_ray,
    start_local_ray,
)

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


PROGRESS_POLL_S = 0.5
"""How often the local processes' shared count of episodes done is read, s."""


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
