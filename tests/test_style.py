"""The code is in ruff format's style (docs/architecture.md, "Conventions").

``ruff format --check`` passes only because what it skips is not checked, so the skips
are counted: a trailing skip comment (``SKIP``) is for a data table laid out as rows or
for a kernel's unpacking of a packed tuple, and there are at most ``LIMIT`` of them in the
package, its tests and its scripts. Off/on regions (``OFF_ON``) are not used (they would
hide any number of lines from the count).
"""

from __future__ import annotations

import io
import tokenize
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TREES = ("iarc_gym", "tests", "scripts")
LIMIT = 60
SKIP = "fmt: " + "skip"  # spelled in two parts so that a grep of the tree does not find it
OFF_ON = ("fmt: " + "off", "fmt: " + "on")


def format_comments(root: Path, trees=TREES) -> tuple[Counter, list[str]]:
    """Per file (relative to ``root``), the number of trailing skip comments, and the
    ``file:line`` of every off/on comment, in the ``*.py`` files under ``trees``.

    Only comment tokens count: a string that mentions the words is not a comment."""
    skips: Counter = Counter()
    regions = []
    for tree in trees:
        for path in sorted((root / tree).rglob("*.py")):
            rel = path.relative_to(root).as_posix()
            source = path.read_text(encoding="utf-8")
            for tok in tokenize.generate_tokens(io.StringIO(source).readline):
                if tok.type != tokenize.COMMENT:
                    continue
                text = tok.string.lstrip("#").strip()
                if text == SKIP:
                    skips[rel] += 1
                elif text in OFF_ON:
                    regions.append(f"{rel}:{tok.start[0]}")
    return skips, regions


def test_format_skips_are_few():
    skips, _ = format_comments(ROOT)
    total = sum(skips.values())
    most = ", ".join(f"{f} ({n})" for f, n in skips.most_common(5))
    assert total <= LIMIT, (
        f"{total} '# {SKIP}' comments, more than {LIMIT}; the most in {most}. "
        f"Let ruff format lay the code out; keep a skip only for a data table or a kernel's "
        f"unpacking of a packed tuple (docs/architecture.md, 'Conventions')"
    )


def test_no_format_off_regions():
    _, regions = format_comments(ROOT)
    assert not regions, f"'# {OFF_ON[0]}' / '# {OFF_ON[1]}' regions in {regions}"


def test_the_count_reads_comments_only(tmp_path):
    pkg = tmp_path / "iarc_gym"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "a.py").write_text(
        f"x = [1,  2]  # {SKIP}\ny = 1  # {SKIP}\ns = '# {SKIP}'\n# {OFF_ON[0]}\nz = 3\n"
    )
    (pkg / "sub" / "b.py").write_text(f"w = (1,\n     2)  # {SKIP}\n")
    (pkg / "c.txt").write_text(f"# {SKIP}\n")  # not Python
    skips, regions = format_comments(tmp_path, trees=("iarc_gym",))
    assert skips == Counter({"iarc_gym/a.py": 2, "iarc_gym/sub/b.py": 1})
    assert regions == ["iarc_gym/a.py:4"]
