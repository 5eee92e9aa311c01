"""One documentation page per environment id, generated from the code.

Every id of Gymnasium's registry in the ``iarc_gym`` namespace gets a page, and so does
the PettingZoo env ``mission7b_v0``; an id registered later gets its page with nothing
added here. A page holds the id's spaces, a quick example (run by the docs build, so that
a failing example fails it), the observation layout (``ObsLayout.table()``), the keyword
arguments with their defaults (the face's signature), the reward terms
(``docs/rewards.md``), the env class docstring, and the animation that
``scripts/render_env_gifs.py`` renders, when it is there (``docs/assets/envs/``).

Two ways to run it:

- as an MkDocs hook (``mkdocs.yml``: ``hooks: [scripts/gen_env_pages.py]``): the pages
  are generated into the build, under ``envs/``, and added to the navigation;
- ``python scripts/gen_env_pages.py --out DIR``: writes the pages as files, to read them
  or diff them.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import re
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
ASSETS = "assets/envs"  # under docs/
NAMESPACE = "iarc_gym/"
PETTINGZOO_IDS = ("mission7b_v0",)
NAV_SECTION = "Environments"


@dataclass
class EnvPage:
    """One env id's page: its id, its file under ``envs/``, its markdown and its example."""

    env_id: str
    slug: str
    markdown: str
    example: str

    @property
    def path(self) -> str:
        return f"envs/{self.slug}.md"


def slug(env_id: str) -> str:
    """The page name of an id: ``iarc_gym/Mission7a-v0`` -> ``mission7a-v0``."""
    name = env_id.removeprefix(NAMESPACE)
    return re.sub(r"[^a-z0-9_.-]+", "-", name.lower()).strip("-")


def gym_ids() -> list[str]:
    """Every registered Gymnasium id of the suite, in registration order."""
    import gymnasium as gym

    import iarc_gym  # noqa: F401  (registers the ids)

    return [k for k in gym.registry if k.startswith(NAMESPACE)]


def all_ids() -> list[str]:
    """The Gymnasium ids, then the PettingZoo envs."""
    return gym_ids() + list(PETTINGZOO_IDS)


def gif_path(env_id: str) -> Path:
    """Where the animation of ``env_id`` is kept (``scripts/render_env_gifs.py``)."""
    return DOCS / ASSETS / f"{slug(env_id)}.gif"


# --- docstrings as markdown --------------------------------------------------------------

_ROLE = re.compile(r":(?:class|mod|func|meth|data|attr|obj|exc):`~?([^`]+)`")
_DOC_REF = re.compile(r"`?\bdocs/([a-z0-9_]+)\.md\b`?")


def link_docs(text: str, prefix: str) -> str:
    """``docs/X.md`` mentions (in backticks or not) as links to the page X, relative to
    ``prefix`` (the linking page's folder, as seen from docs/: "" or "../")."""

    def sub(m: re.Match) -> str:
        name = m.group(1)
        if not (DOCS / f"{name}.md").exists():
            return m.group(0)
        return f"[docs/{name}.md]({prefix}{name}.md)"

    parts = re.split(r"(^```.*?^```)", text, flags=re.M | re.S)  # not in code blocks
    return "".join(p if p.startswith("```") else _DOC_REF.sub(sub, p) for p in parts)


def docstring_markdown(doc: str | None, prefix: str = "../") -> str:
    """A docstring as markdown: Sphinx roles as code, headings one level down (under the
    page's own), ``docs/X.md`` as links."""
    text = inspect.cleandoc(doc or "")

    def role(m: re.Match) -> str:
        target = re.sub(r"\s+", "", m.group(1))
        return f"`{target.split('.')[-1] if m.group(0).count('~') else target}`"

    text = _ROLE.sub(role, text)
    text = re.sub(r"^(#+) ", lambda m: "#" + m.group(1) + " ", text, flags=re.M)
    return link_docs(text, prefix)


# --- spaces, arguments, rewards ----------------------------------------------------------


def space_text(space) -> str:
    """A space in one line: a Box with equal bounds as Gymnasium prints it, else its shape,
    dtype and the range of its bounds (the layout table has every field's)."""
    import numpy as np
    from gymnasium import spaces

    if isinstance(space, spaces.Box):
        lo, hi = np.min(space.low), np.max(space.high)
        if np.all(space.low == lo) and np.all(space.high == hi):
            return f"Box({lo}, {hi}, {space.shape}, {space.dtype})"
        return f"Box(shape {space.shape}, {space.dtype}, bounds in [{lo}, {hi}] by field)"
    if isinstance(space, spaces.Dict):
        return "Dict(" + ", ".join(f"{k}: {space_text(v)}" for k, v in space.items()) + ")"
    return repr(space)


