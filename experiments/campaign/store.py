"""Campaign results on disk: one JSON file per finished run, written atomically.

Layout under the results directory (``results/<profile>/`` by default)::

    runs/<key with '/' as '__'>.json   one record per finished run (source of truth)
    runs.jsonl                         every record, one a line (rebuilt atomically)
    campaign.lock                      held (flock) by the campaign writing here; names its pid

A run counts as done when its record file exists: an interrupted campaign
resumes by skipping those keys.  Every file is written to a temporary name in
the same directory and renamed over the target (``os.replace``), so a reader
never sees half a file and a crash never leaves a truncated record.  One
campaign at a time writes a directory: :meth:`Store.locked` takes an exclusive
``flock`` (released by the kernel when its holder dies, even by ``kill -9``)
and refuses a second campaign with the first one's pid.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import tempfile
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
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


class StoreLocked(Exception):
    """Another campaign holds the results directory."""

    def __init__(self, directory: Path, holder: str):
        self.directory = directory
        self.holder = holder
        super().__init__(f"{directory} is in use by another campaign ({holder or 'pid unknown'}); "
                         "wait for it to end or stop it, then run again")


class Store:
    """The records of one campaign directory."""

    def __init__(self, directory: Path):
        self.directory = directory
        self.runs_dir = directory / "runs"
        self.lock_path = directory / "campaign.lock"

    @contextmanager
    def locked(self) -> Iterator[None]:
        """Hold the directory for this process (raises :class:`StoreLocked` naming the holder's pid).

        Temporary files left by a writer that was killed are removed once the lock is held.
        """
        self.directory.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise StoreLocked(self.directory, os.pread(fd, 400, 0).decode("utf-8", "replace").strip()) from None
            os.ftruncate(fd, 0)
            stamp = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
            os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()} since {stamp}\n".encode(), 0)
            self.remove_temporaries()
            try:
                yield
            finally:
                os.ftruncate(fd, 0)
        finally:
            os.close(fd)

    def remove_temporaries(self) -> list[Path]:
        """Delete the temporary files of interrupted atomic writes (call only while holding the lock)."""
        gone: list[Path] = []
        for folder in (self.directory, self.runs_dir):
            for tmp in folder.glob(".*.tmp") if folder.is_dir() else ():
                tmp.unlink(missing_ok=True)
                gone.append(tmp)
        return gone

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
