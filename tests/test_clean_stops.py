"""Every way a run ends is a clean stop (issue 28; docs/cli.md, "Limits and signals", "Outputs").

Real ``attachplan solve`` processes, driven by subprocess.  The moments a
signal must hit are reached deterministically through the test-only hook
``ATTACHPLAN_TEST_PAUSE=<window>`` (:func:`attachplan.stopping.test_pause`):
the process prints ``attachplan-test-pause: <window>`` on stderr and waits
there, and the test sends the signal then.  Families:

- outputs that disagree with the run: refused before planning, nothing
  written; after any stop, ``--out`` holds exactly the run's plans and the
  statistics count them; the plan-set swap survives SIGKILL;
- stdout that is plans only, whatever a check prints and however;
- signals that are not the planner's (a check's forked child);
- limits that hold: a check stuck in native code, a stray non-daemon thread,
  ``--isolate`` with a worker that dies.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import HOP, ROOT, write

SOLVABLE = HOP.parent / "asp_hop" / "p-back.pddl"
"""hop c3 -> c0: one plan of 3 steps."""

MARKER = "attachplan-test-pause: "

CHECKS = """\
import ctypes, multiprocessing, os, signal, sys, threading, time
from attachplan import check

%(top)s


@check
def can_hop(world, a, b):
    %(body)s
    return not (a == "c1" and b == "c2")


@check
def safe(world, *, state):
    return True
"""


def _domain(tmp_path: Path, body: str = "pass", top: str = "") -> Path:
    """The hop domain bound to a fresh check module whose ``can_hop`` runs ``body`` first."""
    name = "clean_" + os.urandom(4).hex()
    write(tmp_path / f"{name}.py", CHECKS % {"body": body, "top": top})
    return write(tmp_path / "domain.pddl", (HOP / "domain.pddl").read_text().replace('"hopchecks:', f'"{name}:'))


def _argv(domain: Path, *extra: str | Path, backend: str = "search") -> list[str]:
    return [sys.executable, "-m", "attachplan", "solve", str(domain), str(SOLVABLE), "--backend", backend,
            *map(str, extra)]


def _run(tmp_path: Path, argv: list[str], timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=timeout)


def _signal_at(tmp_path: Path, argv: list[str], window: str, signum: int = signal.SIGTERM,
               stdout: int | None = subprocess.PIPE) -> tuple[int, str, str]:
    """Run ``argv`` paused at ``window``; send ``signum`` there; return (exit code, stdout, stderr)."""
    env = dict(os.environ, ATTACHPLAN_TEST_PAUSE=window)
    proc = subprocess.Popen(argv, cwd=tmp_path, stdout=stdout, stderr=subprocess.PIPE, text=True, env=env)
    assert proc.stderr is not None
    seen = []
    for line in proc.stderr:
        seen.append(line)
        if line.startswith(MARKER + window):
            break
    else:
        proc.wait(timeout=60)
        pytest.fail(f"window {window} never reached:\n{''.join(seen)}")
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=60)
    return proc.returncode, out or "", "".join(seen) + err


def _stats(path: Path) -> dict[str, object]:
    data: dict[str, object] = json.loads(path.read_text())
    return data


def _plans(out: Path) -> list[str]:
    return sorted(p.name for p in out.iterdir()) if out.exists() else []


def _previous_run(tmp_path: Path, domain: Path) -> tuple[Path, Path]:
    """An earlier run's outputs: --out with plan.1 ... plan.3, a statistics file."""
    out, stats = tmp_path / "plans", tmp_path / "stats.json"
    out.mkdir()
    for i in (1, 2, 3):
        (out / f"plan.{i}").write_text("; old\n")
    stats.write_text('{"old": true}\n')
    return out, stats


def _agree(out: Path, stats: Path) -> dict[str, object]:
    """The statistics count exactly the plan files, and every plan file is this run's."""
    data = _stats(stats)
    plans = _plans(out)
    assert data["plans_found"] == len(plans), (data, plans)
    assert plans == [f"plan.{i}" for i in range(1, len(plans) + 1)]
    for p in plans:
        assert "; old" not in (out / p).read_text()
    assert not [p for p in out.parent.iterdir() if p.name.startswith(f".{out.name}.")]  # no scratch left
    return data


