"""Every ```python block of README.md runs (docs/contributing-docs.md, "Tested examples").

An HTML comment on the line(s) just above a block changes how it runs, for the blocks
that train or benchmark: ``<!-- readme-test: skip (why) -->`` skips it, and
``<!-- readme-test: replace A => B -->`` runs it with the text A replaced by B (a smaller
budget; A must occur). A block that imports a module of an extra that is not installed
skips, naming the extra. Each block runs on its own, after the quick start's imports
(``PRELUDE``), which the README's later blocks take as read.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from extras import EXTRA_OF, needs

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCK = re.compile(r"((?:^<!-- readme-test: .*? -->\n)*)^```python\n(.*?)^```", re.M | re.S)
PRELUDE = "import gymnasium as gym\nimport iarc_gym\n"
DIRECTIVE = re.compile(r"<!-- readme-test: (skip|replace) (.*?) -->")


def blocks() -> list[tuple[int, list[tuple[str, str]], str]]:
    """(line, directives, code) of each python block."""
    text = README.read_text()
    out = []
    for m in BLOCK.finditer(text):
        line = text[: m.start(2)].count("\n") + 1
        out.append((line, DIRECTIVE.findall(m.group(1)), m.group(2)))
    return out


def prepared(directives, code: str) -> str | None:
    """The code to run (None: skipped), with the replacements applied."""
    for kind, arg in directives:
        if kind == "skip":
            return None
        old, sep, new = arg.partition(" => ")
        if not sep or old not in code:
            raise ValueError(f"readme-test replace {arg!r}: {old!r} is not in the block")
        code = code.replace(old, new)
    return code


def test_readme_has_python_blocks_and_valid_directives():
    found = blocks()
    assert len(found) >= 3
    for _line, directives, code in found:
        prepared(directives, code)  # every replacement finds its text


@pytest.mark.parametrize(
    "line,directives,code", [pytest.param(*b, id=f"line{b[0]}") for b in blocks()]
)
def test_readme_block_runs(line, directives, code, tmp_path, monkeypatch):
    run = prepared(directives, code)
    if run is None:
        pytest.skip(
            f"README.md line {line}: readme-test skip (pip install 'iarc-gym[all]' "
            "does not run it either)"
        )
    for module in sorted(EXTRA_OF, key=len, reverse=True):
        if re.search(rf"^\s*(from|import) {re.escape(module)}\b", run, re.M):
            needs(module)
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "__readme__"}
    exec(PRELUDE, namespace)
    exec(compile(run, f"README.md:{line}", "exec"), namespace)


def test_a_replacement_that_finds_nothing_is_an_error():
    with pytest.raises(ValueError, match="not in the block"):
        prepared([("replace", "learn(1) => learn(2)")], "model.learn(5)\n")
    assert prepared([("skip", "(slow)")], "x = 1\n") is None
