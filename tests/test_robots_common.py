"""The real-robot variants without the robots extra, and helpers for their tests.

The tests here run everywhere: they hide Pinocchio behind a stub that fails
to import, as on an installation without ``attachplan[robots]``, and check
that the check modules say what to install.  The helpers run the CLI as
users do (``solve`` then ``validate`` on every plan).
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

from attachplan.plans import read_plan

ROOT = Path(__file__).resolve().parent.parent
HINT = 'pip install "attachplan[robots]"'


def robots_installed() -> bool:
    if importlib.util.find_spec("pinocchio") is None:
        return False
    try:
        importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return False
    return True


needs_robots = pytest.mark.skipif(
    not robots_installed(), reason=f"needs pin and example-robot-data (the robots extra: {HINT})"
)


def cli(*args: str | Path, env: dict[str, str] | None = None, timeout: float = 900) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "attachplan", *map(str, args)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout,
    )


def solve_all(domain: Path, problem: Path, modes: list[str], backend: str, out: Path) -> frozenset[object]:
    """Every shortest feasible plan (``--plans all``), all re-validated by one ``attachplan validate`` process
    (several plans, as VAL takes them: each check instance evaluated once; a paper-size instance has up to
    810 plans, and a process each, starting Pinocchio, took more than 30 minutes)."""
    out.mkdir(parents=True, exist_ok=True)
    flags = [f for m in modes for f in ("--mode", m)]
    run = cli("solve", domain, problem, "--backend", backend, *flags, "--plans", "all", "--out", out, "-q")
    assert run.returncode == 0, run.stderr
    plans = sorted(out.glob("plan.*"))
    assert plans, run.stderr
    check = cli("validate", domain, problem, *plans)
    assert check.returncode == 0, (check.stdout[-3000:], check.stderr)
    assert check.stdout.count("\nPlan valid\n") == len(plans), check.stdout[-3000:]
    return frozenset(read_plan(p) for p in plans)


# ---------------------------------------------------------------- without the extra


@pytest.fixture()
def no_pinocchio(tmp_path: Path) -> dict[str, str]:
    """An environment in which ``import pinocchio`` fails as if it were not installed."""
    stub = tmp_path / "stub" / "pinocchio"
    stub.mkdir(parents=True)
    (stub / "__init__.py").write_text("raise ModuleNotFoundError(\"No module named 'pinocchio'\", name='pinocchio')\n")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(tmp_path / "stub"), str(ROOT)])
    return env


@pytest.mark.parametrize("module", ["manipulation_panda", "legged_go1", "robot_models"])
def test_import_without_the_extra_names_it(module: str, no_pinocchio: dict[str, str]) -> None:
    code = (
        f"import sys; sys.path.insert(0, {str(ROOT / 'domains')!r})\n"
        f"try:\n    import {module}\n"
        "except ImportError as exc:\n    print('ImportError:', exc)\nelse:\n    print('imported')\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=no_pinocchio, timeout=120)
    assert run.stdout.startswith("ImportError:"), run.stdout + run.stderr
    assert HINT in run.stdout


@pytest.mark.parametrize("domain", ["manipulation-panda", "legged-go1"])
def test_cli_without_the_extra_is_bad_input(domain: str, no_pinocchio: dict[str, str]) -> None:
    folder = ROOT / "pddl" / domain
    run = cli("check", folder / "domain.pddl", folder / "p01.pddl", env=no_pinocchio, timeout=120)
    assert run.returncode == 2, run.stderr
    assert HINT in run.stderr
    assert "Traceback" not in run.stderr


def assert_both_backends_count_the_header(domain: Path, problem: Path, out: Path) -> None:
    """Issue 31: the header's H* and count are what both backends' ``--plans all`` find at int, the same set
    (every plan validated)."""
    from conftest import header_counts

    length, count = header_counts(problem)
    asp = solve_all(domain, problem, ["int"], "asp", out / "asp")
    search = solve_all(domain, problem, ["int"], "search", out / "search")
    assert asp == search and len(asp) == count
    assert all(len(p.steps) == length for p in asp)  # type: ignore[attr-defined]