# ---------------------------------------------------------------- outputs refused before planning


@pytest.mark.parametrize("what", ["link-stats", "link-out", "fifo-stats", "stats-is-domain", "stats-is-module",
                                  "stats-is-problem", "stats-is-a-plan", "out-holds-domain", "stats-is-out"])
def test_a_bad_output_is_refused_before_planning_and_nothing_is_written(tmp_path: Path, what: str) -> None:
    domain = _domain(tmp_path, body='open("ran", "w").close()')
    module = next(tmp_path.glob("clean_*.py"))
    victim = tmp_path / "victim"
    victim.write_text("mine")
    before = {p: p.read_bytes() for p in (domain, module, victim)}
    out, stats = tmp_path / "plans", tmp_path / "stats.json"
    if what == "link-stats":
        stats.symlink_to(victim)
    elif what == "link-out":
        out.symlink_to(tmp_path / "elsewhere")
    elif what == "fifo-stats":
        os.mkfifo(stats)
    elif what == "stats-is-domain":
        stats = domain
    elif what == "stats-is-module":
        stats = module
    elif what == "stats-is-problem":
        stats = SOLVABLE
    elif what == "stats-is-a-plan":
        stats = out / "plan.1"
    elif what == "out-holds-domain":
        out = tmp_path
    elif what == "stats-is-out":
        stats = out
    proc = _run(tmp_path, _argv(domain, "--out", out, "--stats", stats))
    assert proc.returncode == 2, proc.stderr
    assert "error:" in proc.stderr and "Traceback" not in proc.stderr and proc.stdout == ""
    assert not (tmp_path / "ran").exists()  # no check ran: refused before planning
    assert {p: p.read_bytes() for p in before} == before
    assert not (tmp_path / "elsewhere").exists() and not (tmp_path / "plans").is_dir()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_a_read_only_directory_is_refused_before_planning(tmp_path: Path) -> None:
    domain = _domain(tmp_path)
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        for extra in (("--stats", ro / "s.json"), ("--out", ro / "plans")):
            proc = _run(tmp_path, _argv(domain, *extra))
            assert proc.returncode == 2 and "cannot write" in proc.stderr, proc.stderr
    finally:
        ro.chmod(0o700)


def test_stats_to_dev_null_and_stderr_are_accepted(tmp_path: Path) -> None:
    domain = _domain(tmp_path)
    proc = _run(tmp_path, _argv(domain, "--stats", "/dev/null", "-q"))
    assert proc.returncode == 0 and proc.stdout.startswith("(hop c3 c2)"), proc.stderr
    proc = _run(tmp_path, _argv(domain, "--stats", "/dev/stderr", "-q"))
    assert proc.returncode == 0 and '"status": "solved"' in proc.stderr and '"status"' not in proc.stdout


def test_stats_dash_needs_out(tmp_path: Path) -> None:
    domain = _domain(tmp_path)
    proc = _run(tmp_path, _argv(domain, "--stats", "-"))
    assert proc.returncode == 2 and "stdout carries the plans" in proc.stderr and proc.stdout == ""
    proc = _run(tmp_path, _argv(domain, "--stats", "-", "--out", tmp_path / "plans", "-q"))
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["plans_found"] == 1 and _plans(tmp_path / "plans") == ["plan.1"]


