"""Every class of input error: exact file, line, column and message; exit 2, no traceback.

Each case is a small domain (and problem) with one mistake.  The expected
position is located in the text itself (the caret must sit on the offending
name), then checked twice: on the exception the API raises, and on the first
stderr line of ``attachplan check`` (``FILE:LINE:COL: error: ...``, the source
line, a caret).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest
from conftest import RunCli, write

from attachplan.checker import load_domain, load_task
from attachplan.errors import AttachplanError, PDDLSemanticError, PDDLSyntaxError

DOMAIN = """\
(define (domain d)
  (:requirements :typing :negative-preconditions :attachments)
  (:types cell)
  (:constants home - cell)
  (:predicates (at ?c - cell) (free ?c - cell))
  (:functions (w ?c - cell))
  (:attachments
    (:check (ok ?a - cell) :python "chk:ok")%(checks)s)
  (:action go
    :parameters (?a - cell)
    :precondition %(pre)s
    :effect %(eff)s)
%(extra)s)
"""

PROBLEM = """\
(define (problem p) (:domain d)
  (:objects c1 c2 - cell)
  (:init (at c1) %(init)s)
  (:goal %(goal)s))
"""

CHK = """\
from attachplan import check


@check
def ok(world, a):
    return True
"""


def domain(pre: str = "(at ?a)", eff: str = "(not (at ?a))", checks: str = "", extra: str = "") -> str:
    return DOMAIN % {"pre": pre, "eff": eff, "checks": checks, "extra": extra}


def problem(init: str = "", goal: str = "(at c2)") -> str:
    return PROBLEM % {"init": init, "goal": goal}


@dataclass(frozen=True)
class Case:
    id: str
    domain: str
    problem: str | None
    at: str
    """The text the caret must be on (first occurrence after ``after``)."""
    message: str
    after: str = ""
    in_problem: bool = False
    kind: type[AttachplanError] = PDDLSemanticError


CASES = [
    Case("undeclared-predicate", domain(pre="(and (at ?a) (foo ?a))"), None, "foo ?a",
         "undeclared predicate or check 'foo'"),
    Case("undeclared-check", domain(pre="(nochk ?a)"), None, "nochk", "undeclared predicate or check 'nochk'"),
    Case(
        "undeclared-type",
        domain().replace("(?a - cell)", "(?a - celt)"),
        None,
        "?a - celt",
        "undeclared type 'celt' in action 'go'",
    ),
    Case("undeclared-type-in-problem", domain(), problem().replace("c2 - cell", "c2 - room"), "c1 c2 - room",
         "undeclared type 'room' in object 'c1'", in_problem=True),
    Case("undeclared-object-in-init", domain(), problem(init="(at c9)"), "c9)", "undeclared object or constant 'c9'",
         in_problem=True),
    Case("undeclared-object-in-goal", domain(), problem(goal="(at nowhere)"), "nowhere",
         "undeclared object or constant 'nowhere'", in_problem=True),
    Case("undeclared-object-in-domain", domain(pre="(at c9)"), problem(), "c9)",
         "undeclared object or constant 'c9' (neither a domain constant nor a problem object)"),
    Case("wrong-arity-predicate", domain(eff="(at ?a ?a)"), None, "at ?a ?a",
         "predicate 'at' takes 1 argument(s), got 2"),
    Case("wrong-arity-check", domain(pre="(ok)"), None, "ok)", "check 'ok' takes 1 argument(s), got 0",
         after=":precondition"),
    Case("wrong-arity-in-init", domain(), problem(init="(free)"), "free)",
         "predicate 'free' takes 1 argument(s), got 0", in_problem=True),
    Case("wrong-type-in-init", domain(), problem().replace("(:objects c1 c2 - cell)", "(:objects c1 c2 - cell x)")
         .replace("(at c1) ", "(at c1) (at x)"), "x)", "object 'x' of type object does not fit parameter ?c - cell",
         after="(at c1) (at", in_problem=True),
    Case("reads-static", domain(checks='\n    (:check (near ?a - cell) :python "chk:ok" :reads (free))'), None,
         "near", "check 'near' :reads 'free', a static predicate"),
    Case("reads-undeclared", domain(checks='\n    (:check (near ?a - cell) :python "chk:ok" :reads (nope))'), None,
         "near", "check 'near' :reads 'nope', which is not a declared predicate"),
    Case("check-in-effect", domain(eff="(and (not (at ?a)) (ok ?a))"), None, "ok ?a))",
         "check atom 'ok' in an effect: checks are never changed by actions"),
    Case("check-in-init", domain(), problem(init="(ok c1)"), "ok c1", "check atom 'ok' in :init", in_problem=True),
    Case("clash-check-predicate", domain(checks='\n    (:check (free ?a - cell) :python "chk:ok")'), None,
         "free ?a - cell) :python", "check 'free' clashes with the predicate of the same name"),
    Case("clash-function-predicate", domain().replace("(:functions (w ?c - cell))", "(:functions (at ?c - cell))"),
         None, "at ?c - cell))", "function 'at' clashes with the predicate of the same name", after=":functions"),
    Case("function-as-predicate", domain(pre="(w ?a)"), None, "w ?a)", "'w' is a function, not a predicate",
         after=":precondition"),
    Case("changes-static-function", domain(eff="(increase (w ?a) 1)"), None, "w ?a) 1",
         "an action changes function 'w': only (increase (total-cost) N) is supported"),
    Case("numeric-effect", domain(eff="(decrease (w ?a) 1)"), None, "decrease",
         "numeric effect 'decrease' is not supported"),
    Case("numeric-comparison", domain(pre="(> (w ?a) 1)"), None, "> (w", "numeric comparison '>' is not supported"),
    Case("durative-action", domain(extra="  (:durative-action move :parameters (?a - cell) :duration (= ?duration 1)\n"
                                   "    :condition (at start (at ?a)) :effect (at end (not (at ?a))))\n"),
         None, ":durative-action", "durative actions (:durative-action) are not supported"),
    Case("derived-predicate", domain(extra="  (:derived (free ?c - cell) (not (at ?c)))\n"), None, ":derived",
         "derived predicates (:derived) are not supported"),
    Case("preference", domain(), problem(goal="(preference p1 (at c2))"), "(preference",
         "preferences (PDDL3) are not supported", in_problem=True),
    Case("duplicate-action", domain(extra="  (:action go :parameters () :effect (and))\n"), None, "go :parameters ()",
         "action 'go' is declared twice"),
    Case("python-path-not-module", domain(checks='\n    (:check (near ?a - cell) :python "chk.py:ok")'), None,
         '"chk.py:ok"', 'check \'near\': :python must be "MODULE:FUNCTION" with a dotted Python module name'),
    Case("syntax-unexpected-token", domain(pre="(at ?a))"), None, ":effect", "unexpected ':effect'",
         after="(at ?a))", kind=PDDLSyntaxError),
    Case("syntax-bad-character", domain(pre="(at ?a!)"), None, "!", "unexpected character '!'", kind=PDDLSyntaxError),
    Case("syntax-problem", domain(), problem(init="(at c1"), ":goal", "unexpected ':goal'", in_problem=True,
         kind=PDDLSyntaxError),
]


def _position(text: str, at: str, after: str) -> tuple[int, int]:
    start = text.index(after) + len(after) if after else 0
    index = text.index(at, start)
    line = text.count("\n", 0, index) + 1
    column = index - (text.rfind("\n", 0, index) + 1) + 1
    return line, column


def _files(tmp_path: Path, case: Case) -> tuple[Path, Path | None]:
    write(tmp_path / "chk.py", CHK)
    d = tmp_path / "domain.pddl"
    d.write_text(case.domain)
    p = None
    if case.problem is not None:
        p = tmp_path / "problem.pddl"
        p.write_text(case.problem)
    return d, p


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_error_position_and_message(case: Case, tmp_path: Path, run_cli: RunCli) -> None:
    d, p = _files(tmp_path, case)
    source = case.problem if case.in_problem else case.domain
    assert source is not None
    line, column = _position(source, case.at, case.after)
    file = str(p if case.in_problem else d)
    with pytest.raises(AttachplanError) as info:
        if p is None:
            load_domain(d)
        else:
            load_task(d, p)
    exc = info.value
    assert isinstance(exc, case.kind)
    assert exc.span is not None
    assert (exc.span.file, exc.span.line, exc.span.column) == (file, line, column)
    assert case.message in exc.message
    assert exc.exit_code == 2

    args = [d] if p is None else [d, p]
    result = run_cli("check", *args)
    assert result.code == 2
    first, source_line, caret = result.err.splitlines()[:3]
    assert first.startswith(f"{file}:{line}:{column}: error: ")
    assert case.message in first
    assert source_line.strip() == source.splitlines()[line - 1].strip()
    assert caret.strip() == "^" and len(caret) - len(caret.lstrip()) - 4 == column - 1
    assert "Traceback" not in result.err and result.out == ""


def test_end_of_file(tmp_path: Path, run_cli: RunCli) -> None:
    text = domain().rstrip().removesuffix(")")  # the closing parenthesis of define is missing
    d = write(tmp_path / "domain.pddl", text)
    lines = text.splitlines()
    with pytest.raises(PDDLSyntaxError) as info:
        load_domain(d)
    assert (info.value.span.line, info.value.span.column) == (len(lines), len(lines[-1]) + 1)  # type: ignore[union-attr]
    assert "unexpected end of file" in info.value.message
    result = run_cli("check", d)
    assert result.code == 2
    assert result.err.startswith(f"{d}:{len(lines)}:{len(lines[-1]) + 1}: error: unexpected end of file")


def test_empty_file(tmp_path: Path, run_cli: RunCli) -> None:
    d = write(tmp_path / "domain.pddl", "; nothing here\n")
    result = run_cli("check", d)
    assert result.code == 2 and "unexpected end of file" in result.err and "Traceback" not in result.err


def test_missing_file(tmp_path: Path, run_cli: RunCli) -> None:
    result = run_cli("check", tmp_path / "none.pddl")
    assert result.code == 2
    assert result.err.startswith(f"{tmp_path / 'none.pddl'}: error: cannot read file")


def test_problem_given_as_domain(tmp_path: Path, run_cli: RunCli) -> None:
    p = write(tmp_path / "problem.pddl", problem())
    result = run_cli("check", p)
    assert result.code == 2 and result.err.startswith(f"{p}:1:") and "error: unexpected" in result.err


def test_warnings_are_not_errors(tmp_path: Path, run_cli: RunCli) -> None:
    """A missing or unknown requirement flag is a warning: FILE:LINE:COL: warning: ..., exit 0."""
    write(tmp_path / "chk.py", CHK)
    d = write(tmp_path / "domain.pddl", domain().replace(":attachments)", ":attachments :frobnicate)"))
    result = run_cli("check", d)
    assert result.code == 0, result.err
    assert f"{d}:1:1: warning: unknown requirement flag ':frobnicate' (ignored)" in result.err.splitlines()


def test_usage_errors_exit_2(tmp_path: Path, run_cli: RunCli) -> None:
    assert run_cli("solve").code == 2
    assert run_cli("nosuchcommand").code == 2
    assert run_cli("solve", "a", "b", "--plans", "zero").code == 2
