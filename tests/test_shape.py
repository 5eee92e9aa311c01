"""The library's units are small enough to hold in mind (docs/architecture.md,
"Conventions"): outside the compiled kernels, no module of ``iarc_gym/`` is over
``MAX_FILE_LINES`` lines, no function over ``MAX_FUNCTION_LINES``, and a public function
of more than ``MAX_POSITIONAL`` parameters takes the rest by keyword.

A kernel is a function compiled by numba: decorated with ``njit``/``jit`` or
``serial_and_parallel`` (``iarc_gym/_jit.py``), or handed to one of them. numba takes no
keyword-only parameters, and a kernel's loop stays whole for the compiler. A kernel module
is one whose lines are mostly kernels (``KERNEL_SHARE``).
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAX_FILE_LINES = 500
MAX_FUNCTION_LINES = 80
MAX_POSITIONAL = 4
KERNEL_SHARE = 0.5
COMPILERS = ("njit", "jit", "serial_and_parallel")


def _compiler(node: ast.expr) -> bool:
    """Whether ``node`` (a decorator or a called function) names a numba compiler."""
    while isinstance(node, ast.Call):
        node = node.func
    name = node.attr if isinstance(node, ast.Attribute) else getattr(node, "id", "")
    return name in COMPILERS


def kernels(tree: ast.Module) -> set[str]:
    """Names of the functions of ``tree`` that numba compiles."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef) and any(map(_compiler, node.decorator_list)):
            out.add(node.name)
        elif isinstance(node, ast.Call) and _compiler(node.func):
            out.update(a.id for a in node.args if isinstance(a, ast.Name))
    return out


def positional(fn: ast.FunctionDef) -> int:
    """The parameters ``fn`` takes by position, ``self`` and ``cls`` not counted."""
    names = [a.arg for a in fn.args.posonlyargs + fn.args.args]
    return len(names) - (1 if names[:1] in (["self"], ["cls"]) else 0)


def shape_problems(source: str, name: str) -> list[str]:
    """What breaks the rules of this module's docstring in ``source`` (module ``name``)."""
    tree = ast.parse(source)
    compiled = kernels(tree)
    functions = [n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)]
    size = {n: n.end_lineno - n.lineno + 1 for n in functions}
    kernel_lines = sum(size[n] for n in functions if n.name in compiled)
    lines = source.count("\n") + 1
    problems = []
    if lines > MAX_FILE_LINES and kernel_lines < KERNEL_SHARE * lines:
        problems.append(f"{name}: {lines} lines (at most {MAX_FILE_LINES} outside kernels)")
    for fn in functions:
        if fn.name in compiled:
            continue
        if size[fn] > MAX_FUNCTION_LINES:
            problems.append(
                f"{name}:{fn.lineno} {fn.name}: {size[fn]} lines (at most {MAX_FUNCTION_LINES})"
            )
        if not fn.name.startswith("_") and positional(fn) > MAX_POSITIONAL:
            problems.append(
                f"{name}:{fn.lineno} {fn.name}: {positional(fn)} positional parameters "
                f"(at most {MAX_POSITIONAL}; the rest after `*`)"
            )
    return problems


def test_the_library_keeps_its_shape():
    problems = []
    for path in sorted((ROOT / "iarc_gym").rglob("*.py")):
        problems += shape_problems(path.read_text(encoding="utf-8"), path.relative_to(ROOT))
    assert not problems, "\n".join(problems)


def test_the_check_finds_each_kind_of_problem():
    body = "".join(f"    x{i} = {i}\n" for i in range(MAX_FUNCTION_LINES))
    source = (
        "def long():\n" + body + "\n"
        "def wide(a, b, c, d, e):\n    pass\n\n"
        "def narrow(a, b, c, d, *, e):\n    pass\n\n"
        "class C:\n    def wide(self, a, b, c, d, e=1):\n        pass\n\n"
        "@njit(cache=True)\ndef kernel_long(a, b, c, d, e):\n" + body + "\n"
        "def handed(a, b, c, d, e):\n    pass\n\nfast = serial_and_parallel(handed)\n"
    )
    found = shape_problems(source, "m.py")
    assert len(found) == 3, found
    assert "long: 81 lines" in found[0] and "m.py:" in found[0]
    assert all("wide: 5 positional parameters" in f for f in found[1:])
    padded = source + "\n" * MAX_FILE_LINES + "x = 1\n"
    assert any("lines (at most 500 outside kernels)" in f for f in shape_problems(padded, "m"))
