"""parse -> print -> parse gives an equal model, for every PDDL file we have.

Covers every domain and problem in the IPC set, tests/data and pddl/ (the
robotics domains), so a new domain file is covered as soon as it lands.
Spans do not take part in model equality, so the comparison is of content.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import HOP, ROOT, is_domain_file, pddl_files

from attachplan import model as m
from attachplan.checker import check_domain, check_problem, load_task
from attachplan.printer import domain_text, formula_text, number_text, problem_text
from attachplan.syntax import parse_domain, parse_problem, read_domain, read_problem

FILES = pddl_files()


def _id(path: Path) -> str:
    try:
        return str(path.relative_to(ROOT))
    except ValueError:
        return f"{path.parent.name}/{path.name}"


@pytest.mark.parametrize("path", FILES, ids=[_id(p) for p in FILES])
def test_round_trip(path: Path) -> None:
    if is_domain_file(path):
        original: m.Domain | m.Problem = read_domain(path)
        assert isinstance(original, m.Domain)
        text = domain_text(original)
        again: m.Domain | m.Problem = parse_domain(text, "<printed>")
        assert again == original
        assert domain_text(again) == text  # printing is a fixpoint
    else:
        original = read_problem(path)
        text = problem_text(original)
        again = parse_problem(text, "<printed>")
        assert again == original
        assert problem_text(again) == text


def test_round_trip_covers_every_ipc_file() -> None:
    from conftest import IPC, IPC_DIRS

    for d in IPC_DIRS.values():
        assert set(d.glob("*.pddl")) <= set(FILES)
    assert len([p for p in FILES if p.is_relative_to(IPC)]) == 100  # 25 vendored domains, 3 problems each


def test_printed_task_checks_to_the_same_task(tmp_path: Path) -> None:
    """The printed text of the hop task passes the checker and derives the same facts."""
    task = load_task(HOP / "domain.pddl", HOP / "p1.pddl")
    (tmp_path / "d.pddl").write_text(domain_text(task.domain))
    (tmp_path / "p.pddl").write_text(problem_text(task.problem))
    again = load_task(tmp_path / "d.pddl", tmp_path / "p.pddl")
    assert again.init == task.init and again.values == task.values
    assert again.check_occurrences == task.check_occurrences
    assert again.domain == task.domain and again.problem == task.problem


def test_printer_keeps_attachments_and_constraints() -> None:
    text = domain_text(read_domain(HOP / "domain.pddl"))
    assert '(:check (can-hop ?a ?b - cell) :python "hopchecks:can_hop")' in text
    assert ':reads (at flag)' in text
    assert "(:constraints (always (safe)))" in text


def test_printer_constructs(tmp_path: Path) -> None:
    """Every construct of docs/language.md, including corner cases of typed lists."""
    domain = parse_domain(
        """
        (define (domain all)
          (:requirements :adl :action-costs :attachments)
          (:types a b - object c - (either a b) d)
          (:constants k1 k2 - a k3 - c k4)
          (:predicates (p ?x - a ?y) (q) (r ?x - (either a b)))
          (:functions (total-cost) - number (w ?x - a))
          (:attachments (:check (ok ?x - a) :python "m.sub:f" :reads ()) (:check (pure ?x ?y) :python "m:g"))
          (:constraints (and (always (q)) (always (forall (?x - a) (imply (p ?x ?x) (ok ?x))))))
          (:action act
            :parameters (?x - a ?y ?z - b)
            :precondition (and (not (= ?x ?y)) (or (q) (exists (?v - c) (r ?v))) (not (pure ?x ?z)))
            :effect (and (p ?x ?y) (not (q))
                         (forall (?v - b) (when (r ?v) (and (r ?x) (not (r ?v)))))
                         (increase (total-cost) (w ?x)) (increase (total-cost) 2.5)))
          (:action noop))
        """,
        "all.pddl",
    )
    assert parse_domain(domain_text(domain), "x") == domain
    assert domain.checks[0].reads == ()  # ':reads ()' is not 'no :reads'
    problem = parse_problem(
        """
        (define (problem all-1) (:domain all)
          (:objects o1 - a o2 o3 - b o4)
          (:init (q) (p o1 o2) (= (w o1) 3) (= (w k1) 0.125) (= (total-cost) 0))
          (:goal (and))
          (:metric minimize (total-cost)))
        """,
        "p.pddl",
    )
    assert parse_problem(problem_text(problem), "x") == problem
    info = check_domain(domain)
    check_problem(info, problem)  # the constructs are also semantically fine


def test_number_and_formula_text() -> None:
    assert number_text(3.0) == "3" and number_text(2.5) == "2.5" and number_text(-0.125) == "-0.125"
    assert float(number_text(1e20)) == 1e20
    f = m.Exists((m.Typed("?x", ("t",)),), m.And((m.Atom("p", (m.Var("?x"), m.Obj("a"))), m.Not(m.Atom("q")))))
    assert formula_text(f) == "(exists (?x - t) (and (p ?x a) (not (q))))"


def test_long_formulas_are_indented() -> None:
    domain = read_domain(HOP / "domain.pddl")
    long_pre = m.And(tuple(m.Atom("at", (m.Obj(f"cell-with-a-long-name-{i}"),)) for i in range(10)))
    action = m.Action("wide", (), long_pre, ())
    wide = m.Domain(domain.name, domain.requirements, domain.types, (), domain.predicates, actions=(action,))
    text = domain_text(wide)
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= 100
    assert any(line.startswith("      (at cell-with-a-long-name-3)") for line in lines)