def _default_text(p: inspect.Parameter) -> str:
    if p.default is inspect.Parameter.empty:
        return "(required)"
    return f"`{p.default!r}`"


def _annotation_text(p: inspect.Parameter) -> str:
    a = p.annotation
    if a is inspect.Parameter.empty:
        return ""
    return f"`{a if isinstance(a, str) else getattr(a, '__name__', repr(a))}`".replace("|", "\\|")


def _parameters(cls, forwarded=None) -> list[inspect.Parameter]:
    """The named parameters of ``cls``, then, where it takes ``**kwargs`` and hands them
    to ``forwarded`` (a class), the keyword-only ones of ``forwarded``."""
    params = list(inspect.signature(cls).parameters.values())
    named = [p for p in params if p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)]
    if forwarded is not None and any(p.kind == p.VAR_KEYWORD for p in params):
        seen = {p.name for p in named}
        more = inspect.signature(forwarded).parameters.values()
        named += [p for p in more if p.kind == p.KEYWORD_ONLY and p.name not in seen]
    return named


_ARGS_HEAD = re.compile(r"^\s*(Args|Arguments|Keyword arguments):\s*$")
_ARG_LINE = re.compile(r"^(\s+)([A-Za-z_][A-Za-z0-9_, ]*):\s*(.*)$")


def arg_docs(*objs) -> dict[str, str]:
    """Each argument's text (what it is, its units and bounds) from the Google-style
    ``Args:`` sections of the docstrings of ``objs`` and of the classes they derive from
    (the first text of a name wins; ``x, y: ...`` documents both)."""
    out: dict[str, str] = {}
    for obj in objs:
        for c in getattr(obj, "__mro__", (obj,)):
            lines = inspect.cleandoc(getattr(c, "__doc__", None) or "").splitlines()
            inside, indent, names = False, None, []
            for line in lines:
                if _ARGS_HEAD.match(line):
                    inside, indent, names = True, None, []
                    continue
                if not inside:
                    continue
                if not line.strip():
                    names = []
                    continue
                m = _ARG_LINE.match(line)
                lead = len(line) - len(line.lstrip())
                if m and (indent is None or lead == indent):
                    indent = lead
                    names = [n.strip() for n in m.group(2).split(",")]
                    for n in names:
                        out.setdefault(n, m.group(3).strip())
                elif indent is not None and lead > indent and names:
                    for n in names:
                        if out.get(n) is not None and not out[n].endswith(line.strip()):
                            out[n] = (out[n] + " " + line.strip()).strip()
                elif lead <= (indent or 0):
                    inside = False
    return out


def arguments_table(cls, registered: dict, forwarded=None) -> str:
    """The keyword arguments of ``cls`` from its signature (the face's, for a task env:
    ``iarc_gym.envs.faces``; with those of ``forwarded``, where ``cls`` hands its
    ``**kwargs`` on), with the defaults the id is registered with and each one's text
    (meaning, units and bounds) from the docstrings' ``Args:`` sections."""
    docs = arg_docs(cls, getattr(cls, "task_class", None) or cls, forwarded or cls)
    reg_col = ["registered with"] if registered else []
    head = ["argument", "default", *reg_col, "type", "meaning and bounds"]
    rows = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for p in _parameters(cls, forwarded):
        name = p.name
        cells = [f"`{name}`", _default_text(p)]
        if registered:
            cells.append(f"`{registered[name]!r}`" if name in registered else "")
        text = docstring_markdown(docs.get(name, "")).replace("\n", " ").replace("|", "\\|")
        rows.append("| " + " | ".join(cells + [_annotation_text(p), text]) + " |")
    return "\n".join(rows)


def _sections(md: str) -> list[tuple[str, str]]:
    """(heading, body) of each level-2 section of a markdown page."""
    parts = re.split(r"^## (.+)$", md, flags=re.M)
    return [(parts[i].strip(), parts[i + 1]) for i in range(1, len(parts) - 1, 2)]


def reward_section(env_id: str) -> tuple[str, str] | None:
    """The section of docs/rewards.md whose heading names this id (or, for a PettingZoo
    env, names it in parentheses), as (heading, body); None when there is none."""
    name = env_id.removeprefix(NAMESPACE)
    page = (DOCS / "rewards.md").read_text()
    word = re.compile(rf"(?<![\w-]){re.escape(name)}(?![\w-])")
    for heading, body in _sections(page):
        if word.search(heading):
            return heading, body.strip()
    return None


