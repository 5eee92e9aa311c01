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
from pathlib import Path

import numpy as np

__all__ = [
    "SEED_MAX",
    "UsageError",
    "arg_count",
    "arg_file",
    "arg_number",
    "arg_out",
    "check_actions",
    "check_discrete_actions",
    "check_dt",
    "check_int",
    "check_kwargs",
    "check_mask",
    "check_number",
    "check_params",
    "check_seed",
    "check_space_actions",
    "resolve_seeds",
]

SEED_MAX = 2**32 - 1
"""The largest seed a command takes: seeds fit in 32 bits, the range of every generator's
seeding (``np.random.seed`` takes no more), so a seed of the suite seeds any library."""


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
            raise ValueError(f"{name} has unknown {cls.__name__} fields {unknown}; valid: {names}")
        return cls(**value)
    raise TypeError(
        f"{name} must be {cls.__name__} or a mapping of its fields, got {type(value).__name__}"
    )


def check_number(
    name: str, value, low: float, high: float, *, low_open: bool = False, integer: bool = False
) -> float | int:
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


_DTYPE_KINDS = {
    "b": "bool",
    "c": "complex",
    "U": "str",
    "S": "bytes",
    "O": "object",
    "M": "datetime",
    "m": "timedelta",
    "V": "void",
}
"""The names of the dtype kinds that are no actions (numpy's ``dtype.kind`` codes)."""

_NOT_NUMBERS = (bool, np.bool_, complex, np.complexfloating, str, bytes)


def _numbers(actions, shape: tuple[int, ...], who: str) -> np.ndarray:
    """``actions`` as an array of a real numeric dtype (float, signed or unsigned int),
    as given: ``TypeError`` for None, for a bool, complex, str or object dtype (the
    dtype named), and for a list or tuple holding None, bools, complex numbers or
    strings (which numpy would turn into numbers or into objects); ``ValueError`` for a
    ragged list."""
    if actions is None:
        raise TypeError(f"{who} is None; expected numbers of shape {tuple(shape)}")
    if isinstance(actions, (list, tuple)):
        try:
            items = np.asarray(actions, dtype=object).ravel()
        except (TypeError, ValueError):
            items = np.empty(0, object)
        if any(x is None for x in items):
            raise TypeError(f"{who} contains None; expected numbers of shape {tuple(shape)}")
        odd = sorted({type(x).__name__ for x in items if isinstance(x, _NOT_NUMBERS)})
        if odd:
            raise TypeError(
                f"{who} contains {', '.join(odd)} values; actions are real numbers (float or int)"
            )
    try:
        a = np.asarray(actions)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{who} cannot be read as numbers of shape {shape}: {e}") from None
    if a.dtype.kind not in "fiu":
        kind = _DTYPE_KINDS.get(a.dtype.kind, a.dtype.kind)
        what = str(a.dtype) if str(a.dtype) == kind else f"{a.dtype} ({kind})"
        raise TypeError(f"{who} has dtype {what}; actions are real numbers: a float or int dtype")
    return a


def check_actions(
    actions, shape: tuple[int, ...], who: str = "action", *, finite: bool = True
) -> np.ndarray:
    """``actions`` as float64 of exactly ``shape``, finite (unless ``finite`` is False:
    a face that hands them on to its task, which checks the values, checks only the
    dtype and the shape).

    Only real numbers are actions: a float or int dtype (a list of Python numbers too);
    None, bool, complex, str and object arrays are a ``TypeError`` that names what was
    given. No reshaping: a transposed, flattened or padded batch would send actions to
    the wrong worlds, so any other shape is a ``ValueError``, as is NaN or inf; nothing
    is changed.
    """
    a = _numbers(actions, shape, who)
    if a.shape != tuple(shape):
        raise ValueError(f"{who} has shape {a.shape}; expected {tuple(shape)}")
    a = np.asarray(a, dtype=np.float64)
    if finite and not all_finite(a):
        raise ValueError(f"{who} contains NaN or inf; nothing was stepped")
    return a


_FEW = 16
"""Up to this many values, :func:`all_finite` reads them as Python floats (a single
env's action: a quarter of numpy's ``isfinite(...).all()`` time)."""


def all_finite(a: np.ndarray) -> bool:
    """Whether every value of the float array ``a`` is finite (no NaN, no inf)."""
    if a.size <= _FEW:
        return all(map(math.isfinite, a.ravel().tolist()))
    return bool(np.isfinite(a).all())


def _shown(values: np.ndarray, most: int = 5) -> str:
    """Up to ``most`` of ``values`` as they were given (``1e+30``, not a wrapped int)."""
    v = values.ravel().tolist()
    return ", ".join(map(repr, v[:most])) + (f" and {len(v) - most} more" if len(v) > most else "")


def check_discrete_actions(
    actions, shape: tuple[int, ...], n: int, who: str = "action", *, start: int = 0
) -> np.ndarray:
    """``actions`` as int64 of exactly ``shape``, each an integer in [``start``,
    ``start + n``) (a ``Discrete(n, start)`` space's values).

    An int dtype, or a float dtype holding integral values (``3.0``); None, bool,
    complex, str and object are a ``TypeError`` (:func:`check_actions`), another shape,
    a non-integral or non-finite float and a value out of range a ``ValueError`` that
    shows the values as given. Nothing is changed.
    """
    a = _numbers(actions, shape, who)
    if a.shape != tuple(shape):
        raise ValueError(f"{who} has shape {a.shape}; expected {tuple(shape)}")
    hi = start + n - 1
    if a.dtype.kind == "f":
        odd = ~np.isfinite(a) | (a != np.round(a))
        if odd.any():
            raise ValueError(f"{who} must be integers in [{start}, {hi}], got {_shown(a[odd])}")
    out = (a < start) | (a > hi)
    if out.any():
        raise ValueError(f"{who} must be in [{start}, {hi}], got {_shown(a[out])}")
    return a.astype(np.int64)


def check_space_actions(
    actions, space, lead: tuple[int, ...] = (), who: str = "action", *, finite: bool = False
) -> np.ndarray:
    """``actions`` of ``space`` (one agent's), batched along ``lead``, checked:
    :func:`check_discrete_actions` for a ``Discrete`` space (int64), else
    :func:`check_actions` of shape ``(*lead, *space.shape)`` (float64; ``finite`` as
    there)."""
    from gymnasium import spaces

    shape = (*lead, *space.shape)
    if isinstance(space, spaces.Discrete):
        return check_discrete_actions(actions, shape, int(space.n), who, start=int(space.start))
    return check_actions(actions, shape, who, finite=finite)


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
    current directory), not an existing file, and no folder above it a file (``FILE/x``)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must name a folder, got an empty string")
    if os.path.isfile(text):
        raise argparse.ArgumentTypeError(f"{text} is a file, not a folder")
    for parent in Path(text).parents:
        if parent.exists() and not parent.is_dir():
            raise argparse.ArgumentTypeError(f"{parent} is a file, so {text} cannot be a folder")
    return text


def arg_file(text: str) -> str:
    """An argparse ``type`` for an output file: not empty and not an existing folder."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must name a file, got an empty string")
    if os.path.isdir(text) or text.endswith(("/", os.sep)):
        raise argparse.ArgumentTypeError(f"{text} is a folder, not a file")
    return text
