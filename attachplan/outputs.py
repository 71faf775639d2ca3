"""Writing a run's outputs — plans, statistics, compiled files — safely (docs/cli.md, "Outputs").

- ``-``, ``/dev/stdout`` and ``/dev/stderr`` (also ``/dev/fd/1``, ``/dev/fd/2``,
  ``/proc/self/fd/1``, ``/proc/self/fd/2``) are this process's own streams and
  are written in order with everything else printed there.
- Any other output path must be absent or a regular file, and never a
  symbolic link: a link planted at the path is refused, not followed, and so
  are FIFOs, devices and directories (a FIFO would block the run).  Only the
  last component is checked, as ``O_NOFOLLOW`` does; the directories above it
  are the user's.  :func:`check_file` and :func:`check_dir` refuse bad paths
  before any planning starts; the writers check again.
- A file is written to a temporary file beside it, given the permissions the
  user's umask allows (0666 less the umask, as ``open`` would), and renamed
  into place (``os.replace`` replaces a path, it never follows a link), so a
  reader sees the old file or the new one, never half of one.
- ``--out DIR`` holds one run's plan set: :func:`write_plan_set` replaces the
  whole set (no stale ``plan.N`` of an earlier, longer run stays behind).
"""

from __future__ import annotations

import os
import re
import shutil
import stat
import sys
import tempfile
from pathlib import Path

from attachplan.errors import Span, UsageError

OWN_STREAMS = {
    f"{prefix}{n}": name for n, name in ((1, "stdout"), (2, "stderr")) for prefix in ("/dev/fd/", "/proc/self/fd/")
} | {"/dev/stdout": "stdout", "/dev/stderr": "stderr", "-": "stdout"}
"""Paths that name this process's own stdout/stderr."""

PLAN_FILE = re.compile(r"plan\.[0-9]+")


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_MODE_FILE = 0o666 & ~_umask()
_MODE_DIR = 0o777 & ~_umask()


def _refuse(path: Path, why: str) -> UsageError:
    return UsageError(f"output {path}: {why}", Span(str(path), 0, 0))


def _own_stream(path: str | Path) -> str | None:
    text = str(path)
    return OWN_STREAMS.get(text) or OWN_STREAMS.get(str(Path(text).absolute()))


def _existing_mode(target: Path) -> int | None:
    """The mode of what is at ``target`` itself (a link is not followed), None if nothing; a link is refused."""
    try:
        st = os.lstat(target)
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise _refuse(target, exc.strerror or str(exc)) from None
    if stat.S_ISLNK(st.st_mode):
        raise _refuse(target, "is a symbolic link; refusing to write through it (remove it or choose another path)")
    return st.st_mode


def check_file(path: str | Path) -> None:
    """Refuse an output file path that is a symbolic link or not a regular file (own streams pass)."""
    if _own_stream(path) is not None:
        return
    target = Path(path)
    mode = _existing_mode(target)
    if mode is not None and not stat.S_ISREG(mode):
        kind = "a directory" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode) else "not a regular file"
        raise _refuse(target, f"is {kind}; outputs go to regular files (or -, /dev/stdout, /dev/stderr)")


def check_dir(path: str | Path) -> None:
    """Refuse an output directory that is a symbolic link or exists as something else than a directory."""
    target = Path(path)
    mode = _existing_mode(target)
    if mode is not None and not stat.S_ISDIR(mode):
        raise _refuse(target, "exists and is not a directory")


def _cannot_write(target: Path, exc: OSError) -> UsageError:
    return _refuse(target, f"cannot write: {exc.strerror or exc}")


def write_file(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path``: an own stream in order, any other path atomically (see the module doc)."""
    own = _own_stream(path)
    if own is not None:  # our own stdout/stderr: share the stream (and its file offset)
        stream = getattr(sys, own)
        stream.write(text)
        stream.flush()
        return
    target = Path(path)
    check_file(target)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(text)
            os.chmod(tmp, _MODE_FILE)
            os.replace(tmp, target)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError as exc:
        raise _cannot_write(target, exc) from None


def write_plan_set(directory: Path, texts: list[str]) -> None:
    """Make ``directory`` hold exactly ``plan.1`` ... ``plan.N`` for ``texts``.

    An absent directory, or one holding only ``plan.N`` files, is replaced
    whole: the new set is written into a temporary directory beside it and
    renamed into place.  A directory with other files in it keeps them; its
    ``plan.N`` files are replaced one by one (each atomically) and the stale
    ones removed.
    """
    check_dir(directory)
    try:
        directory.parent.mkdir(parents=True, exist_ok=True)
        existing = list(directory.iterdir()) if directory.exists() else []
        if any(not PLAN_FILE.fullmatch(p.name) or p.is_symlink() or not p.is_file() for p in existing):
            for i, text in enumerate(texts, 1):
                write_file(directory / f"plan.{i}", text)
            for p in existing:
                if PLAN_FILE.fullmatch(p.name) and int(p.name[5:]) > len(texts) and p.is_file():
                    p.unlink()
            return
        fresh = Path(tempfile.mkdtemp(dir=directory.parent, prefix=f".{directory.name}.", suffix=".new"))
        try:
            for i, text in enumerate(texts, 1):
                (fresh / f"plan.{i}").write_text(text, encoding="utf-8")
                os.chmod(fresh / f"plan.{i}", _MODE_FILE)
            os.chmod(fresh, _MODE_DIR)
            if existing or directory.exists():
                old = Path(tempfile.mkdtemp(dir=directory.parent, prefix=f".{directory.name}.", suffix=".old"))
                os.replace(directory, old / "set")
                os.replace(fresh, directory)
                shutil.rmtree(old, ignore_errors=True)
            else:
                os.replace(fresh, directory)
        except BaseException:
            shutil.rmtree(fresh, ignore_errors=True)
            raise
    except OSError as exc:
        raise _cannot_write(directory, exc) from None
