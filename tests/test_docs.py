"""The documentation site: a page per registered env id, small animations, and the
strict build itself (scripts/gen_env_pages.py, mkdocs.yml; docs/contributing-docs.md)."""

from __future__ import annotations

import importlib.util
import inspect
import shutil
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import iarc_gym  # noqa: F401  (registers the ids)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import gen_env_pages as gen  # noqa: E402


def _registered() -> list[str]:
    return [k for k in gym.registry if k.startswith("iarc_gym/")]


def test_every_registered_id_has_a_generated_page():
    pages = {p.env_id: p for p in gen.all_pages()}
    assert set(_registered()) | {"mission7b_v0"} == set(pages)
    for env_id, page in pages.items():
        md = page.markdown
        assert md.startswith(f"# {env_id}\n")
        assert "## Keyword arguments" in md and "| argument | default |" in md
        assert "| field | shape | bounds | scale | meaning |" in md  # ObsLayout.table()
        assert "## Reward terms" in md and "## Specification" in md
        assert f'"{env_id}"' in page.example or f"import {env_id}" in page.example
    assert len({p.slug for p in pages.values()}) == len(pages)
    # every keyword the env accepts is in its table, those it hands on included
    from iarc_gym.multiagent.mission7b_v0 import Mission7bParallelEnv

    for name in inspect.signature(Mission7bParallelEnv).parameters:
        assert f"| `{name}` |" in pages["mission7b_v0"].markdown, name
    for env_id in _registered():
        cls = gen._describe(env_id)[0]
        for name in inspect.signature(cls).parameters:
            assert f"| `{name}` |" in pages[env_id].markdown, (env_id, name)


def test_a_newly_registered_id_gets_its_page_from_the_registry():
    """An id registered later (with keyword arguments of its own) is documented with
    nothing added to the generator: its spaces, its registered keywords, its example."""
    env_id = "iarc_gym/DocsProbe-v0"
    gym.register(id=env_id, entry_point="iarc_gym.envs.mission7a:Mission7aEnv", kwargs={"dt": 0.2})
    try:
        assert env_id in gen.all_ids()
        page = gen.render_page(env_id)
        assert page.path == "envs/docsprobe-v0.md"
        assert "`dt=0.2`" in page.markdown and "| `dt` | `0.1` | `0.2` |" in page.markdown
        gen.run_example(page)
    finally:
        del gym.registry[env_id]
    assert env_id not in gen.all_ids()


def test_a_failing_example_names_its_page():
    page = gen.EnvPage("iarc_gym/Nope-v0", "nope-v0", "", "raise KeyError('boom')\n")
    with pytest.raises(RuntimeError, match=r"envs/nope-v0\.md.*boom"):
        gen.run_example(page)


def test_docs_mentions_become_links_only_to_pages_that_exist_and_not_in_code():
    text = "see `docs/rewards.md`, docs/nothing.md\n```\ndocs/rules.md\n```\n"
    out = gen.link_docs(text, "../")
    assert "[docs/rewards.md](../rewards.md)" in out
    assert "docs/nothing.md" in out and "(../nothing.md)" not in out
    assert "```\ndocs/rules.md\n```" in out


def test_the_animations_are_small_loops_of_every_env_that_draws():
    from PIL import Image

    for env_id in gen.all_ids():
        gif = gen.gif_path(env_id)
        if env_id in gen.PETTINGZOO_IDS:
            draws = True
        else:
            with gym.make(env_id) as env:
                draws = "rgb_array" in env.metadata["render_modes"]
        assert gif.exists() == draws, (env_id, gif)
        if draws:
            assert gif.stat().st_size < 2_000_000
            with Image.open(gif) as im:
                assert im.n_frames >= 32 and max(im.size) <= 512


def test_rst_forms_of_docstrings_become_markdown():
    """scripts/griffe_rst.py, the API reference's docstring conversion."""
    from extras import needs

    needs("griffe")
    import griffe_rst

    text = "See :class:`~iarc_gym.rules.MissionRules` and :mod:`iarc_gym.layout`.\n"
    text += "Frame::\n\n    y up\n    o--> x\n\nAfter.\n"
    text += "=== ===\na   b\n=== ===\nx   y\n=== ===\n"
    out = griffe_rst.convert(text)
    assert "`MissionRules`" in out and "`iarc_gym.layout`" in out and ":class:" not in out
    assert "Frame:\n\n```text\ny up\no--> x\n```\n\nAfter." in out
    assert "```text\n=== ===\na   b\n=== ===\nx   y\n=== ===\n```" in out


