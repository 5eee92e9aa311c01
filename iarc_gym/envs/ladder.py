"""The ladder: named levels of Mission 7a, from one target to the full mission.

Each :class:`Rung` is a registered env id whose world is Mission7a-v0's
(:class:`~iarc_gym.envs.mission7a.Mission7aEnv`) or Mission7aMacro-v0's
(:class:`~iarc_gym.envs.mission7a_macro.Mission7aMacroEnv`) with some fields of
:class:`~iarc_gym.rules.MissionRules` changed: fewer targets, no obstacles, a shorter clock,
faults that do not end the run at once. Rewards, observations and actions are those of
the family's env for those rules. :data:`RUNGS` is the one table of them;
``iarc_gym/__init__.py`` registers every row, and ``docs/ladder.md`` is its page (the
planner's and the baselines' figures on every rung).

A rung's ``rules=`` (a preset name or a ``MissionRules``) is the base its changes are
applied to: ``gym.make("iarc_gym/Mission7a-Herd1-v0", rules="thesis")`` is the thesis'
robots with one target. A rung is *solved* by a policy whose mean share of targets herded
out through the green line, over the evaluation seeds, is at least :data:`SOLVED_SHARE`;
``info["is_success"]`` marks an episode that herded at least that share
(``success_herded`` = ceil(0.9 n_targets)).

A rung's definition (:meth:`Rung.definition`: its changes, the rules they give on the
firmware preset, its step limit and entry points) is pinned by ``tests/envs/
test_ladder.py``; changing it is a new version of the rung (``-vN`` one higher), so
that results under one id always mean the same task.

The env classes (``Mission7aHerd1V0Env``, ``Mission7aHerd1V0VectorEnv``, ...) are made on
first use (module ``__getattr__``), so that registering the ids imports no simulator.
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import json
import math
import textwrap
from dataclasses import dataclass
from typing import Any

from ..rules import MissionRules, get_rules

__all__ = [
    "Rung",
    "RUNGS",
    "SOLVED_SHARE",
    "DEFAULT_DT",
    "FAMILIES",
    "rung",
    "rung_names",
    "base_id",
]

SOLVED_SHARE = 0.9
"""A rung is solved at this mean share of its targets herded out through the green line."""

DEFAULT_DT = 0.1
"""The worlds' step, s (Mission7a-v0's default); a rung's ``max_episode_steps`` is its
clock over this."""

FAMILIES = {
    "Mission7a": ("iarc_gym.envs.mission7a", "Mission7aEnv", "Mission7aVectorEnv", "Mission7Batch"),
    "Mission7aMacro": (
        "iarc_gym.envs.mission7a_macro",
        "Mission7aMacroEnv",
        "Mission7aMacroVectorEnv",
        "MacroBatch",
    ),
}
"""Family -> (module, single env, vector env, task) of the env a rung is a level of."""


@dataclass(frozen=True)
class Rung:
    """One level of the ladder (module docstring).

    Attributes:
        family: ``"Mission7a"`` (velocity actions) or ``"Mission7aMacro"`` (one planner
            skill per decision).
        level: the level's name in the id (``"Herd1"``).
        version: the id's ``-vN``; one higher for any change of the definition.
        description: what the level is and what solving it takes (the env's docstring).
        changes: ``(field, value)`` pairs applied to the base :class:`MissionRules`.
        max_episode_steps: the registered step limit: the clock over :data:`DEFAULT_DT`
            (the env's own clock truncates at the same step; a macro decision lasts at
            least one step, so there the clock always comes first).
    """

    family: str
    level: str
    version: int
    description: str
    changes: tuple[tuple[str, Any], ...]
    max_episode_steps: int

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise ValueError(f"Rung.family must be one of {list(FAMILIES)}, got {self.family!r}")
        if not (self.level.isidentifier() and self.level[:1].isupper()):
            raise ValueError(f"Rung.level must be a capitalised identifier, got {self.level!r}")
        if isinstance(self.version, bool) or not isinstance(self.version, int) or self.version < 0:
            raise ValueError(f"Rung.version must be an int >= 0, got {self.version!r}")
        names = {f.name for f in dataclasses.fields(MissionRules)} - {"name"}
        bad = [k for k, _ in self.changes if k not in names]
        if bad:
            raise ValueError(f"Rung {self.level}: unknown MissionRules fields {bad}")
        ru = self.rules()  # the changes must make valid rules
        steps = math.ceil(ru.time_limit / DEFAULT_DT - 1e-9)
        if self.max_episode_steps != steps:
            raise ValueError(
                f"Rung {self.level}: max_episode_steps {self.max_episode_steps} "
                f"is not the clock over {DEFAULT_DT} s ({steps})"
            )

    @property
    def name(self) -> str:
        """The id without the namespace (``Mission7a-Herd1-v0``; ``iarc-gym benchmark
        --env`` takes it)."""
        return f"{self.family}-{self.level}-v{self.version}"

    @property
    def id(self) -> str:
        """The registered id, ``iarc_gym/<family>-<level>-v<version>``."""
        return f"iarc_gym/{self.name}"

    @property
    def base_id(self) -> str:
        """The id of the env this is a level of (``iarc_gym/Mission7a-v0``)."""
        return f"iarc_gym/{self.family}-v0"

    @property
    def stem(self) -> str:
        """The prefix of the rung's class names (``Mission7aHerd1V0``)."""
        return f"{self.family}{self.level}V{self.version}"

    @property
    def entry_point(self) -> str:
        return f"{__name__}:{self.stem}Env"

    @property
    def vector_entry_point(self) -> str:
        return f"{__name__}:{self.stem}VectorEnv"

    def rules(self, base: str | MissionRules | None = None) -> MissionRules:
        """The rung's rules: ``base`` (a preset name, a ``MissionRules``, or None for the
        firmware preset) with :attr:`changes` applied; named ``<base>/<level>``."""
        ru = get_rules(base)
        return dataclasses.replace(ru, **dict(self.changes), name=f"{ru.name}/{self.level}")

    def definition(self) -> dict[str, Any]:
        """Everything that makes the task of the id, as JSON-able values: the family,
        level, version, changes, step limit, entry points, and every field of the rules
        the changes give on the firmware preset (the description is not part of it)."""
        ru = dataclasses.asdict(self.rules())
        del ru["name"]
        return {
            "id": self.id,
            "family": self.family,
            "level": self.level,
            "version": self.version,
            "changes": dict(self.changes),
            "max_episode_steps": self.max_episode_steps,
            "solved_share": SOLVED_SHARE,
            "entry_point": self.entry_point,
            "vector_entry_point": self.vector_entry_point,
            "rules": ru,
        }

    def fingerprint(self) -> str:
        """SHA-256 (hex) of :meth:`definition` as sorted JSON."""
        text = json.dumps(self.definition(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def register_kwargs(self) -> dict[str, Any]:
        """The keywords of ``gymnasium.register`` for this rung."""
        return dict(
            id=self.id,
            entry_point=self.entry_point,
            vector_entry_point=self.vector_entry_point,
            max_episode_steps=self.max_episode_steps,
        )


def _success(n: int) -> int:
    """Targets an episode must herd to count as a success: ceil(SOLVED_SHARE x n)."""
    return math.ceil(SOLVED_SHARE * n - 1e-9)


_HERD1 = (
    ("n_targets", 1),
    ("n_obstacles", 0),
    ("time_limit", 120.0),
    ("success_herded", _success(1)),
)
_HERD3 = (
    ("n_targets", 3),
    ("n_obstacles", 0),
    ("time_limit", 300.0),
    ("success_herded", _success(3)),
)
_HERD3_OBSTACLES = (
    ("n_targets", 3),
    ("n_obstacles", 4),
    ("time_limit", 300.0),
    ("max_faults", 3),
    ("success_herded", _success(3)),
)
_HERD10 = (
    ("n_targets", 10),
    ("n_obstacles", 4),
    ("time_limit", 600.0),
    ("max_faults", 3),
    ("success_herded", _success(10)),
)

_TEXT = {
    "Herd1": "One target and no obstacles, 120 s. The target starts 1 m east of the centre "
    "heading east (toward a white edge); the UAV must turn it north (top touches, 45 deg "
    "clockwise each, or a block, 180 deg) and keep it heading north through its 20 s "
    "reversals until it leaves through the green line. Solved: the target herded in at "
    "least 90% of the episodes.",
    "Herd3": "Three targets and no obstacles, 300 s: the same herding as Herd1, and the "
    "choice of which target to work on while the others wander. Solved: at least 90% of "
    "the targets herded (an episode is a success with all three).",
    "Herd3Obstacles": "Three targets and the four obstacle robots with their poles (0.05-2 "
    "m, drawn per seed), 300 s. Contact with an obstacle or its pole, the ceiling or "
    "leaving the arena is a fault (-1 each); the third ends the run, costing every target "
    "still in play. Solved: at least 90% of the targets herded.",
    "Herd10": "The full world, ten targets and four obstacles with poles, 600 s, except "
    "that a fault ends the run only at the third (the first two cost -1 each): the step "
    "below Mission7a-v0, where the first fault ends it. Solved: at least 90% of the "
    "targets herded (nine of ten in an episode is a success).",
}
"""What each level is and what solving it takes (the macro rungs add their actions)."""

_MACRO = (
    " Actions: Mission7aMacro-v0's, a touch or a block of target slot i or a wait "
    "(Discrete(2 n_targets + 1)), each flown by the herding planner's skills with "
    "obstacle and pole avoidance on."
)


def _rung(family: str, level: str, changes, version: int = 0) -> Rung:
    text = _TEXT[level] + (_MACRO if family == "Mission7aMacro" else "")
    time_limit = dict(changes)["time_limit"]
    return Rung(family, level, version, text, changes, math.ceil(time_limit / DEFAULT_DT - 1e-9))


RUNGS: tuple[Rung, ...] = (
    _rung("Mission7a", "Herd1", _HERD1),
    _rung("Mission7a", "Herd3", _HERD3),
    _rung("Mission7a", "Herd3Obstacles", _HERD3_OBSTACLES),
    _rung("Mission7a", "Herd10", _HERD10),
    _rung("Mission7aMacro", "Herd1", _HERD1),
    _rung("Mission7aMacro", "Herd3", _HERD3),
    _rung("Mission7aMacro", "Herd3Obstacles", _HERD3_OBSTACLES),
)
"""The ladder, easiest first in each family; ``iarc_gym/Mission7a-v0`` (the first fault
ends the run, ten targets, 600 s) is the top rung above ``Mission7a-Herd10``."""

_BY_NAME = {r.name: r for r in RUNGS} | {r.id: r for r in RUNGS}
_BY_STEM = {r.stem: r for r in RUNGS}


def rung_names(family: str | None = None) -> list[str]:
    """The rungs' names without the namespace (``Mission7a-Herd1-v0``), of ``family``
    (or every family)."""
    return [r.name for r in RUNGS if family is None or r.family == family]


def rung(name: str) -> Rung:
    """The rung of ``name`` (with or without ``iarc_gym/``); ``ValueError`` listing the
    rungs otherwise."""
    try:
        return _BY_NAME[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown rung {name!r}; valid: {', '.join(rung_names())}") from None


def base_id(env_id: str) -> str:
    """The id of the env that ``env_id`` is a level of (``env_id`` itself for any id that
    is not a rung)."""
    r = _BY_NAME.get(env_id)
    return env_id if r is None else r.base_id


# ---------------------------------------------------------------------------- classes
_CLASSES: dict[str, type] = {}


def _rung_doc(r: Rung, face: str) -> str:
    """The docstring of a rung's env class: its description, what it changes, its version."""
    ch = ", ".join(f"{k}={v!r}" for k, v in r.changes)
    parts = (
        f"``{r.id}``: {r.description}",
        f"{face} of :class:`{FAMILIES[r.family][0]}.{FAMILIES[r.family][1]}` with the rules "
        f"``rules`` (default firmware) changed by {ch} (``docs/ladder.md``). Spaces, rewards "
        f"and options are as there; the clock ({r.rules().time_limit:g} s) truncates, and "
        f"the id is registered with max_episode_steps {r.max_episode_steps}.",
    )
    history = "first release" if r.version == 0 else "see docs/ladder.md"
    body = "\n\n".join(textwrap.fill(p, 88) for p in parts)
    return f"{body}\n\n## Version History\n- v{r.version}: {history}.\n"


def _make_classes(r: Rung) -> None:
    import importlib

    module, single, vector, task = FAMILIES[r.family]
    mod = importlib.import_module(module)
    base_task = getattr(mod, task)

    def __init__(self, n_worlds: int, *, rules=None, **kwargs) -> None:
        base_task.__init__(self, n_worlds, rules=r.rules(rules), **kwargs)

    __init__.__signature__ = inspect.signature(base_task.__init__)
    made = {}
    for suffix, base, doc in (
        (
            "Batch",
            base_task,
            f"The task of ``{r.id}``: :class:`{module}.{task}` on the rung's "
            "rules (``rules`` is the base they are applied to).",
        ),
        ("Env", getattr(mod, single), _rung_doc(r, "The single env")),
        ("VectorEnv", getattr(mod, vector), _rung_doc(r, "The native vector env")),
    ):
        name = r.stem + suffix
        ns: dict[str, Any] = {
            "__module__": __name__,
            "__qualname__": name,
            "__doc__": doc,
            "rung": r,
        }
        if suffix == "Batch":
            __init__.__qualname__ = f"{name}.__init__"
            ns["__init__"] = __init__
        else:
            ns["task_class"] = made["Batch"]
        made[suffix] = _CLASSES[name] = type(name, (base,), ns)


def __getattr__(name: str):
    if name in _CLASSES:
        return _CLASSES[name]
    for suffix in ("VectorEnv", "Batch", "Env"):
        if name.endswith(suffix) and name[: -len(suffix)] in _BY_STEM:
            _make_classes(_BY_STEM[name[: -len(suffix)]])
            return _CLASSES[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
