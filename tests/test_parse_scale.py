"""The parser and checker at scale: nesting depth, wide error excerpts, large problems.

* Formulas nested exactly ``MAX_DEPTH`` levels go through every stage (check,
  both backends, validate, the printer); one level more is a clean error
  naming the depth, with the caret on the opening parenthesis that passes the
  limit — for ``and`` and ``not`` nesting, in preconditions, goals and effects.
* An error on a very long line shows a cut excerpt with the caret on the
  offending character.
* The parser's fast paths (flat ``:init`` runs, flat ``(and ...)``, plain
  ``:objects``) give the model and the positions the regular rules give:
  checked against positions found in the text independently, and by errors
  pointing at an argument inside a large ``:init``.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from conftest import RunCli, is_domain_file, pddl_files, write

from attachplan import model as m
from attachplan.checker import check_domain, check_problem, load_task
from attachplan.errors import EXCERPT_WIDTH, PDDLSemanticError, PDDLSyntaxError, Span, excerpt
from attachplan.printer import domain_text, problem_text
from attachplan.semantics import Semantics
from attachplan.syntax import MAX_DEPTH, parse_domain, parse_problem, read_domain, read_problem

L = MAX_DEPTH

# ---------------------------------------------------------------- nesting depth


def nest(op: str, depth: int, inner: str) -> str:
    """A formula ``depth`` levels deep: ``depth - 1`` times ``(op ...)`` around the one-level ``inner``."""
    text = inner
    for _ in range(depth - 1):
        text = f"({op} {text})"
    return text


DEEP_CHECKS = '''\
from attachplan import check


@check
def deep_ok(world, a, b):
    return a != b
'''


def deep_task(kind: str, depth: int) -> tuple[str, str]:
    """A domain and problem whose precondition, effect and goal all nest ``depth`` levels.

    The negations are chosen so that the plan (go c0 c1) (go c1 c2) is feasible.
    """
    if kind == "and":
        pre = f"(and (next ?a ?b) {nest('and', depth - 1, '(deep-ok ?a ?b)')} {nest('and', depth - 1, '(at ?a)')})"
        eff = f"(and (not (at ?a)) {nest('and', depth - 1, '(at ?b)')})"
        goal = nest("and", depth, "(at c2)")
    else:
        k = depth - 2  # negations below the precondition's and
        pre = f"(and (at ?a) (next ?a ?b) {nest('not', k + 1, '(deep-ok ?a ?b)' if k % 2 == 0 else '(at ?b)')})"
        goal = f"(and (at c2) {nest('not', k + 1, '(at c2)' if k % 2 == 0 else '(at c0)')})"
        k = depth - 3  # negations in the when condition, below the and and the when
        cond = nest("not", k + 1, "(at ?a)" if k % 2 == 0 else "(at ?b)")
        eff = f"(and (not (at ?a)) (at ?b) (when {cond} (visited ?b)))"
    domain = f"""\
(define (domain deep)
  (:requirements :typing :negative-preconditions :conditional-effects :attachments)
  (:types cell)
  (:predicates (at ?c - cell) (next ?a ?b - cell) (visited ?c - cell))
  (:attachments (:check (deep-ok ?a ?b - cell) :python "deepchecks:deep_ok"))
  (:action go
    :parameters (?a ?b - cell)
    :precondition {pre}
    :effect {eff}))
"""
    problem = f"""\
(define (problem deep-p) (:domain deep)
  (:objects c0 c1 c2 - cell)
  (:init (at c0) (next c0 c1) (next c1 c2))
  (:goal {goal}))
