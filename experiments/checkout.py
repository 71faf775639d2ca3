"""The commit a measurement ran on: one place for the campaign's records and the benchmarks' headers."""

from __future__ import annotations

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def describe(*paths: str) -> tuple[str, list[str]]:
    """The checkout's short commit ("unknown" without git) and the tracked files under ``paths`` that differ
    from it (staged or not): what the measured code was."""
    def git(*a: str) -> str:
        return subprocess.run(["git", *a], cwd=ROOT, capture_output=True, text=True, timeout=10).stdout.strip()

    try:
        head = git("rev-parse", "--short", "HEAD")
        dirty = git("diff", "HEAD", "--name-only", "--", *paths).split()
    except (OSError, subprocess.SubprocessError):
        return "unknown", []
    return head or "unknown", dirty
