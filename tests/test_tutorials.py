"""Every tutorial's code, docs/tutorials/*.py, runs as a script (docs/tutorials/index.md):
in a fresh process, in an empty folder, with the small budgets of
``IARC_GYM_TUTORIAL_SMALL=1``. A script that imports a module of an extra that is not
installed skips, naming the extra. The pages include their code by snippet sections, and
every section a page names exists in its script."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from extras import EXTRA_OF, needs

ROOT = Path(__file__).resolve().parents[1]
TUTORIALS = ROOT / "docs" / "tutorials"
SCRIPTS = sorted(TUTORIALS.glob("*.py"))
SNIPPET = re.compile(r'^--8<-- "(docs/tutorials/[\w.]+\.py)(?::(\w+))?"$', re.M)
TIMEOUT_S = 600


def test_there_are_tutorial_scripts_and_each_page_includes_existing_sections():
    assert len(SCRIPTS) >= 6
    included = set()
    for page in TUTORIALS.glob("*.md"):
        for path, section in SNIPPET.findall(page.read_text()):
            script = ROOT / path
            assert script.exists(), (page.name, path)
            included.add(script)
            if section:
                text = script.read_text()
                assert f"# --8<-- [start:{section}]" in text, (page.name, path, section)
                assert f"# --8<-- [end:{section}]" in text, (page.name, path, section)
    assert included == set(SCRIPTS), "a script no page shows"


@pytest.mark.parametrize("script", SCRIPTS, ids=[s.stem for s in SCRIPTS])
def test_tutorial_runs(script, tmp_path):
    code = script.read_text()
    for module in sorted(EXTRA_OF, key=len, reverse=True):
        if re.search(rf"^\s*(from|import) {re.escape(module)}\b", code, re.M):
            needs(module)
    env = {**os.environ, "IARC_GYM_TUTORIAL_SMALL": "1", "MPLBACKEND": "Agg"}
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    run = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
    )
    assert run.returncode == 0, f"{script.name} failed:\n{run.stdout[-4000:]}\n{run.stderr[-4000:]}"
    assert run.stdout.strip(), f"{script.name} printed nothing"
