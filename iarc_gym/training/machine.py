"""The machine and the library versions a training run ran on, for its card
(docs/training.md, "Cards and what a retrain reproduces"): a retrain on the same
machine, build and thread count gives identical parameters; on another CPU or BLAS
build float reductions differ, so it reproduces the benchmark figure within its
interval, not the parameters."""

from __future__ import annotations

import importlib
import os
import platform
from pathlib import Path
from typing import Any

#: the libraries a card names the version of (``None`` where one is not installed)
LIBRARIES = ("numpy", "torch", "stable_baselines3", "sb3_contrib", "gymnasium", "numba")


def cpu_name() -> str:
    """The CPU's model name (``/proc/cpuinfo``'s ``model name``; else what the
    ``platform`` module knows)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def library_version(name: str) -> str | None:
    """``name``'s ``__version__``, or None where it is not installed."""
    try:
        return str(importlib.import_module(name).__version__)
    except ImportError:
        return None


def machine_fields(torch_threads: int, *, sb3_contrib: bool = False) -> dict[str, Any]:
    """A card's machine fields: ``cpu`` (model name), ``cpu_count`` (logical cores),
    ``torch_threads``, and the versions of ``python`` and of :data:`LIBRARIES`
    (``sb3_contrib`` only where the run used it)."""
    out: dict[str, Any] = {
        "cpu": cpu_name(),
        "cpu_count": os.cpu_count(),
        "torch_threads": int(torch_threads),
        "python": platform.python_version(),
    }
    for name in LIBRARIES:
        if name == "sb3_contrib" and not sb3_contrib:
            continue
        out[name] = library_version(name)
    return out


def parameters_sha256(path: str | Path) -> str:
    """The SHA-256 (hex) of a Stable-Baselines3 model file's network parameters: each
    tensor of its ``policy.pth`` by name, in sorted order, name then raw bytes. The file's
    own SHA-256 differs from one save to the next; this reads the weights only, so two runs
    that trained the same parameters give the same digest (docs/training.md, "Cards and
    what a retrain reproduces"). The file must be one of this user's: it is opened with
    ``torch.load(weights_only=True)``, which loads tensors only."""
    import hashlib
    import io
    import zipfile

    import torch

    with zipfile.ZipFile(path) as z:
        state = torch.load(io.BytesIO(z.read("policy.pth")), map_location="cpu", weights_only=True)
    h = hashlib.sha256()
    for name in sorted(state):
        h.update(name.encode())
        h.update(state[name].detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()