def test_a_full_stdout_is_a_clear_error(tmp_path: Path) -> None:
    domain = _domain(tmp_path)
    with open("/dev/full", "w") as full:
        proc = subprocess.run(_argv(domain), cwd=tmp_path, stdout=full, stderr=subprocess.PIPE, text=True,
                              timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "No space left on device" in proc.stderr and "Traceback" not in proc.stderr


# ---------------------------------------------------------------- every stop: --out and --stats agree


@pytest.mark.parametrize("backend", ["search", "asp"])
@pytest.mark.parametrize("window", ["load", "bound"])
def test_a_signal_before_the_backend_returns_empties_the_old_plan_set(tmp_path: Path, window: str,
                                                                      backend: str) -> None:
    domain = _domain(tmp_path)
    out, stats = _previous_run(tmp_path, domain)
    code, stdout, err = _signal_at(tmp_path, _argv(domain, "--out", out, "--stats", stats, backend=backend), window)
    assert code == 11 and "Traceback" not in err, err
    data = _agree(out, stats)
    assert data["status"] == "limit" and data["plans_found"] == 0 and "SIGTERM" in str(data["message"])
    assert out.is_dir() and stdout == ""


@pytest.mark.parametrize("backend", ["search", "asp"])
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_while_the_plans_are_formatted_keeps_them(tmp_path: Path, backend: str, signum: int) -> None:
    domain = _domain(tmp_path)
    out, stats = _previous_run(tmp_path, domain)
    code, _, err = _signal_at(tmp_path, _argv(domain, "--out", out, "--stats", stats, backend=backend), "format",
                              signum)
    assert code == 11 and "Traceback" not in err, err
    data = _agree(out, stats)
    assert data["status"] == "limit" and data["plans_found"] == 1
    assert data["message"] == f"interrupted by {signal.Signals(signum).name}"


def test_a_signal_while_the_plans_are_formatted_keeps_them_on_stdout(tmp_path: Path) -> None:
    domain = _domain(tmp_path)
    stats = tmp_path / "stats.json"
    code, stdout, err = _signal_at(tmp_path, _argv(domain, "--stats", stats), "format")
    assert code == 11, err
    assert stdout.startswith("(hop c3 c2)") and _stats(stats)["plans_found"] == 1


@pytest.mark.parametrize("window", ["plan-swap", "commit"])
def test_a_signal_while_the_outputs_are_written_changes_nothing(tmp_path: Path, window: str) -> None:
    domain = _domain(tmp_path)
    out, stats = _previous_run(tmp_path, domain)
    code, _, err = _signal_at(tmp_path, _argv(domain, "--out", out, "--stats", stats), window)
    assert code == 0 and "Traceback" not in err, err
    data = _agree(out, stats)
    assert data["status"] == "solved" and data["plans_found"] == 1


def test_a_signal_while_plans_are_replaced_in_place_keeps_other_files(tmp_path: Path) -> None:
    domain = _domain(tmp_path)
    out, stats = _previous_run(tmp_path, domain)
    (out / "notes.txt").write_text("mine")
    code, _, err = _signal_at(tmp_path, _argv(domain, "--out", out, "--stats", stats), "plan-in-place")
    assert code == 0, err
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "plan.1"]
    assert _stats(stats)["plans_found"] == 1


@pytest.mark.parametrize("body", ["raise ValueError('broken')", "return 'yes'"])
def test_a_failing_check_empties_the_old_plan_set(tmp_path: Path, body: str) -> None:
    domain = _domain(tmp_path, body=f"if (a, b) == ('c2', 'c1'):\n        {body}")
    out, stats = _previous_run(tmp_path, domain)
    proc = _run(tmp_path, _argv(domain, "--out", out, "--stats", stats))
    assert proc.returncode == 3, proc.stderr
    data = _agree(out, stats)
    assert data["status"] == "error" and data["plans_found"] == 0


def test_a_timeout_while_a_check_module_loads_empties_the_old_plan_set(tmp_path: Path) -> None:
    domain = _domain(tmp_path, top="time.sleep(60)")
    out, stats = _previous_run(tmp_path, domain)
    proc = _run(tmp_path, _argv(domain, "--out", out, "--stats", stats, "--timeout", "1"))
    assert proc.returncode == 11, proc.stderr
    data = _agree(out, stats)
    assert data["status"] == "limit" and data["plans_found"] == 0


def test_a_solved_run_after_a_longer_one_leaves_no_stale_plan(tmp_path: Path) -> None:
    domain = _domain(tmp_path)
    out, stats = _previous_run(tmp_path, domain)
    proc = _run(tmp_path, _argv(domain, "--out", out, "--stats", stats))
    assert proc.returncode == 0, proc.stderr
    assert _agree(out, stats)["plans_found"] == 1


# ---------------------------------------------------------------- the plan-set swap survives SIGKILL

SWAP = """\
import sys
from pathlib import Path
from attachplan import outputs
if sys.argv[2] == "two-renames":
    outputs._exchange = lambda a, b: False  # a system without RENAME_EXCHANGE
outputs.write_plan_set(Path(sys.argv[1]), ["; new 1\\n", "; new 2\\n"])
"""