"""
    return domain, problem


def _depth(text: str) -> int:
    depth = deepest = 0
    for ch in text:
        depth += {"(": 1, ")": -1}.get(ch, 0)
        deepest = max(deepest, depth)
    return deepest


def _plans(out: str) -> set[tuple[str, ...]]:
    plans: set[tuple[str, ...]] = set()
    steps: list[str] = []
    for line in out.splitlines():
        if line.startswith("("):
            steps.append(line.strip())
        elif line.startswith("; cost"):
            plans.add(tuple(steps))
            steps = []
    return plans


@pytest.mark.parametrize("kind", ["and", "not"])
def test_depth_at_the_limit_goes_through_every_stage(kind: str, tmp_path: Path, run_cli: RunCli) -> None:
    domain, problem = deep_task(kind, L)
    # the precondition, the effect and the goal are each exactly L levels deep
    assert _depth(domain.split(":precondition")[1].split(":effect")[0]) == L
    assert _depth(domain.split(":effect")[1]) == L
    assert _depth(problem.split("(:goal")[1]) == L
    d = write(tmp_path / "domain.pddl", domain)
    p = write(tmp_path / "p.pddl", problem)
    write(tmp_path / "deepchecks.py", DEEP_CHECKS)

    checked = run_cli("check", d, p)
    assert checked.code == 0, checked.err
    plan_sets = []
    for backend in ("asp", "search"):
        solved = run_cli("solve", d, p, "--backend", backend, "--plans", "all")
        assert solved.code == 0, solved.err
        plans = _plans(solved.out)
        assert plans == {("(go c0 c1)", "(go c1 c2)")}
        plan_sets.append(plans)
        first = write(tmp_path / f"{backend}.plan", solved.out.split("; cost")[0] + "; cost = 2 (unit cost)\n")
        validated = run_cli("validate", d, p, first)
        assert validated.code == 0, validated.out + validated.err
    assert plan_sets[0] == plan_sets[1]
    # the printer and parse -> print -> parse
    task = load_task(d, p)
    assert parse_domain(domain_text(task.domain)) == task.domain
    assert parse_problem(problem_text(task.problem)) == task.problem
    # the semantics (the validator's): the plan reaches the goal
    plan = m.Plan.sequential([m.PlanStep("go", ("c0", "c1")), m.PlanStep("go", ("c1", "c2"))])
    assert Semantics(task).simulate(plan, lambda name, args, state: args[0] != args[1]).ok


DEEP_BASE_DOMAIN = """\
(define (domain d)
  (:requirements :negative-preconditions :conditional-effects)
  (:predicates (p ?x) (q ?x))
  (:action a
    :parameters (?x)
    :precondition PRE
    :effect EFF))
"""
DEEP_BASE_PROBLEM = """\
(define (problem pp) (:domain d)
  (:objects c1)
  (:init (q c1))
  (:goal GOAL))
