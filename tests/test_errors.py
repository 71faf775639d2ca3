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
from conftest import DATA, HOP, IPC, PDDL, RunCli, ipc_files, ipc_problems, write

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


def typed(pre: str = "(at ?a)", eff: str = "(not (at ?a))", constraint: str = "", params: str = "") -> str:
    """``domain()`` with more types (robot, arm) and a robot parameter ?r, for the type checks of arguments."""
    text = domain(pre, eff).replace("(:types cell)", "(:types cell robot arm)")
    text = text.replace("(free ?c - cell))", "(free ?c - cell) (idle ?r - robot) (near ?x - (either robot arm)))")
    text = text.replace(":parameters (?a - cell)", f":parameters (?a - cell ?r - robot{params})")
    text = text.replace(':python "chk:ok")', ':python "chk:ok")\n    (:check (busy ?r - robot) :python "chk:ok")', 1)
    if constraint:
        text = text.replace("  (:action", f"  (:constraints (always {constraint}))\n  (:action")
    return text


TYPED_PROBLEM = problem().replace("c1 c2 - cell)", "c1 c2 - cell r1 - robot)")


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
    Case("duplicate-object", domain(), problem().replace("c1 c2 - cell", "c1 c2 c1 - cell"), "c1 - cell",
         "object 'c1' is declared twice", after="c1 c2 ", in_problem=True),
    Case("metric-without-total-cost", domain(), problem().replace("(:goal (at c2)))", "(:goal (at c2))\n"
         "  (:metric minimize (total-cost)))"), "minimize (total-cost)",
         "the metric minimises (total-cost), but the domain declares no function total-cost", in_problem=True),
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
    # -- the type of every argument (variable, constant, object) against its parameter's
    Case("type-variable-in-precondition", typed(pre="(and (at ?a) (idle ?a))"), None, "?a))",
         "variable '?a' of type cell does not fit parameter ?r - robot of predicate 'idle'", after="(idle"),
    Case("type-variable-in-effect", typed(eff="(not (at ?r))"), None, "?r))",
         "variable '?r' of type robot does not fit parameter ?c - cell of predicate 'at'", after="(not (at"),
    Case("type-variable-in-when-condition", typed(eff="(when (free ?r) (not (at ?a)))"), None, "?r)",
         "variable '?r' of type robot does not fit parameter ?c - cell of predicate 'free'", after="(when (free"),
    Case("type-variable-in-when-effect", typed(eff="(when (free ?a) (idle ?a))"), None, "?a))",
         "variable '?a' of type cell does not fit parameter ?r - robot of predicate 'idle'", after="(idle"),
    Case("type-forall-effect", typed(eff="(forall (?x - robot) (not (free ?x)))"), None, "?x)))",
         "variable '?x' of type robot does not fit parameter ?c - cell of predicate 'free'", after="(free"),
    Case("type-exists-precondition", typed(pre="(exists (?x - cell) (idle ?x))"), None, "?x))",
         "variable '?x' of type cell does not fit parameter ?r - robot of predicate 'idle'", after="(idle"),
    Case("type-forall-precondition", typed(pre="(forall (?x - robot) (imply (idle ?x) (at ?x)))"), None, "?x)))",
         "variable '?x' of type robot does not fit parameter ?c - cell of predicate 'at'", after="(at"),
    Case("type-check-atom", typed(pre="(and (at ?a) (ok ?r))"), None, "?r))",
         "variable '?r' of type robot does not fit parameter ?a - cell of check 'ok'", after="(ok"),
    Case("type-negated-check-atom", typed(pre="(not (busy ?a))"), None, "?a))",
         "variable '?a' of type cell does not fit parameter ?r - robot of check 'busy'", after="(busy"),
    Case("type-constant", typed(pre="(and (at ?a) (idle home))"), None, "home))",
         "constant 'home' of type cell does not fit parameter ?r - robot of predicate 'idle'"),
    Case("type-constraint", typed(constraint="(forall (?x - robot) (not (at ?x)))"), None, "?x)))",
         "variable '?x' of type robot does not fit parameter ?c - cell of predicate 'at'", after="(not (at"),
    Case("type-check-in-constraint", typed(constraint="(forall (?x - cell) (busy ?x))"), None, "?x))",
         "variable '?x' of type cell does not fit parameter ?r - robot of check 'busy'", after="(busy"),
    Case("type-either-parameter", typed(pre="(and (at ?a) (near ?a))"), None, "?a))",
         "variable '?a' of type cell does not fit parameter ?x - (either robot arm) of predicate 'near'",
         after="(near"),
    Case("type-either-variable", typed(pre="(and (at ?a) (at ?e))", params=" ?e - (either robot arm)"), None,
         "?e))", "variable '?e' of type (either robot arm) does not fit parameter ?c - cell of predicate 'at'",
         after="(at ?a) (at"),
    Case("type-function-in-cost", typed(eff="(and (not (at ?a)) (increase (total-cost) (w ?r)))"), None, "?r)))",
         "variable '?r' of type robot does not fit parameter ?c - cell of function 'w'", after="(w"),
    Case("type-object-in-goal", typed(), TYPED_PROBLEM.replace("(:goal (at c2))", "(:goal (and (at c2) (idle c2)))"),
         "c2)))", "object 'c2' of type cell does not fit parameter ?r - robot of predicate 'idle'", after="(idle",
         in_problem=True),
    Case("type-check-object-in-goal", typed(), TYPED_PROBLEM.replace("(:goal (at c2))", "(:goal (busy c2))"),
         "c2))", "object 'c2' of type cell does not fit parameter ?r - robot of check 'busy'", in_problem=True),
    Case("type-variable-in-goal", typed(), TYPED_PROBLEM.replace("(:goal (at c2))", "(:goal (exists (?x - robot) "
         "(at ?x)))"), "?x)))", "variable '?x' of type robot does not fit parameter ?c - cell of predicate 'at'",
         after="(at", in_problem=True),
    Case("type-object-in-init-value", typed(), TYPED_PROBLEM.replace("(at c1) ", "(at c1) (= (w r1) 3)"), "r1) 3",
         "object 'r1' of type robot does not fit parameter ?c - cell of function 'w'", in_problem=True),
    Case("type-free-object-in-domain", typed(pre="(and (at ?a) (at r1))"), TYPED_PROBLEM, "r1))",
         "object 'r1' of type robot does not fit parameter ?c - cell of predicate 'at'"),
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