@pytest.mark.parametrize(("mode", "window"), [("exchange", "plan-swap"), ("two-renames", "plan-swap"),
                                              ("two-renames", "plan-between-renames")])
def test_sigkill_during_the_swap_leaves_the_old_set_or_recovers_it(tmp_path: Path, mode: str,
                                                                    window: str) -> None:
    from attachplan.outputs import recover_plan_set, write_plan_set

    out = tmp_path / "plans"
    write_plan_set(out, ["; old 1\n", "; old 2\n", "; old 3\n"])
    script = write(tmp_path / "swap.py", SWAP)
    code, _, err = _signal_at(tmp_path, [sys.executable, str(script), str(out), mode], window, signal.SIGKILL)
    assert code == -signal.SIGKILL, err
    recover_plan_set(out)  # what the next run does first
    assert [(out / p).read_text() for p in _plans(out)] == ["; old 1\n", "; old 2\n", "; old 3\n"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".plans.")]
    write_plan_set(out, ["; next\n"])
    assert _plans(out) == ["plan.1"]


def test_the_swap_is_one_atomic_exchange_here(tmp_path: Path) -> None:
    from attachplan.outputs import _exchange

    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "x").write_text("a")
    if not _exchange(a, b):
        pytest.skip("no renameat2(RENAME_EXCHANGE) on this system or file system")
    assert (b / "x").read_text() == "a" and not (a / "x").exists()


# ---------------------------------------------------------------- stdout is plans only

NOISE = {
    "print-at-import": ("pass", 'print("(hop c0 c3) ; banner")'),
    "dunder-stdout-at-import": ("pass", 'sys.__stdout__.write("(hop c0 c3) ; dunder\\n"); sys.__stdout__.flush()'),
    "fd-1-at-import": ("pass", 'os.write(1, b"(hop c0 c3) ; fd\\n")'),
    "c-stdio-at-import": ("pass", 'ctypes.CDLL(None).printf(b"(hop c0 c3) ; printf at import\\n")'),
    "print-in-check": ('print("(hop c0 c3) ; check")', ""),
    "dunder-in-check": ('print("(hop c0 c3) ; dunder", file=sys.__stdout__)', ""),
    "c-stdio-in-check": ('ctypes.CDLL(None).printf(b"(hop c0 c3) ; printf\\n")', ""),
    "c-stdio-unflushed": ('ctypes.CDLL(None).printf(b"(hop c0 c3) ; no newline")', ""),
}


@pytest.mark.parametrize("backend", ["search", "asp"])
@pytest.mark.parametrize("noise", sorted(NOISE))
def test_what_a_check_prints_never_reaches_stdout(tmp_path: Path, noise: str, backend: str) -> None:
    body, top = NOISE[noise]
    domain = _domain(tmp_path, body=body, top=top)
    proc = _run(tmp_path, _argv(domain, backend=backend))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "(hop c3 c2)\n(hop c2 c1)\n(hop c1 c0)\n; cost = 3 (unit cost)\n"
    assert "(hop c0 c3)" in proc.stderr  # it is not lost: it is on stderr


# ---------------------------------------------------------------- signals that are not the planner's

FORKS = {
    "process-sigterm": "p = multiprocessing.get_context('fork').Process(target=time.sleep, args=(30,)); "
                       "p.start(); os.kill(p.pid, signal.SIGTERM); p.join()",
    "process-sigint": "p = multiprocessing.get_context('fork').Process(target=time.sleep, args=(30,)); "
                      "p.start(); time.sleep(0.3); os.kill(p.pid, signal.SIGINT); p.join()",
    "pool-terminate": "pool = multiprocessing.get_context('fork').Pool(2); pool.map(abs, [1, -2]); "
                      "pool.terminate(); pool.join()",
    "os-fork": "pid = os.fork()\n        if pid == 0:\n            time.sleep(30); os._exit(0)\n        "
               "os.kill(pid, signal.SIGTERM); os.waitpid(pid, 0)",
}


