"""Random mutations of valid PDDL give a model or a clean AttachplanError, never another exception.

Hypothesis deletes, duplicates and swaps tokens (names, keywords, variables,
numbers, parentheses) of valid domain, problem and plan files; the result
goes through the parser and the checker (and, for domains, the printer: a
mutated text that parses must still round-trip).  Every failure must be an
:class:`AttachplanError` whose ``render()`` works and whose span, when it has
a line, lies inside the text.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from conftest import HOP, IPC_DIRS, ipc_files
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from attachplan.checker import check_domain, check_problem
from attachplan.errors import AttachplanError
from attachplan.plans import parse_plan
from attachplan.printer import domain_text, problem_text
from attachplan.syntax import parse_domain, parse_problem, read_domain

TOKEN = re.compile(r"\(|\)|;[^\n]*|\"[^\"\n]*\"|[^\s()]+")

SOURCES = [(HOP / "domain.pddl", HOP / "p1.pddl")] + [
    ipc_files(d)
    for d in ("miconic-simpleadl", "briefcaseworld", "elevators-opt11-strips", "tyreworld")
    if d in IPC_DIRS
]

MUTATIONS = st.lists(
    st.tuples(st.sampled_from(["delete", "duplicate", "swap", "open", "close"]), st.integers(0, 10**6),
              st.integers(0, 10**6)),
    min_size=1,
    max_size=4,
)


def mutate(text: str, ops: list[tuple[str, int, int]]) -> str:
    """Apply token-level mutations; tokens keep their surrounding whitespace."""
    spans = [(mo.start(), mo.end()) for mo in TOKEN.finditer(text)]
    pieces: list[str] = []
    last = 0
    for start, end in spans:
        pieces.append(text[last:start])
        pieces.append(text[start:end])
        last = end
    pieces.append(text[last:])
    tokens = list(range(1, len(pieces), 2))  # indices of token pieces
    for op, i, j in ops:
        if not tokens:
            break
        a, b = tokens[i % len(tokens)], tokens[j % len(tokens)]
        if op == "delete":
            pieces[a] = ""
        elif op == "duplicate":
            pieces[a] = pieces[a] + " " + pieces[a]
        elif op == "swap":
            pieces[a], pieces[b] = pieces[b], pieces[a]
        elif op == "open":
            pieces[a] = "(" + pieces[a]
        else:
            pieces[a] = pieces[a] + ")"
    return "".join(pieces)


def _clean(exc: AttachplanError, text: str) -> None:
    rendered = exc.render()
    assert "error:" in rendered
    if exc.span is not None and exc.span.line > 0:
        # a mutated problem can also be wrong where the (unmutated) domain uses one of its objects:
        # tyreworld's actions name `wrench`, which only the problem declares
        assert exc.span.file == "<fuzz>" or Path(exc.span.file).exists(), exc.span
        if exc.span.file == "<fuzz>":
            assert exc.span.line <= max(text.count("\n") + 1, 1)


FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.mark.parametrize("source", SOURCES, ids=[s[0].parent.name for s in SOURCES])
@FUZZ
@given(ops=MUTATIONS)
def test_mutated_domain(source: tuple[Path, Path], ops: list[tuple[str, int, int]]) -> None:
    text = mutate(source[0].read_text(), ops)
    try:
        domain = parse_domain(text, "<fuzz>")
        check_domain(domain)
    except AttachplanError as exc:
        _clean(exc, text)
        return
    assert parse_domain(domain_text(domain), "<printed>") == domain


@pytest.mark.parametrize("source", SOURCES, ids=[s[0].parent.name for s in SOURCES])
@FUZZ
@given(ops=MUTATIONS)
def test_mutated_problem(source: tuple[Path, Path], ops: list[tuple[str, int, int]]) -> None:
    info = check_domain(read_domain(source[0]))
    text = mutate(source[1].read_text(), ops)
    try:
        problem = parse_problem(text, "<fuzz>")
        check_problem(info, problem)
    except AttachplanError as exc:
        _clean(exc, text)
        return
    assert parse_problem(problem_text(problem), "<printed>") == problem


@FUZZ
@given(ops=MUTATIONS)
def test_mutated_plan(ops: list[tuple[str, int, int]]) -> None:
    text = mutate("; plan\n(hop c0 c1)\n(hop c1 c4)\n\n0: (toggle)\n", ops)
    try:
        parse_plan(text, "<fuzz>")
    except AttachplanError as exc:
        _clean(exc, text)


@given(text=st.text(alphabet="()?-:;= \n\tabc0123.\"", max_size=80))
@FUZZ
def test_random_text(text: str) -> None:
    for parse in (parse_domain, parse_problem, parse_plan):
        try:
            parse(text, "<fuzz>")  # type: ignore[operator]
        except AttachplanError as exc:
            _clean(exc, text)


def test_mutate_changes_text() -> None:
    text = "(define (domain d) (:predicates (p)))"
    assert mutate(text, [("delete", 0, 0)]) == "define (domain d) (:predicates (p)))"
    assert mutate(text, [("swap", 1, 3)]) != text


def test_an_object_the_domain_uses_and_the_problem_lacks_is_shown_where_the_domain_uses_it(tmp_path: Path) -> None:
    domain, original = ipc_files("tyreworld")
    problem = tmp_path / "p01.pddl"
    problem.write_text(original.read_text().replace("wrench jack pump - tool", "jack pump - tool"))
    info = check_domain(read_domain(domain))
    with pytest.raises(AttachplanError) as caught:
        check_problem(info, parse_problem(problem.read_text(), str(problem)))
    span = caught.value.span
    assert span is not None and (span.file, span.line, span.column) == (str(domain), 51, 26)
    assert "undeclared object or constant 'wrench'" in caught.value.render()
