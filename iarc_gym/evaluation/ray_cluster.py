"""The Ray of the benchmark's ``ray`` backend and of ``iarc-gym tune``: a cluster's
address checked within :data:`CONNECT_TIMEOUT_S` (:func:`check_ray_address`), or a local
Ray started for the run and stopped at its end (:func:`connect_ray`,
:func:`start_local_ray`, :func:`disconnect_ray`; docs/scaling.md). Ray is imported only
here and in :mod:`iarc_gym.evaluation.backends`."""

from __future__ import annotations

import logging
import os
import socket
import threading
import time

CONNECT_TIMEOUT_S = 5.0
"""How long the probe of a Ray address waits for its port to accept a connection, s."""


RAY_HINT = "the ray backend needs Ray: pip install 'iarc-gym[ray]'"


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
