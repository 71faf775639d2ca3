"""The asp backend on hand-made domains with known answers, and the cross-level oracle.

Every plan any test here produces is re-validated with the shared semantics
(real check values) and attachplan's validator (∀-step interference for
parallel plans).  The oracle: ``plans=None`` gives the same set of plans at
pre, int, filt, repl and their combinations; pre and int never produce an
infeasible candidate.
"""

from __future__ import annotations

from pathlib import Path

import clingo
import pytest

from attachplan import model as m
from attachplan.asp.backend import solve
from attachplan.asp.compile import compile_text
from attachplan.asp.names import NameMap
from attachplan.attachments import KnowledgeBase, bind_checks
from attachplan.checker import load_task
from attachplan.errors import UsageError
from attachplan.semantics import Semantics
from attachplan.solving import Deadline, SolveOptions, SolveResult, Status, parse_modes, quiet
from attachplan.task import Task
from attachplan.validate import validate_plan

DATA = Path(__file__).parent / "data"
HOP = DATA / "hop" / "domain.pddl"
HOP_P1 = DATA / "hop" / "p1.pddl"
BYPASS = DATA / "asp_hop" / "p-bypass.pddl"
FEAT = DATA / "asp_feat" / "domain.pddl"
FEAT_P1 = DATA / "asp_feat" / "p01.pddl"


def run(
    domain: Path, problem: Path, modes: list[str], plans: int | None = None, **kw: object
) -> tuple[SolveResult, Task, KnowledgeBase]:
    task = load_task(domain, problem)
    kb = KnowledgeBase(task, bind_checks(task))
    timeout = kw.pop("timeout", None)
    options = SolveOptions(modes=parse_modes(modes, task), plans=plans, **kw)  # type: ignore[arg-type]
    result = solve(task, kb, options, quiet, Deadline(timeout))  # type: ignore[arg-type]
    sem = Semantics(task)
    for plan, cost in zip(result.plans, result.costs):
        sim = sem.simulate(plan, lambda n, a, s: kb.holds(n, a, s))
        assert sim.ok, (plan, sim.failure)
        assert cost == (sim.cost if task.uses_costs else len(plan.actions))
        report = validate_plan(task, plan, kb)
        assert report.feasible, report.text()
    assert len(result.plans) == len(set(result.plans)), "a plan was returned twice"
    return result, task, kb


def seq(*lines: str) -> m.Plan:
    return m.Plan.sequential([m.PlanStep(s.split()[0], tuple(s.split()[1:])) for s in lines])


BYPASS_PLANS = {seq("toggle", "hop c0 c2"), seq("hop c0 c2", "toggle")}
FEAT_PLANS = {
    seq("move r0 r1", "move r1 r2", f"pick {b} r2", "move r2 r3", "paint r3") for b in ("b3", "b4")
}

# every combination of levels that docs/levels.md allows on the feat domain (pure: door-open, heavy)
FEAT_MODES = [
    ["int"],
    ["filt"],
    ["repl"],
    ["door-open=pre", "heavy=pre", "lit=int", "calm=int"],
    ["door-open=pre", "heavy=pre", "lit=filt", "calm=filt"],
    ["door-open=pre", "heavy=pre", "lit=repl", "calm=repl"],
    ["door-open=int", "heavy=filt", "lit=int", "calm=filt"],
    ["door-open=repl", "heavy=int", "lit=repl", "calm=int"],
    ["door-open=pre", "heavy=repl", "lit=int", "calm=repl"],
    ["auto"],
]


# ---------------------------------------------------------------- known answers


def test_hop_p1_is_unsolvable_at_every_level() -> None:
    # the only way to c3 crosses the broken bridge c1 -> c2
    for modes in (["int"], ["can-hop=pre"], ["filt"], ["repl"]):
        result, _, _ = run(HOP, HOP_P1, modes, plans=1, max_horizon=5)
        assert result.status is Status.UNSOLVABLE, modes
        assert not result.plans


