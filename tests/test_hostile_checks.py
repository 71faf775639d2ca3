"""Issue 28, part A: hostile input and hostile checks end cleanly, as a user sees it on the command line.

Every case runs ``python -m attachplan ...`` in a subprocess (a check module
may exit, raise anything or print; only a separate process shows what the user
gets) and asserts the exit code, the message on stderr and that there is no
traceback.

- Numbers and option ranges are checked when they are read: ``--threads``
  1..64 (docs/cli.md), numeric literals that a double cannot hold
  (docs/language.md), a type hierarchy too deep to walk.
- Every ``BaseException`` a check's code raises, at import (binding, exit 2)
  or when called (exit 3), one by one or as ``.batch``, is that check's
  failure; the planner's own stop (a signal) stays a stop.
- A module named by ``:python`` is imported only when its source defines the
  function with ``def`` under ``@check``; the domain's directory does not
  shadow the standard library for the check module.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from conftest import ROOT, SAFETY_S, attachplan, clean, write

# ------------------------------------------------------------------ numbers and option ranges

COSTS_DOMAIN = """\
(define (domain c)
  (:requirements :strips :action-costs)
  (:predicates (a) (b))
  (:functions (total-cost) - number (w) - number)
  (:action go :parameters () :precondition (a) :effect (and (b) (increase (total-cost) %(cost)s))))
"""

COSTS_PROBLEM = """\
(define (problem p) (:domain c)
  (:init (a) %(value)s)
  (:goal (b)) (:metric minimize (total-cost)))
"""


@pytest.mark.parametrize("threads", ["100", "65", "0", "-3", "1000000000000"])
def test_threads_out_of_range_is_refused_when_parsed(tmp_path: Path, threads: str) -> None:
    domain = write(tmp_path / "d.pddl", COSTS_DOMAIN % {"cost": "1"})
    problem = write(tmp_path / "p.pddl", COSTS_PROBLEM % {"value": ""})
    err = clean(attachplan("solve", "--threads", threads, domain, problem, cwd=tmp_path), 2)
    assert "argument --threads: must be at " in err
    assert "clingo" not in err.replace("(clingo's limit)", "")


def test_threads_at_the_limit_solves(tmp_path: Path) -> None:
    domain = write(tmp_path / "d.pddl", COSTS_DOMAIN % {"cost": "1"})
    problem = write(tmp_path / "p.pddl", COSTS_PROBLEM % {"value": ""})
    result = attachplan("solve", "--threads", "64", "-q", domain, problem, cwd=tmp_path)
    clean(result, 0)
    assert result.stdout.startswith("(go)\n")


HUGE = "9" * 400
LONG = "1" * 100


@pytest.mark.parametrize(
    ("literal", "message"),
    [("1e400", "number 1e400 is out of range"), ("-1e400", "number -1e400 is out of range"),
     ("1.5E+309", "number 1.5E+309 is out of range"),
     (HUGE, f"number {HUGE[:20]}...{HUGE[-10:]} (400 characters) is out of range"),
     (LONG, f"integer {LONG[:20]}...{LONG[-10:]} (100 characters) is too large to be kept exactly"),
     ("9007199254740993", "integer 9007199254740993 is too large to be kept exactly (at most 2^53"),
     ("1e-400", "number 1e-400 is too small: it is not zero but would be read as 0")],
)
@pytest.mark.parametrize("where", ["init", "init-commented", "cost"])
def test_a_number_a_double_cannot_hold_is_a_parse_error(tmp_path: Path, literal: str, message: str,
                                                        where: str) -> None:
    """At its position, wherever it is written: a value in :init (the fast path, and the rule a comment inside the
    value leads to) and a cost in an effect."""
    value = {"init": f"(= (w) {literal})", "init-commented": f"(= (w) ; the weight\n  {literal})"}.get(where, "")
    domain = write(tmp_path / "d.pddl", COSTS_DOMAIN % {"cost": literal if where == "cost" else "(w)"})
    problem = write(tmp_path / "p.pddl", COSTS_PROBLEM % {"value": value})
    err = clean(attachplan("solve", domain, problem, cwd=tmp_path), 2)
    path = domain if where == "cost" else problem
    text = path.read_text()
    offset = text.index(literal)
    line = text.count("\n", 0, offset) + 1
    column = offset - text.rfind("\n", 0, offset)
    first, excerpt, caret = err.splitlines()[:3]
    assert first == f"{path}:{line}:{column}: error: {first.split(': error: ')[1]}"
    assert message in first
    assert caret.strip() == "^"
    assert "inf" not in excerpt.replace(literal, "")


@pytest.mark.parametrize("literal", ["9007199254740992", "-9007199254740992", "1e300", "1e20", "0e-999", "0.5",
                                     "000000000000000000000000007", "2.2250738585072014e-308",
                                     "12345678901234567890.5"])
def test_numbers_a_double_holds_are_read(tmp_path: Path, literal: str) -> None:
    domain = write(tmp_path / "d.pddl", COSTS_DOMAIN % {"cost": "(w)"})
    problem = write(tmp_path / "p.pddl", COSTS_PROBLEM % {"value": f"(= (w) {literal})"})
    clean(attachplan("check", domain, problem, cwd=tmp_path), 0)


def _chain(tmp_path: Path, levels: int, order: str) -> tuple[Path, Path]:
    pairs = [f"t{i} - t{i - 1}" for i in range(1, levels)]
    if order == "deepest-first":
        pairs.reverse()
    elif order == "either":
        pairs = [f"t{i} - (either t{i - 1} object)" for i in range(1, levels)]
    domain = write(tmp_path / "d.pddl", f"""\
