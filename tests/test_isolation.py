"""Checks cannot break the planner's own contract (docs/cli.md, ``--isolate``).

In-process: a check's prints go to stderr, ``sys.exit`` and
``KeyboardInterrupt`` raised by a check are that check's failure (exit 3),
and a check that changes the working directory does not move ``--out``.
With ``--isolate`` also a segfault or ``os._exit`` is reported as the check's
failure, with the statistics written; a limit (``--timeout``, a signal) that
comes while a check runs is a stop as in process (exit 11, naming the check),
and the check's worker is killed at once.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import HOP, ROOT, RunCli, write

from attachplan import KnowledgeBase, load_task
from attachplan.attachments import bind_checks
from attachplan.isolation import IsolatedEvaluator

SOLVABLE = HOP.parent / "asp_hop" / "p-back.pddl"

BAD = """\
import os, sys, time, ctypes
from attachplan import check


@check
def can_hop(world, a, b):
    %(always)s
    if (a, b) == ("c2", "c1"):
        %(action)s
    return True


@check
def safe(world, *, state):
    return True
"""


def _domain(tmp_path: Path, action: str, always: str = "pass") -> Path:
    name = "bad_" + os.urandom(4).hex()
    write(tmp_path / f"{name}.py", BAD % {"action": action, "always": always})
    return write(tmp_path / "domain.pddl", (HOP / "domain.pddl").read_text().replace('"hopchecks:', f'"{name}:'))


def _solve(tmp_path: Path, domain: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    argv = [sys.executable, "-m", "attachplan", "solve", str(domain), str(SOLVABLE), "--stats",
            str(tmp_path / "stats.json"), *extra]
    return subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=120)


def test_a_printing_check_cannot_corrupt_the_plans(tmp_path: Path, run_cli: RunCli) -> None:
    domain = _domain(tmp_path, "pass", always='print("(hop c0 c3)"); os.write(1, b"; native noise\\n")')
    proc = _solve(tmp_path, domain)
    assert proc.returncode == 0, proc.stderr
    assert "(hop c0 c3)" in proc.stderr and "; native noise" in proc.stderr
    plan = write(tmp_path / "plan", proc.stdout)
    assert run_cli("validate", domain, SOLVABLE, plan).code == 0


@pytest.mark.parametrize(("action", "raised"), [("sys.exit(0)", "SystemExit"),
                                                ("raise KeyboardInterrupt", "KeyboardInterrupt")])
def test_exit_and_interrupt_in_a_check_are_its_failure(tmp_path: Path, action: str, raised: str) -> None:
    proc = _solve(tmp_path, _domain(tmp_path, action))
    assert proc.returncode == 3, proc.stderr
    assert f"check (can-hop c2 c1) raised {raised}" in proc.stderr and "Traceback" not in proc.stderr
    assert json.loads((tmp_path / "stats.json").read_text())["status"] == "error"


def test_chdir_in_a_check_does_not_move_relative_outputs(tmp_path: Path) -> None:
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    proc = _solve(tmp_path, _domain(tmp_path, f"os.chdir({str(elsewhere)!r})"), "--out", "plans")
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "plans" / "plan.1").is_file() and not (elsewhere / "plans").exists()


@pytest.mark.parametrize(("action", "cause"), [
    ("ctypes.string_at(0)", "killed by signal SIGSEGV"),
    ("os._exit(0)", "exit code 0"),
])
def test_isolate_reports_a_check_that_breaks_its_process(tmp_path: Path, action: str, cause: str) -> None:
    proc = _solve(tmp_path, _domain(tmp_path, action), "--isolate", "--timeout", "60")
    assert proc.returncode == 3, proc.stderr
    assert "check (can-hop c2 c1)" in proc.stderr and cause in proc.stderr and "Traceback" not in proc.stderr
    data = json.loads((tmp_path / "stats.json").read_text())
    assert data["status"] == "error" and cause in data["message"]


def test_isolate_chdir_stays_in_the_worker(tmp_path: Path) -> None:
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    proc = _solve(tmp_path, _domain(tmp_path, f"os.chdir({str(elsewhere)!r})"), "--isolate")
    assert proc.returncode == 0, proc.stderr


def test_isolated_values_equal_in_process_values() -> None:
    """The workers evaluate through the same K: every pure and state-dependent value agrees."""
    from experiments.instances import ipc_dir  # noqa: F401 - the checkout is importable (pytest's rootdir)

    domain, problem = ROOT / "pddl" / "legged" / "domain.pddl", ROOT / "pddl" / "legged" / "p01.pddl"
    task = load_task(domain, problem)
    here = KnowledgeBase(task, bind_checks(task))
    cells = task.objects("cell")[:12]
    legs = task.objects("leg")
    keys = [here.key("reachable", (leg, a, b)) for leg in legs for a in cells for b in cells]
    with IsolatedEvaluator(str(domain), str(problem), [], workers=2) as ev:
        there = KnowledgeBase(task, bind_checks(task), isolated=ev)
        assert there.evaluate_many(keys) == here.evaluate_many(keys)
        state = task.fluent_init
        assert there.holds("balanced", (), state) == here.holds("balanced", (), state)
    assert there.stats["reachable"].distinct == len(keys)


def test_isolate_supports_a_check_that_starts_processes(tmp_path: Path) -> None:
    # the workers are not daemons: multiprocessing refuses children to a daemonic process
    action = ("p = __import__('multiprocessing').get_context('spawn').Process(target=time.sleep, args=(0.1,)); "
              "p.start(); p.join(); assert p.exitcode == 0")
    proc = _solve(tmp_path, _domain(tmp_path, action), "--isolate")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "stats.json").read_text())["status"] == "solved"


HANGING = """\
import os, pathlib, time
from attachplan import check