def _anchor(heading: str) -> str:
    """Python-Markdown's toc anchor of a heading."""
    a = re.sub(r"[^\w\s-]", "", heading).strip().lower()
    return re.sub(r"[-\s]+", "-", a)


# --- the pages ---------------------------------------------------------------------------


def _example_gym(env_id: str) -> str:
    return textwrap.dedent(f"""\
        import gymnasium as gym

        import iarc_gym  # noqa: F401  (registers the ids)

        env = gym.make("{env_id}")
        obs, info = env.reset(seed=0)
        for _ in range(10):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            assert env.observation_space.contains(obs)
            if terminated or truncated:
                obs, info = env.reset()
        env.close()
        """)


def _example_pz(env_id: str) -> str:
    return textwrap.dedent(f"""\
        from iarc_gym.multiagent import {env_id}

        env = {env_id}.parallel_env()
        obs, infos = env.reset(seed=0)
        for _ in range(10):
            actions = {{a: env.action_space(a).sample() for a in env.agents}}
            obs, rewards, terminations, truncations, infos = env.step(actions)
            assert all(env.observation_space(a).contains(o) for a, o in obs.items())
        env.close()
        """)


def _describe(env_id: str):
    """(class, env, docstring, registration rows, example) of an id."""
    if env_id in PETTINGZOO_IDS:
        mod = importlib.import_module(f"iarc_gym.multiagent.{env_id}")
        env = mod.parallel_env()
        agent = env.possible_agents[0]
        rows = [
            ("agents", ", ".join(f"`{a}`" for a in env.possible_agents)),
            (f"action space (each; `{agent}`)", f"`{space_text(env.action_space(agent))}`"),
            (
                f"observation space (each; `{agent}`)",
                f"`{space_text(env.observation_space(agent))}`",
            ),
            ("state space", f"`{space_text(env.state_space)}`"),
            ("import", f"`from iarc_gym.multiagent import {env_id}`"),
            ("API", "PettingZoo `parallel_env()`; `env()` is the AEC form"),
        ]
        return type(env), env, mod.__doc__, rows, _example_pz(env_id), {}, type(env.core)
    import gymnasium as gym

    import iarc_gym  # noqa: F401

    spec = gym.registry[env_id]
    mod, _, name = spec.entry_point.partition(":")
    cls = getattr(importlib.import_module(mod), name)
    env = gym.make(env_id)
    rows = [
        ("action space", f"`{space_text(env.action_space)}`"),
        ("observation space", f"`{space_text(env.observation_space)}`"),
        ("import", f'`gym.make("{env_id}")`'),
        ("entry point", f"`{spec.entry_point}`"),
    ]
    if spec.vector_entry_point:
        rows.append(("vector entry point", f"`{spec.vector_entry_point}`"))
    if spec.kwargs:
        rows.append(("registered with", ", ".join(f"`{k}={v!r}`" for k, v in spec.kwargs.items())))
    if spec.max_episode_steps:
        rows.append(("max_episode_steps", f"{spec.max_episode_steps}"))
    return cls, env, cls.__doc__, rows, _example_gym(env_id), dict(spec.kwargs), None


