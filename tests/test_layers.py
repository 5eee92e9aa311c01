"""The package's layers import only downward (docs/architecture.md, "Layers").

Every import in every module, lazy ones inside functions included, is read with ``ast``;
an import from one unit (a subpackage or a top-level module) into another must point to
a lower layer. So there is no import cycle between units and no upward import.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "iarc_gym"

LAYERS = [
    {"_jit", "rules", "layout", "checks"},
    {"seeds"},
    {"sim", "vehicle"},
    {"guidance"},
    {"planning"},
    {"perception", "render"},
    {"envs"},
    {"multiagent"},
    {"agents"},
    {"mavlink"},
    {"versus"},
    {"evaluation"},
    {"training"},
    {"cli"},
]
RANK = {unit: i for i, units in enumerate(LAYERS) for unit in units}


def unit_of(parts: tuple[str, ...]) -> str:
    """The unit of module ``iarc_gym.<parts>``."""
    return parts[0] if parts else "__init__"


def imports(path: Path) -> list[tuple[str, int]]:
    """(target unit, line) of each import of ``iarc_gym`` modules in ``path``."""
    rel = path.relative_to(PKG).with_suffix("").parts
    package = rel[:-1] if rel[-1] != "__init__" else rel[:-1]
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                mod = base + tuple(node.module.split(".")) if node.module else base
                if not node.module:  # from . import x: x are modules of base
                    out += [(unit_of(base + (a.name,)), node.lineno) for a in node.names]
                    continue
            elif node.module and node.module.split(".")[0] == "iarc_gym":
                mod = tuple(node.module.split(".")[1:])
            else:
                continue
            out.append((unit_of(mod), node.lineno))
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "iarc_gym":
                    out.append((unit_of(tuple(a.name.split(".")[1:])), node.lineno))
    return out


def test_every_unit_has_a_layer():
    units = {
        p.name if p.is_dir() else p.stem
        for p in PKG.iterdir()
        if (p.is_dir() and (p / "__init__.py").exists()) or p.suffix == ".py"
    }
    assert units - {"__init__"} <= set(RANK), units - set(RANK)


@pytest.mark.parametrize("path", sorted(PKG.rglob("*.py")), ids=lambda p: str(p.relative_to(PKG)))
def test_imports_point_down(path):
    me = unit_of(path.relative_to(PKG).with_suffix("").parts)
    if me == "__init__":
        return  # the package itself registers the env ids by name only
    bad = [
        (u, line)
        for u, line in imports(path)
        if u != me and u != "__init__" and RANK[u] >= RANK[me]
    ]
    assert not bad, f"{path.relative_to(PKG)} ({me}) imports upward or sideways: {bad}"
