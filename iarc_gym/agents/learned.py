"""Learned policies: Stable-Baselines3 models as ``policy(obs) -> action``, loaded safely.

A saved Stable-Baselines3 model (``.zip``) holds pickled Python objects, and loading one
runs whatever they were made to run. So:

- the **shipped** policies (``policies/<name>/`` at the top of the repository, packaged
  into the wheel as ``iarc_gym/policies/``: ``model.zip`` and its card, ``card.json``)
  load by name after their file's SHA-256 matches the card's;
- **any other file** loads only with ``trust=True`` (``--trust-model`` on the command
  line), and the error without it names the risk;
- the algorithm comes from the card (``card.json`` beside the file, or ``<stem>.json``),
  or from ``algo=``: never by trying one algorithm after another.

A card whose algorithm is ``rllib_ppo`` names an RLlib policy instead: the folder holds
``module/``, an RLlib ``RLModule`` checkpoint (it holds pickled objects too), and the
card's ``sha256`` is :func:`tree_sha256` of that folder; it acts with the mode of its
action distribution, clipped to its action space (``pip install 'iarc-gym[rllib]'``).

The card also names the env id and keyword arguments the policy was trained with; a
policy refuses an env whose observation has another size. A card with a ``residual``
entry (``{"base": NAME, "scale": S}``, :mod:`iarc_gym.agents.residual`) makes the policy
act as ``clip(base(obs) + S * model(obs))``, as it was trained; an ``obs_normalization``
entry (``mean``, ``var``, ``clip``, ``epsilon``, the frozen statistics of SB3's
``VecNormalize``) makes it feed the model ``clip((obs - mean) / sqrt(var + epsilon))``;
a ``shield`` entry (``"safety"``, :mod:`iarc_gym.agents.shield`) passes each action
through the safety filter of ``pfpn_safe`` before it is returned.
"""

from __future__ import annotations

import hashlib
import json
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "ALGOS",
    "LearnedPolicy",
    "load_model",
    "shipped_names",
    "shipped_dir",
    "shipped_card",
    "file_sha256",
    "tree_sha256",
    "RLLIB_ALGOS",
]

ALGOS = {
    "ppo": ("stable_baselines3", "PPO"),
    "sac": ("stable_baselines3", "SAC"),
    "td3": ("stable_baselines3", "TD3"),
    "a2c": ("stable_baselines3", "A2C"),
    "maskable_ppo": ("sb3_contrib", "MaskablePPO"),
}
"""Algorithm names of the cards, and the class each one loads with."""

RLLIB_ALGOS = ("rllib_ppo",)
"""Algorithm names of the cards of RLlib policies (an ``RLModule`` in ``module/``)."""

TRUST_HINT = (
    "a Stable-Baselines3 .zip holds pickled Python objects and loading one can run "
    "arbitrary code; pass trust=True (--trust-model) only for a file you made or trust"
)


def shipped_dir() -> Path:
    """The folder of the shipped policies: ``policies/`` at the top of the repository in a
    source checkout (an editable install), ``policies/`` in an installed wheel,
    which carries that folder there (``pyproject.toml``)."""
    installed = Path(str(resources.files("iarc_gym"))) / "policies"
    if installed.is_dir():
        return installed
    return Path(__file__).resolve().parents[2] / "policies"


def shipped_names() -> list[str]:
    """The names of the shipped policies (folders with a ``card.json``)."""
    d = shipped_dir()
    if not d.is_dir():
        return []
    return sorted(p.name for p in d.iterdir() if (p / "card.json").is_file())


def shipped_card(name: str) -> dict[str, Any]:
    """The card (``card.json``) of the shipped policy ``name``."""
    return json.loads((shipped_dir() / name / "card.json").read_text())