@pytest.mark.parametrize("modes", [["int"], ["can-hop=pre"], ["filt"], ["repl"], ["can-hop=pre", "safe=repl"]])
def test_hop_bypass_all_plans(modes: list[str]) -> None:
    result, _, _ = run(HOP, BYPASS, modes)
    assert result.status is Status.SOLVED and result.horizon == 2
    assert set(result.plans) == BYPASS_PLANS
    assert result.costs == [2.0, 2.0]


@pytest.mark.parametrize("modes", FEAT_MODES, ids=lambda ms: ",".join(ms))
def test_feat_cross_level_oracle(modes: list[str]) -> None:
    result, _, kb = run(FEAT, FEAT_P1, modes)
    assert result.status is Status.SOLVED and result.horizon == 5
    assert set(result.plans) == FEAT_PLANS
    assert result.costs == [9.0, 9.0]
    levels = set(modes_of(kb, modes).values())
    assert result.candidates_all is not None and result.infeasible_all is not None
    if not levels & {"filt", "repl"}:
        # pre and int never produce an infeasible candidate
        assert result.infeasible_all == 0 and result.candidates_all == 2
    if "filt" in levels and levels <= {"filt", "pre"}:
        # the classical candidates include the closed door, the heavy ball and holding b2
        assert result.infeasible_all > 0
        assert result.candidates_all == len(FEAT_PLANS) + result.infeasible_all
    if "repl" in levels:
        assert result.learned_constraints is not None and result.learned_constraints > 0


def modes_of(kb: KnowledgeBase, modes: list[str]) -> dict[str, str]:
    return {c: str(lv) for c, lv in parse_modes(modes, kb.task).items()}


def test_first_plan_is_shortest_and_counts_candidates() -> None:
    for modes in (["int"], ["filt"], ["repl"]):
        result, _, _ = run(FEAT, FEAT_P1, modes, plans=1)
        assert result.status is Status.SOLVED and result.horizon == 5
        assert len(result.plans) == 1 and result.plans[0] in FEAT_PLANS
        assert result.candidates_first is not None and result.candidates_first >= 1
        assert result.time_first_s is not None
        assert result.candidates_all is None  # does not apply to --plans 1


def test_filt_enumerates_all_classical_candidates_once() -> None:
    # with every check optimistic, the candidates are the classical plans of length 5
    result, task, kb = run(FEAT, FEAT_P1, ["filt"])
    sem = Semantics(task)
    assert result.candidates_all is not None and result.infeasible_all is not None
    assert result.candidates_all - result.infeasible_all == 2
    # the known infeasible ones: the closed door r0 -> r3 and holding b2 are among them
    door = seq("move r0 r3", "move r3 r2", "pick b3 r2", "move r2 r3", "paint r3")
    assert sem.simulate(door, lambda n, a, s: n == "door-open" or kb.holds(n, a, s)).ok
    assert not sem.simulate(door, lambda n, a, s: kb.holds(n, a, s)).ok


def test_repl_multishot_and_restart_agree() -> None:
    shot, _, _ = run(FEAT, FEAT_P1, ["repl"])
    restart, _, _ = run(FEAT, FEAT_P1, ["repl"], restart=True)
    assert set(shot.plans) == set(restart.plans) == FEAT_PLANS
    assert shot.solver_restarts == 0
    assert restart.solver_restarts is not None and restart.solver_restarts > 0


def test_fixed_horizon() -> None:
    result, _, _ = run(FEAT, FEAT_P1, ["int"], horizon=6)
    assert result.status is Status.SOLVED and result.horizon == 6
    assert all(len(p) == 6 for p in result.plans) and result.plans
    short, _, _ = run(FEAT, FEAT_P1, ["int"], horizon=4)
    assert short.status is Status.UNSOLVABLE


def test_plan_cap() -> None:
    result, _, _ = run(FEAT, FEAT_P1, ["filt"], plans=None, max_plans=1)
    assert len(result.plans) == 1


def test_parallel_plans_are_forall_step() -> None:
    sets = []
    for modes in (["int"], ["filt"], ["repl"]):
        result, _, _ = run(FEAT, FEAT_P1, modes, parallel=True)
        assert result.status is Status.SOLVED and result.horizon == 5
        assert all(p.parallel for p in result.plans)
        sets.append(set(result.plans))
    assert sets[0] == sets[1] == sets[2]
    # drop and paint can share the last step
    assert any(len(step) == 2 for p in sets[0] for step in p.steps)
    assert len(sets[0]) == 4


