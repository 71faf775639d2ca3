"""A stranger's install: a fresh clone, nothing beside it, installed non-editable
in a new virtual environment, and the README's commands run as written.

Slow (it installs every dependency into a new environment): ``pytest -m slow
tests/test_install.py``.  It clones the committed HEAD, so commit first.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from conftest import ROOT

pytestmark = pytest.mark.slow


def _readme_command(marker: str) -> str:
    """The README's one-line shell command that contains ``marker``."""
    blocks = re.findall(r"```sh\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)
    lines = [line for b in blocks for line in b.splitlines() if marker in line]
    assert len(lines) == 1, f"README has {len(lines)} commands with {marker!r}"
    return lines[0]


def _run(argv: list[str] | str, cwd: Path, env: dict[str, str], timeout: float = 1800) -> str:
    proc = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout,
                          shell=isinstance(argv, str), executable="/bin/bash" if isinstance(argv, str) else None)
    assert proc.returncode == 0, f"{argv}\nstdout:\n{proc.stdout[-3000:]}\nstderr:\n{proc.stderr[-3000:]}"
    return proc.stdout + proc.stderr


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, dict[str, str]]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("needs a git checkout to clone")
    base = tmp_path_factory.mktemp("stranger")
    clone = base / "attachplan"  # no shared/ or anything else beside it
    subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
    venv = base / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "ATTACHPLAN_PATH")}
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env["VIRTUAL_ENV"] = str(venv)
    # the README's non-editable command, as written (it installs, then plans from a new directory)
    out = _run(_readme_command("pip install . &&"), clone, env)
    assert "; cost = " in out
    return clone, venv, env


def test_readme_demo_plans_from_any_directory(installed: tuple[Path, Path, dict[str, str]]) -> None:
    clone, venv, env = installed
    site = next((venv / "lib").glob("python*/site-packages"))
    assert not (site / "domains").exists() and not (site / "pddl").exists()  # nothing generic at top level
    assert (site / "attachplan" / "bundled" / "domains" / "legged.py").is_file()
    work = clone.parent / "elsewhere"
    work.mkdir()
    _run(["attachplan", "examples", "manipulation", "--copy", "."], work, env)
    _run(["attachplan", "solve", "manipulation/domain.pddl", "manipulation/p01.pddl", "--out", "plans", "-q"],
         work, env)
    report = _run(["attachplan", "validate", "manipulation/domain.pddl", "manipulation/p01.pddl", "plans/plan.1"],
                  work, env)
    assert "Plan valid" in report


def test_render_hint_and_render_from_a_wheel_install(installed: tuple[Path, Path, dict[str, str]]) -> None:
    clone, venv, env = installed
    work = clone.parent / "render"
    work.mkdir()
    _run(["attachplan", "examples", "legged", "--copy", "."], work, env)
    args = ["attachplan", "render", "legged/domain.pddl", "legged/p01.pddl", "legged/p01.plan", "-o", "p01.png"]
    proc = subprocess.run(args, cwd=work, env=env, capture_output=True, text=True, timeout=600)
    if proc.returncode == 2:  # matplotlib missing: the hint must name the wheel user's command
        assert 'pip install "attachplan[render]"' in proc.stderr, proc.stderr
        _run(["pip", "install", "-q", f"{clone}[render]"], work, env)
        _run(args, work, env)
    else:
        assert proc.returncode == 0, proc.stderr
    assert (work / "p01.png").stat().st_size > 1000


def test_wheel_contents(tmp_path: Path, installed: tuple[Path, Path, dict[str, str]]) -> None:
    clone, _, env = installed
    _run(["pip", "wheel", "-q", "--no-deps", "-w", str(tmp_path), str(clone)], tmp_path, env)
    (wheel,) = tmp_path.glob("attachplan-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names}
    assert tops == {"attachplan", wheel.name.split("-")[0] + "-" + wheel.name.split("-")[1] + ".dist-info"}
    tracked = subprocess.run(["git", "ls-files", "pddl", "domains"], cwd=clone, capture_output=True, text=True,
                             check=True).stdout.split()
    shipped = {f"attachplan/bundled/{t}" for t in tracked if not t.endswith(".py") or t.startswith("domains/")}
    assert shipped <= set(names), sorted(shipped - set(names))[:10]
