"""The manifest of an ``iarc-gym tune`` run: ``OUT/manifest.json`` holds the SHA-256 of
every file of the Tune experiment (``OUT/trials/``) that Ray unpickles when it resumes
it, signed with a key of this user's (HMAC-SHA256), so that ``tune`` resumes only a
folder it wrote itself (docs/training.md, "Resuming a search").

What Ray's ``Tuner.restore`` and the resumed run read with pickle (Ray 2.x:
``tune/impl/tuner_internal.py``, ``tune/execution/tune_controller.py``,
``tune/experiment/trial.py``): ``tuner.pkl`` (the tuner: the trainable, the search
space, the run's configuration), the newest ``experiment_state-*.json`` (each trial's
state, with cloudpickled fields), and every ``.json`` and ``.pkl`` at the top of the
experiment folder, which the resume copies and hands to the search algorithm and the
callbacks (``searcher-state-*.pkl``, ``basic-variant-state-*.json``, ...); below it,
each trial's ``params.pkl`` and ``error.pkl``. :func:`restore_files` lists those: every
``.pkl`` anywhere in the folder and every ``.json`` at its top. One that is not in the
manifest, or differs from it, is refused.

The trials' checkpoints (``checkpoint_*/``) are no pickles of Ray's, but ``OUT/best`` is
copied from one, and a later step loads that model: the manifest lists them as well
(:func:`checkpoint_files`). A trial writes its checkpoint before the run's next refresh,
so a run killed in between leaves one the manifest does not know: that is no reason to
refuse the resume, but such a checkpoint (or one that differs) is marked unverified in
the manifest from then on (:func:`unverified_files`), and ``OUT/best`` is never copied
from it.

The key (32 random bytes, hex) is kept in ``$IARC_GYM_KEY_FILE``, else
``$XDG_CONFIG_HOME/iarc-gym/run.key``, else ``~/.config/iarc-gym/run.key``, made on first
use, readable by its owner only. A manifest that anyone could rewrite would bless any
folder; one signed with this key is one this user's ``tune`` wrote. A run copied from
another machine or user therefore resumes only with ``--trust-model``.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import os
import secrets
import time
from pathlib import Path
from typing import Any

__all__ = [
    "MANIFEST",
    "EXPERIMENT",
    "KEY_ENV",
    "key_path",
    "restore_files",
    "checkpoint_files",
    "unverified_files",
    "write_manifest",
    "check_manifest",
    "ManifestRefresher",
    "ManifestCallback",
]

MANIFEST = "manifest.json"
"""The manifest's name in a run's folder ``OUT``."""

EXPERIMENT = "trials"
"""The Tune experiment's folder in ``OUT``."""

KEY_ENV = "IARC_GYM_KEY_FILE"
"""The environment variable that names the key file (default: module docstring)."""

FORMAT = 1


def key_path() -> Path:
    """Where this user's key is kept (module docstring)."""
    if os.environ.get(KEY_ENV):
        return Path(os.environ[KEY_ENV])
    base = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(base) / "iarc-gym" / "run.key"


def _key(create: bool) -> bytes | None:
    """This user's key; made (owner-only) when ``create`` and missing, else None."""
    path = key_path()
    try:
        text = path.read_text().strip()
    except FileNotFoundError:
        if not create:
            return None
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        except FileExistsError:  # made meanwhile by another run
            return _key(create=False)
        with os.fdopen(fd, "w") as f:
            f.write(secrets.token_hex(32) + "\n")
        text = path.read_text().strip()
    if len(text) < 32:
        raise ValueError(f"the key file {path} is damaged; remove it to make a new one")
    return text.encode()


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def restore_files(experiment: Path) -> list[Path]:
    """The files of the Tune experiment folder ``experiment`` that a resume reads with
    pickle (module docstring), sorted: every ``.pkl`` in it or below it, and every
    ``.json`` at its top."""
    experiment = Path(experiment)
    if not experiment.is_dir():
        return []
    found = {p for p in experiment.rglob("*.pkl") if p.is_file()}
    found |= {p for p in experiment.glob("*.json") if p.is_file()}
    return sorted(found)