@pytest.mark.parametrize("backend", ["search", "asp"])
@pytest.mark.parametrize("fork", sorted(FORKS))
def test_a_signal_to_a_checks_child_is_not_a_stop(tmp_path: Path, fork: str, backend: str) -> None:
    body = f"if (a, b) == ('c2', 'c1'):\n        {FORKS[fork]}"
    domain = _domain(tmp_path, body=body)
    stats = tmp_path / "stats.json"
    proc = _run(tmp_path, _argv(domain, "--stats", stats, backend=backend))
    assert proc.returncode == 0, proc.stderr
    assert "interrupted" not in proc.stderr and _stats(stats)["status"] == "solved"
    assert proc.stdout.startswith("(hop c3 c2)")


# ---------------------------------------------------------------- limits that hold

STUCK = ("if (a, b) == ('c2', 'c1'):\n        sys.stderr.write('stuck\\n'); sys.stderr.flush(); "
         "signal.pthread_sigmask(signal.SIG_BLOCK, [signal.SIGALRM, signal.SIGINT, signal.SIGTERM]); "
         "ctypes.CDLL(None).sleep(100)")
"""Native code that never comes back to Python: its thread blocks the signals (as libraries that run their
own threads do), so neither the timer's wake-up nor a signal interrupts its sleep."""


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["search", "asp"])
def test_a_check_stuck_in_native_code_does_not_outlive_the_timeout(tmp_path: Path, backend: str) -> None:
    domain = _domain(tmp_path, body=STUCK)
    out, stats = _previous_run(tmp_path, domain)
    limit = {"asp": "4", "search": "10"}[backend]  # past the search backend's import of unified-planning
    proc = _run(tmp_path, _argv(domain, "--out", out, "--stats", stats, "--timeout", limit, backend=backend),
                timeout=60)
    assert proc.returncode == 11, proc.stderr
    assert "stuck" in proc.stderr, "the limit came before the check ran: a slower machine needs a longer limit"
    assert "did not stop within the grace" in proc.stderr and "Traceback" not in proc.stderr
    data = _agree(out, stats)
    assert data["status"] == "limit" and data["plans_found"] == 0


@pytest.mark.slow
def test_a_check_stuck_in_native_code_does_not_ignore_sigterm(tmp_path: Path) -> None:
    domain = _domain(tmp_path, body=STUCK)
    stats = tmp_path / "stats.json"
    proc = subprocess.Popen(_argv(domain, "--stats", stats), cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stderr is not None
    for line in proc.stderr:
        if line.startswith("stuck"):
            break
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=40)
    assert proc.returncode == 11, err
    data = _stats(stats)
    assert data["status"] == "limit" and out == ""
    assert data["message"] == "interrupted by SIGTERM while check (can-hop c2 c1) was running"  # (issue 29)


@pytest.mark.parametrize("backend", ["search", "asp"])
def test_a_stray_non_daemon_thread_does_not_keep_the_run_alive(tmp_path: Path, backend: str) -> None:
    domain = _domain(tmp_path, top="threading.Thread(target=time.sleep, args=(600,)).start()")
    stats = tmp_path / "stats.json"
    proc = _run(tmp_path, _argv(domain, "--stats", stats, backend=backend), timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert _stats(stats)["plans_found"] == 1 and proc.stdout.startswith("(hop c3 c2)")


DEATHS = {
    "segfault": ("ctypes.string_at(0)", "killed by signal SIGSEGV"),
    "os-exit-0": ("os._exit(0)", "exit code 0"),
    "sigkill-self": ("os.kill(os.getpid(), signal.SIGKILL)", "killed by signal SIGKILL"),
}


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["search", "asp"])
@pytest.mark.parametrize("death", sorted(DEATHS))
def test_isolate_reports_a_dead_worker_as_exit_3_every_time(tmp_path: Path, death: str, backend: str) -> None:
    action, cause = DEATHS[death]
    domain = _domain(tmp_path, body=f"if (a, b) == ('c2', 'c1'):\n        {action}")
    stats = tmp_path / "stats.json"
    for _ in range(20):
        proc = _run(tmp_path, _argv(domain, "--stats", stats, "--isolate", backend=backend))
        assert proc.returncode == 3, proc.stderr
        assert cause in proc.stderr and "Traceback" not in proc.stderr and proc.stdout == ""
        data = _stats(stats)
        assert data["status"] == "error" and cause in str(data["message"])
        stats.unlink()