@pytest.mark.parametrize("text", ["; nothing here\n", "", "\n  \n"])
def test_empty_file(tmp_path: Path, run_cli: RunCli, text: str) -> None:
    d = write(tmp_path / "domain.pddl", text)
    result = run_cli("check", d)
    assert result.code == 2 and "Traceback" not in result.err and result.out == ""
    assert result.err.startswith(f"{d}:1:1: error: the file has no domain (it is empty or only comments); "
                                 "expected '(define (domain NAME) ...)'")


def test_empty_problem_file(tmp_path: Path, run_cli: RunCli) -> None:
    d = write(tmp_path / "domain.pddl", domain())
    p = write(tmp_path / "p01.pddl", "")
    result = run_cli("solve", d, p)
    assert result.code == 2 and "Traceback" not in result.err
    assert f"{p}:1:1: error: the file has no problem (it is empty or only comments)" in result.err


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


@dataclass(frozen=True)
class WarningCase:
    id: str
    domain: str
    problem: str | None
    at: str
    """The text the warning's position is on (first occurrence after ``after``)."""
    message: str
    after: str = ""
    in_problem: bool = False


WARNING_CASES = [
    WarningCase("supertype-variable", typed(pre="(and (at ?a) (idle ?o))", params=" ?o - object"), None, "?o))",
                "variable '?o' of type object may be an object that does not fit parameter ?r - robot of predicate "
                "'idle' (object is not robot or a subtype of it; VAL rejects this, Fast Downward accepts it)",
                after="(idle"),
    WarningCase("either-variable-partly-fits", typed(pre="(and (at ?a) (busy ?e))", params=" ?e - (either cell robot)"),
                None, "?e))", "variable '?e' of type (either cell robot) may be an object that does not fit "
                "parameter ?r - robot of check 'busy' (cell is not robot or a subtype of it; VAL rejects this, "
                "Fast Downward accepts it)", after="(busy"),
    WarningCase("supertype-variable-in-goal", typed(pre="(and (at ?a) (busy ?r))"),
                TYPED_PROBLEM.replace("(:goal (at c2))", "(:goal (forall (?x) (not (idle ?x))))"), "?x)))",
                "variable '?x' of type object may be an object that does not fit parameter ?r - robot of predicate "
                "'idle'", after="(idle", in_problem=True),
    WarningCase("unused-check-domain", domain(), None, "ok ?a - cell",
                "check 'ok' is used in no precondition, effect condition or constraint of the domain "
                "(only a goal can still use it)"),
    WarningCase("unused-check-task", domain(), problem(), "ok ?a - cell",
                "check 'ok' is declared but used nowhere (in no precondition, effect condition, constraint or goal)"),
    WarningCase("missing-attachments-requirement", domain(pre="(ok ?a)").replace(" :attachments)", ")"), None,
                "ok ?a - cell", "the domain declares checks (check 'ok' here) but its :requirements do not list "
                ":attachments"),
]


