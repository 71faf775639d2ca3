"""Core model, semantics and knowledge base, on domains with answers worked out by hand."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
from conftest import ipc_files, ipc_problems

from attachplan import check, load_task
from attachplan import model as m
from attachplan.attachments import KnowledgeBase, State, bind_checks
from attachplan.checker import check_domain, check_problem
from attachplan.errors import AttachmentFailure
from attachplan.semantics import Semantics, optimistic
from attachplan.syntax import parse_domain, parse_problem

HOP = Path(__file__).parent / "data" / "hop"


def steps(*lines: str) -> m.Plan:
    return m.Plan.sequential([m.PlanStep(s.split()[0], tuple(s.split()[1:])) for s in lines])


@pytest.fixture()
def hop() -> tuple[KnowledgeBase, Semantics]:
    task = load_task(HOP / "domain.pddl", HOP / "p1.pddl")
    return KnowledgeBase(task, bind_checks(task)), Semantics(task)


def test_hop_model_derived_facts() -> None:
    task = load_task(HOP / "domain.pddl", HOP / "p1.pddl")
    assert task.fluent_predicates == {"at", "flag"}
    assert task.info.static_predicates == {"next"}
    assert task.checks["safe"].reads == ("at", "flag")
    assert not task.checks["can-hop"].state_dependent and task.checks["safe"].state_dependent
    assert task.check_occurrences == {"can-hop": ("action hop",), "safe": ("constraint",)}
    assert task.objects("cell") == ("c0", "c1", "c2", "c3")
    assert task.value("pos", "c2") == 2.0


def test_spans_point_at_names() -> None:
    task = load_task(HOP / "domain.pddl", HOP / "p1.pddl")
    decl = task.checks["can-hop"]
    line = (HOP / "domain.pddl").read_text().splitlines()[decl.span.line - 1]
    assert line[decl.span.column - 1 :].startswith("can-hop")


def test_hop_known_answers(hop: tuple[KnowledgeBase, Semantics]) -> None:
    kb, sem = hop

    def real(n: str, a: tuple[str, ...], s: frozenset[m.GroundAtom]) -> bool:
        return kb.holds(n, a, s)

    # the bridge c1 -> c2 is broken: classically fine, infeasible with checks
    direct = steps("hop c0 c1", "hop c1 c2", "hop c2 c3")
    assert sem.simulate(direct, optimistic).ok
    failure = sem.simulate(direct, real).failure
    assert failure is not None and failure.kind == "check" and failure.step == 1
    assert failure.check is not None and failure.check[:2] == ("can-hop", ("c1", "c2"))
    # standing on c1 (odd) with the flag up violates (always (safe)) in S2
    unsafe = steps("hop c0 c1", "toggle")
    f2 = sem.simulate(unsafe, real).failure
    assert f2 is not None and f2.kind == "check" and f2.step == 2 and f2.check is not None
    assert f2.check[0] == "safe"
    # the conditional effect toggles the flag back and forth
    sim = sem.simulate(steps("toggle", "toggle"), real)
    assert [("flag",) in s for s in sim.states] == [False, True, False]


def test_goal_failure_and_unknown_action(hop: tuple[KnowledgeBase, Semantics]) -> None:
    kb, sem = hop
    sim = sem.simulate(steps("hop c0 c1"), optimistic)
    assert sim.failure is not None and sim.failure.kind == "goal"
    bad = sem.simulate(steps("jump c0 c3"), optimistic)
    assert bad.failure is not None and bad.failure.kind == "unknown-action"
    wrong_type = sem.simulate(steps("hop c0 nowhere"), optimistic)
    assert wrong_type.failure is not None and "unknown object" in wrong_type.failure.message


def test_knowledge_base_counts_calls_and_distinct(hop: tuple[KnowledgeBase, Semantics]) -> None:
    kb, _ = hop
    for _ in range(3):
        assert kb.holds("can-hop", ("c0", "c1"))
    assert not kb.holds("can-hop", ("c1", "c2"))
    st = kb.stats["can-hop"]
    assert (st.calls, st.distinct, st.false) == (4, 2, 1)
    # state-dependent: keyed by the restriction of the state to :reads
    s1 = frozenset({("at", "c1"), ("flag",)})
    assert not kb.holds("safe", (), s1)
    assert kb.key("safe", (), s1) == ("safe", (), State(frozenset(s1)))
    assert kb.known(kb.key("safe", (), frozenset({("at", "c0")}))) is None


def _inline_task(tmp_path: Path, module: str) -> KnowledgeBase:
    (tmp_path / "inline.py").write_text(textwrap.dedent(module))
    domain = textwrap.dedent("""
        (define (domain d) (:types c)
          (:predicates (p ?x - c))
          (:attachments (:check (ok ?x - c) :python "inline:ok"))
          (:action a :parameters (?x - c) :precondition (ok ?x) :effect (p ?x)))""")
    problem = "(define (problem q) (:domain d) (:objects a b c - c) (:init) (:goal (p a)))"
    (tmp_path / "domain.pddl").write_text(domain)
    (tmp_path / "problem.pddl").write_text(problem)
    task = load_task(tmp_path / "domain.pddl", tmp_path / "problem.pddl")
    return KnowledgeBase(task, bind_checks(task))


def test_batch_is_used_for_many(tmp_path: Path) -> None:
    kb = _inline_task(
        tmp_path,
        """
        from attachplan import check
        CALLS = []
        @check
        def ok(world, x):
            CALLS.append(("one", x))
            return x != "b"
        @ok.batch
        def ok_many(world, args):
            CALLS.append(("batch", len(args)))
            return [a[0] != "b" for a in args]
        """,
    )
    keys = [("ok", (o,)) for o in ("a", "b", "c", "a")]
    assert kb.evaluate_many(keys) == [True, False, True, True]
    module = kb.functions["ok"].func.__globals__
    assert module["CALLS"] == [("batch", 3)]
    assert kb.stats["ok"].distinct == 3 and kb.stats["ok"].calls == 4


@pytest.mark.parametrize(
    ("body", "fragment"),
    [("return 1", "returned int 1, not a bool"), ("raise ValueError('no IK')", "raised ValueError: no IK")],
)
def test_check_failure_names_check_and_arguments(tmp_path: Path, body: str, fragment: str) -> None:
    kb = _inline_task(tmp_path, f"from attachplan import check\n@check\ndef ok(world, x):\n    {body}\n")
    with pytest.raises(AttachmentFailure) as info:
        kb.holds("ok", ("b",))
    assert "(ok b)" in info.value.message and fragment in info.value.message
    assert info.value.exit_code == 3


def test_check_decorator_keeps_function() -> None:
    @check
    def f(world: object, x: str) -> bool:
        """Doc."""
        return x == "y"

    assert f(None, "y") and f.__doc__ == "Doc." and f.batch_func is None


def test_either_and_subtypes() -> None:
    domain = parse_domain(
        """(define (domain t) (:types truck plane - vehicle vehicle place - object)
           (:predicates (at ?v - (either truck plane) ?p - place))
           (:action go :parameters (?v - vehicle ?a ?b - place)
              :precondition (at ?v ?a) :effect (and (not (at ?v ?a)) (at ?v ?b))))""",
        "t.pddl",
    )
    info = check_domain(domain)
    assert info.ancestors["truck"] == {"truck", "vehicle", "object"}
    problem = parse_problem(
        "(define (problem p) (:domain t) (:objects t1 - truck p1 - plane x y - place) "
        "(:init (at t1 x) (at p1 y)) (:goal (and (at t1 y))))",
        "p.pddl",
    )
    task = check_problem(info, problem)
    assert task.objects("vehicle") == ("t1", "p1")
    assert task.objects_of(("truck", "place")) == ("t1", "x", "y")


def test_every_ipc_problem_checks() -> None:
    problems = ipc_problems()
    assert len(problems) >= 75
    for d, p in problems:
        task = load_task(*ipc_files(d, p))
        assert task.domain.actions and task.init