def test_the_test_hook_is_documented_as_test_only() -> None:
    source = (ROOT / "attachplan" / "stopping.py").read_text()
    assert "ATTACHPLAN_TEST_PAUSE" in source and "TEST-ONLY" in source


def test_compile_out_never_overwrites_its_input(tmp_path: Path) -> None:
    domain = _domain(tmp_path)  # tmp_path/domain.pddl: what compile --to pddl --out tmp_path would write
    before = domain.read_bytes()
    proc = subprocess.run([sys.executable, "-m", "attachplan", "compile", str(domain), str(SOLVABLE), "--to", "pddl",
                           "--out", str(tmp_path)], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "is the input file" in proc.stderr, proc.stderr
    assert domain.read_bytes() == before


@pytest.mark.parametrize("window", ["bound", "format"])
def test_a_second_signal_changes_nothing(tmp_path: Path, window: str) -> None:
    domain = _domain(tmp_path)
    out, stats = _previous_run(tmp_path, domain)
    env = dict(os.environ, ATTACHPLAN_TEST_PAUSE=window)
    proc = subprocess.Popen(_argv(domain, "--out", out, "--stats", stats), cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    assert proc.stderr is not None
    for line in proc.stderr:
        if line.startswith(MARKER):
            break
    proc.send_signal(signal.SIGTERM)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 11 and "Traceback" not in err, err
    data = _agree(out, stats)
    # both may be pending when the handler runs: the lower-numbered one is delivered first, and the first one counts
    assert data["status"] == "limit" and data["message"] in ("interrupted by SIGTERM", "interrupted by SIGINT")
    assert data["plans_found"] == (1 if window == "format" else 0)


CYCLE = """\
(define (problem cycle) (:domain blocks)
  (:objects b0 b1 b2 b3 b4 b5 b6 b7 b8)
  (:init (handempty) (clear b0) (clear b1) (clear b2) (clear b3) (clear b4) (clear b5) (clear b6) (clear b7)
         (clear b8) (ontable b0) (ontable b1) (ontable b2) (ontable b3) (ontable b4) (ontable b5) (ontable b6)
         (ontable b7) (ontable b8))
  (:goal (and (on b0 b1) (on b1 b0))))
"""
"""Unsolvable, but each goal atom is reachable in the relaxation: Fast Downward's search runs through the
reachable states for minutes."""


def _marked(mark: str) -> list[tuple[int, str]]:
    """The processes whose environment carries ``mark`` (the run's and everything it started), with their
    command lines."""
    found = []
    for env in Path("/proc").glob("[0-9]*/environ"):
        try:
            if mark.encode() in env.read_bytes():
                found.append((int(env.parent.name), (env.parent / "cmdline").read_bytes().replace(b"\0", b" ")
                              .decode(errors="replace")))
        except OSError:  # ended meanwhile, or not ours
            continue
    return found


@pytest.mark.skipif(not Path("/proc/self/environ").exists(), reason="reads the processes' environments in /proc")
@pytest.mark.parametrize("stop", ["timeout", "SIGTERM"])
def test_no_engine_process_outlives_the_run(tmp_path: Path, stop: str) -> None:
    """unified-planning runs Fast Downward in a session of its own and kills it only at its own timeout; a stop
    of ours that came first (the time limit, a signal) left it running after attachplan had exited."""
    problem = write(tmp_path / "cycle.pddl", CYCLE)
    mark = f"attachplan-test-{os.getpid()}-{stop}"
    domain = ROOT / "tests" / "data" / "ipc" / "blocks" / "domain.pddl"
    argv = [sys.executable, "-m", "attachplan", "solve", str(domain), str(problem), "--backend", "search",
            "--timeout", "60" if stop == "SIGTERM" else "8"]
    proc = subprocess.Popen(argv, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, ATTACHPLAN_TEST_RUN=mark))
    try:
        for _ in range(600):  # Fast Downward's search must run when the stop comes, or the test proves nothing
            if any("downward" in cmd and pid != proc.pid for pid, cmd in _marked(mark)) or proc.poll() is not None:
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the run ended before Fast Downward started"
        if stop == "SIGTERM":
            proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 11 and "Traceback" not in err, err
        time.sleep(0.5)
        assert _marked(mark) == []
    finally:
        for pid, _ in _marked(mark):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
