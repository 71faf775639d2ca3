"""Errors that point into the author's code (issue 29, item 2; docs/api.md#return-values-and-failures).

A raising check's message names the file and line of the raise in the
check's module (or a file beside it); ``solve --traceback`` prints the
check's own traceback, attachplan's frames left out; a limit that stops a
running check names it and its arguments.  Every test runs ``python -m
attachplan ...`` as a user would.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT, SAFETY_S, attachplan

DOMAIN = """\
(define (domain depot)
  (:requirements :typing :attachments)
  (:types place)
  (:predicates (at ?p - place) (road ?a ?b - place))
  (:attachments
    (:check (clear ?a ?b - place) :python "drone:clear")
    (:check (safe) :reads (at) :python "drone:safe"))
  (:constraints (always (safe)))
  (:action fly
    :parameters (?a ?b - place)
    :precondition (and (at ?a) (road ?a ?b) (clear ?a ?b))
    :effect (and (not (at ?a)) (at ?b))))
"""

PROBLEM = """\
(define (problem depot-1) (:domain depot)
  (:objects depot hub cust - place)
  (:init (at depot) (road depot hub) (road hub cust) (road depot cust))
  (:goal (at cust)))
"""

CHECKS = """\
import json
import time

import geo
from attachplan import check


@check
def clear(world, a, b):
    if (a, b) == ("depot", "cust"):
        %(clear)s
    return True


@check
def safe(world, *, state):
    %(safe)s
    return True
"""

GEO = """\
def zone_of(cell):
    raise LookupError(f"no zone for {cell}")  # line 2
