"""Checks of what users pass, shared by every layer: numbers, seeds, masks, actions.

Each raises ``TypeError`` for a value of the wrong kind and ``ValueError`` for one out of
range, with a message that names the argument; none changes anything. Bounds on options
keep every option in the range where a step takes bounded time.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
from collections.abc import Mapping

import numpy as np

__all__ = ["UsageError", "arg_count", "arg_number", "arg_out", "check_actions", "check_dt",
           "check_int", "check_kwargs", "check_mask", "check_number", "check_params",
           "check_seed", "resolve_seeds"]  # fmt: skip


def check_kwargs(owner: str, given: Mapping, valid) -> None:
    """``TypeError`` naming the keys of ``given`` not in ``valid`` and listing ``valid``."""
    unknown = [k for k in given if k not in valid]
    if unknown:
        raise TypeError(
            f"{owner} got unknown keyword argument(s) {', '.join(map(repr, unknown))}; "
            f"valid keyword arguments: {', '.join(valid)}"
        )


def check_params(name: str, value, cls):
    """``value`` as the parameter dataclass ``cls``: ``None`` gives its defaults, an
    instance is returned as it is, a mapping of its fields (from a YAML file or
    ``--env-kwargs``) is built into one; ``ValueError`` naming unknown fields,
    ``TypeError`` for anything else."""
    if value is None:
        return cls()
    if isinstance(value, cls):
        return value
    if isinstance(value, Mapping):
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(value) - set(names))
        if unknown:
            raise ValueError(f"{name} has unknown {cls.__name__} fields {unknown}; valid: "
                             f"{names}")  # fmt: skip
        return cls(**value)
    raise TypeError(f"{name} must be {cls.__name__} or a mapping of its fields, "
                    f"got {type(value).__name__}")  # fmt: skip


def check_number(name: str, value, low: float, high: float, *, low_open: bool = False,
                 integer: bool = False) -> float | int:  # fmt: skip
    """``value`` as a float (or int) within [low, high] (``(low, high]`` with ``low_open``).

    ``TypeError`` for a non-number (a string, a bool, None), ``ValueError`` out of range.
    The bounds keep every option in the range where a step takes bounded time.
    """
    kinds = (int, np.integer) if integer else (int, float, np.integer, np.floating)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, kinds):
        what = "an int" if integer else "a number"
        raise TypeError(f"{name} must be {what}, got {type(value).__name__} {value!r}")
    v = int(value) if integer else float(value)
    ok = math.isfinite(v) and (low < v if low_open else low <= v) and v <= high
    if not ok:
        lo = "(" if low_open else "["
        raise ValueError(f"{name} must be in {lo}{low}, {high}], got {value!r}")
    return v


def check_int(name: str, value, low: int, high: int) -> int:
    """``value`` as an int in [low, high] (see :func:`check_number`)."""
    return int(check_number(name, value, low, high, integer=True))


def check_dt(dt, high: float = 1.0) -> float:
    """The env step ``dt`` in (0, ``high``] s."""
    return float(check_number("dt", dt, 0.0, high, low_open=True))


def check_seed(seed) -> int | None:
    """``seed`` None or a non-negative int (a bool is no seed)."""
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed must be an int or None, got {type(seed).__name__} {seed!r}")
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    return int(seed)


def resolve_seeds(seed, n: int) -> list[int | None]:
    """Per-world seeds from None (fresh entropy), an int s (s, s + 1, ...), or a list of n."""
    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer, bool, np.bool_)):
        s = check_seed(seed)
        return [s + i for i in range(n)]
    if isinstance(seed, (str, bytes)) or not hasattr(seed, "__len__"):
        raise TypeError(f"seed must be an int, a list of {n} ints or None, got {seed!r}")
    seeds = list(seed)
    if len(seeds) != n:
        raise ValueError(f"expected {n} seeds, got {len(seeds)}")
    return [check_seed(s) for s in seeds]


def check_mask(mask, n: int, name: str = "reset_mask") -> np.ndarray:
    """A (n,) bool mask; integer indices or another shape are a ``ValueError``."""
    m = np.asarray(mask)
    if m.dtype != np.bool_:
        raise ValueError(
            f"{name} must be a boolean array of shape ({n},), got dtype {m.dtype} "
            "(integer indices are not a mask: use np.isin(np.arange(n), idx))"
        )
    if m.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {m.shape}")
    return m


def check_actions(actions, shape: tuple[int, ...], who: str = "action", *,
                  finite: bool = True) -> np.ndarray:  # fmt: skip
    """``actions`` as float64 of exactly ``shape``, finite (unless ``finite`` is False:
    a face that hands them on to its task, which checks the values, checks only the shape).

    No reshaping: a transposed, flattened or padded batch would send actions to the wrong
    worlds, so any other shape is a ``ValueError``, as is NaN or inf; nothing is changed.
    """
    try:
        a = np.asarray(actions, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{who} cannot be read as numbers of shape {shape}: {e}") from None
    if a.shape != tuple(shape):
        raise ValueError(f"{who} has shape {a.shape}; expected {tuple(shape)}")
    if finite and not np.isfinite(a).all():
        raise ValueError(f"{who} contains NaN or inf; nothing was stepped")
    return a


class UsageError(Exception):
    """A bad argument of a command: ``iarc-gym`` prints it as one line and exits with
    status 2, as argparse does for the arguments it checks itself."""


def arg_count(high: int, low: int = 1):
    """An argparse ``type``: an int in [``low``, ``high``] (a count: episodes, worlds,
    steps), written as an integer (``1e11`` and ``-3`` are refused)."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
        if not low <= v <= high:
            raise argparse.ArgumentTypeError(f"must be in [{low}, {high}], got {v}")
        return v

    parse.__name__ = "count"  # argparse names the type in its message
    return parse


def arg_number(low: float, high: float, *, low_open: bool = False):
    """An argparse ``type``: a finite float in [``low``, ``high``] (``(low, high]`` with
    ``low_open``); ``nan`` and ``inf`` are refused."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
        ok = math.isfinite(v) and (low < v if low_open else low <= v) and v <= high
        if not ok:
            lo = "(" if low_open else "["
            raise argparse.ArgumentTypeError(
                f"must be a finite number in {lo}{low}, {high}], got {text!r}"
            )
        return v

    parse.__name__ = "number"
    return parse


def arg_out(text: str) -> str:
    """An argparse ``type`` for an output folder: not empty (``""`` would write into the
    current directory) and not an existing file."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must name a folder, got an empty string")
    if os.path.isfile(text):
        raise argparse.ArgumentTypeError(f"{text} is a file, not a folder")
    return text