def test_timeout_stops_cleanly() -> None:
    result, _, _ = run(HOP, HOP_P1, ["filt"], plans=1, timeout=0.0)
    assert result.status is Status.LIMIT and not result.plans


def test_precompute_figures() -> None:
    result, _, kb = run(FEAT, FEAT_P1, ["door-open=pre", "heavy=pre"], plans=1)
    assert result.time_precompute_s is not None
    assert kb.stats["door-open"].distinct > 0
    everything, _, kb_all = run(FEAT, FEAT_P1, ["door-open=pre", "heavy=pre"], plans=1, pre_scope="all")
    assert kb_all.stats["door-open"].distinct == 16  # the full cartesian product rooms x rooms


def test_int_is_lazy() -> None:
    # int evaluates only what the search relies on: fewer door checks than the full product
    _, _, kb = run(FEAT, FEAT_P1, ["int"], plans=1)
    assert 0 < kb.stats["door-open"].distinct < 16


# ---------------------------------------------------------------- program text and names


def test_compile_text_is_a_valid_incremental_program() -> None:
    task = load_task(FEAT, FEAT_P1)
    kb = KnowledgeBase(task, bind_checks(task))
    options = SolveOptions(modes=parse_modes(["door-open=pre", "heavy=pre"], task))
    text = compile_text(task, kb, options)
    assert "#program step(t)." in text and "#external query(t)." in text
    assert "chk(door_open(r0,r1))." in text and "chk(door_open(r0,r3))." not in text
    ctl = clingo.Control(["--warn=none"])
    ctl.add("base", [], text)
    ctl.ground([("base", []), ("state", [clingo.Number(0)]), ("check", [clingo.Number(0)])])
    for t in range(1, 6):
        ctl.ground([("step", [clingo.Number(t)]), ("state", [clingo.Number(t)]), ("check", [clingo.Number(t)])])
    ctl.assign_external(clingo.Function("query", [clingo.Number(5)]), True)
    # checks lit/calm are free choices in the text (the propagator is not attached): a model exists
    assert ctl.solve().satisfiable


def test_name_map_is_injective_and_refuses_clashes() -> None:
    names = NameMap()
    assert names.add("can-hop") == "can_hop"
    assert names.add("can-hop") == "can_hop"
    assert names.pddl("can_hop") == "can-hop"
    assert names.add("1st") == "n_1st"
    assert names.add("not") != "not"
    assert names.add("t") == "t_"  # the program parts' parameter (see the test below)
    with pytest.raises(UsageError, match="both map"):
        names.add("can_hop")


NAMED_T_DOMAIN = """
(define (domain letters)
  (:requirements :strips :typing)
  (:types char slot)
  (:predicates (t) (at ?s - slot ?c - char) (free ?s - slot))
  (:action t :parameters (?s - slot) :precondition (and (free ?s) (t))
     :effect (and (not (free ?s)) (at ?s t)))
  (:action put :parameters (?s - slot ?c - char) :precondition (free ?s)
     :effect (and (not (free ?s)) (at ?s ?c) (t))))
"""
NAMED_T_PROBLEM = """
(define (problem letters-1) (:domain letters)
  (:objects t o - char s1 s2 - slot)
  (:init (free s1) (free s2))
  (:goal (and (at s1 t) (at s2 o))))
"""