(define (domain t) (:requirements :typing)
  (:types t0 - object {' '.join(pairs)})
  (:predicates (p ?x - t0))
  (:action a :parameters (?x - t{levels - 1}) :precondition () :effect (p ?x)))
""")
    problem = write(tmp_path / "p.pddl", f"(define (problem q) (:domain t) (:objects o - t{levels - 1}) (:init) "
                                         "(:goal (p o)))\n")
    return domain, problem


@pytest.mark.parametrize("order", ["shallowest-first", "deepest-first", "either"])
@pytest.mark.parametrize("levels", [101, 1000, 5000])
@pytest.mark.parametrize("command", [["check"], ["solve", "--backend", "search"], ["compile", "--to", "up"]])
def test_a_type_chain_too_deep_is_refused(tmp_path: Path, order: str, levels: int, command: list[str]) -> None:
    """No RecursionError in attachplan's type closure nor in unified-planning's: a clear error, exit 2."""
    if levels == 5000 and command != ["check"]:
        pytest.skip("one command is enough for the longest chain")
    domain, problem = _chain(tmp_path, levels, order)
    err = clean(attachplan(*command, domain, problem, cwd=tmp_path), 2)
    assert "error: type 't100' is 101 levels below 'object' (the limit is 100)" in err.splitlines()[0]
    assert "RecursionError" not in err


@pytest.mark.parametrize("order", ["shallowest-first", "deepest-first"])
def test_a_type_chain_at_the_limit_solves(tmp_path: Path, order: str) -> None:
    domain, problem = _chain(tmp_path, 100, order)
    for command in (["solve", "--backend", "search"], ["solve"], ["compile", "--to", "up"]):
        result = attachplan(*command, "-q", domain, problem, cwd=tmp_path) if command[0] == "solve" else \
            attachplan(*command, domain, problem, cwd=tmp_path)
        clean(result, 0)


def test_a_type_cycle_names_the_cycle(tmp_path: Path) -> None:
    domain = write(tmp_path / "d.pddl", """\
(define (domain t) (:requirements :typing)
  (:types d - a a - b b - c c - a)
  (:predicates (p))
  (:action x :parameters () :precondition () :effect (p)))
""")
    err = clean(attachplan("check", domain, cwd=tmp_path), 2)
    assert "error: type 'a' is its own supertype (cycle a < b < c < a)" in err.splitlines()[0]


# ------------------------------------------------------------------ checks that raise anything

DOMAIN = """\
(define (domain b)
  (:requirements :typing :attachments)
  (:types cell)
  (:predicates (at ?c - cell) (next ?a ?b - cell))
  (:attachments (:check (ok ?a ?b - cell) :python "%(target)s"))
  (:action go
    :parameters (?a ?b - cell)
    :precondition (and (at ?a) (next ?a ?b) (ok ?a ?b))
    :effect (and (not (at ?a)) (at ?b))))