"""

PLACES = {
    # place: (file, placeholder, how a formula of the given depth is written there)
    "precondition-and": ("domain", "PRE", lambda n: nest("and", n, "(p ?x)")),
    "precondition-not": ("domain", "PRE", lambda n: nest("not", n, "(p ?x)")),
    "goal-and": ("problem", "GOAL", lambda n: nest("and", n, "(p c1)")),
    "goal-not": ("problem", "GOAL", lambda n: nest("not", n, "(p c1)")),
    "effect-and": ("domain", "EFF", lambda n: nest("and", n, "(p ?x)")),
    # effects negate atoms only: nest the condition of a when instead
    "effect-not": ("domain", "EFF", lambda n: f"(when {nest('not', n - 1, '(q ?x)')} (p ?x))"),
}


def _deep_files(tmp_path: Path, place: str, depth: int) -> tuple[Path, Path, str, str]:
    which, slot, formula = PLACES[place]
    text = formula(depth)
    assert _depth(text) == depth
    domain = DEEP_BASE_DOMAIN.replace("PRE", "(q ?x)").replace("EFF", "(p ?x)")
    problem = DEEP_BASE_PROBLEM.replace("GOAL", "(p c1)")
    if which == "domain":
        domain = DEEP_BASE_DOMAIN.replace(slot, text).replace("PRE", "(q ?x)").replace("EFF", "(p ?x)")
    else:
        problem = DEEP_BASE_PROBLEM.replace(slot, text)
    d = write(tmp_path / "domain.pddl", domain)
    p = write(tmp_path / "p.pddl", problem)
    return d, p, domain if which == "domain" else problem, text


@pytest.mark.parametrize("place", sorted(PLACES))
def test_depth_past_the_limit_is_a_clean_error(place: str, tmp_path: Path, run_cli: RunCli) -> None:
    d, p, _, _ = _deep_files(tmp_path, place, L)
    load_task(d, p)  # exactly at the limit: fine
    d, p, source, formula = _deep_files(tmp_path, place, L + 1)
    # the caret belongs on the first parenthesis at level L + 1 of the formula
    level, offset = 0, source.index(formula)
    for i, ch in enumerate(formula):
        level += {"(": 1, ")": -1}.get(ch, 0)
        if level == L + 1:
            offset += i
            break
    line = source.count("\n", 0, offset) + 1
    column = offset - source.rfind("\n", 0, offset)
    file = d if source.startswith("(define (domain") else p
    with pytest.raises(PDDLSyntaxError) as info:
        load_task(d, p)
    message = f"formula nested {L + 1} levels deep (the limit is {L})"
    assert info.value.message == message
    assert info.value.span is not None
    assert (info.value.span.file, info.value.span.line, info.value.span.column) == (str(file), line, column)
    result = run_cli("check", d, p)
    assert result.code == 2
    first, source_line, caret = result.err.splitlines()[:3]
    assert first == f"{file}:{line}:{column}: error: {message}"
    shown_column = len(caret) - 4 - 1  # the caret's 0-based column in the (cut) excerpt line
    assert source_line[4 + shown_column] == "("
    assert "Traceback" not in result.err


def test_very_deep_nesting_is_refused_without_recursion(tmp_path: Path, run_cli: RunCli) -> None:
    """Far past the limit (and past Python's recursion limit): still the clean error."""
    text = DEEP_BASE_DOMAIN.replace("PRE", nest("not", 5000, "(p ?x)")).replace("EFF", "(p ?x)")
    d = write(tmp_path / "domain.pddl", text)
    result = run_cli("check", d)
    assert result.code == 2
    assert "formula nested 5000 levels deep (the limit is 100)" in result.err
    assert "Traceback" not in result.err and len(result.err) < 1000


# ---------------------------------------------------------------- excerpts


def test_excerpt_of_a_long_line_is_cut_around_the_column() -> None:
    line = "".join(f"w{i} " for i in range(5000))
    for column in (1, 50, 61, 62, 63, 2000, len(line) - 70, len(line) - 1, len(line), len(line) + 1):
        shown, caret = excerpt(Span("f", 2, column), "first\n" + line + "\nlast\n").split("\n")
        assert len(shown) - 4 <= EXCERPT_WIDTH
        at = len(caret) - 5
        if column <= len(line):
            assert shown[4 + at] == line[column - 1]
        else:
            assert at == len(shown) - 4  # just past the end
        assert shown[4:].startswith("...") == (column > EXCERPT_WIDTH // 2)
        assert shown.endswith("...") == (column < len(line) - EXCERPT_WIDTH // 2)
    short = excerpt(Span("f", 1, 3), "(and x)\n")
    assert short == "    (and x)\n      ^"


def test_error_on_a_huge_line_has_a_short_excerpt(tmp_path: Path, run_cli: RunCli) -> None:
    atoms = " ".join(f"(next c{i} c{i + 1})" for i in range(20000))
    objects = " ".join(f"c{i}" for i in range(20001))
    domain = DEEP_BASE_DOMAIN.replace("(p ?x) (q ?x)", "(p ?x) (q ?x) (next ?x ?y)")
    d = write(tmp_path / "domain.pddl", domain.replace("PRE", "(q ?x)").replace("EFF", "(p ?x)"))
    init = f"{atoms} (next c1 c7 c8) {atoms}"
    text = f"(define (problem pp) (:domain d) (:objects {objects}) (:init {init}) (:goal (p c1)))"
    p = tmp_path / "p.pddl"
    p.write_text(text)
    column = text.index("(next c1 c7 c8)") + 2
    result = run_cli("check", d, p)
    assert result.code == 2
    assert len(result.err) < 500
    first, shown, caret = result.err.splitlines()[:3]
    assert first == f"{p}:1:{column}: error: predicate 'next' takes 2 argument(s), got 3"
    assert shown[4 + len(caret) - 5 :].startswith("next c1 c7 c8")


# ---------------------------------------------------------------- the fast paths


def large_problem(n: int) -> tuple[str, str]:
    """A legged-like grid: per cell (free c) and (near c d) for its 4 neighbours; mixed layouts.

    Some atoms span lines, carry comments between them, use upper case or are
    written so that the fast path cannot take them (a comment inside an atom,
    a ``not``), so that both paths meet in one ``:init``.
    """
    domain = """\
(define (domain grid)
  (:requirements :strips :typing)
  (:types cell)
  (:predicates (free ?c - cell) (near ?a ?b - cell) (at ?c - cell))
  (:functions (cost ?c - cell))
  (:action step
    :parameters (?a ?b - cell)
    :precondition (and (at ?a) (near ?a ?b) (free ?b))
    :effect (and (not (at ?a)) (at ?b))))
"""
    cells = [f"c{x}_{y}" for x in range(n) for y in range(n)]
    lines = ["(define (problem grid-p) (:domain grid)", "  (:objects ; every cell"]
    lines += ["   " + " ".join(cells), "   - cell)"]
    lines.append("  (:init (at c0_0)")
    for x in range(n):
        for y in range(n):
            c = f"c{x}_{y}"
            items = [f"(free {c})" if (x + y) % 5 else f"(FREE {c.upper()})"]
            for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                if 0 <= x + dx < n and 0 <= y + dy < n:
                    items.append(f"(near {c} c{x + dx}_{y + dy})")
            if (x * n + y) % 7 == 0:
                items[0] = items[0].replace(" ", "\n      ")  # an atom over two lines
            if (x * n + y) % 11 == 0:
                items.append(f"(near {c} ; the way back\n   {c})")  # a comment inside: the regular rules
            if (x * n + y) % 13 == 0:
                items.append(f"(not (at {c}))")
            items.append(f"(= (cost {c}) {x - y})")
            lines.append("    " + " ".join(items) + (" ; a comment" if y % 3 == 0 else ""))
    lines.append("  )")
    lines.append("  (:goal (and " + " ".join(f"(free {c})" for c in cells[: n * 2]) + ")))")
    return domain, "\n".join(lines) + "\n"


def _atoms_in_text(text: str) -> list[tuple[str, int, int]]:
    """(predicate, line, column of its name) of every positive :init atom, found by a plain scan."""
    init = text[text.index("(:init") : text.index("(:goal")]
    base = text.index("(:init")
    out = []
    for mo in re.finditer(r"\((\s*)(?!not\b|=)([A-Za-z][\w-]*)", init):
        if init[mo.start() - 5 : mo.start()].rstrip().endswith("(not") or init[: mo.start()].rstrip().endswith("(="):
            continue
        offset = base + mo.start(2)
        out.append((mo.group(2).lower(), text.count("\n", 0, offset) + 1, offset - text.rfind("\n", 0, offset)))
    return [a for a in out if a[0] != "cost"]


def test_fast_path_gives_the_model_and_positions_of_the_regular_rules(tmp_path: Path) -> None:
    domain_src, problem_src = large_problem(30)
    d = write(tmp_path / "domain.pddl", domain_src)
    p = tmp_path / "p.pddl"
    p.write_text(problem_src)
    task = load_task(d, p)
    problem = task.problem
    expected = _atoms_in_text(problem_src)
    assert [(a.pred, a.span.line, a.span.column) for a in problem.init] == expected
    assert len(problem.objects) == 900 and all(o.types == ("cell",) for o in problem.objects)
    assert [o.name for o in problem.objects][:3] == ["c0_0", "c0_1", "c0_2"]
    assert problem.objects[1].span.line == 3  # every object keeps its own position
    assert len(problem.init_values) == 900
    assert task.values[("cost", "c3_1")] == 2.0 and task.values[("cost", "c0_4")] == -4.0
    assert ("free", "c0_0") in task.init and ("near", "c0_0", "c0_0") in task.init
    assert not any(a[0] == "at" and a[1] != "c0_0" for a in task.init)  # (not ...) says nothing
    assert len(problem.goal.args) == 60  # type: ignore[union-attr]
    assert problem.goal.args[1].args[0].span.line == problem_src.count("\n")  # type: ignore[union-attr]
    # parse -> print -> parse
    assert parse_problem(problem_text(problem)) == problem
    # the same problem written without any fast path (every atom with a comment inside)
    slow = re.sub(r"\((free|near|FREE) ", r"(\1 ;\n ", problem_src)
    assert parse_problem(slow) == problem


@pytest.mark.parametrize(
    ("mistake", "replace", "message"),
    [
        ("undeclared object", "(near c5_5 c5_6)", "undeclared object or constant 'c5_66'"),
        ("wrong type", "(near c5_5 c5_6)",
         "object 'c5_6x' of type thing does not fit parameter ?b - cell of predicate 'near'"),
        ("arity", "(near c5_5 c5_6)", "predicate 'near' takes 2 argument(s), got 1"),
        ("undeclared predicate", "(near c5_5 c5_6)", "undeclared predicate or check 'nearby'"),
        ("undeclared value object", "(= (cost c5_5) 0)", "undeclared object or constant 'c5_55'"),
    ],
)
def test_errors_inside_a_large_init_point_at_the_argument(
    mistake: str, replace: str, message: str, tmp_path: Path, run_cli: RunCli
) -> None:
    domain_src, problem_src = large_problem(12)
    bad = {
        "undeclared object": "(near c5_5\n     c5_66)",
        "wrong type": "(near c5_5 c5_6x)",
        "arity": "(near c5_5)",
        "undeclared predicate": "(nearby c5_5 c5_6)",
        "undeclared value object": "(= (cost   c5_55) 0)",
    }[mistake]
    assert replace in problem_src
    problem_src = problem_src.replace(replace, bad, 1)
    if mistake == "wrong type":
        problem_src = problem_src.replace("   - cell)", "   - cell c5_6x - thing)")
        domain_src = domain_src.replace("(:types cell)", "(:types cell thing)")
    d = write(tmp_path / "domain.pddl", domain_src)
    p = tmp_path / "p.pddl"
    p.write_text(problem_src)
    # where the error belongs: the offending argument, or the atom's name
    targets = {"arity": "near c5_5)", "undeclared predicate": "nearby", "undeclared value object": "c5_55"}
    target = targets.get(mistake, bad.split()[-1].rstrip(")"))
    offset = problem_src.index(bad) + bad.index(target)
    line, column = problem_src.count("\n", 0, offset) + 1, offset - problem_src.rfind("\n", 0, offset)
    with pytest.raises(PDDLSemanticError) as info:
        load_task(d, p)
    assert info.value.message == message
    assert info.value.span is not None and (info.value.span.line, info.value.span.column) == (line, column)
    result = run_cli("check", d, p)
    assert result.code == 2
    assert result.err.startswith(f"{p}:{line}:{column}: error: {message}")


def test_flat_conjunctions_in_every_context() -> None:
    """A flat (and ...) is one token wherever a formula or an effect may start."""
    text = """\
(define (domain d)
  (:requirements :adl)
  (:predicates (p ?x) (q ?x) (r))
  (:action a
    :parameters (?x ?y)
    :precondition (AND (imply (p ?x) (and (q ?x) (r))) (or (and) (and (p ?y) ; c
                   (q ?y))) (not (and (r))) (exists (?z) (and (p ?z))))
    :effect (and (when (and (p ?x)) (and (q ?x) (r))) (forall (?z) (and (q ?z))) (when (r) (and))))
  (:action b :parameters () :precondition (and) :effect (and (r) (not (r)))))
"""
    domain = parse_domain(text)
    pre = domain.actions[0].precondition
    assert domain_text(domain).count("(and") >= 7
    assert parse_domain(domain_text(domain)) == domain
    assert pre.args[0].right.args[1].pred == "r"  # type: ignore[union-attr]
    assert pre.args[1].args[0].args == ()  # type: ignore[union-attr]
    second = pre.args[1].args[1]  # type: ignore[union-attr]
    assert [(a.pred, a.span.line, a.span.column) for a in second.args] == [("p", 6, 72), ("q", 7, 21)]
    assert second.span == Span("<domain>", 6, 66, 7, 27)
    effects = domain.actions[0].effects
    assert [type(e).__name__ for e in effects] == ["When", "ForallEffect", "When"]
    assert effects[2].effects == ()  # type: ignore[union-attr]
    info = check_domain(domain)
    problem = parse_problem("(define (problem p) (:domain d) (:objects o) (:init) (:goal (and (p o) (q o))))")
    assert check_problem(info, problem).problem.goal.args[1].args[0].span.column == 75  # type: ignore[union-attr]


def test_the_depth_limit_allows_every_bundled_and_ipc_file() -> None:
    for path in pddl_files():
        if is_domain_file(path):
            read_domain(path)
        else:
            read_problem(path)
