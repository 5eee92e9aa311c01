"""The benchmark's chunks (:mod:`iarc_gym.evaluation.backends`): their grid of episode
indices (:func:`plan_chunks`) and their files under ``OUT/chunks/``, each with its hash,
read back only when it matches (:class:`ChunkStore`; docs/benchmark.md)."""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

DEFAULT_CHUNK_SIZE = 32
"""Episodes per chunk: enough to fill one batched env, few enough that 2,000 episodes make
dozens of chunks to share out."""


@dataclass(frozen=True)
class Chunk:
    """One piece of work: ``policy`` on ``seeds`` (consecutive seeds of one seed set), the
    first of which is episode ``first_index`` of the set."""

    policy: str
    first_index: int
    seeds: tuple[int, ...]

    @property
    def name(self) -> str:
        """The chunk's file name: its first and last episode indices."""
        return f"{self.first_index:06d}-{self.first_index + len(self.seeds) - 1:06d}.csv"


def plan_chunks(
    policies: Sequence[str],
    seeds: Sequence[int],
    size: int = DEFAULT_CHUNK_SIZE,
    done: set[tuple[str, int]] | frozenset = frozenset(),
) -> list[Chunk]:
    """The chunks that run ``policies`` on ``seeds`` (the first ``len(seeds)`` seeds of a
    seed set, so seed ``seeds[i]`` is episode ``i``), leaving out the (policy, seed) pairs
    in ``done``: for each policy in order, each block ``[k * size, (k + 1) * size)`` of
    episode indices gives one chunk per run of consecutive seeds not yet done."""
    if isinstance(size, bool) or not isinstance(size, int) or size < 1:
        raise ValueError(f"the chunk size must be an int >= 1, got {size!r}")
    seeds = [int(s) for s in seeds]
    if seeds and seeds != list(range(seeds[0], seeds[0] + len(seeds))):
        raise ValueError("plan_chunks takes the consecutive seeds of a seed set")
    out: list[Chunk] = []
    for p in policies:
        for start in range(0, len(seeds), size):
            run: list[int] = []
            for i in range(start, min(start + size, len(seeds))):
                if (p, seeds[i]) in done:
                    if run:
                        out.append(Chunk(p, run[0], tuple(seeds[j] for j in run)))
                    run = []
                else:
                    run.append(i)
            if run:
                out.append(Chunk(p, run[0], tuple(seeds[j] for j in run)))
    return out


def _slug(policy: str) -> str:
    """A folder name for ``policy`` (a name, or a model file's path)."""
    s = re.sub(r"[^A-Za-z0-9_.-]", "_", policy)
    if s == policy and len(s) <= 64 and not s.startswith("."):
        return s
    return f"{s.strip('._')[-40:]}-{hashlib.sha256(policy.encode()).hexdigest()[:10]}"


CHUNK_FORMAT = 1
"""The version of the chunk files' layout, part of every chunk's hash."""


_CHUNK_NAME = re.compile(r"(\d{6,})-(\d{6,})\.csv")


_PARSE = {int: int, float: float, str: str}
"""How a column of each type is read back from its text (``int("3.0")`` is refused)."""