def file_sha256(path: Path) -> str:
    """The SHA-256 of a file, hex."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def tree_sha256(folder: Path) -> str:
    """The SHA-256 of a folder: of each file's path (relative, '/'-separated) and SHA-256,
    in sorted order, one ``path sha256`` line each; hex."""
    folder = Path(folder)
    lines = [f"{p.relative_to(folder).as_posix()} {file_sha256(p)}\n"
             for p in sorted(folder.rglob("*")) if p.is_file()]  # fmt: skip
    return hashlib.sha256("".join(lines).encode()).hexdigest()


class RLlibModel:
    """An RLlib ``RLModule`` checkpoint with the part of Stable-Baselines3's model
    interface a :class:`LearnedPolicy` uses: ``observation_space``, ``action_space`` and
    ``predict(obs, deterministic)`` (the distribution's mode, or a sample, clipped to the
    action space)."""

    def __init__(self, folder: Path) -> None:
        try:
            from ray.rllib.core.rl_module.rl_module import RLModule
        except ImportError:
            raise ImportError(
                "an RLlib policy needs ray[rllib]: pip install 'iarc-gym[rllib]'"
            ) from None
        self.module = RLModule.from_checkpoint(str(folder))
        self.observation_space = self.module.observation_space
        self.action_space = self.module.action_space
        self._dist = self.module.get_inference_action_dist_cls()

    def predict(self, obs, deterministic: bool = True):
        import torch

        with torch.no_grad():
            out = self.module.forward_inference({"obs": torch.as_tensor(obs, dtype=torch.float32)})
            dist = self._dist.from_logits(out["action_dist_inputs"])
            act = (dist.to_deterministic() if deterministic else dist).sample().numpy()
        low, high = self.action_space.low, self.action_space.high
        return np.clip(act, low, high).astype(self.action_space.dtype), None


def _algo_class(name: str):
    if name not in ALGOS:
        raise ValueError(f"unknown algorithm {name!r}; valid algorithms: {', '.join(ALGOS)}")
    module, cls = ALGOS[name]
    try:
        mod = __import__(module, fromlist=[cls])
    except ImportError as e:
        raise ImportError(f"{name} needs {module}: pip install 'iarc-gym[train]' ({e})") from None
    return getattr(mod, cls)


def _card_of(path: Path) -> dict[str, Any] | None:
    for c in (path.with_suffix(".json"), path.parent / "card.json"):
        if c.is_file():
            return json.loads(c.read_text())
    return None


def load_model(spec: str | Path, *, trust: bool = False, algo: str | None = None):
    """``(model, card)`` for a shipped policy's name or a model file (module docstring).

    Raises ``ValueError`` for a shipped file whose hash does not match its card, for
    another file without ``trust=True``, and for a file whose algorithm no card or
    ``algo`` names.
    """
    spec = str(spec)
    if spec in shipped_names():
        folder = shipped_dir() / spec
        card = json.loads((folder / "card.json").read_text())
        rllib = card.get("algorithm") in RLLIB_ALGOS
        path = folder / ("module" if rllib else "model.zip")
        digest = tree_sha256(path) if rllib else file_sha256(path)
        if digest != card.get("sha256"):
            raise ValueError(
                f"the shipped policy {spec!r} does not match its card's SHA-256 "
                f"({digest[:12]}... != {str(card.get('sha256'))[:12]}...); refusing to load it"
            )
        if rllib:
            return RLlibModel(path), card
        return _algo_class(card["algorithm"]).load(str(path), device="cpu"), card
    path = Path(spec)
    if not path.is_file():
        have = ", ".join(shipped_names()) or "none"
        raise ValueError(f"unknown policy {spec!r}: not a shipped policy ({have}) nor a model file")
    if not trust:
        raise ValueError(f"refusing to load {spec}: {TRUST_HINT}")
    card = _card_of(path) or {}
    name = algo or card.get("algorithm")
    if name is None:
        raise ValueError(
            f"no card beside {spec} names its algorithm; pass algo= (one of {', '.join(ALGOS)})"
        )
    return _algo_class(name).load(str(path), device="cpu"), dict(card, algorithm=name)


class LearnedPolicy:
    """A Stable-Baselines3 model as a batched policy (module docstring).

    Args:
        env: the env it flies (single, vector or SB3 adapter); its observation must have
            the model's size.
        spec: a shipped policy's name or a model file.
        trust: load a file that is not shipped (see :func:`load_model`).
        algo: the algorithm of a file without a card.
        deterministic: the mode of the action distribution (else a sample).
    """

    def __init__(self, env, spec: str | Path, *, trust: bool = False, algo: str | None = None,
                 deterministic: bool = True) -> None:  # fmt: skip
        self.model, self.card = load_model(spec, trust=trust, algo=algo)
        self.deterministic = deterministic
        self.width = int(np.prod(self.model.observation_space.shape))
        space = getattr(env, "single_observation_space", None) or env.observation_space
        if callable(space):  # a PettingZoo env: each agent's space
            space = space(env.possible_agents[0])
        got = int(np.prod(space.shape))
        if got < self.width:
            raise ValueError(
                f"{spec} reads {self.width} observation values but the env gives {got}; it was "
                f"trained on {self.card.get('env_id', '?')} with {self.card.get('env_kwargs', {})}"
            )
        self._masks = getattr(getattr(env, "unwrapped", env), "action_masks", None)
        self._maskable = self.card.get("algorithm") == "maskable_ppo"
        self._norm = None
        norm = self.card.get("obs_normalization")
        if norm:
            mean, var = np.asarray(norm["mean"], np.float64), np.asarray(norm["var"], np.float64)
            if mean.shape != (self.width,) or var.shape != (self.width,):
                raise ValueError(f"{spec}: its card's obs_normalization is not {self.width} wide")
            self._norm = (mean, np.sqrt(var + float(norm["epsilon"])), float(norm["clip"]))
        self.base = None
        res = self.card.get("residual")
        if res:
            from . import make
            from .residual import check_residual

            base, self.scale = check_residual(res.get("base"), res.get("scale"))
            self.base = make(base, env)
            space = self.model.action_space
            self._low, self._high = space.low, space.high
        self.shield = None
        from .shield import SafetyShield, check_shield

        if check_shield(self.card.get("shield")) is not None:
            self.shield = SafetyShield(env)

    def _norm_obs(self, obs: np.ndarray) -> np.ndarray:
        """The model's input: the first ``width`` values of each (n, size) observation,
        normalised with the card's statistics when it has them."""
        o = np.asarray(obs, np.float32)[:, : self.width]
        if self._norm is not None:
            mean, std, clip = self._norm
            o = np.clip((o - mean) / std, -clip, clip).astype(np.float32)
        return o

    def __call__(self, obs):
        obs = np.asarray(obs, np.float32)
        single = obs.ndim == 1
        o = self._norm_obs(obs.reshape(-1, obs.shape[-1]))
        kw = {}
        if self._maskable and self._masks is not None:
            kw["action_masks"] = np.asarray(self._masks()).reshape(len(o), -1)
        act, _ = self.model.predict(o, deterministic=self.deterministic, **kw)
        if self.base is not None:
            from .residual import combine

            act = combine(self.base(obs.reshape(len(o), -1)), act, self.scale, self._low,
                          self._high)  # fmt: skip
        if self.shield is not None:
            act = self.shield(obs.reshape(len(o), -1), act)
        return act[0] if single else act
