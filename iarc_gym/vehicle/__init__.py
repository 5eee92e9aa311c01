"""UAV plants and controllers behind one interface (:class:`UAVModel`).

:func:`make_uav_model` resolves the ``uav_model=`` argument of the envs: a registered
name or a :class:`UAVModel` instance.
"""

from __future__ import annotations

from collections.abc import Callable

from .base import UAVModel
from .kinematic import KinematicParams, KinematicUAV
from .x8 import X8Gains, X8Model, X8Params, X8Plant, X8State

__all__ = [
    "UAVModel",
    "KinematicUAV",
    "KinematicParams",
    "X8Model",
    "X8Params",
    "X8Plant",
    "X8Gains",
    "X8State",
    "make_uav_model",
    "register_uav_model",
    "uav_model_names",
]

_REGISTRY: dict[str, Callable[[], UAVModel]] = {"kinematic": KinematicUAV, "x8": X8Model}


def register_uav_model(name: str, factory: Callable[[], UAVModel]) -> None:
    """Make ``uav_model=name`` build ``factory()``."""
    _REGISTRY[name] = factory


def uav_model_names() -> list[str]:
    """Names accepted by :func:`make_uav_model`."""
    return list(_REGISTRY)


def make_uav_model(model: str | UAVModel | None = None) -> UAVModel:
    """A UAV model from a registered name, an instance (returned as is), or ``None``
    (the default, ``"kinematic"``). Unknown names raise ``ValueError`` listing the valid
    ones."""
    if model is None:
        model = "kinematic"
    if isinstance(model, UAVModel):
        return model
    if isinstance(model, str):
        if model not in _REGISTRY:
            raise ValueError(
                f"unknown uav_model {model!r}; valid choices: "
                f"{', '.join(_REGISTRY)} (or a UAVModel instance)"
            )
        return _REGISTRY[model]()
    raise TypeError(f"uav_model must be a name or a UAVModel, got {type(model).__name__}")