class ChunkStore:
    """The chunk files of a benchmark: ``root/<policy>/<first>-<last>.csv`` (the header
    ``fields`` and the rows of one chunk) and beside it ``<first>-<last>.json``, its hash.

    The hash is the SHA-256 of the chunk's description (the policy, its first episode
    index and seeds, the columns, the benchmark's ``settings`` and :data:`CHUNK_FORMAT`)
    followed by the CSV file's bytes; the JSON file holds the description and the hash.
    :meth:`load` uses a chunk only when the hash computed from this run's description
    and the file's bytes equals the stored one and every row reads back as its seed's
    row with values of the columns' ``types``; any other chunk (edited, cut short,
    another chunk's file, other seeds, settings or columns, no hash) is returned as
    rejected, with the reason, and never used. Both files are written aside and renamed
    into place, the CSV first, so an interrupted write leaves no chunk whose hash
    matches half of its rows. ``base`` is the first seed of the seed set: a chunk's
    episode i has seed ``base + i``.
    """

    def __init__(
        self,
        root: Path | str,
        fields: Sequence[str],
        *,
        settings: dict | None = None,
        types: dict[str, type] | None = None,
        base: int = 0,
    ) -> None:
        self.root, self.fields = Path(root), list(fields)
        self.settings = dict(settings or {})
        self.types = {k: types.get(k, str) for k in self.fields} if types else {}
        self.base = int(base)
        self.ignored: list[str] = []

    def path(self, chunk: Chunk) -> Path:
        return self.root / _slug(chunk.policy) / chunk.name

    @staticmethod
    def hash_path(path: Path) -> Path:
        """The hash file of the chunk file ``path``."""
        return path.with_suffix(".json")

    def _description(self, chunk: Chunk) -> dict:
        return {
            "format": CHUNK_FORMAT,
            "policy": chunk.policy,
            "first_index": chunk.first_index,
            "seeds": [int(s) for s in chunk.seeds],
            "columns": self.fields,
            "settings": self.settings,
        }

    @staticmethod
    def _digest(description: dict, data: bytes) -> str:
        h = hashlib.sha256(json.dumps(description, sort_keys=True).encode())
        h.update(b"\n")
        h.update(data)
        return h.hexdigest()

    def _bad_value(self, row: dict) -> str | None:
        """The first column of ``row`` (as text) that does not read as its type."""
        for k, kind in self.types.items():
            v = row.get(k)
            try:
                if v is None:
                    raise ValueError
                _PARSE.get(kind, str)(v)
            except ValueError:
                return f"{k} {v!r} is not {'an' if kind is int else 'a'} {kind.__name__}"
        return None

    def write(self, chunk: Chunk, rows: Sequence[dict]) -> Path:
        """Store the rows of ``chunk`` with its hash (``ValueError`` when they are not
        its seeds', or hold a value that does not read back as its column's type)."""
        got = [(r["policy"], int(r["seed"])) for r in rows]
        if got != [(chunk.policy, s) for s in chunk.seeds]:
            raise ValueError(f"the rows of chunk {chunk.policy} {chunk.name} are not its seeds")
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=self.fields)
        writer.writeheader()
        writer.writerows(rows)
        data = buf.getvalue().encode("utf-8")
        if self.types:
            for r in csv.DictReader(io.StringIO(buf.getvalue(), newline="")):
                bad = self._bad_value(r)
                if bad:
                    raise ValueError(f"chunk {chunk.policy} {chunk.name}: {bad}")
        description = self._description(chunk)
        record = {**description, "rows": len(rows), "sha256": self._digest(description, data)}
        path = self.path(chunk)
        path.parent.mkdir(parents=True, exist_ok=True)
        tag = f".tmp{os.getpid()}"
        tmp, tmp_hash = path.with_suffix(tag), path.with_suffix(".json" + tag)
        tmp.write_bytes(data)
        tmp_hash.write_text(json.dumps(record) + "\n", encoding="utf-8")
        os.replace(tmp, path)
        os.replace(tmp_hash, self.hash_path(path))
        return path

    def _chunk_of(self, policy: str, name: str) -> Chunk | None:
        m = _CHUNK_NAME.fullmatch(name)
        if m is None:
            return None
        a, b = int(m[1]), int(m[2])
        c = Chunk(policy, a, tuple(range(self.base + a, self.base + b + 1)))
        return c if b >= a and c.name == name else None

    def _why(self, stored, description: dict, data: bytes) -> str:
        """Why a chunk file ``data`` with the hash file ``stored`` does not match this
        run's ``description``: what differs between them, else what its rows show."""
        if not isinstance(stored, dict) or "sha256" not in stored:
            return "an unreadable hash file"
        for key, what in (
            ("format", "written by another version"),
            ("policy", "written for another policy"),
            ("first_index", "written for other episodes"),
            ("seeds", "written for other seeds"),
            ("columns", "written with other columns"),
            ("settings", "written with other settings"),
        ):
            if stored.get(key) != description[key]:
                return what
        if not data.endswith(b"\n"):
            return "it is cut short"
        try:
            rows = list(csv.reader(io.StringIO(data.decode("utf-8"), newline="")))
        except (UnicodeDecodeError, csv.Error):
            return "it is not the CSV it was"
        want = [[description["policy"], str(s)] for s in description["seeds"]]
        if len(rows) - 1 < len(want):
            return "it has rows missing"
        pi, si = self.fields.index("policy"), self.fields.index("seed")
        if [[r[pi], r[si]] if len(r) > max(pi, si) else r for r in rows[1:]] != want:
            return "it holds another chunk's rows"
        return "its rows were changed"

    def _read(self, chunk: Chunk, path: Path) -> tuple[list[dict] | None, str]:
        """(rows, "") of a chunk file that matches its hash, else (None, why not)."""
        try:
            data = path.read_bytes()
        except OSError as e:
            return None, f"cannot be read ({e.strerror or e})"
        try:
            stored = json.loads(self.hash_path(path).read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None, "has no hash"
        except (OSError, ValueError):
            stored = None
        description = self._description(chunk)
        if not isinstance(stored, dict) or stored.get("sha256") != self._digest(description, data):
            return None, f"does not match its hash ({self._why(stored, description, data)})"
        try:
            reader = csv.DictReader(io.StringIO(data.decode("utf-8"), newline=""))
            rows = list(reader)
        except (UnicodeDecodeError, csv.Error) as e:
            return None, f"does not read as CSV ({e})"
        if reader.fieldnames != self.fields:
            return None, "has other columns than this benchmark's rows"
        if [(r["policy"], r["seed"]) for r in rows] != [
            (chunk.policy, str(s)) for s in chunk.seeds
        ]:
            return None, "holds other episodes than its name says"
        for r in rows:
            bad = "a row has more cells than columns" if None in r else self._bad_value(r)
            if bad:
                return None, f"holds a value that does not read back ({bad})"
        return rows, ""

    def load(self, policies: Sequence[str]) -> tuple[list[dict], list[tuple[str, str]]]:
        """The rows of ``policies``' chunks that match their hashes, as strings, and the
        chunks rejected: (name, why), name relative to ``root``. CSV files not named as
        chunks (``FIRST-LAST.csv``) are left alone and listed in :attr:`ignored`; files
        of an interrupted write (``*.tmp<pid>``) are removed. ``ValueError`` for a
        (policy, seed) stored in two valid chunks."""
        self.ignored: list[str] = []
        out: list[dict] = []
        rejected: list[tuple[str, str]] = []
        seen: dict[tuple[str, str], str] = {}
        for policy in dict.fromkeys(policies):
            folder = self.root / _slug(policy)
            if not folder.is_dir():
                continue
            for left in folder.glob("*.tmp*"):
                if re.fullmatch(r".*\.tmp\d+", left.name):
                    left.unlink(missing_ok=True)
            for path in sorted(folder.glob("*.csv")):
                name = f"{folder.name}/{path.name}"
                chunk = self._chunk_of(policy, path.name)
                if chunk is None:
                    self.ignored.append(name)
                    continue
                rows, why = self._read(chunk, path)
                if rows is None:
                    rejected.append((name, why))
                    continue
                for r in rows:
                    key = (r["policy"], r["seed"])
                    if key in seen:
                        raise ValueError(
                            f"{r['policy']} seed {r['seed']} is stored twice: in "
                            f"{seen[key]} and {name}"
                        )
                    seen[key] = name
                out += rows
        return out, rejected

    def discard(self, name: str) -> None:
        """Remove the chunk file ``name`` (as :meth:`load` names it) and its hash."""
        path = self.root / name
        path.unlink(missing_ok=True)
        self.hash_path(path).unlink(missing_ok=True)

    def rows(self, policies: Sequence[str] | None = None) -> list[dict]:
        """The rows of the valid chunks of ``policies`` (default: every policy folder
        whose name is its policy's), as strings; rejected chunks are left out."""
        if policies is None:
            policies = sorted(p.name for p in self.root.glob("*") if p.is_dir())
        return self.load(policies)[0]
