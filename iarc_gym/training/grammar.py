"""The closed grammar the hyperparameter files are read through
(:mod:`iarc_gym.training.hyperparams`; docs/training.md, "Hyperparameter files"): YAML
as plain data (:func:`load_yaml`), and RL Zoo's Python-like ``policy_kwargs`` text read
from its syntax tree, never evaluated (:func:`parse_expression`)."""

from __future__ import annotations

import ast
import math
from dataclasses import dataclass
from typing import Any

MAX_TEXT = 4000
"""The longest ``policy_kwargs`` or ``normalize`` text read (characters)."""


@dataclass(frozen=True)
class Name:
    """A dotted name in a ``policy_kwargs`` text (``nn.Tanh``), resolved only by the key
    that holds it (:data:`ACTIVATIONS`, :data:`OPTIMIZERS`, :data:`EXTRACTORS`)."""

    dotted: str


def load_yaml(text: str, where: str) -> Any:
    """``text`` read by ``yaml.safe_load``: plain data only. A tag that names Python
    (``!!python/object/apply:...``) or any other unreadable text is a one-line
    ``ValueError`` naming ``where``."""
    import yaml

    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as e:
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        mark = getattr(e, "problem_mark", None)
        line = f" (line {mark.line + 1})" if mark is not None else ""
        hint = (
            "; tags such as !!python/ name code and are refused"
            if "tag" in problem or "constructor" in problem
            else ""
        )
        problem = " ".join(str(problem).split())
        raise ValueError(f"{where} is not plain YAML data: {problem}{line}{hint}") from None


def _where(where: str, key: str) -> str:
    return f"{where}: {key}" if where else key


def parse_expression(text: str, where: str) -> Any:
    """The value of RL Zoo's Python-like text (``"dict(net_arch=[64], activation_fn=
    nn.Tanh)"``, ``"{'norm_obs': True}"``) read from its syntax tree, never evaluated:
    ``dict(key=...)`` calls, ``{...}`` with string keys, lists, tuples, numbers (a sign
    allowed), booleans, ``None``, strings and dotted names (returned as :class:`Name`,
    which only the keys of :data:`ACTIVATIONS`, :data:`OPTIMIZERS` and :data:`EXTRACTORS`
    resolve). Anything else (a subscript, an attribute of anything but a name, a call of
    anything but ``dict``, a name with an underscore first) is a ``ValueError`` naming
    ``where``."""
    if not isinstance(text, str):
        raise TypeError(f"{where} must be text, got {type(text).__name__}")
    if len(text) > MAX_TEXT:
        raise ValueError(f"{where} is longer than {MAX_TEXT} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError) as e:
        msg = getattr(e, "msg", None) or type(e).__name__
        raise ValueError(f"{where} is not a dict(...) expression: {msg}") from None
    try:
        return _node(tree.body, where)
    except RecursionError:
        raise ValueError(f"{where} is nested too deeply") from None


def _dotted(node: ast.AST, where: str) -> str:
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        raise ValueError(
            f"{where}: an attribute of {type(node).__name__.lower()} is not "
            "allowed (only names such as nn.Tanh)"
        )
    parts.append(node.id)
    dotted = ".".join(reversed(parts))
    if any(p.startswith("_") for p in parts):
        raise ValueError(f"{where}: the name {dotted!r} is not allowed")
    return dotted


def _node(node: ast.AST, where: str) -> Any:
    if isinstance(node, ast.Constant):
        v = node.value
        if v is None or isinstance(v, (bool, str)):
            return v
        if isinstance(v, (int, float)) and math.isfinite(v):
            return v
        raise ValueError(f"{where}: the constant {v!r} is not allowed")
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        v = _node(node.operand, where)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError(f"{where}: a sign applies to numbers only")
        return -v if isinstance(node.op, ast.USub) else v
    if isinstance(node, ast.List):
        return [_node(e, where) for e in node.elts]
    if isinstance(node, ast.Tuple):
        return tuple(_node(e, where) for e in node.elts)
    if isinstance(node, ast.Dict):
        out = {}
        for k, v in zip(node.keys, node.values, strict=True):
            if not (isinstance(k, ast.Constant) and isinstance(k.value, str)):
                raise ValueError(f"{where}: a mapping's keys must be strings")
            out[k.value] = _node(v, _where(where, k.value))
        return out
    if isinstance(node, ast.Call):
        if not (isinstance(node.func, ast.Name) and node.func.id == "dict"):
            what = (
                _dotted(node.func, where)
                if isinstance(node.func, (ast.Name, ast.Attribute))
                else type(node.func).__name__.lower()
            )
            raise ValueError(f"{where}: calling {what} is not allowed (only dict(...))")
        if node.args or any(k.arg is None for k in node.keywords):
            raise ValueError(f"{where}: dict(...) takes key=value arguments only")
        return {k.arg: _node(k.value, _where(where, k.arg)) for k in node.keywords}
    if isinstance(node, (ast.Name, ast.Attribute)):
        return Name(_dotted(node, where))
    raise ValueError(
        f"{where}: {type(node).__name__} is not allowed (only dict(...), "
        "literals and the allow-listed names)"
    )