def _warning_files(tmp_path: Path, case: WarningCase) -> tuple[Path, Path | None]:
    write(tmp_path / "chk.py", CHK)
    d = write(tmp_path / "domain.pddl", case.domain)
    p = write(tmp_path / "problem.pddl", case.problem) if case.problem is not None else None
    return d, p


@pytest.mark.parametrize("case", WARNING_CASES, ids=[c.id for c in WARNING_CASES])
def test_warning_position_and_message(case: WarningCase, tmp_path: Path, run_cli: RunCli) -> None:
    """A warning is FILE:LINE:COL: warning: MESSAGE on stderr; the run goes on (exit 0)."""
    d, p = _warning_files(tmp_path, case)
    source = case.problem if case.in_problem else case.domain
    assert source is not None
    line, column = _position(source, case.at, case.after)
    file = str(p if case.in_problem else d)
    warnings = (load_domain(d) if p is None else load_task(d, p)).warnings
    found = [w for w in warnings if case.message in w.message]
    assert len(found) == 1, warnings
    assert (found[0].span.file, found[0].span.line, found[0].span.column) == (file, line, column)

    result = run_cli("check", *([d] if p is None else [d, p]))
    assert result.code == 0, result.err
    lines = [x for x in result.err.splitlines() if case.message in x]
    assert len(lines) == 1 and lines[0].startswith(f"{file}:{line}:{column}: warning: "), result.err


def test_unused_check_warned_once(tmp_path: Path, run_cli: RunCli) -> None:
    """With a problem, the task's warning replaces the domain's (which could not know the goal)."""
    write(tmp_path / "chk.py", CHK)
    d = write(tmp_path / "domain.pddl", domain())
    p = write(tmp_path / "problem.pddl", problem())
    err = run_cli("check", d, p).err
    assert err.count("check 'ok'") == 1 and "is declared but used nowhere" in err


@pytest.mark.parametrize(
    ("pre", "eff", "goal", "constraint"),
    [("(ok ?a)", "(not (at ?a))", "(at c2)", ""), ("(at ?a)", "(when (not (ok ?a)) (not (at ?a)))", "(at c2)", ""),
     ("(at ?a)", "(not (at ?a))", "(and (at c2) (ok c2))", ""),
     ("(at ?a)", "(not (at ?a))", "(at c2)", "(forall (?c - cell) (ok ?c))")],
    ids=["precondition", "effect-condition", "goal", "constraint"],
)
def test_used_check_not_warned(tmp_path: Path, run_cli: RunCli, pre: str, eff: str, goal: str, constraint: str) -> None:
    write(tmp_path / "chk.py", CHK)
    extra = f"  (:constraints (always {constraint}))\n" if constraint else ""
    text = domain(pre, eff).replace("  (:action", extra + "  (:action") if constraint else domain(pre, eff)
    d = write(tmp_path / "domain.pddl", text)
    p = write(tmp_path / "problem.pddl", problem(goal=goal))
    result = run_cli("check", d, p)
    assert result.code == 0 and "warning" not in result.err, result.err


def test_no_warnings_on_the_benchmarks() -> None:
    """The type and usage warnings do not fire on the IPC domains nor on the bundled domains (first problems)."""
    pairs = [ipc_files(d, p) for d, p in ipc_problems(first_only=True)]
    pairs += [(q.parent / "domain.pddl", q) for q in sorted(PDDL.glob("*/p01.pddl"))]
    for q in sorted(DATA.glob("*/p*.pddl")):  # the test domains (asp_hop's problems are hop's)
        if not q.is_relative_to(IPC):
            pairs.append((q.parent / "domain.pddl" if (q.parent / "domain.pddl").is_file() else HOP / "domain.pddl", q))
    assert len(pairs) >= 30
    for d, p in pairs:
        assert load_task(d, p).warnings == (), (d, p)


def test_type_error_stops_solve_before_planning(tmp_path: Path, run_cli: RunCli) -> None:
    """Issue 10's case: a wrongly typed variable in an action body is exit 2 naming it, not 'no feasible plan'."""
    write(tmp_path / "chk.py", CHK)
    d = write(tmp_path / "domain.pddl", typed(pre="(and (at ?a) (ok ?a) (idle ?a))"))
    p = write(tmp_path / "problem.pddl", TYPED_PROBLEM)
    line, column = _position(d.read_text(), "?a))", "(idle")
    result = run_cli("solve", d, p)
    assert result.code == 2
    assert result.err.startswith(
        f"{d}:{line}:{column}: error: variable '?a' of type cell does not fit parameter ?r - robot of predicate 'idle'"
    )
    assert result.out == "" and "Traceback" not in result.err
