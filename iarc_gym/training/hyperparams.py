"""Hyperparameter files as pure data: RL Zoo's YAML format read through a closed grammar
(docs/training.md, "Hyperparameter files"), so that no file runs code.

A file is read with ``yaml.safe_load`` (a tag such as ``!!python/object`` is refused);
an env id's entry is then checked key by key:

- ``n_envs`` and ``n_timesteps``: positive counts (``!!float 2e6`` is a count);
- ``policy``: one of :data:`POLICIES`;
- ``policy_kwargs``: a mapping, or RL Zoo's text ``"dict(net_arch=[64, 64],
  activation_fn=nn.Tanh)"``, which is read by :func:`parse_expression` (a walk over its
  syntax tree that admits only ``dict(...)``, ``{...}``, lists, numbers, booleans,
  ``None``, strings and the allow-listed names; nothing is evaluated). ``activation_fn``
  names a class of :data:`ACTIVATIONS`, ``optimizer_class`` one of :data:`OPTIMIZERS`,
  ``features_extractor_class`` one of :data:`EXTRACTORS`; ``net_arch`` is a list of layer
  widths or a mapping of ``pi``, ``vf`` or ``qf`` to one; every other key holds numbers,
  booleans, ``None``, lists or mappings of them;
- ``normalize``: ``true``, ``false``, or a mapping (or its text) of
  :data:`NORMALIZE_KEYS`;
- ``learning_rate``, ``clip_range``, ``clip_range_vf``: a number or a linear schedule
  ``lin_<start>`` (the value falls linearly from ``start`` to 0 over the run);
  ``ent_coef``: a number, ``auto`` or ``auto_<start>``; ``target_entropy``: a number or
  ``auto``; ``train_freq``: a count or ``[count, step | episode]``;
- the algorithm's other keywords: numbers, booleans, ``None``, lists or mappings of
  them (a string is refused: no keyword of these algorithms takes free text);
- ``env_kwargs``: a mapping of the env's keyword arguments (plain data);
  ``env_wrapper``: :class:`~iarc_gym.agents.residual.ResidualAction` only;
  ``frame_stack``, ``callback`` and ``vec_env_wrapper`` are refused (the last two name
  code to import).

Anything else is a ``ValueError`` naming the file, the entry and the key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from .grammar import (  # noqa: F401  (importable from here as before)
    MAX_TEXT,
    Name,
    _dotted,
    _node,
    _where,
    load_yaml,
    parse_expression,
)

__all__ = [
    "ACTIVATIONS",
    "OPTIMIZERS",
    "EXTRACTORS",
    "POLICIES",
    "NORMALIZE_KEYS",
    "MAX_ENVS",
    "MAX_STEPS",
    "Hyperparams",
    "load_yaml",
    "parse_expression",
    "parse_hyperparams",
    "policy_kwargs",
    "normalize_kwargs",
    "residual_of",
    "schedule",
]

MAX_ENVS = 4096
"""The most worlds of one training run (``n_envs``, ``--n-envs``)."""

MAX_STEPS = 10_000_000_000
"""The most env steps of one training run (``n_timesteps``, ``--steps``)."""


ACTIVATIONS = (
    "CELU",
    "ELU",
    "GELU",
    "Hardswish",
    "Hardtanh",
    "Identity",
    "LeakyReLU",
    "Mish",
    "PReLU",
    "ReLU",
    "ReLU6",
    "SELU",
    "SiLU",
    "Sigmoid",
    "Softplus",
    "Softsign",
    "Tanh",
    "Tanhshrink",
)
"""The ``torch.nn`` activations ``activation_fn`` may name, written ``Tanh``, ``nn.Tanh``,
``th.nn.Tanh`` or ``torch.nn.Tanh``."""

OPTIMIZERS = {
    "Adam": ("torch.optim", "Adam"),
    "AdamW": ("torch.optim", "AdamW"),
    "RMSprop": ("torch.optim", "RMSprop"),
    "SGD": ("torch.optim", "SGD"),
    "RMSpropTFLike": ("stable_baselines3.common.sb2_compat.rmsprop_tf_like", "RMSpropTFLike"),
}
"""The optimizers ``optimizer_class`` may name (``Adam``, ``optim.Adam``, ``th.optim.Adam``
or ``torch.optim.Adam``; ``RMSpropTFLike`` is Stable-Baselines3's)."""

EXTRACTORS = ("FlattenExtractor", "NatureCNN", "CombinedExtractor")
"""The Stable-Baselines3 feature extractors ``features_extractor_class`` may name."""

POLICIES = ("MlpPolicy", "CnnPolicy", "MultiInputPolicy")
"""The policy names an entry's ``policy`` may hold."""

NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon")
"""The keys of a ``normalize`` mapping (SB3's ``VecNormalize`` keywords); observations
only are normalised, so ``norm_reward`` must be false and ``clip_reward`` and ``gamma``,
which concern rewards, are read and left unused."""

SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")
"""The algorithm keywords that take a number or a linear schedule ``lin_<start>``."""

_PREFIXES = {
    "activation_fn": ("", "nn.", "th.nn.", "torch.nn."),
    "optimizer_class": ("", "optim.", "th.optim.", "torch.optim."),
    "features_extractor_class": ("",),
}
_DATA_KEYS = ("optimizer_kwargs", "features_extractor_kwargs", "net_arch")
_SET_BY_TRAIN = ("env", "seed", "device", "tensorboard_log", "verbose")
_UNSUPPORTED = ("frame_stack", "callback", "vec_env_wrapper")
_ZOO_KEYS = (
    "n_envs",
    "n_timesteps",
    "policy",
    "policy_kwargs",
    "normalize",
    "env_wrapper",
    "env_kwargs",
    *_UNSUPPORTED,
)


@dataclass
class Hyperparams:
    """An entry of a hyperparameter file, checked (module docstring): what
    :func:`~iarc_gym.training.train.train` builds the run from. ``raw`` is the entry as
    the file wrote it (for the card)."""

    policy: str
    policy_kwargs: dict[str, Any]
    algo_kwargs: dict[str, Any]
    n_envs: int
    n_timesteps: int
    normalize: dict[str, Any] | None
    env_kwargs: dict[str, Any]
    residual: dict[str, Any] | None
    raw: dict[str, Any] = field(default_factory=dict)


def _plain(v: Any) -> Any:
    """A numpy scalar (a tuner's sample) as the Python number it holds."""
    import numpy as np

    return v.item() if isinstance(v, np.generic) else v


def _plain_tree(v: Any) -> Any:
    """``v`` with every numpy scalar in it as the Python number it holds (for the card,
    which is JSON)."""
    if isinstance(v, dict):
        return {k: _plain_tree(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return type(v)(_plain_tree(x) for x in v)
    return _plain(v)


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _looks_numeric(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _data(v: Any, where: str) -> Any:
    """``v`` if it is numbers, booleans, ``None``, or lists or mappings (string keys) of
    them; a ``ValueError`` naming ``where`` otherwise."""
    if v is None or isinstance(v, bool) or _number(v):
        return v
    if isinstance(v, (list, tuple)):
        return type(v)(_data(x, f"{where}[{i}]") for i, x in enumerate(v))
    if isinstance(v, dict):
        for k in v:
            if not isinstance(k, str):
                raise ValueError(f"{where}: a mapping's keys must be strings, got {k!r}")
        return {k: _data(x, _where(where, k)) for k, x in v.items()}
    if isinstance(v, Name):
        raise ValueError(
            f"{where}: the name {v.dotted!r} is not allowed here (names only "
            f"for {', '.join(_PREFIXES)})"
        )
    if isinstance(v, str):
        hint = (
            " (YAML reads 3e-4 as text: write 3.0e-4 or !!float 3e-4)" if _looks_numeric(v) else ""
        )
        raise ValueError(
            f"{where}: text {v!r} is not allowed here; only numbers, booleans, "
            f"null, lists and mappings{hint}"
        )
    if isinstance(v, float):
        raise ValueError(f"{where}: {v!r} is not a finite number")
    raise ValueError(
        f"{where}: a {type(v).__name__} is not allowed; only numbers, booleans, "
        "null, lists and mappings"
    )


def _resolve(key: str, v: Any, where: str):
    """The class an allow-listed name of ``key`` names (module docstring)."""
    dotted = v.dotted if isinstance(v, Name) else v
    if not isinstance(dotted, str):
        raise ValueError(f"{where} must name a class, got {v!r}")
    allowed = {
        "activation_fn": ACTIVATIONS,
        "optimizer_class": tuple(OPTIMIZERS),
        "features_extractor_class": EXTRACTORS,
    }[key]
    name = next(
        (
            dotted[len(p) :]
            for p in _PREFIXES[key]
            if dotted.startswith(p) and dotted[len(p) :] in allowed
        ),
        None,
    )
    if name is None or (key == "optimizer_class" and name == "RMSpropTFLike" and dotted != name):
        raise ValueError(f"{where}: {dotted!r} is not an allowed name; valid: {', '.join(allowed)}")
    import importlib

    if key == "activation_fn":
        import torch

        return getattr(torch.nn, name)
    if key == "optimizer_class":
        module, cls = OPTIMIZERS[name]
        return getattr(importlib.import_module(module), cls)
    from stable_baselines3.common import torch_layers

    return getattr(torch_layers, name)


def _net_arch(v: Any, where: str):
    def widths(x, w):
        if not isinstance(x, (list, tuple)) or not all(
            isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= 65536 for n in x
        ):
            raise ValueError(f"{w} must be a list of layer widths (ints in [1, 65536]), got {x!r}")
        return list(x)

    if isinstance(v, dict):
        bad = sorted(set(v) - {"pi", "vf", "qf"})
        if bad:
            raise ValueError(f"{where} maps pi, vf or qf to layer widths, got {bad}")
        return {k: widths(x, f"{where}: {k}") for k, x in v.items()}
    if isinstance(v, (list, tuple)) and v and isinstance(v[0], dict):
        raise ValueError(
            f"{where}: a list holding dict(pi=..., vf=...) is the old form; "
            "write net_arch=dict(pi=[...], vf=[...])"
        )
    return widths(v, where)


def policy_kwargs(value: Any, where: str = "policy_kwargs") -> dict[str, Any]:
    """``policy_kwargs`` (a mapping, RL Zoo's text, or None) as the keywords of the
    policy (module docstring); ``ValueError`` naming the key otherwise."""
    if value is None:
        return {}
    if isinstance(value, str):
        value = parse_expression(value, where)
    if not isinstance(value, dict):
        raise ValueError(f"{where} must be a mapping or dict(...), got {type(value).__name__}")
    out: dict[str, Any] = {}
    for k, v in value.items():
        w = _where(where, str(k))
        if not isinstance(k, str) or k.startswith("_"):
            raise ValueError(f"{where}: the key {k!r} is not allowed")
        if k in _PREFIXES:
            out[k] = _resolve(k, v, w)
        elif k == "net_arch":
            out[k] = _net_arch(v, w)
        else:
            out[k] = _data(v, w)
    return out


def normalize_kwargs(value: Any, where: str = "normalize") -> dict[str, Any] | None:
    """VecNormalize's keywords from ``normalize`` (``true``, ``false``/``None``, a mapping
    of :data:`NORMALIZE_KEYS` or its text): ``norm_obs``, ``norm_reward`` (always false),
    ``clip_obs`` and ``epsilon``; None when nothing is normalised."""
    if value is None or value is False:
        return None
    if isinstance(value, str):
        value = parse_expression(value, where)
    if value is True:
        value = {}
    if not isinstance(value, dict):
        raise ValueError(f"{where} must be true, false or a mapping, got {value!r}")
    bad = [k for k in value if k not in NORMALIZE_KEYS]
    if bad:
        raise ValueError(f"{where}: unknown key {bad[0]!r}; valid: {', '.join(NORMALIZE_KEYS)}")
    for k, v in value.items():
        w = _where(where, k)
        if k in ("norm_obs", "norm_reward"):
            if not isinstance(v, bool):
                raise ValueError(f"{w} must be true or false, got {v!r}")
        elif not _number(v) or v < 0:
            raise ValueError(f"{w} must be a number >= 0, got {v!r}")
    kw = {"norm_obs": True, "norm_reward": False, "clip_obs": 10.0, **value}
    if kw["norm_reward"] or not kw["norm_obs"]:
        raise ValueError(
            f"{where}: iarc-gym train normalises observations only "
            "(norm_obs true, norm_reward false)"
        )
    out = {k: kw[k] for k in ("norm_obs", "norm_reward", "clip_obs")}
    if "epsilon" in kw:
        out["epsilon"] = kw["epsilon"]
    return out


def schedule(value: Any, where: str):
    """A number, or ``lin_<start>``: SB3's ``LinearSchedule`` from ``start`` at the first
    step to 0 at the last (RL Zoo's ``linear_schedule``); ``ValueError`` otherwise."""
    value = _plain(value)
    if _number(value):
        if value < 0:
            raise ValueError(f"{where} must be >= 0, got {value!r}")
        return value
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            start = float(value[4:])
        except ValueError:
            start = float("nan")
        if not math.isfinite(start) or start < 0:
            raise ValueError(f"{where}: {value!r} is not lin_<number >= 0>")
        from stable_baselines3.common.utils import LinearSchedule

        return LinearSchedule(start, 0.0, 1.0)
    raise ValueError(
        f"{where} must be a number or a linear schedule lin_<start> (e.g. lin_3e-4), got {value!r}"
    )


def _algo_value(key: str, v: Any, where: str) -> Any:
    v = _plain(v)
    if key in SCHEDULE_KEYS:
        return schedule(v, where)
    if key == "ent_coef" and isinstance(v, str):
        if v == "auto" or (
            v.startswith("auto_")
            and _looks_numeric(v[5:])
            and math.isfinite(float(v[5:]))
            and float(v[5:]) > 0
        ):
            return v
        raise ValueError(f"{where} must be a number, auto or auto_<start>, got {v!r}")
    if key == "target_entropy" and v == "auto":
        return v
    if key == "train_freq":
        if isinstance(v, int) and not isinstance(v, bool) and v >= 1:
            return v
        if (
            isinstance(v, (list, tuple))
            and len(v) == 2
            and isinstance(v[0], int)
            and not isinstance(v[0], bool)
            and v[0] >= 1
            and v[1] in ("step", "episode")
        ):
            return (v[0], v[1])
        raise ValueError(f"{where} must be a count or [count, step|episode], got {v!r}")
    return _data(v, where)


def _count(v: Any, where: str, high: int) -> int:
    v = _plain(v)
    if isinstance(v, bool) or not _number(v) or v != int(v) or not 1 <= v <= high:
        raise ValueError(f"{where} must be a whole number in [1, {high}], got {v!r}")
    return int(v)


RESIDUAL_WRAPPER = "iarc_gym.agents.residual.ResidualAction"


def residual_of(wrapper: Any) -> dict[str, Any] | None:
    """The ``{"base", "scale"}`` of an entry's ``env_wrapper``, which may name only
    :class:`~iarc_gym.agents.residual.ResidualAction` (RL Zoo wraps each env with it;
    ``iarc-gym train`` wraps the batched env with its vector form), or None."""
    if wrapper is None:
        return None
    items = wrapper if isinstance(wrapper, list) else [wrapper]
    if len(items) != 1:
        raise ValueError(f"env_wrapper may hold only {RESIDUAL_WRAPPER}, got {wrapper!r}")
    item = items[0]
    if isinstance(item, str):
        name, kw = item, {}
    elif isinstance(item, dict) and len(item) == 1:
        name, kw = next(iter(item.items()))
    else:
        raise ValueError(f"env_wrapper may hold only {RESIDUAL_WRAPPER}, got {wrapper!r}")
    if name != RESIDUAL_WRAPPER:
        raise ValueError(f"env_wrapper may name only {RESIDUAL_WRAPPER}, got {name!r}")
    from ..agents.residual import check_residual

    if kw is not None and not isinstance(kw, dict):
        raise ValueError(f"{RESIDUAL_WRAPPER} takes a mapping of base and scale, got {kw!r}")
    kw = dict(kw or {})
    unknown = set(kw) - {"base", "scale"}
    if unknown:
        raise ValueError(f"{RESIDUAL_WRAPPER} takes base and scale, got {sorted(unknown)}")
    base, scale = check_residual(kw.get("base", "pfpn"), kw.get("scale", 0.5))
    return {"base": base, "scale": scale}


def parse_hyperparams(hp: dict[str, Any], algo: str, where: str = "") -> Hyperparams:
    """An entry (the file's, with any overrides merged) checked and built (module
    docstring); ``ValueError`` naming ``where`` and the key of the first bad value.
    Keys the algorithm ``algo`` does not take are refused by name."""
    import inspect

    from ..agents.learned import _algo_class

    if not isinstance(hp, dict):
        raise ValueError(
            f"{where or 'the entry'} must be a mapping of hyperparameters, got {type(hp).__name__}"
        )
    for k in hp:
        if not isinstance(k, str):
            raise ValueError(f"{_where(where, repr(k))}: keys must be strings")
    for k in _UNSUPPORTED:
        if hp.get(k) is not None:
            raise ValueError(
                f"{_where(where, k)}: not supported by iarc-gym train (it names "
                "code to run or changes the observation); remove it"
            )
    policy = hp.get("policy", "MlpPolicy")
    if policy not in POLICIES:
        raise ValueError(
            f"{_where(where, 'policy')} must be one of {', '.join(POLICIES)}, got {policy!r}"
        )
    n_envs = _count(hp.get("n_envs", 8), _where(where, "n_envs"), MAX_ENVS)
    n_timesteps = _count(hp.get("n_timesteps", 100_000), _where(where, "n_timesteps"), MAX_STEPS)
    env_kwargs = hp.get("env_kwargs") or {}
    if not isinstance(env_kwargs, dict) or not all(isinstance(k, str) for k in env_kwargs):
        raise ValueError(
            f"{_where(where, 'env_kwargs')} must be a mapping of keyword "
            f"arguments, got {env_kwargs!r}"
        )
    try:
        residual = residual_of(hp.get("env_wrapper"))
    except (TypeError, ValueError) as e:
        raise ValueError(f"{_where(where, 'env_wrapper')}: {e}") from None
    pk = policy_kwargs(hp.get("policy_kwargs"), _where(where, "policy_kwargs"))
    norm = normalize_kwargs(hp.get("normalize"), _where(where, "normalize"))
    params = inspect.signature(_algo_class(algo).__init__).parameters
    algo_kwargs = {}
    for k, v in hp.items():
        if k in _ZOO_KEYS:
            continue
        w = _where(where, k)
        if k in _SET_BY_TRAIN:
            raise ValueError(f"{w}: set by iarc-gym train, not by the file")
        if k not in params:
            raise ValueError(f"{w}: {algo} takes no keyword {k!r}")
        algo_kwargs[k] = _algo_value(k, v, w)
    return Hyperparams(
        policy=policy,
        policy_kwargs=pk,
        algo_kwargs=algo_kwargs,
        n_envs=n_envs,
        n_timesteps=n_timesteps,
        normalize=norm,
        env_kwargs=dict(env_kwargs),
        residual=residual,
        raw=_plain_tree(hp),
    )
