"""The wheel carries the shipped policies: ``policies/`` at the top of the repository is
packaged as ``iarc_gym/policies/``, so that ``agents.make(name, env)`` works from an
installed wheel, with no checkout beside it (``pyproject.toml``)."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

IN_THE_WHEEL = r"""
import json, sys
from pathlib import Path
import iarc_gym
from iarc_gym.agents import learned
out = dict(module=iarc_gym.__file__, shipped=str(learned.shipped_dir()),
           names=learned.shipped_names())
try:
    import gymnasium as gym
    from iarc_gym import agents
    env = gym.make("iarc_gym/Intercept-v0")
    obs, _ = env.reset(seed=0)
    out["action"] = [float(x) for x in agents.make("ppo_intercept", env)(obs)]
except ImportError as e:
    out["skip"] = str(e)
print(json.dumps(out))
"""


def test_the_package_list_names_every_package_of_the_source():
    block = re.search(r"^packages = \[(.*?)\]", (ROOT / "pyproject.toml").read_text(), re.S | re.M)
    listed = set(re.findall(r'"([\w.]+)"', block.group(1)))
    found = {
        ".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "iarc_gym").rglob("__init__.py")
    }
    assert listed == found | {"iarc_gym.policies"}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    # built from a copy of what the wheel is made of: a build in the checkout would leave
    # build/ and *.egg-info there
    src = tmp_path_factory.mktemp("src")
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    for name in ("iarc_gym", "policies"):
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
    out = tmp_path_factory.mktemp("wheel")
    done = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(out), str(src)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    (path,) = out.glob("iarc_gym-*.whl")
    return path


def test_the_wheel_holds_every_shipped_file(wheel):
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
    shipped = [
        p for p in (ROOT / "policies").rglob("*") if p.is_file() and p.name != ".gitattributes"
    ]
    assert shipped
    for p in shipped:
        assert f"iarc_gym/policies/{p.relative_to(ROOT / 'policies').as_posix()}" in names


def test_a_shipped_policy_loads_by_name_from_the_installed_wheel(wheel, tmp_path):
    venv = tmp_path / "fresh"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    python = venv / "bin" / "python"
    # The dependencies come from this environment's site-packages, as plain folders on
    # the path: its .pth files (this checkout's editable install among them) are not read.
    site = Path(
        subprocess.check_output(
            [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], text=True
        ).strip()
    )
    deps = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (site / "deps.pth").write_text("".join(f"{d}\n" for d in sorted(deps)))
    subprocess.run(
        [python, "-m", "pip", "install", "--quiet", "--no-deps", str(wheel)],
        check=True,
        timeout=600,
    )
    done = subprocess.run(
        [python, "-c", IN_THE_WHEEL], cwd=tmp_path, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-3000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert Path(out["module"]).is_relative_to(site)  # not this checkout
    assert Path(out["shipped"]) == site / "iarc_gym" / "policies"
    want = sorted(p.name for p in (ROOT / "policies").iterdir() if (p / "card.json").is_file())
    assert out["names"] == want
    if "skip" in out:
        pytest.skip(out["skip"])
    assert len(out["action"]) == 3 and all(-1 <= a <= 1 for a in out["action"])
