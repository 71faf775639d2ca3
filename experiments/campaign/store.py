"""Campaign results on disk: one JSON file per finished run, written atomically.

Layout under the results directory (``results/<profile>/`` by default)::

    runs/<key with '/' as '__'>.json   one record per finished run (source of truth)
    runs.jsonl                         every record, one a line (rebuilt atomically)

A run counts as done when its record file exists: an interrupted campaign
resumes by skipping those keys.  Every file is written to a temporary name in
the same directory and renamed over the target (``os.replace``), so a reader
never sees half a file and a crash never leaves a truncated record.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

Record = dict[str, Any]


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that readers see the old or the new file, never a part."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def record_filename(key: str) -> str:
    """The file name of a run key (keys contain ``/``; ``:`` is kept)."""
    safe = key.replace("/", "__").replace(" ", "_")
    return safe + ".json"


class Store:
    """The records of one campaign directory."""

    def __init__(self, directory: Path):
        self.directory = directory
        self.runs_dir = directory / "runs"

    def path_of(self, key: str) -> Path:
        return self.runs_dir / record_filename(key)

    def save(self, record: Record) -> None:
        """Store one finished run (atomically)."""
        atomic_write_text(self.path_of(record["key"]), json.dumps(record, indent=1, sort_keys=True) + "\n")

    def load(self) -> list[Record]:
        """Every stored record, sorted by key; unreadable files are ignored."""
        out: list[Record] = []
        if not self.runs_dir.is_dir():
            return out
        for p in sorted(self.runs_dir.glob("*.json")):
            try:
                rec = json.loads(p.read_text(encoding="utf-8"))
            except (OSError, json.JSONDecodeError):
                continue
            if isinstance(rec, dict) and "key" in rec:
                out.append(rec)
        return sorted(out, key=lambda r: r["key"])

    def done_keys(self, *, retry: Iterable[str] = ()) -> set[str]:
        """Keys of finished runs, except those whose outcome is in ``retry``."""
        again = set(retry)
        return {r["key"] for r in self.load() if r.get("outcome") not in again}

    def write_jsonl(self) -> Path:
        """Rebuild ``runs.jsonl`` from the record files (atomically)."""
        target = self.directory / "runs.jsonl"
        atomic_write_text(target, "".join(json.dumps(r, sort_keys=True) + "\n" for r in self.load()))
        return target


def read_jsonl(path: Path) -> list[Record]:
    """Records of a JSON-lines file; a truncated last line is ignored."""
    out: list[Record] = []
    for line in path.read_text(encoding="utf-8").splitlines():
        line = line.strip()
        if not line:
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(rec, dict):
            out.append(rec)
    return out
