"""Named observation layouts: the one description of a flat observation vector.

An :class:`ObsLayout` is an ordered list of :class:`ObsField` s, each with a shape,
finite bounds, a scale and a meaning; a flat observation is their concatenation. It sits
below every layer that reads or writes observations (the envs that build them, the
perception view that fills target fields from tracks, the policies that read them), so
that none of them holds an offset of its own:

- ``layout.slice(obs, name)``: field ``name`` of observations of any leading shape;
- ``layout.value(obs, name)``: the same field in physical units (times its scale);
- ``layout.put(out, name, value)``: its inverse, a field in physical units written
  (over its scale) into observations;
- ``layout.unpack(obs)``: every field by name (the ``obs_format="dict"`` form);
- ``layout.offset(name)`` / ``layout.offsets(names)``: where fields start, for the
  compiled kernels that fill observations (which take their scales from
  ``layout.field(name).scale``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

__all__ = ["ObsField", "ObsLayout"]


@dataclass(frozen=True)
class ObsField:
    """One named field of an observation.

    Attributes:
        name: the field's name.
        shape: its shape in one observation.
        low, high: finite bounds of every value.
        doc: what the values mean (normalised).
        scale: physical units per observation unit (a number, or one number per entry of
            the last axis), so that ``value * scale`` is in SI units; 1 for unitless fields.
    """

    name: str
    shape: tuple[int, ...]
    low: float
    high: float
    doc: str
    scale: float | tuple[float, ...] = 1.0

    @property
    def size(self) -> int:
        return int(np.prod(self.shape)) if self.shape else 1


class ObsLayout:
    """An ordered set of :class:`ObsField` (module docstring)."""

    def __init__(self, fields: list[ObsField]) -> None:
        self.fields = list(fields)
        self._slices: dict[str, tuple[slice, tuple[int, ...]]] = {}
        self._by_name: dict[str, ObsField] = {}
        self._scale_cache: dict = {}
        start = 0
        for f in self.fields:
            if f.name in self._slices:
                raise ValueError(f"duplicate observation field {f.name!r}")
            if not (np.isfinite(f.low) and np.isfinite(f.high) and f.low < f.high):
                raise ValueError(f"field {f.name!r} needs finite bounds low < high")
            self._slices[f.name] = (slice(start, start + f.size), f.shape)
            self._by_name[f.name] = f
            start += f.size
        self.size = start

    def __contains__(self, name: str) -> bool:
        return name in self._slices

    @property
    def names(self) -> list[str]:
        return [f.name for f in self.fields]

    def field(self, name: str) -> ObsField:
        """The field ``name`` (``KeyError`` listing the fields when there is none)."""
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(
                f"no observation field {name!r}; fields: {', '.join(self.names)}"
            ) from None

    def offset(self, name: str) -> int:
        """Index of the first value of field ``name`` in a flat observation."""
        self.field(name)
        return self._slices[name][0].start

    def offsets(self, names) -> np.ndarray:
        """(len(names),) int64: :meth:`offset` of each name (for compiled kernels)."""
        return np.array([self.offset(n) for n in names], np.int64)

    def slice(self, obs: np.ndarray, name: str) -> np.ndarray:
        """Field ``name`` of flat observations ``obs`` (..., size), shaped (..., *shape)."""
        self.field(name)
        sl, shape = self._slices[name]
        obs = np.asarray(obs)
        if obs.shape[-1:] != (self.size,):
            raise ValueError(f"observation has shape {obs.shape}; expected (..., {self.size})")
        return obs[..., sl].reshape(obs.shape[:-1] + shape)

    def value(self, obs: np.ndarray, name: str) -> np.ndarray:
        """Field ``name`` of ``obs`` in physical units (float64, times its scale).

        >>> layout = ObsLayout([ObsField("pos", (2,), -1.0, 1.0, "x, y over 10 m", 10.0),
        ...                     ObsField("alt", (1,), 0.0, 1.0, "altitude over 3 m", 3.0)])
        >>> obs = np.array([0.5, -0.25, 0.5], np.float32)
        >>> layout.value(obs, "pos")
        array([ 5. , -2.5])
        >>> layout.value(obs, "alt")
        array([1.5])
        """
        return self.slice(obs, name).astype(np.float64) * np.asarray(self.field(name).scale)

    def put(self, out: np.ndarray, name: str, value, *, clip: bool = False) -> np.ndarray:
        """Write field ``name`` of flat observations ``out`` (..., size) in place from
        ``value`` in physical units, divided by the field's scale: the inverse of
        :meth:`value`. Returns ``out``.

        ``value`` has the field's shape, with the leading shape of ``out`` or none (one
        value for every row); a number fills the whole field. The division is done in
        ``value``'s floating precision (float64 for integers and booleans), and with
        ``clip=True`` the result is clipped to the field's bounds before it is stored.
        ``KeyError`` listing the fields for an unknown ``name``, ``ValueError`` naming the
        field for a shape that does not fit (nothing is written then).

        >>> layout = ObsLayout([ObsField("pos", (2,), -1.0, 1.0, "x, y over 10 m", 10.0),
        ...                     ObsField("alt", (1,), 0.0, 1.0, "altitude over 3 m", 3.0)])
        >>> obs = np.zeros((2, layout.size), np.float32)
        >>> _ = layout.put(obs, "pos", [[5.0, -2.5], [1.0, 2.0]])
        >>> _ = layout.put(obs, "alt", [4.5], clip=True)
        >>> obs
        array([[ 0.5 , -0.25,  1.  ],
               [ 0.1 ,  0.2 ,  1.  ]], dtype=float32)
        >>> layout.value(obs, "pos")[0]
        array([ 5. , -2.5])
        """
        try:
            sl, shape = self._slices[name]
        except KeyError:
            self.field(name)  # the KeyError that lists the fields
            raise
        f = self._by_name[name]
        if not isinstance(out, np.ndarray) or out.shape[-1:] != (self.size,):
            got = getattr(out, "shape", type(out).__name__)
            raise ValueError(f"observation has shape {got}; expected (..., {self.size})")
        v = np.asarray(value)
        if v.dtype.kind != "f":
            v = v.astype(np.float64)
        if v.ndim and v.shape != shape and v.shape != out.shape[:-1] + shape:
            raise ValueError(
                f"field {name!r} takes values of shape {shape} or "
                f"{out.shape[:-1] + shape}, got {v.shape}"
            )
        v = v / self._scales(name, v.dtype)
        if clip:  # np.clip's values, without its dispatch (put runs on every step)
            w = v if v.ndim else None
            v = np.minimum(np.maximum(v, f.low, out=w), f.high, out=w)
        # (..., *shape) -> (..., size); numpy broadcasts a value without the leading shape
        size = sl.stop - sl.start
        out[..., sl] = v.reshape(v.shape[: v.ndim - len(shape)] + (size,)) if v.ndim else v
        return out

    def _scales(self, name: str, dtype) -> np.ndarray:
        """Field ``name``'s scale as an array of ``dtype`` (cached: :meth:`put` runs on
        every step of the faces that fill through it)."""
        key = (name, np.dtype(dtype))
        s = self._scale_cache.get(key)
        if s is None:
            s = self._scale_cache[key] = np.asarray(self._by_name[name].scale, dtype)
        return s

    def unpack(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        """All fields of ``obs`` by name."""
        return {name: self.slice(obs, name) for name in self.names}

    def low(self) -> np.ndarray:
        return np.concatenate([np.full(f.size, f.low, np.float32) for f in self.fields])

    def high(self) -> np.ndarray:
        return np.concatenate([np.full(f.size, f.high, np.float32) for f in self.fields])

    def box(self) -> spaces.Box:
        """The flat observation space."""
        return spaces.Box(self.low(), self.high(), (self.size,), np.float32)

    def dict_space(self) -> spaces.Dict:
        """The ``obs_format="dict"`` observation space."""
        return spaces.Dict(
            {f.name: spaces.Box(f.low, f.high, f.shape, np.float32) for f in self.fields}
        )

    def extend(self, fields: list[ObsField]) -> ObsLayout:
        """A new layout: this one's fields followed by ``fields``."""
        return ObsLayout(self.fields + list(fields))

    def table(self) -> str:
        """A markdown table of the layout, one row per field in order (the env pages of
        the documentation show it): its name, shape, bounds, the scale that turns it into
        SI units (:meth:`value`) and its meaning.

        >>> print(ObsLayout([ObsField("pos", (2,), -1.0, 1.0, "x, y over 10 m", 10.0)]).table())
        | field | shape | bounds | scale | meaning |
        | --- | --- | --- | --- | --- |
        | `pos` | (2,) | [-1.0, 1.0] | 10 | x, y over 10 m |
        """
        rows = ["| field | shape | bounds | scale | meaning |", "| --- | --- | --- | --- | --- |"]
        for f in self.fields:
            scale = ", ".join(f"{v:.4g}" for v in np.ravel(f.scale))
            doc = f.doc.replace("|", "\\|")
            rows.append(f"| `{f.name}` | {f.shape} | [{f.low}, {f.high}] | {scale} | {doc} |")
        return "\n".join(rows)