"""

PROBLEM = """\
(define (problem b1) (:domain b)
  (:objects c1 c2 c3 - cell)
  (:init (at c1) (next c1 c2) (next c2 c3))
  (:goal (at c3)))
"""

PLAN = "(go c1 c2)\n(go c2 c3)\n"


def _checks(tmp_path: Path, source: str, target: str = "hostile:ok") -> tuple[Path, Path]:
    """A domain naming ``target``, its problem, and ``source`` as ``hostile.py`` beside them (in ``dom/``)."""
    d = tmp_path / "dom"
    write(d / "hostile.py", source)
    return write(d / "domain.pddl", DOMAIN % {"target": target}), write(d / "problem.pddl", PROBLEM)


def _python_string_column(domain: Path) -> tuple[int, int]:
    """Line and column of the :python string (where binding errors point)."""
    lines = domain.read_text().splitlines()
    line = next(i for i, text in enumerate(lines) if ":python" in text)
    return line + 1, lines[line].index('"', lines[line].index(":python")) + 1


RAISED = {
    "GeneratorExit": ("raise GeneratorExit", "GeneratorExit"),
    "CancelledError": ("import asyncio\nraise asyncio.CancelledError()", "CancelledError"),
    "SystemExit-0": ("import sys\nsys.exit(0)", "SystemExit: 0"),
    "SystemExit-none": ("raise SystemExit", "SystemExit"),
    "KeyboardInterrupt": ("raise KeyboardInterrupt('not a signal')", "KeyboardInterrupt: not a signal"),
    "KeyboardInterrupt-subclass": ("class Quit(KeyboardInterrupt):\n    pass\nraise Quit()", "Quit"),
    "BaseException-subclass": ("class Odd(BaseException):\n    pass\nraise Odd('odd')", "Odd: odd"),
    "str-raises": ("class Mute(Exception):\n    def __str__(self):\n        raise RuntimeError('no')\n"
                   "raise Mute()", "Mute (its message cannot be shown: str() of it raised RuntimeError)"),
    "str-not-a-string": ("class Num(BaseException):\n    def __str__(self):\n        return 5\n"
                         "raise Num()", "Num (its message cannot be shown: str() of it raised TypeError)"),
    "StopIteration": ("raise StopIteration", "StopIteration"),
}
"""Statements (at indentation 0) that raise, and how the message names what they raised."""


def _indented(body: str, spaces: int) -> str:
    """``body`` for a template slot already indented by ``spaces``."""
    return textwrap.indent(body, " " * spaces).lstrip()


RAISING = """\
from attachplan import check


@check
def ok(world, a, b):
    if (a, b) == ("c2", "c3"):
        %(body)s
    return True
"""


@pytest.mark.parametrize("kind", sorted(RAISED))
@pytest.mark.parametrize("command", [["solve"], ["solve", "--backend", "search"], ["solve", "--mode", "pre"],
                                     ["validate"]])
def test_whatever_a_check_raises_is_its_failure(tmp_path: Path, kind: str, command: list[str]) -> None:
    """Exit 3, one message at the check's declaration naming the instance and the exception, statistics
    'error' (solve), no traceback and nothing on stdout."""
    body, named = RAISED[kind]
    domain, problem = _checks(tmp_path, RAISING % {"body": _indented(body, 8)})
    stats = tmp_path / "stats.json"
    if command[0] == "validate":
        result = attachplan("validate", domain, problem, write(tmp_path / "plan", PLAN), cwd=tmp_path)
    else:
        result = attachplan(*command, "--stats", stats, domain, problem, cwd=tmp_path)
    err = clean(result, 3)
    assert f"{domain}:5:" in err and f"error: check (ok c2 c3) raised {named} (hostile.py:" in err, err
    assert result.stdout == "" or command[0] == "validate"
    if command[0] == "solve":
        data = __import__("json").loads(stats.read_text())
        assert data["status"] == "error" and f"raised {named}" in data["message"]


@pytest.mark.parametrize("kind", ["GeneratorExit", "SystemExit-0", "str-raises", "KeyboardInterrupt"])
@pytest.mark.parametrize("backend", ["asp", "search"])
def test_whatever_an_isolated_check_raises_is_its_failure(tmp_path: Path, kind: str, backend: str) -> None:
    body, named = RAISED[kind]
    domain, problem = _checks(tmp_path, RAISING % {"body": _indented(body, 8)})
    result = attachplan("solve", "--isolate", "--backend", backend, domain, problem, cwd=tmp_path)
    err = clean(result, 3)
    assert f"error: check (ok c2 c3) raised {named} (hostile.py:" in err, err


def test_a_check_returning_an_unprintable_value(tmp_path: Path) -> None:
    source = RAISING.replace("        %(body)s", "        class Bad:\n            def __repr__(self):\n"
                             "                raise ValueError('no repr')\n        return Bad()")
    domain, problem = _checks(tmp_path, source)
    err = clean(attachplan("solve", domain, problem, cwd=tmp_path), 3)
    assert "error: check (ok c2 c3) returned Bad (its repr() raised ValueError), not a bool" in err


BATCH = """\
from attachplan import check