@check
def can_hop(world, a, b):
    if %(pure)s and (a, b) == ("c2", "c1"):
        pathlib.Path("worker.pid").write_text(str(os.getpid()))
        time.sleep(600)
    return True


@check
def safe(world, *, state):
    if not %(pure)s and ("at", "c1") in state:
        pathlib.Path("worker.pid").write_text(str(os.getpid()))
        time.sleep(600)
    return True
"""


def _gone(pid: int) -> bool:
    """Whether process ``pid`` has ended (a zombie not yet reaped counts as ended)."""
    try:
        return Path(f"/proc/{pid}/status").read_text().split("State:")[1].split()[0] in ("Z", "X")
    except (OSError, IndexError):
        return True


LIMIT_WHILE_RUNNING_S = {"asp": "6", "search": "12"}
"""--timeout of the runs whose limit must come while the hanging check runs: past the start of the check's
worker and, on search, unified-planning's import (4 s was not enough for the search backend in a loaded CI run:
the limit came before the check ran)."""


@pytest.mark.parametrize(("which", "running"), [
    ("pure", "can-hop"),
    ("state", "check (safe) in state {(at c1)}"),  # on asp in clingo's propagator, a thread of its own
])
@pytest.mark.parametrize("stop", ["timeout", "SIGTERM"])
@pytest.mark.parametrize("backend", ["asp", "search"])
def test_isolate_a_limit_while_a_check_runs_is_a_stop_naming_it(tmp_path: Path, which: str, running: str,
                                                                 stop: str, backend: str) -> None:
    """As in process (tests/test_check_errors.py): exit 11, statistics 'limit', the message naming the check that
    was running; and its worker does not outlive the run."""
    name = "hang_" + os.urandom(4).hex()
    write(tmp_path / f"{name}.py", HANGING % {"pure": which == "pure"})
    domain = write(tmp_path / "domain.pddl", (HOP / "domain.pddl").read_text().replace('"hopchecks:', f'"{name}:'))
    limit = LIMIT_WHILE_RUNNING_S[backend]
    argv = [sys.executable, "-m", "attachplan", "solve", str(domain), str(SOLVABLE), "--isolate", "--backend",
            backend, "--stats", str(tmp_path / "stats.json"), *(["--timeout", limit] if stop == "timeout" else [])]
    proc = subprocess.Popen(argv, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if stop == "SIGTERM":
        for _ in range(1200):  # the check is running once its worker wrote its pid (never a timing assertion)
            if (tmp_path / "worker.pid").is_file() and (tmp_path / "worker.pid").read_text():
                break
            __import__("time").sleep(0.05)
        proc.terminate()
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 11, err
    assert "Traceback" not in err and "did not return" not in err
    reason = f"time limit of {limit} s reached" if stop == "timeout" else "interrupted by SIGTERM"
    data = json.loads((tmp_path / "stats.json").read_text())
    assert data["status"] == "limit" and data["message"].startswith(f"{reason} while ")
    assert running in data["message"] and f"{running}" in err, (data["message"], err)
    assert _gone(int((tmp_path / "worker.pid").read_text()))