def checkpoint_files(experiment: Path) -> list[Path]:
    """The files of the trials' checkpoints (``*/checkpoint_*/``) in ``experiment`` that
    are not already :func:`restore_files`, sorted."""
    experiment = Path(experiment)
    strict = set(restore_files(experiment))
    found = set()
    for ckpt in experiment.glob("*/checkpoint_*"):
        if ckpt.is_dir():
            found |= {p for p in ckpt.rglob("*") if p.is_file() and p not in strict}
    return sorted(found)


def _sign(key: bytes, body: dict[str, Any]) -> str:
    text = json.dumps(body, sort_keys=True, separators=(",", ":")).encode()
    return hmac.new(key, text, hashlib.sha256).hexdigest()


def _signed(out: Path) -> dict[str, Any] | None:
    """The manifest of ``out`` if it is one signed with this user's key, else None."""
    try:
        data = json.loads((out / MANIFEST).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    key = _key(create=False)
    if not isinstance(data, dict) or key is None:
        return None
    body = {k: v for k, v in data.items() if k != "hmac"}
    if not hmac.compare_digest(str(data.get("hmac", "")), _sign(key, body)):
        return None
    return data


def unverified_files(out: str | Path) -> set[str]:
    """The checkpoint files (relative to ``out``, '/'-separated) that ``out``'s signed
    manifest marks unverified (module docstring); none without a signed manifest."""
    data = _signed(Path(out)) or {}
    return {str(r) for r in data.get("unverified", ()) if isinstance(r, str)}


def write_manifest(out: str | Path, unverified=()) -> Path:
    """Write ``OUT/manifest.json``: the SHA-256 of each of :func:`restore_files` and
    :func:`checkpoint_files` of ``OUT/trials`` now, signed with this user's key (made if
    missing). The checkpoint files the last signed manifest marked unverified, and those
    of ``unverified``, are listed as unverified while they exist, not with their hash.
    Written to a temporary file and renamed, so a run killed meanwhile leaves the last
    whole one. Returns its path."""
    out = Path(out)
    exp = out / EXPERIMENT
    keep = unverified_files(out) | {str(r) for r in unverified}
    keep = {r for r in keep if (out / r).is_file()}
    body = {
        "format": FORMAT,
        "experiment": EXPERIMENT,
        "files": {p.relative_to(out).as_posix(): _sha256(p) for p in restore_files(exp)},
        "checkpoints": {
            rel: _sha256(p)
            for p in checkpoint_files(exp)
            if (rel := p.relative_to(out).as_posix()) not in keep
        },
        "unverified": sorted(keep),
    }
    data = {**body, "hmac": _sign(_key(create=True), body)}
    path = out / MANIFEST
    tmp = out / f".{MANIFEST}.tmp"
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    os.replace(tmp, path)
    return path


def check_manifest(out: str | Path) -> list[str]:
    """Check ``OUT/manifest.json`` before a resume: it must be signed with this user's
    key and list every file of :func:`restore_files` of ``OUT/trials`` with its SHA-256
    (a listed file that is gone is nothing Ray can read); otherwise a one-line
    ``ValueError`` names the file that is not listed or changed. Returns the checkpoint
    files (relative to ``OUT``) that the manifest does not vouch for: not listed,
    changed, or marked unverified. Reads no file with pickle."""
    out = Path(out)
    path = out / MANIFEST
    hint = (
        "resume only a run this user's iarc-gym tune wrote, or pass --trust-model "
        "if you trust the folder (Ray unpickles its files: they can run code)"
    )
    if not path.is_file():
        raise ValueError(
            f"{out} has no {MANIFEST}, so nothing says iarc-gym tune wrote its trials; {hint}"
        )
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{path} cannot be read ({e}); {hint}") from None
    if not isinstance(data, dict) or not isinstance(data.get("files"), dict):
        raise ValueError(f"{path} is not a manifest of iarc-gym tune; {hint}")
    if _signed(out) is None:
        raise ValueError(f"{path} is not signed with this user's key ({key_path()}); {hint}")
    if data.get("experiment") != EXPERIMENT or data.get("format") != FORMAT:
        raise ValueError(f"{path} is of another format; {hint}")
    want = data["files"]
    have = {p.relative_to(out).as_posix(): p for p in restore_files(out / EXPERIMENT)}
    extra = sorted(set(have) - set(want))
    if extra:
        raise ValueError(f"{out / extra[0]} is not in {path}; {hint}")
    for rel, digest in sorted(want.items()):
        if rel in have and _sha256(have[rel]) != digest:
            raise ValueError(f"{out / rel} changed since {path} was written; {hint}")
    listed = data.get("checkpoints") if isinstance(data.get("checkpoints"), dict) else {}
    marked = set(data.get("unverified") or ())
    doubtful = []
    for p in checkpoint_files(out / EXPERIMENT):
        rel = p.relative_to(out).as_posix()
        if rel in marked or listed.get(rel) != _sha256(p):
            doubtful.append(rel)
    return doubtful


class ManifestRefresher:
    """Rewrites the manifest of a running search when a file of :func:`restore_files` or
    :func:`checkpoint_files` changed (size or modification time), at most every
    ``period`` seconds unless forced: Ray saves the experiment's state as the run goes
    (then uploads it to ``OUT/trials`` in the background), so refreshing after each of
    its steps keeps the manifest of a run killed mid-way current but for the last
    moments."""

    def __init__(self, out: str | Path, period: float = 1.0) -> None:
        self.out = Path(out)
        self.period = float(period)
        self._last = -float("inf")
        self._stamp: tuple | None = None

    def _signature(self) -> tuple:
        sig = []
        exp = self.out / EXPERIMENT
        for p in restore_files(exp) + checkpoint_files(exp):
            try:
                st = p.stat()
            except FileNotFoundError:
                continue
            sig.append((str(p), st.st_size, st.st_mtime_ns))
        return tuple(sig)

    def refresh(self, force: bool = False) -> bool:
        """Rewrite the manifest if a file changed (always with ``force``); whether it did."""
        now = time.monotonic()
        if not force and now - self._last < self.period:
            return False
        self._last = now
        sig = self._signature()
        if not force and sig == self._stamp:
            return False
        write_manifest(self.out)
        self._stamp = sig
        return True


try:
    from ray.tune import Callback as _TuneCallback
except ImportError:  # no Ray: nothing runs a search, so nothing needs the callback
    _TuneCallback = object


class ManifestCallback(_TuneCallback):
    """A Ray Tune callback that keeps ``OUT/manifest.json`` current
    (:class:`ManifestRefresher`): after each step of the run's loop (throttled) and at
    its end. It finds ``OUT`` from the trials' experiment folder, so a moved run's
    manifest is written where the run now is; it holds no key and no path (Ray pickles
    it into ``tuner.pkl``)."""

    def __init__(self, period: float = 1.0) -> None:
        self.period = float(period)
        self._refresher: ManifestRefresher | None = None

    def __getstate__(self):
        return {"period": self.period, "_refresher": None}

    def _refresh(self, trials, force: bool) -> None:
        if not trials:
            return
        exp = Path(trials[0].storage.experiment_fs_path)
        if exp.name != EXPERIMENT or not exp.is_dir():
            return
        if self._refresher is None or self._refresher.out != exp.parent:
            self._refresher = ManifestRefresher(exp.parent, self.period)
        self._refresher.refresh(force=force)

    def on_step_end(self, iteration, trials, **info) -> None:
        self._refresh(trials, force=False)

    def on_experiment_end(self, trials, **info) -> None:
        self._refresh(trials, force=True)