def _docs_tools():
    for module in ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python"):
        if importlib.util.find_spec(module.split(".")[0]) is None:
            pytest.skip(f"needs {module}: pip install 'iarc-gym[docs]'")


def test_the_site_builds_strict(tmp_path):
    """``mkdocs build --strict``, the README's command, into a temporary folder."""
    _docs_tools()
    site = tmp_path / "site"
    t0 = time.monotonic()
    run = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=180,
        env={**__import__("os").environ, "NO_MKDOCS_2_WARNING": "1"},
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert time.monotonic() - t0 < 180
    for env_id in gen.all_ids():
        assert (site / "envs" / gen.slug(env_id) / "index.html").exists(), env_id
    index = (site / "index.html").read_text()
    assert "About these docs" in index and 'href="rewards/"' in index
    assert (site / "api" / "layout" / "index.html").exists()


def test_a_broken_link_fails_the_strict_build(tmp_path):
    """Strictness is real: the same configuration over a page with a dead link fails."""
    _docs_tools()
    docs = tmp_path / "docs"
    shutil.copytree(ROOT / "docs", docs)
    (docs / "x8.md").write_text((docs / "x8.md").read_text() + "\n[dead](no_such_page.md)\n")
    cfg = (ROOT / "mkdocs.yml").read_text().replace("docs_dir: docs", f"docs_dir: {docs}")
    cfg = cfg.replace("scripts/gen_env_pages.py", str(ROOT / "scripts" / "gen_env_pages.py"))
    (tmp_path / "mkdocs.yml").write_text(cfg)
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "mkdocs",
            "build",
            "--strict",
            "-f",
            str(tmp_path / "mkdocs.yml"),
            "--site-dir",
            str(tmp_path / "site"),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert run.returncode != 0
    assert "no_such_page.md" in run.stdout + run.stderr


@pytest.mark.browser
def test_the_served_site_in_a_headless_chromium(tmp_path):
    """The built site served over HTTP, opened in headless Chromium: screenshots of the
    index and of Mission7a-v0's page, whose DOM as Chromium built it holds the
    animation and the spaces and layout tables; the browser fetched the animation."""
    import functools
    import http.server
    import threading

    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        pytest.skip("needs a headless Chromium (Debian's chromium package on the PATH)")
    _docs_tools()
    site = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT,
        check=True,
        capture_output=True,
        timeout=180,
    )
    fetched: list[str] = []

    class Handler(http.server.SimpleHTTPRequestHandler):
        def log_message(self, fmt, *args):  # noqa: D401 - record, do not print
            fetched.append(self.path)

    server = http.server.ThreadingHTTPServer(
        ("127.0.0.1", 0), functools.partial(Handler, directory=str(site))
    )
    threading.Thread(target=server.serve_forever, daemon=True).start()
    base = f"http://127.0.0.1:{server.server_address[1]}"
    flags = [browser, "--headless", "--disable-gpu", "--no-sandbox", "--hide-scrollbars"]
    try:
        from PIL import Image

        for name, url in (("index", f"{base}/"), ("env", f"{base}/envs/mission7a-v0/")):
            shot = tmp_path / f"{name}.png"
            subprocess.run(
                [*flags, f"--screenshot={shot}", "--window-size=1200,1600", url],
                check=True,
                capture_output=True,
                timeout=120,
            )
            im = np.asarray(Image.open(shot).convert("L"), float)
            assert im.shape == (1600, 1200) and im.std() > 10, name  # not a blank page
        dom = subprocess.run(
            [*flags, "--dump-dom", f"{base}/envs/mission7a-v0/"],
            check=True,
            capture_output=True,
            text=True,
            timeout=120,
        ).stdout
    finally:
        server.shutdown()
    assert 'src="../../assets/envs/mission7a-v0.gif"' in dom
    assert "action space" in dom and 'id="observation-layout"' in dom and "<table" in dom
    assert "/assets/envs/mission7a-v0.gif" in fetched  # the browser loaded the animation


def test_the_keyword_table_gives_each_arguments_meaning_and_bounds():
    from iarc_gym.envs.mission7a import Mission7aEnv

    rows = {r.split("|")[1].strip(): r for r in gen.arguments_table(Mission7aEnv, {}).splitlines()}
    assert "in (0, 1]" in rows["`dt`"] and "[16, 4096]" in rows["`render_size`"]
    assert '"perception"' in rows["`obs_mode`"]
    # an Args entry of a base class documents the subclass's argument too
    docs = gen.arg_docs(
        type("Sub", (Mission7aEnv,), {"__doc__": "Sub.\n\n    Args:\n        dt: mine.\n"})
    )
    assert docs["dt"] == "mine." and "render_size" in docs
