"""Input checks shared by the guidance functions."""

from __future__ import annotations

import numpy as np

__all__ = ["as_finite", "unit"]


def as_finite(name: str, value, min_ndim: int = 0) -> np.ndarray:
    """``value`` as a float64 array; ``ValueError`` naming ``name`` when it holds NaN or
    inf or cannot be read as numbers, or has fewer than ``min_ndim`` axes."""
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name} cannot be read as an array of numbers: {e}") from None
    if a.ndim < min_ndim:
        raise ValueError(f"{name} must have at least {min_ndim} axes, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} contains NaN or inf")
    return a


def unit(v: np.ndarray, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """(v / |v|, |v|) over the last axis; the unit vector is 0 where |v| <= eps."""
    n = np.linalg.norm(v, axis=-1)
    safe = np.where(n > eps, n, 1.0)
    u = np.where((n > eps)[..., None], v / safe[..., None], 0.0)
    return u, n
