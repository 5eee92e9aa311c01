"""A griffe extension for the API reference (``mkdocs.yml``): the few reStructuredText
forms of the docstrings as markdown, so that mkdocstrings renders them as meant.

- Sphinx roles (``:class:`~a.b.C```, ``:mod:``, ``:func:``, ...) become code spans;
- a literal block (a line ending in ``::`` and the indented lines after it) becomes a
  fenced code block;
- a simple table (lines of ``=`` columns) is kept as preformatted text.
"""

from __future__ import annotations

import re

import griffe

_ROLE = re.compile(r":(?:class|mod|func|meth|data|attr|obj|exc):`(~?)([^`]+)`")


def _role(m: re.Match) -> str:
    target = re.sub(r"\s+", "", m.group(2))
    return f"`{target.split('.')[-1] if m.group(1) else target}`"


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def convert(text: str) -> str:
    """``text`` (a docstring) with its reStructuredText forms as markdown."""
    text = _ROLE.sub(_role, text)
    lines, out, i = text.split("\n"), [], 0
    while i < len(lines):
        line = lines[i]
        if re.fullmatch(r"\s*=+(\s+=+)+\s*", line):  # a simple table: to its last rule
            j, rules = i, [i]
            while j + 1 < len(lines) and lines[j + 1].strip():
                j += 1
                if re.fullmatch(r"\s*=+(\s+=+)+\s*", lines[j]):
                    rules.append(j)
            end = rules[-1] if len(rules) >= 3 else j
            out += ["```text", *lines[i : end + 1], "```"]
            i = end + 1
            continue
        if line.rstrip().endswith("::") and not line.strip().startswith(">>>"):
            head = line.rstrip()[:-2].rstrip()
            out.append(head + ":" if head else "")
            j = i + 1
            while j < len(lines) and not lines[j].strip():
                j += 1
            base = _indent(line)
            block = []
            while j < len(lines) and (not lines[j].strip() or _indent(lines[j]) > base):
                block.append(lines[j])
                j += 1
            while block and not block[-1].strip():
                block.pop()
            if block:
                cut = min(_indent(b) for b in block if b.strip())
                out += ["", "```text", *(b[cut:] for b in block), "```", ""]
                i = j
                continue
        out.append(line)
        i += 1
    return "\n".join(out)


class RstToMarkdown(griffe.Extension):
    """Convert every docstring as griffe loads it."""

    def on_instance(self, *, obj, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = convert(obj.docstring.value)