def render_page(env_id: str) -> EnvPage:
    """The page of one id (the env is built once, to read its spaces and layout)."""
    cls, env, doc, rows, example, registered, forwarded = _describe(env_id)
    layout = getattr(getattr(env, "unwrapped", env), "layout", None)
    draws = "rgb_array" in env.metadata.get("render_modes", [])
    env.close()
    out = [f"# {env_id}", ""]
    summary = inspect.cleandoc(doc or "").split("\n\n")[0].replace("\n", " ")
    out += [_ROLE.sub(lambda m: f"`{m.group(1)}`", summary), ""]
    gif = gif_path(env_id)
    if gif.exists():
        out += [f"![{env_id}, flown by a policy](../{ASSETS}/{gif.name})", ""]
        caption = gif.with_suffix(".txt")
        if caption.exists():
            out += [
                f"*{caption.read_text().strip()} The colours: "
                "[Rendering and legend](../rendering.md).*",
                "",
            ]
    elif draws:
        out += ["*No animation yet: `python scripts/render_env_gifs.py` renders it.*", ""]
    else:
        out += [
            '*This env draws nothing (it has no `render_mode="rgb_array"`), so it has no '
            "animation; `world_state()` gives its state.*",
            "",
        ]
    out += ["| | |", "| --- | --- |"]
    out += [f"| {k} | {v} |" for k, v in rows]
    out += [
        "",
        "## Quick example",
        "",
        "Run by the documentation build: a failing example fails it.",
        "",
        "```python",
        example.rstrip(),
        "```",
        "",
    ]
    if layout is not None:
        out += [
            "## Observation layout",
            "",
            f"{layout.size} values, in this order (`env.unwrapped.layout`, "
            "`iarc_gym.layout.ObsLayout`; `layout.value(obs, name)` reads a field in "
            "SI units: the value times its scale).",
            "",
            layout.table(),
            "",
        ]
    out += [
        "## Keyword arguments",
        "",
        f"From the signature of `{cls.__module__}.{cls.__name__}`"
        + (f" and of `{forwarded.__name__}`, which takes the others" if forwarded else "")
        + "; an unknown keyword is a `TypeError` that lists the valid ones.",
        "",
        arguments_table(cls, registered, forwarded),
        "",
    ]
    section = reward_section(env_id)
    out += ["## Reward terms", ""]
    if section is None:
        out += [
            "[docs/rewards.md](../rewards.md) has no section of its own for this id; "
            "the class docstring's *Rewards* below gives them.",
            "",
        ]
    else:
        heading, body = section
        body = re.sub(r"^(#+) ", lambda m: "#" + m.group(1) + " ", body, flags=re.M)
        out += [
            f'From [docs/rewards.md, "{heading}"](../rewards.md#{_anchor(heading)}):',
            "",
            link_docs(body, "../"),
            "",
        ]
    owner = cls.__module__ if env_id in PETTINGZOO_IDS else f"{cls.__module__}.{cls.__name__}"
    out += ["## Specification", "", f"The docstring of `{owner}`.", "", docstring_markdown(doc), ""]
    return EnvPage(env_id, slug(env_id), "\n".join(out), example)


def overview_page(pages: list[EnvPage]) -> str:
    """envs/index.md: every id with its summary line."""
    out = [
        "# Environments",
        "",
        "One page per registered id, generated from the code by "
        "`scripts/gen_env_pages.py` at every build (an id registered in "
        "`iarc_gym/__init__.py` gets its page with nothing else to write). "
        "The colours of the animations: [the legend](../rendering.md).",
        "",
        "| id | summary |",
        "| --- | --- |",
    ]
    for p in pages:
        summary = p.markdown.split("\n")[2].replace("|", "\\|")
        out.append(f"| [`{p.env_id}`]({p.slug}.md) | {summary} |")
    return "\n".join(out) + "\n"


def run_example(page: EnvPage) -> None:
    """Run a page's quick example; an exception names the page."""
    try:
        exec(compile(page.example, f"<{page.path} example>", "exec"), {"__name__": "__example__"})
    except Exception as e:
        raise RuntimeError(f"the example of {page.path} ({page.env_id}) failed: {e!r}") from e


def all_pages() -> list[EnvPage]:
    return [render_page(i) for i in all_ids()]


# --- the MkDocs hook ---------------------------------------------------------------------

_PAGES: list[EnvPage] = []


def on_config(config):
    """Generate the pages and put them in the navigation's "Environments" section."""
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    _PAGES[:] = all_pages()
    entries = [{"Overview": "envs/index.md"}] + [{p.env_id: p.path} for p in _PAGES]
    nav = config.get("nav") or []
    for i, item in enumerate(nav):
        if isinstance(item, dict) and NAV_SECTION in item:
            nav[i] = {NAV_SECTION: entries}
            break
    else:
        nav.append({NAV_SECTION: entries})
    config["nav"] = nav
    return config


def on_files(files, config):
    """Add the generated pages to the build, after running their examples."""
    from mkdocs.structure.files import File

    for p in _PAGES:
        run_example(p)
        files.append(File.generated(config, p.path, content=p.markdown))
    files.append(File.generated(config, "envs/index.md", content=overview_page(_PAGES)))
    return files


_README = '--8<-- "README.md"'


def on_page_markdown(markdown, page, config, files):
    """The home page includes README.md (its snippet line), with the README's
    ``docs/X.md`` mentions as links to the pages."""
    if page.file.src_uri == "index.md" and _README in markdown:
        readme = (ROOT / "README.md").read_text().replace("](docs/", "](")
        return markdown.replace(_README, link_docs(readme, ""))
    return markdown


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, required=True, help="folder to write the pages in")
    ap.add_argument("--run-examples", action="store_true", help="run each page's example")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    pages = all_pages()
    args.out.mkdir(parents=True, exist_ok=True)
    for p in pages:
        if args.run_examples:
            run_example(p)
        (args.out / f"{p.slug}.md").write_text(p.markdown)
    (args.out / "index.md").write_text(overview_page(pages))
    print(f"{len(pages)} pages in {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
