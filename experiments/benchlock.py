"""The benchmark lock every timed experiment takes, and one child run under it.

Agents sharing this machine time one thing at a time: each timed run holds
``flock`` on :data:`LOCK` (``flock /tmp/attachplan-bench.lock CMD`` from a
shell does the same).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LOCK = "/tmp/attachplan-bench.lock"


@contextlib.contextmanager
def bench_lock() -> Iterator[None]:
    """Hold the benchmark lock for the enclosed block."""
    with open(LOCK, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def run_json(module: str, args: Sequence[str], wall_s: float) -> dict[str, object]:
    """``python -m MODULE ARGS`` under the lock, from the checkout's root; the last JSON line it printed.

    Killed after ``wall_s``: ``{"status": "killed", "seconds": …}``; a failure or no JSON line:
    ``{"status": "error", "seconds": nan, "message": the last line of its stderr}``.
    """
    with bench_lock():
        start = time.perf_counter()
        try:
            proc = subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True,
                                  timeout=wall_s, cwd=ROOT)
        except subprocess.TimeoutExpired:
            return {"status": "killed", "seconds": round(time.perf_counter() - start, 1)}
    lines = [x for x in proc.stdout.splitlines() if x.startswith("{")]
    if proc.returncode != 0 or not lines:
        return {"status": "error", "seconds": float("nan"),
                "message": (proc.stderr.strip().splitlines() or [""])[-1]}
    out: dict[str, object] = json.loads(lines[-1])
    return out
