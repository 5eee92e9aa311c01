"""Learned policies: Stable-Baselines3 models as ``policy(obs) -> action``, loaded safely.

A saved Stable-Baselines3 model (``.zip``) holds pickled Python objects, and loading one
runs whatever they were made to run. So:

- the **shipped** policies (``policies/<name>/`` at the top of the repository, packaged
  into the wheel as ``iarc_gym/policies/``: ``model.zip`` and its card, ``card.json``)
  load by name after their card's SHA-256 matches the folder's manifest
  (``policies/MANIFEST.json``: each name's SHA-256 of its ``card.json``), and then their
  file's SHA-256 matches the card's; so neither an edited card (its ``sha256``,
  ``residual``, ``shield`` or ``obs_normalization``) nor a swapped model loads;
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

A card is checked before anything of it is used (:func:`check_card`): a card that is not
JSON, lacks a field, names an unknown algorithm, or holds a bad ``obs_normalization``,
``residual`` or ``shield`` is a ``ValueError`` naming the card's path and the field; so
is a residual whose chain of bases loops (a policy that is its own base, or A on B on A).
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
    "MANIFEST",
    "check_card",
    "read_card",
    "update_manifest",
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


MANIFEST = "MANIFEST.json"
"""The manifest of a policies folder: each policy's name and the SHA-256 of its card."""


def update_manifest(folder: str | Path, name: str) -> Path:
    """Record the SHA-256 of ``folder/name/card.json`` as ``name``'s in
    ``folder/MANIFEST.json`` (created if missing); returns the manifest's path. Run it
    whenever a shipped card is written (``scripts/ship_policy.py`` does)."""
    folder = Path(folder)
    path = folder / MANIFEST
    table = _manifest(folder) if path.is_file() else {}
    table[name] = file_sha256(folder / name / "card.json")
    path.write_text(json.dumps(dict(sorted(table.items())), indent=2) + "\n")
    return path


def _manifest(folder: Path) -> dict[str, str]:
    """The manifest of ``folder`` (name to SHA-256); ``ValueError`` naming it if it is
    missing or not a JSON mapping of names to hex digests."""
    path = folder / MANIFEST
    try:
        table = json.loads(path.read_text())
    except OSError:
        raise ValueError(
            f"the shipped policies have no manifest {path}; refusing to load them"
        ) from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(
            f"the manifest {path} is not JSON ({e}); refusing to load a shipped policy"
        ) from None
    if not isinstance(table, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in table.items()
    ):
        raise ValueError(f"the manifest {path} must map policy names to SHA-256 digests")
    return table


def _shipped_card_path(name: str) -> Path:
    """The path of the shipped policy ``name``'s card, once its SHA-256 matches the
    manifest's entry for ``name`` (``ValueError`` otherwise: a card changed after it was
    shipped, or one the manifest does not know)."""
    folder = shipped_dir()
    path = folder / name / "card.json"
    want = _manifest(folder).get(name)
    if want is None:
        raise ValueError(
            f"the shipped policy {name!r} is not in {folder / MANIFEST}; refusing to load it"
        )
    digest = file_sha256(path)
    if digest != want:
        raise ValueError(
            f"the card {path} does not match its SHA-256 in {folder / MANIFEST} "
            f"({digest[:12]}... != {want[:12]}...); refusing to load it"
        )
    return path


def shipped_card(name: str) -> dict[str, Any]:
    """The card (``card.json``) of the shipped policy ``name``, after its SHA-256 matched
    the manifest's and its fields were checked (:func:`check_card`)."""
    return read_card(_shipped_card_path(name), shipped=True)


def read_card(path: str | Path, *, shipped: bool = False) -> dict[str, Any]:
    """The card at ``path``, read as JSON and checked (:func:`check_card`); a card that
    cannot be read or is not JSON is a ``ValueError`` naming ``path``."""
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"cannot read the card {path}: {e}") from None
    try:
        card = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(
            f"the card {path} is not JSON: {e.msg} at line {e.lineno}, column {e.colno}"
        ) from None
    return check_card(card, path, shipped=shipped)


def _finite_list(v: Any) -> bool:
    return (
        isinstance(v, list)
        and len(v) > 0
        and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and np.isfinite(x) for x in v
        )
    )


def _finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and bool(np.isfinite(v))


NORM_FIELDS = ("mean", "var", "clip", "epsilon")


