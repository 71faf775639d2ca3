"""The repository itself: nothing in it depends on one machine's layout.

A stranger's clone has none of the developers' absolute folders, no sibling
folder of shared material and no one's home directory, so no tracked file may
name them (the tests' data is vendored, benchmarks take their inputs from
options or ``$ATTACHPLAN_IPC``).  The patterns are assembled from their parts
below, so that this file, too, passes its own test.
"""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest
from conftest import ROOT

_ROOTS = ("work", "root")
"""Top-level folders of the developers' machines."""
_HOMES = ("home/[a-z]", "Users/[A-Za-z]")
_SIBLING = "." + "./" + "shared"
"""The folder beside the checkout that only the developers' machines have."""

MACHINE_PATH = re.compile(
    r"(?<![\w.])("
    + "|".join([*(f"/{r}/" for r in _ROOTS), *(f"/{h}" for h in _HOMES), re.escape(_SIBLING) + r"\b",
                r"[A-Z]:\\\\Users"])
    + ")"
)
"""Absolute paths of one machine, and the sibling folder only the developers' machines have."""

BINARY = (".png", ".gif", ".gz", ".jpg", ".pdf")


def tracked_files() -> list[str]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True)
    return [f for f in out.stdout.decode().split("\0") if f]


def test_no_machine_paths_in_tracked_files() -> None:
    hits = []
    for name in tracked_files():
        if name.endswith(BINARY) or not (ROOT / name).is_file():
            continue
        text = (ROOT / name).read_text(encoding="utf-8", errors="replace")
        for lineno, line in enumerate(text.splitlines(), 1):
            if MACHINE_PATH.search(line):
                hits.append(f"{name}:{lineno}: {line.strip()[:120]}")
    assert not hits, "machine-specific paths in tracked files:\n" + "\n".join(hits)


@pytest.mark.parametrize(
    "line", [f"/{_ROOTS[0]}/shared/ipc", f"see {_SIBLING}/SPEC.md", f"/{_ROOTS[1]}/.cache/x", "/" + "home/alice/x"]
)
def test_the_pattern_catches_machine_paths(line: str) -> None:
    assert MACHINE_PATH.search(line)


@pytest.mark.parametrize("line", ["tests/data/ipc", "docs/cli.md", "shared semantics", f"a/{_ROOTS[0]}/b"])
def test_the_pattern_spares_ordinary_text(line: str) -> None:
    assert not MACHINE_PATH.search(line)