"""



def domain_with(tmp_path: Path, clear: str = "pass", safe: str = "pass") -> tuple[Path, Path]:
    d = tmp_path / "dom"
    d.mkdir(parents=True, exist_ok=True)
    (d / "drone.py").write_text(CHECKS % {"clear": clear, "safe": safe})
    (d / "geo.py").write_text(GEO)
    (d / "domain.pddl").write_text(DOMAIN)
    (d / "p1.pddl").write_text(PROBLEM)
    return d / "domain.pddl", d / "p1.pddl"


def error_line(result: subprocess.CompletedProcess[str], code: int) -> str:
    """The one ``error:`` line of stderr, after asserting the exit code and that no traceback was printed."""
    assert result.returncode == code, (result.returncode, result.stdout, result.stderr)
    assert "Traceback" not in result.stderr, result.stderr
    (line,) = [x for x in result.stderr.splitlines() if ": error: " in x]
    return line


# ------------------------------------------------------------------ the file and line of the raise


@pytest.mark.parametrize("command", [["solve"], ["solve", "--backend", "search"], ["solve", "--mode", "clear=pre"],
                                     ["solve", "--isolate"]])
def test_the_message_names_the_line_of_the_raise_in_the_check_module(tmp_path: Path, command: list[str]) -> None:
    domain, problem = domain_with(tmp_path, clear="raise ValueError('boom')")
    line = error_line(attachplan(*command, domain, problem, cwd=tmp_path), 3)
    assert line == f"{domain}:6:14: error: check (clear depot cust) raised ValueError: boom (drone.py:11)"


def test_a_raise_in_a_module_beside_the_check_names_that_module(tmp_path: Path) -> None:
    domain, problem = domain_with(tmp_path, clear="geo.zone_of(b)")
    line = error_line(attachplan("solve", domain, problem, cwd=tmp_path), 3)
    assert line.endswith("check (clear depot cust) raised LookupError: no zone for cust (geo.py:2)"), line


def test_a_raise_inside_a_library_names_the_check_line_that_called_it(tmp_path: Path) -> None:
    domain, problem = domain_with(tmp_path, clear="json.loads('{')")
    line = error_line(attachplan("solve", domain, problem, cwd=tmp_path), 3)
    assert "check (clear depot cust) raised JSONDecodeError: " in line and line.endswith("(drone.py:11)"), line


def test_the_statistics_carry_the_same_message(tmp_path: Path) -> None:
    domain, problem = domain_with(tmp_path, clear="raise ValueError('boom')")
    stats = tmp_path / "stats.json"
    error_line(attachplan("solve", "--stats", stats, domain, problem, cwd=tmp_path), 3)
    data = json.loads(stats.read_text())
    assert data["status"] == "error"
    assert data["message"] == "check (clear depot cust) raised ValueError: boom (drone.py:11)"


# ------------------------------------------------------------------ --traceback


@pytest.mark.parametrize("backend", ["asp", "search"])
def test_traceback_prints_the_checks_own_frames_and_not_attachplans(tmp_path: Path, backend: str) -> None:
    domain, problem = domain_with(tmp_path, clear="geo.zone_of(b)")
    result = attachplan("solve", "--backend", backend, "--traceback", domain, problem, cwd=tmp_path)
    assert result.returncode == 3, result.stderr
    err = result.stderr
    drone, geo = domain.parent / "drone.py", domain.parent / "geo.py"
    assert "attachplan: the traceback of check (clear depot cust) (attachplan's own frames left out):" in err
    assert "Traceback (most recent call last):" in err
    assert f'File "{drone}", line 11, in clear\n    geo.zone_of(b)' in err, err
    assert f'File "{geo}", line 2, in zone_of' in err, err
    assert "LookupError: no zone for cust" in err
    frames = [x for x in err.splitlines() if x.lstrip().startswith('File "')]
    assert len(frames) == 2, frames  # nothing of attachplan (attachments.py, the backends, the CLI)
    assert str(ROOT / "attachplan") not in err
    # the message follows, as without --traceback
    assert err.rstrip().splitlines()[-3].endswith("raised LookupError: no zone for cust (geo.py:2)")


def test_traceback_is_printed_only_when_asked_for(tmp_path: Path) -> None:
    domain, problem = domain_with(tmp_path, clear="raise ValueError('boom')")
    error_line(attachplan("solve", domain, problem, cwd=tmp_path), 3)  # asserts no "Traceback"
    solved = attachplan("solve", "-q", "--traceback", *domain_with(tmp_path / "fine"), cwd=tmp_path)
    assert solved.returncode == 0 and solved.stderr == "", solved.stderr


# ------------------------------------------------------------------ a limit names the running check


@pytest.mark.parametrize(("backend", "timeout", "which", "running"), [
    ("asp", "4", "clear", "check (clear depot cust)"),  # (past the start on a loaded machine)
    ("asp", "4", "safe", "check (safe) in state {(at cust)}"),  # in clingo's propagator, another thread
    ("search", "10", "clear", "check (clear depot cust)"),  # (unified-planning's import takes seconds)
])
def test_a_limit_names_the_check_that_was_running(tmp_path: Path, backend: str, timeout: str, which: str,
                                                  running: str) -> None:
    sleep = "time.sleep(120)"
    if which == "clear":
        domain, problem = domain_with(tmp_path, clear=sleep)
    else:
        domain, problem = domain_with(tmp_path, safe=f"if ('at', 'cust') in state:\n        {sleep}")
    stats = tmp_path / "stats.json"
    result = attachplan("solve", "--backend", backend, "--timeout", timeout, "--stats", stats, domain, problem,
                        cwd=tmp_path)
    assert result.returncode == 11, result.stderr
    assert "Traceback" not in result.stderr
    expected = f"time limit of {timeout} s reached while {running} was running"
    assert expected in result.stderr, result.stderr
    assert expected in json.loads(stats.read_text())["message"]


@pytest.mark.parametrize(("backend", "which", "running"), [
    ("asp", "clear", "check (clear depot cust)"),
    ("asp", "safe", "check (safe) in state {(at cust)}"),  # in clingo's propagator, another thread
    ("search", "clear", "check (clear depot cust)"),
    ("search", "safe", "check (safe) in state {(at cust)}"),
])
@pytest.mark.parametrize("signum", ["SIGTERM", "SIGINT"])
@pytest.mark.parametrize("isolate", [False, True])
def test_a_signal_names_the_check_that_was_running(tmp_path: Path, backend: str, which: str, running: str,
                                                  signum: str, isolate: bool) -> None:
    """A signal's stop names the running check wherever it runs, as the time limit does (the main thread, a
    solver's thread, a worker process under --isolate)."""
    import signal

    sleep = "__import__('sys').stderr.write('check running\\n'); __import__('sys').stderr.flush(); time.sleep(120)"
    if which == "clear":
        domain, problem = domain_with(tmp_path, clear=sleep)
    else:
        domain, problem = domain_with(tmp_path, safe=f"if ('at', 'cust') in state:\n        {sleep}")
    if isolate and backend == "asp" and which == "clear":  # its instances go to the workers at once (docs/cli.md)
        running = "check 'clear' (batch of 2, first (clear depot cust))"
    stats = tmp_path / "stats.json"
    environ = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH"))
                                                           if p)}
    proc = subprocess.Popen([sys.executable, "-m", "attachplan", "solve", "--backend", backend,
                             *(["--isolate"] if isolate else []), "--stats", str(stats), str(domain), str(problem)],
                            cwd=tmp_path, env=environ, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stderr is not None
    seen = ""
    for line in proc.stderr:
        seen += line
        if line.startswith("check running"):
            proc.send_signal(getattr(signal, signum))
            break
    _, err = proc.communicate(timeout=SAFETY_S)
    err = seen + err
    assert proc.returncode == 11, err
    assert "Traceback" not in err
    expected = f"interrupted by {signum} while {running} was running"
    assert expected in err, err
    assert json.loads(stats.read_text())["message"].startswith(expected)