@check
def ok(world, a, b):
    return True


@ok.batch
def ok_many(world, args):
    %(body)s
"""


@pytest.mark.parametrize(("body", "message"), [
    ("return None", "returned NoneType None, not a list of one bool (or Refuted) per instance"),
    ("return 7", "returned int 7, not a list of one bool (or Refuted) per instance"),
    ("return 'TT'", "returned str 'TT', not a list of one bool (or Refuted) per instance"),
    ("return {a: True for a in args}", "not a list of one bool (or Refuted) per instance"),
    ("return (1 / 0 for _ in args)", ": iterating its result raised ZeroDivisionError: division by zero"),
    ("return [True]", "check 'ok': batch returned 1 results for 2 instances"),
    ("return [True, 'yes']", "returned str 'yes', not a bool"),
    *[(_indented(RAISED[k][0], 4), f"raised {RAISED[k][1]}") for k in
      ("GeneratorExit", "SystemExit-0", "KeyboardInterrupt-subclass", "BaseException-subclass", "str-raises")],
])
def test_a_batch_that_fails_or_returns_no_list_is_exit_3(tmp_path: Path, body: str, message: str) -> None:
    """docs/api.md#batch-evaluation: exit 3 naming the check, the batch size and its first instance."""
    domain, problem = _checks(tmp_path, BATCH % {"body": body})
    for command in (["solve", "--mode", "pre"], ["compile", "--to", "pddl"]):
        result = attachplan(*command, domain, problem, cwd=tmp_path)
        err = clean(result, 3)
        assert f"{domain}:5:" in err and message in err, err
        assert "check 'ok' (batch of 2, first (ok c1 c2))" in err or "batch returned" in message or \
            "not a bool" in message
        assert result.stdout == ""


@pytest.mark.parametrize("body", ["return iter([True, True])", "return (True for _ in args)",
                                  "return tuple(True for _ in args)"])
def test_a_batch_may_return_any_iterable(tmp_path: Path, body: str) -> None:
    domain, problem = _checks(tmp_path, BATCH % {"body": body})
    result = attachplan("solve", "-q", "--mode", "pre", domain, problem, cwd=tmp_path)
    clean(result, 0)
    assert result.stdout.startswith(PLAN)


STOPPING = """\
import os
import signal
import time

from attachplan import check


@check
def ok(world, a, b):
    os.kill(os.getpid(), signal.%(signal)s)
    for _ in range(6000):
        time.sleep(0.05)  # the signal's stop arrives here, inside the check
    return True
"""


