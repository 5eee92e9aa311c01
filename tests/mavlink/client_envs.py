"""Real MAVLink clients for tests/mavlink/test_real_clients.py: where each one's Python
is, and a bounded way to run it.

- MAVSDK-Python, two packages of the same gRPC API with their bundled mavsdk_server:
  ``mavsdk-grpc`` (``import mavsdk_grpc``, the ``clients`` extra) and ``mavsdk`` 3.x
  (``import mavsdk``, its last gRPC release, what most companion code imports; ``mavsdk``
  4.x is the native binding, another API). Each runs from this environment when it is
  installed here (``mavsdk-grpc`` also from the Python in ``$IARC_GYM_MAVSDK_PYTHON``),
  else ``mavsdk`` from a virtual environment of its own (below).
- MAVProxy needs the non-headless ``opencv-python`` (it clashes with the suite's
  ``opencv-python-headless``), so it lives in a virtual environment of its own.

The environments live under ``$IARC_GYM_CLIENT_VENVS`` (default: the pytest cache), made
on first use and reused. ``python tests/mavlink/client_envs.py mavproxy`` (or ``mavsdk``)
makes one ahead of a test run (CI does, so that its install time is not test time).
"""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import subprocess
import sys
import threading
import time
import venv
from pathlib import Path

MAVSDK_REQUIREMENT = "mavsdk-grpc==4.0.5"
"""Pinned in pyproject.toml's ``clients`` extra too: the gRPC MAVSDK-Python whose bundled
mavsdk_server runs with no network (``mavsdk`` 4.x is the native binding, another API)."""
MAVSDK_LEGACY_REQUIREMENT = "mavsdk==3.17.4"
"""The ``mavsdk`` package's last gRPC release (pinned in the ``clients`` extra too)."""
MAVSDK_PACKAGES = {"mavsdk-grpc": "mavsdk_grpc", "mavsdk": "mavsdk"}
"""MAVSDK-Python package -> the module it installs."""
MAVPROXY_REQUIREMENT = "MAVProxy==1.8.75"
VENVS_ENV = "IARC_GYM_CLIENT_VENVS"
MAVSDK_PYTHON_ENV = "IARC_GYM_MAVSDK_PYTHON"
INSTALL_TIMEOUT_S = 1200.0
CLIENTS = Path(__file__).parent / "clients"


class ClientUnavailable(RuntimeError):
    """The client cannot be installed or started here (the test skips with the reason)."""


def mavsdk_python() -> str:
    """The Python that runs the MAVSDK flight: ``$IARC_GYM_MAVSDK_PYTHON`` if set (any
    Python with mavsdk-grpc), else this one, with the ``clients`` extra."""
    other = os.environ.get(MAVSDK_PYTHON_ENV, "").strip()
    if other:
        return other
    if importlib.util.find_spec("mavsdk_grpc") is None:
        raise ClientUnavailable(
            "MAVSDK-Python is not installed: pip install 'iarc-gym[clients]' "
            f"({MAVSDK_REQUIREMENT})"
        )
    return sys.executable


def _legacy_mavsdk_here() -> bool:
    """Whether this environment has the ``mavsdk`` package at a 3.x (gRPC) release."""
    try:
        from importlib.metadata import PackageNotFoundError, version
    except ImportError:  # pragma: no cover - Python 3.8+
        return False
    try:
        return version("mavsdk").split(".")[0] == "3"
    except PackageNotFoundError:
        return False


def mavsdk_legacy(root: Path) -> str:
    """The Python of an environment with ``mavsdk`` 3.x: this one if it has it, else
    the one under ``root`` made (``python -m venv`` and pip, within
    ``INSTALL_TIMEOUT_S``) if it is not there yet."""
    if _legacy_mavsdk_here():
        return sys.executable
    return str(_venv(root, MAVSDK_LEGACY_REQUIREMENT, "python"))


def mavsdk_client(package: str, root: Path | None) -> tuple[str, str]:
    """(Python, module) that runs MAVSDK-Python ``package`` (a key of
    ``MAVSDK_PACKAGES``); ``ClientUnavailable`` when it cannot be had here."""
    if package == "mavsdk-grpc":
        return mavsdk_python(), MAVSDK_PACKAGES[package]
    if _legacy_mavsdk_here():
        return sys.executable, MAVSDK_PACKAGES[package]
    if root is None:
        raise ClientUnavailable(f"set {VENVS_ENV} to a folder for client environments")
    return mavsdk_legacy(root), MAVSDK_PACKAGES[package]