def check_card(card: Any, path: str | Path, *, shipped: bool = False) -> dict[str, Any]:
    """``card`` if its fields are what a policy reads: ``algorithm`` one of :data:`ALGOS`
    or :data:`RLLIB_ALGOS` (required for a shipped card, which also needs ``sha256``, 64
    hex digits); ``env_id`` text; ``env_kwargs`` a mapping; ``residual`` None or
    ``{"base": NAME, "scale": S}``; ``shield`` None or a shield's name;
    ``obs_normalization`` None or ``mean`` and ``var`` (equally long lists of finite
    numbers, ``var`` >= 0), ``clip`` (> 0) and ``epsilon`` (>= 0). Otherwise a
    ``ValueError`` naming ``path`` and the field."""

    def bad(field: str, msg: str):
        return ValueError(f"the card {path}: field {field!r}: {msg}")

    if not isinstance(card, dict):
        raise ValueError(f"the card {path} must be a JSON object, got {type(card).__name__}")
    required = ("algorithm", "sha256") if shipped else ()
    for f in required:
        if f not in card:
            raise bad(f, "missing")
    algo = card.get("algorithm")
    if algo is not None and (
        not isinstance(algo, str) or (algo not in ALGOS and algo not in RLLIB_ALGOS)
    ):
        raise bad(
            "algorithm", f"unknown algorithm {algo!r}; valid: {', '.join((*ALGOS, *RLLIB_ALGOS))}"
        )
    digest = card.get("sha256")
    if shipped and not (
        isinstance(digest, str)
        and len(digest) == 64
        and all(c in "0123456789abcdef" for c in digest)
    ):
        raise bad("sha256", f"must be 64 lowercase hex digits, got {digest!r}")
    if card.get("env_id") is not None and not isinstance(card["env_id"], str):
        raise bad("env_id", f"must be an env id, got {card['env_id']!r}")
    if card.get("env_kwargs") is not None and not isinstance(card["env_kwargs"], dict):
        raise bad("env_kwargs", f"must be a mapping, got {type(card['env_kwargs']).__name__}")
    res = card.get("residual")
    if res is not None:
        from .residual import check_residual

        if not isinstance(res, dict) or set(res) != {"base", "scale"}:
            raise bad("residual", f'must be {{"base": NAME, "scale": S}}, got {res!r}')
        try:
            check_residual(res["base"], res["scale"])
        except (TypeError, ValueError) as e:
            raise bad("residual", str(e)) from None
    from .shield import check_shield

    try:
        check_shield(card.get("shield"))
    except (TypeError, ValueError) as e:
        raise bad("shield", str(e)) from None
    norm = card.get("obs_normalization")
    if norm is not None:
        if not isinstance(norm, dict) or set(norm) != set(NORM_FIELDS):
            got = sorted(norm) if isinstance(norm, dict) else type(norm).__name__
            raise bad("obs_normalization", f"must hold exactly {', '.join(NORM_FIELDS)}, got {got}")
        for f in ("mean", "var"):
            if not _finite_list(norm[f]):
                raise bad("obs_normalization", f"{f} must be a non-empty list of finite numbers")
        if len(norm["mean"]) != len(norm["var"]):
            raise bad(
                "obs_normalization",
                f"mean has {len(norm['mean'])} values and var {len(norm['var'])}",
            )
        if min(norm["var"]) < 0:
            raise bad("obs_normalization", "var must be >= 0")
        if not _finite(norm["clip"]) or norm["clip"] <= 0:
            raise bad(
                "obs_normalization", f"clip must be a finite number > 0, got {norm['clip']!r}"
            )
        if not _finite(norm["epsilon"]) or norm["epsilon"] < 0:
            raise bad(
                "obs_normalization",
                f"epsilon must be a finite number >= 0, got {norm['epsilon']!r}",
            )
    return card


def residual_chain(label: str, card: dict[str, Any]) -> list[str]:
    """The chain of policies a card's residual stands on: ``[label, base, base's base,
    ...]`` through the shipped policies' cards until a base has no residual (or is no
    shipped policy); ``ValueError`` naming the chain if it comes back to a policy already
    in it (a policy that is its own base, or A on B on A), which would load for ever."""
    chain = [label]
    res = card.get("residual")
    while res:
        base = res.get("base")
        if base in chain:
            raise ValueError(f"the residual chain of {label} loops: {' -> '.join([*chain, base])}")
        chain.append(base)
        if base not in shipped_names():
            break
        res = shipped_card(base).get("residual")
    return chain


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
    lines = [
        f"{p.relative_to(folder).as_posix()} {file_sha256(p)}\n"
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    ]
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


def _card_of(path: Path) -> tuple[dict[str, Any] | None, Path | None]:
    """The checked card beside a model file (``<stem>.json``, else ``card.json``) and its
    path, or (None, None)."""
    for c in (path.with_suffix(".json"), path.parent / "card.json"):
        if c.is_file():
            return read_card(c), c
    return None, None


def load_model(spec: str | Path, *, trust: bool = False, algo: str | None = None):
    """``(model, card)`` for a shipped policy's name or a model file (module docstring).

    Raises ``ValueError`` for a shipped card whose hash does not match the manifest's, for
    a shipped file whose hash does not match its card, for a card with a bad field
    (:func:`check_card`), for another file without ``trust=True``, and for a file whose
    algorithm no card or ``algo`` names.
    """
    spec = str(spec)
    if spec in shipped_names():
        folder = shipped_dir() / spec
        card = shipped_card(spec)
        rllib = card["algorithm"] in RLLIB_ALGOS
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
    card, _ = _card_of(path)
    card = card or {}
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

    def __init__(
        self,
        env,
        spec: str | Path,
        *,
        trust: bool = False,
        algo: str | None = None,
        deterministic: bool = True,
    ) -> None:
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
                raise ValueError(
                    f"the card {self._card_path(spec)}: field 'obs_normalization' "
                    f"holds {mean.size} values, but the model reads "
                    f"{self.width}"
                )
            self._norm = (mean, np.sqrt(var + float(norm["epsilon"])), float(norm["clip"]))
        self.base = None
        res = self.card.get("residual")
        if res:
            from . import make
            from .residual import check_residual

            base, self.scale = check_residual(res.get("base"), res.get("scale"))
            residual_chain(str(spec), self.card)  # a loop is refused before it recurses
            self.base = make(base, env)
            space = self.model.action_space
            self._low, self._high = space.low, space.high
        self.shield = None
        from .shield import SafetyShield, check_shield

        if check_shield(self.card.get("shield")) is not None:
            self.shield = SafetyShield(env)

    @staticmethod
    def _card_path(spec) -> Path | str:
        """The path of the card of ``spec`` (a shipped name or a model file)."""
        if str(spec) in shipped_names():
            return shipped_dir() / str(spec) / "card.json"
        return _card_of(Path(spec))[1] or f"of {spec}"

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

            base = self.base(obs.reshape(len(o), -1))
            act = combine(base, act, scale=self.scale, low=self._low, high=self._high)
        if self.shield is not None:
            act = self.shield(obs.reshape(len(o), -1), act)
        return act[0] if single else act