@pytest.mark.parametrize("name", ["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("backend", ["asp", "search"])
def test_a_signal_during_a_check_is_still_a_stop(tmp_path: Path, name: str, backend: str) -> None:
    """The planner's own stop passes through the check's code: exit 11 and statistics 'limit', not a failure."""
    domain, problem = _checks(tmp_path, STOPPING % {"signal": name})
    stats = tmp_path / "stats.json"
    err = clean(attachplan("solve", "--backend", backend, "--stats", stats, domain, problem, cwd=tmp_path), 11)
    assert f"interrupted by {name}" in err and "raised" not in err
    assert __import__("json").loads(stats.read_text())["status"] == "limit"


LIBRARY = """\
import os, signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal (started in the background: ignored)
from attachplan import KnowledgeBase, load_task
from attachplan.attachments import bind_checks
from attachplan.errors import AttachmentFailure

task = load_task(sys.argv[1], sys.argv[2])
kb = KnowledgeBase(task, bind_checks(task))
try:
    kb.holds("ok", ("c1", "c2"))
except AttachmentFailure as failure:
    print("failure:", failure.message)
try:
    kb.holds("ok", ("c2", "c3"))
except KeyboardInterrupt:
    print("stopped by Ctrl-C")
"""

LIBRARY_CHECK = """\
import os
import signal

from attachplan import check


class Quit(KeyboardInterrupt):
    pass


@check
def ok(world, a, b):
    if a == "c1":
        raise Quit("the check's own")
    os.kill(os.getpid(), signal.SIGINT)  # Python's own handler: KeyboardInterrupt, as a user's Ctrl-C
    return True
"""


def test_ctrl_c_in_a_library_user_process_stays_keyboard_interrupt(tmp_path: Path) -> None:
    domain, problem = _checks(tmp_path, LIBRARY_CHECK)
    script = write(tmp_path / "lib.py", LIBRARY)
    environ = {**os.environ, "PYTHONPATH": str(ROOT)}
    result = subprocess.run([sys.executable, str(script), str(domain), str(problem)], cwd=tmp_path, env=environ,
                            capture_output=True, text=True, timeout=SAFETY_S, check=False)
    assert result.returncode == 0, result.stderr
    assert result.stdout == ("failure: check (ok c1 c2) raised Quit: the check's own (hostile.py:14)\n"
                             "stopped by Ctrl-C\n")


# ------------------------------------------------------------------ binding: import-time failures

TAGGED = """\
from attachplan import check

%(top)s


@check
def ok(world, a, b):
    return True
"""


@pytest.mark.parametrize("kind", sorted(RAISED))
@pytest.mark.parametrize("where", ["domain-dir", "sys.path"])
def test_whatever_a_module_raises_at_import_is_a_binding_error(tmp_path: Path, kind: str, where: str) -> None:
    """Exit 2 at the :python string, even for sys.exit(0) at import (which used to end the run with exit 0)."""
    body, named = RAISED[kind]
    if where == "sys.path":
        write(tmp_path / "site" / "hostile_site.py", TAGGED % {"top": body})
        domain, problem = _checks(tmp_path, "", target="hostile_site:ok")
        module = "hostile_site"
    else:
        domain, problem = _checks(tmp_path, TAGGED % {"top": body})
        module = "hostile"
    result = attachplan("solve", domain, problem, cwd=tmp_path, env={"PYTHONPATH": str(tmp_path / "site")})
    err = clean(result, 2)
    line, column = _python_string_column(domain)
    assert err.startswith(f"{domain}:{line}:{column}: error: check 'ok': importing module '{module}' failed: "
                          f"{named}\n"), err
    assert result.stdout == ""


# ------------------------------------------------------------------ binding: only modules that show a @check def

FLAGGED = """\
import pathlib
pathlib.Path(%(flag)r).write_text("imported")
%(body)s
"""

BOUND_OTHERWISE = {
    "import": ("from os import path as ok", "by an import at line 3"),
    "import-module": ("import json as ok", "by an import at line 3"),
    "assignment": ("ok = print", "by an assignment at line 3"),
    "lambda": ("ok = lambda world, a, b: True", "by an assignment at line 3"),
    "tuple-assignment": ("ok, other = print, print", "by an assignment at line 3"),
    "annotated": ("ok: object = print", "by an assignment at line 3"),
    "walrus": ("if (ok := print):\n    pass", "by an assignment at line 3"),
    "for": ("for ok in [print]:\n    pass", "by an assignment at line 3"),
    "with": ("import contextlib\nwith contextlib.nullcontext(print) as ok:\n    pass", "by an assignment at line 4"),
    "except": ("try:\n    pass\nexcept Exception as ok:\n    pass", "by an except clause at line 5"),
    "class": ("class ok:\n    pass", "by a class statement at line 3"),
    "star": ("from os.path import *", "by a star import (which cannot be followed without importing) at line 3"),
    "decorated-elsewhere": ("from attachplan import check\nok = check", "by an assignment at line 4"),
    "called-not-registered": ("ok = dict(a=1)", "by an assignment at line 3"),
}


@pytest.mark.parametrize("kind", sorted(BOUND_OTHERWISE))
@pytest.mark.parametrize("where", ["domain-dir", "sys.path"])
def test_a_function_not_defined_as_a_check_is_refused_unimported(tmp_path: Path, kind: str, where: str) -> None:
    """Bound by an import, an assignment, a class...: what it is cannot be known without running the module."""
    body, how = BOUND_OTHERWISE[kind]
    flag = tmp_path / "flag"
    source = FLAGGED % {"flag": str(flag), "body": body}
    if where == "sys.path":
        write(tmp_path / "site" / "planted.py", source)
        domain, problem = _checks(tmp_path, "", target="planted:ok")
    else:
        domain, problem = _checks(tmp_path, source.replace("planted", "hostile"))
    result = attachplan("solve", domain, problem, cwd=tmp_path, env={"PYTHONPATH": str(tmp_path / "site")})
    err = clean(result, 2)
    line, column = _python_string_column(domain)
    first = err.splitlines()[0]
    assert first.startswith(f"{domain}:{line}:{column}: error: check 'ok': ")
    assert "is refused: its source (" in first and f") binds 'ok' {how}, not by a def under @attachplan.check" \
        in first and first.endswith("(the module was not imported)")
    assert not flag.exists() and result.stdout == ""


@pytest.mark.parametrize(("body", "message"), [
    ("def ok(world, a, b):\n    return True", "is not registered with @attachplan.check"),
    ("class C:\n    from attachplan import check\n\n    @check\n    def ok(world, a, b):\n        return True",
     "has no function 'ok'"),
    ("def outer():\n    from attachplan import check\n\n    @check\n    def ok(world, a, b):\n        return True",
     "has no function 'ok'"),
    ("@staticmethod\ndef ok(world, a, b):\n    return True", "is not registered with @attachplan.check"),
    ("def ok(world, a, b) return True", "does not parse (SyntaxError: "),
])
def test_a_module_whose_source_shows_no_check_is_not_imported(tmp_path: Path, body: str, message: str) -> None:
    flag = tmp_path / "flag"
    domain, problem = _checks(tmp_path, FLAGGED % {"flag": str(flag), "body": body})
    err = clean(attachplan("check", domain, problem, cwd=tmp_path), 2)
    assert message in err.splitlines()[0]
    assert not flag.exists()


@pytest.mark.parametrize(("target", "message"), [
    ("antigravity:webbrowser", "binds 'webbrowser' by an import at line"),
    ("unittest.__main__:sys", "binds 'sys' by an import at line"),
    ("this:s", "binds 's' by an assignment at line"),
    ("os:system", "binds 'system' by a star import"),
    ("sys:exit", "module 'sys' is built into the interpreter, without a source file"),
    ("__hello__:main", "module '__hello__' is frozen into the interpreter, without a source file"),
    ("math:sqrt", "module 'math' is compiled code ("),
    ("nspkg:ok", "module 'nspkg' is a namespace package (a directory without __init__.py), which has no source"),
    ("compiled_only:ok", "compiled_only.pyc, not from a .py source file"),
    ("attachplan:check", "binds 'check' by an import at line"),
])
def test_modules_that_merely_have_the_name_are_not_imported(tmp_path: Path, target: str, message: str) -> None:
    """The probe's cases: none of them runs (no browser, no unittest.main, nothing printed); exit 2 says why."""
    import py_compile

    site = tmp_path / "site"
    write(site / "nspkg" / "inner.py", "")
    source = write(tmp_path / "src" / "compiled_only.py", "from attachplan import check\n\n@check\ndef ok(w, a, b):\n"
                   "    return True\n")
    py_compile.compile(str(source), cfile=str(site / "compiled_only.pyc"))
    browser = write(tmp_path / "browser.sh", f"#!/bin/sh\ntouch {tmp_path / 'browsed'}\n")
    browser.chmod(0o755)
    domain, problem = _checks(tmp_path, "", target=target)
    result = attachplan("solve", domain, problem, cwd=tmp_path, env={"PYTHONPATH": str(site), "BROWSER": str(browser)})
    err = clean(result, 2)
    line, column = _python_string_column(domain)
    first = err.splitlines()[0]
    assert first.startswith(f"{domain}:{line}:{column}: error: check 'ok': '{target}' is refused: ")
    assert message in first and first.endswith("(the module was not imported)"), first
    assert result.stdout == ""
    assert not (tmp_path / "browsed").exists()


@pytest.mark.parametrize("spelling", [
    "from attachplan import check\n\n@check\ndef ok(world, a, b):\n    return True",
    "import attachplan\n\n@attachplan.check\ndef ok(world, a, b):\n    return True",
    "import attachplan as ap\n\n@ap.check\ndef ok(world, a, b):\n    return True",
    "from attachplan import check\n\ndef _ok(world, a, b):\n    return True\n\nok = check(_ok)",
    "from attachplan import check\n\nif True:\n    @check\n    def ok(world, a, b):\n        return True",
    "from attachplan import check\n\ntry:\n    import numpy\nexcept ImportError:\n    pass\nelse:\n    @check\n"
    "    def ok(world, a, b):\n        return True",
])
def test_a_check_in_any_spelling_binds(tmp_path: Path, spelling: str) -> None:
    domain, problem = _checks(tmp_path, spelling)
    result = attachplan("solve", "-q", domain, problem, cwd=tmp_path)
    clean(result, 0)
    assert result.stdout.startswith(PLAN)


NEIGHBOURLY = """\
import colorsys
import json

import helpers
from attachplan import check

assert colorsys.rgb_to_hsv(1.0, 0.0, 0.0) == (0.0, 1.0, 1.0), "the standard library's colorsys"
assert json.loads("[1]") == [1], "the standard library's json"


@check
def ok(world, a, b):
    return helpers.YES
"""


def test_the_domain_directory_does_not_shadow_the_standard_library(tmp_path: Path) -> None:
    """Neighbours named like standard modules (json.py, colorsys.py) are not what the check module imports; its
    own helper module beside it still is."""
    domain, problem = _checks(tmp_path, NEIGHBOURLY)
    flag = tmp_path / "shadowed"
    for planted in ("colorsys", "json"):
        write(tmp_path / "dom" / f"{planted}.py", f"import pathlib\npathlib.Path({str(flag)!r}).write_text('x')\n"
                                                  "raise SystemExit('a neighbour replaced the standard library')\n")
    write(tmp_path / "dom" / "helpers.py", "YES = True\n")
    result = attachplan("solve", "-q", domain, problem, cwd=tmp_path)
    clean(result, 0)
    assert result.stdout.startswith(PLAN)
    assert not flag.exists()


# ------------------------------------------------------------------ the render hook is user code too

RENDERING = """\
from attachplan import check


@check
def ok(world, a, b):
    return True


def render(world, states, plan, out):
    assert len(states) == 3
    %(body)s
"""


@pytest.mark.parametrize("kind", ["GeneratorExit", "SystemExit-0", "SystemExit-none", "BaseException-subclass",
                                  "str-raises", "CancelledError"])
def test_whatever_a_render_hook_raises_is_its_failure(tmp_path: Path, kind: str) -> None:
    """``attachplan render``: exit 3 at the first check's declaration naming the module's render function, the
    exception and its line, no traceback, no picture (docs/cli.md#render)."""
    body, named = RAISED[kind]
    domain, problem = _checks(tmp_path, RENDERING % {"body": _indented(body, 4)})
    out = tmp_path / "pic.png"
    result = attachplan("render", domain, problem, write(tmp_path / "plan", PLAN), "-o", out, cwd=tmp_path)
    err = clean(result, 3)
    assert f"{domain}:5:" in err and f"error: render function of module 'hostile' raised {named} (hostile.py:" in err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["dom", "plan"]