@pytest.mark.parametrize("backend", ["asp", "search"])
def test_pddl_names_equal_to_the_step_parameter(tmp_path: Path, backend: str) -> None:
    """An object, a predicate and an action named t, the program parts' parameter (flashfill-sat18 names a
    character t): every backend finds the same plans, the asp backend's not read as another step's atoms."""
    domain, problem = tmp_path / "domain.pddl", tmp_path / "p1.pddl"
    domain.write_text(NAMED_T_DOMAIN)
    problem.write_text(NAMED_T_PROBLEM)
    expected = {seq("put s2 o", "t s1"), seq("put s1 t", "put s2 o"), seq("put s2 o", "put s1 t")}
    if backend == "asp":
        result, _, _ = run(domain, problem, [], plans=None, max_horizon=4)
        assert result.status is Status.SOLVED and set(result.plans) == expected
    else:
        from attachplan.solving import load_backend

        task = load_task(domain, problem)
        kb = KnowledgeBase(task, bind_checks(task))
        found = load_backend("search")(task, kb, SolveOptions(modes={}, plans=None), quiet, Deadline(120))
        assert found.status is Status.SOLVED and set(found.plans) == expected
        for plan in found.plans:
            assert validate_plan(task, plan, kb).feasible


BROKEN_DOMAIN = """
(define (domain broken)
  (:requirements :typing :attachments)
  (:types cell)
  (:predicates (at ?c - cell))
  (:attachments (:check (ok ?a ?b - cell) :python "brokenchecks:ok"))
  (:action go :parameters (?a ?b - cell) :precondition (and (at ?a) (ok ?a ?b))
     :effect (and (not (at ?a)) (at ?b))))
"""
BROKEN_PROBLEM = """
(define (problem broken-1) (:domain broken)
  (:objects c0 c1 - cell) (:init (at c0)) (:goal (at c1)))
"""
BROKEN_CHECKS = """
from attachplan import check

@check
def ok(world, a, b):
    raise ValueError("no geometry today")
"""


@pytest.mark.parametrize("modes", [["int"], ["filt"], ["repl"], ["pre"]])
def test_failing_attachment_stops_the_run(tmp_path: Path, modes: list[str]) -> None:
    from attachplan.errors import AttachmentFailure

    (tmp_path / "domain.pddl").write_text(BROKEN_DOMAIN)
    (tmp_path / "p.pddl").write_text(BROKEN_PROBLEM)
    (tmp_path / "brokenchecks.py").write_text(BROKEN_CHECKS)
    with pytest.raises(AttachmentFailure, match="no geometry today"):
        run(tmp_path / "domain.pddl", tmp_path / "p.pddl", modes)


@pytest.mark.parametrize("modes", [["int"], ["filt"], ["repl"]])
def test_goal_true_initially_gives_the_empty_plan(modes: list[str]) -> None:
    result, _, _ = run(HOP, DATA / "asp_hop" / "p-trivial.pddl", modes)
    assert result.status is Status.SOLVED and result.horizon == 0
    assert result.plans == [m.Plan(())]


def test_progress_reports_horizons_and_checks() -> None:
    task = load_task(FEAT, FEAT_P1)
    kb = KnowledgeBase(task, bind_checks(task))
    lines: list[str] = []
    solve(task, kb, SolveOptions(modes=parse_modes(["filt"], task)), lines.append, Deadline(None))
    assert any("horizon 5" in line and "distinct checks" in line for line in lines)


LAMP = DATA / "asp_when"
LAMP_PLANS = {seq("walk c0 c1", "walk c1 c0", "walk c0 c3"), seq("walk c0 c3", "walk c3 c0", "walk c0 c1")}


@pytest.mark.parametrize(
    "modes", [["int"], ["pre"], ["filt"], ["repl"], ["bright=pre", "cursed=repl"], ["bright=filt", "cursed=int"]]
)
def test_checks_in_conditional_effects_and_pure_always(modes: list[str]) -> None:
    result, _, _ = run(LAMP / "domain.pddl", LAMP / "p01.pddl", modes)
    assert result.status is Status.SOLVED and result.horizon == 3
    assert set(result.plans) == LAMP_PLANS


@pytest.mark.parametrize("modes", [["int"], ["can-hop=pre"], ["filt"], ["repl"], ["can-hop=filt", "safe=int"]])
def test_atoms_simplified_away_are_false(modes: list[str]) -> None:
    result, _, _ = run(HOP, DATA / "asp_hop" / "p-back.pddl", modes)
    assert result.status is Status.SOLVED and result.horizon == 3
    assert set(result.plans) == {seq("hop c3 c2", "hop c2 c1", "hop c1 c0")}