def venvs_dir(default: Path | None = None) -> Path:
    """Where client environments live: ``$IARC_GYM_CLIENT_VENVS``, else ``default``."""
    d = os.environ.get(VENVS_ENV, "").strip()
    if d:
        return Path(d)
    if default is None:
        raise ClientUnavailable(f"set {VENVS_ENV} to a folder for client environments")
    return default


def _venv(root: Path, requirement: str, exe_name: str) -> Path:
    """``bin/exe_name`` of the environment under ``root`` that has ``requirement``
    (``name==version``), made (``python -m venv`` and pip, within ``INSTALL_TIMEOUT_S``)
    if it is not there yet; ``ClientUnavailable`` when that fails."""
    name, version = requirement.split("==")
    env = root / f"{name.lower()}-{version}"
    exe = env / "bin" / exe_name
    ready = env / "installed"
    if exe.exists() and ready.exists():
        return exe
    try:
        venv.EnvBuilder(with_pip=True, clear=True).create(env)
        r = subprocess.run(
            [str(env / "bin" / "python"), "-m", "pip", "install", "--quiet", requirement],
            capture_output=True,
            text=True,
            timeout=INSTALL_TIMEOUT_S,
        )
    except (OSError, subprocess.SubprocessError) as e:
        raise ClientUnavailable(f"could not make the {name} environment in {env}: {e}") from e
    if r.returncode != 0 or not exe.exists():
        tail = (r.stderr or r.stdout).strip().splitlines()[-3:]
        raise ClientUnavailable(f"pip install {requirement} failed: {' | '.join(tail)}")
    ready.write_text(requirement + "\n")
    return exe


def mavproxy(root: Path) -> Path:
    """``mavproxy.py`` of the MAVProxy environment under ``root``, made if it is not
    there yet (:func:`_venv`)."""
    return _venv(root, MAVPROXY_REQUIREMENT, "mavproxy.py")


class Client:
    """A client process in its own process group, its output collected line by line
    (JSON lines parsed into :attr:`steps`); :meth:`close` ends the whole group."""

    def __init__(self, argv, cwd=None, stdin=False):
        self.proc = subprocess.Popen(
            [str(a) for a in argv],
            cwd=cwd,
            text=True,
            bufsize=1,
            stdin=subprocess.PIPE if stdin else subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        self.lines: list[str] = []
        self.steps: dict[str, dict] = {}
        self.errors: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.proc.stdout:
            line = line.rstrip("\n")
            self.lines.append(line)
            if line.startswith("{"):
                try:
                    d = json.loads(line)
                except ValueError:
                    continue
                if "error" in d:
                    self.errors.append(d["error"])
                elif "step" in d:
                    self.steps[d["step"]] = d

    def send(self, line: str) -> None:
        """One line on the client's stdin (a MAVProxy command)."""
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def wait(self, timeout: float) -> int:
        """The exit status, or ``AssertionError`` (the group killed) after ``timeout``."""
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.close()
            raise AssertionError(
                f"the client did not end within {timeout:g} s: {self.tail()}"
            ) from None

    def tail(self, n: int = 15) -> str:
        """The last ``n`` distinct lines of output (a repeated command echoes often)."""
        out: list[str] = []
        for line in reversed(self.lines):
            if line not in out:
                out.append(line)
            if len(out) == n:
                break
        return "\n".join(reversed(out))

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGTERM)
                self.proc.wait(timeout=5.0)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                pass
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)  # mavsdk_server and any other child
        except ProcessLookupError:
            pass
        if self.proc.poll() is None:
            self.proc.wait(timeout=5.0)
        self._reader.join(timeout=5.0)


def wait_output(client: Client, text: str, timeout: float) -> str:
    """The first output line containing ``text`` within ``timeout`` wall s."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        hit = next((ln for ln in list(client.lines) if text in ln), None)
        if hit is not None:
            return hit
        if client.proc.poll() is not None:
            break
        time.sleep(0.02)
    raise AssertionError(f"no {text!r} from the client: {client.tail()}")


if __name__ == "__main__":
    if sys.argv[1:] not in (["mavproxy"], ["mavsdk"]):
        sys.exit("usage: python tests/mavlink/client_envs.py mavproxy|mavsdk")
    print(mavproxy(venvs_dir()) if sys.argv[1] == "mavproxy" else mavsdk_legacy(venvs_dir()))
