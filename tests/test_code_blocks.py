"""Every ```python block of README.md and of the site's pages (docs/**/*.md) runs
(docs/contributing-docs.md, "Tested examples").

HTML comments on the lines just above a block change how it runs:

- ``<!-- code-test: replace A => B -->`` runs it with the text A replaced by B: a smaller
  budget for a block that trains or benchmarks (A must occur in the block);
- ``<!-- code-test: continues -->`` runs the page's earlier blocks first, in the same
  namespace, for a block that uses what they define;
- ``<!-- code-test: needs M -->`` names a module of an extra that the block needs without
  importing it itself (it skips, naming the extra, where M is not installed);
- ``<!-- code-test: vehicle -->`` starts the suite's simulated vehicle, sending to the
  ``udpin:127.0.0.1:PORT`` link the block listens on (PORT replaced by a free port).

There is no skip directive: every block runs where its extras are installed. A block
that imports a module of an extra that is not installed skips, naming the extra (a block
that needs RLlib is marked ``rllib``). A block that includes a tutorial's snippet
(``--8<--``) is run as part of its script by tests/test_tutorials.py. Each block runs
after ``PRELUDE``, the quick start's imports, which later blocks take as read; ids that
a block registers are removed from Gymnasium's registry afterwards.
"""

from __future__ import annotations

import re
import socket
from pathlib import Path

import gymnasium as gym
import pytest
from extras import EXTRA_OF, extra_of, needs

import iarc_gym  # noqa: F401 - the suite's own ids are registered before any block runs

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
BLOCK = re.compile(r"((?:^<!-- code-test: .*? -->\n)*)^```python\n(.*?)^```", re.M | re.S)
DIRECTIVE = re.compile(r"<!-- code-test: (\w+) ?(.*?) -->")
KINDS = ("replace", "continues", "needs", "vehicle")
SNIPPET = re.compile(r'^--8<-- "(docs/tutorials/[\w.]+\.py)(?::\w+)?"\s*$')
PRELUDE = "import gymnasium as gym\nimport iarc_gym\n"
VEHICLE_LINK = re.compile(r"udpin:127\.0\.0\.1:(\d+)")


def blocks(page: Path) -> list[tuple[int, list[tuple[str, str]], str]]:
    """(line, directives, code) of each python block of ``page``, in order."""
    text = page.read_text()
    out = []
    for m in BLOCK.finditer(text):
        line = text[: m.start(2)].count("\n") + 1
        out.append((line, DIRECTIVE.findall(m.group(1)), m.group(2)))
    return out


def is_snippet(code: str) -> bool:
    """Whether the block only includes a tutorial script's section (run elsewhere)."""
    lines = [x for x in code.splitlines() if x.strip()]
    return bool(lines) and all(SNIPPET.match(x) for x in lines)


def prepared(directives, code: str) -> str:
    """The code to run, with the replacements applied; ValueError for a directive of
    an unknown kind or a replacement that finds nothing."""
    for kind, arg in directives:
        if kind not in KINDS:
            raise ValueError(f"code-test {kind!r}: unknown directive (one of {', '.join(KINDS)})")
        if kind != "replace":
            continue
        old, sep, new = arg.partition(" => ")
        if not sep or old not in code:
            raise ValueError(f"code-test replace {arg!r}: {old!r} is not in the block")
        code = code.replace(old, new)
    return code


def modules_needed(directives, code: str) -> list[str]:
    """The optional modules the block imports or names with ``needs``."""
    found = [arg for kind, arg in directives if kind == "needs"]
    for module in sorted(EXTRA_OF, key=len, reverse=True):
        if re.search(rf"^\s*(from|import) {re.escape(module)}\b", code, re.M):
            found.append(module)
    return found


def cases():
    out = []
    for page in PAGES:
        for line, directives, code in blocks(page):
            if is_snippet(code):
                continue
            name = page.relative_to(ROOT).as_posix()
            marks = []
            if any(extra_of(m) == "rllib" for m in modules_needed(directives, code)):
                marks.append(pytest.mark.rllib)
            out.append(pytest.param(page, line, id=f"{name}:{line}", marks=marks))
    return out


def test_the_pages_have_python_blocks_and_valid_directives():
    found = cases()
    pages = {c.values[0] for c in found}
    assert ROOT / "README.md" in pages and len(pages) >= 6, sorted(pages)
    for page in PAGES:
        for _line, directives, code in blocks(page):
            prepared(directives, code)  # every directive is known, every replacement finds its text


def test_a_bad_directive_is_an_error():
    with pytest.raises(ValueError, match="not in the block"):
        prepared([("replace", "learn(1) => learn(2)")], "model.learn(5)\n")
    with pytest.raises(ValueError, match="unknown directive"):
        prepared([("skip", "(slow)")], "x = 1\n")
    assert prepared([("replace", "learn(5) => learn(2)")], "model.learn(5)\n") == "model.learn(2)\n"


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def clean_registry():
    """Removes the ids a block registers (a page's example task), not the suite's own."""
    before = set(gym.registry)
    yield
    for key in set(gym.registry) - before:
        if not key.startswith("iarc_gym"):
            del gym.registry[key]


@pytest.mark.parametrize("page,line", cases())
def test_block_runs(page, line, tmp_path, monkeypatch, clean_registry, request):
    found = blocks(page)
    index = next(i for i, b in enumerate(found) if b[0] == line)
    _, directives, code = found[index]
    chain = [found[index]]
    while any(kind == "continues" for kind, _ in chain[0][1]) and index > 0:
        index -= 1
        chain.insert(0, found[index])
    for _, d, c in chain:
        for module in modules_needed(d, c):
            needs(module)
            if extra_of(module) in ("ray", "rllib"):
                request.getfixturevalue("ray_session")  # one local Ray for the session
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "__docs__"}
    exec(PRELUDE, namespace)
    name = page.relative_to(ROOT).as_posix()
    for at, d, c in chain:
        run = prepared(d, c)
        sim = None
        if any(kind == "vehicle" for kind, _ in d):
            sim, run = start_vehicle(run)
        try:
            exec(compile(run, f"{name}:{at}", "exec"), namespace)
        finally:
            if sim is not None:
                sim.stop()


def start_vehicle(code: str):
    """The simulated ArduCopter sending to a free port, and ``code`` listening on it."""
    m = VEHICLE_LINK.search(code)
    assert m, "a code-test vehicle block listens on udpin:127.0.0.1:PORT"
    from iarc_gym.mavlink.sim_vehicle import SimVehicle

    port = free_udp_port()
    sim = SimVehicle(f"udpout:127.0.0.1:{port}", personality="arducopter")
    return sim, VEHICLE_LINK.sub(f"udpin:127.0.0.1:{port}", code)
