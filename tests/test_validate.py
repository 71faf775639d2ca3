"""The plan validator: known verdicts on hand-made tasks, and agreement with unified-planning.

Hand-made: the hop domain (tests/data/hop) with a problem that has a bypass,
so feasible and infeasible plans of every kind exist.  IPC: valid plans from
Fast Downward (through unified-planning, on UP's own reading of the files)
and corrupted copies of them (a step dropped, two steps swapped, a step
repeated); attachplan's classical verdict must equal UP's
``sequential_plan_validator`` on each.
"""

from __future__ import annotations

import warnings
from functools import cache
from pathlib import Path
from typing import Any

import pytest
from conftest import HOP, UP_UNREADABLE, RunCli, ipc_files, ipc_name, ipc_problems, write

from attachplan import model as m
from attachplan.attachments import KnowledgeBase, bind_checks
from attachplan.checker import load_task
from attachplan.plans import format_plan, parse_plan
from attachplan.task import Task
from attachplan.validate import validate_plan

BYPASS = """\
(define (problem hop-bypass) (:domain hop)
  (:objects c0 c1 c2 c3 c4 - cell)
  (:init (at c0) (next c0 c1) (next c1 c2) (next c2 c3) (next c1 c4) (next c4 c3)
         (= (pos c0) 0) (= (pos c1) 1) (= (pos c2) 2) (= (pos c3) 3) (= (pos c4) 4))
  (:goal (at c3)))
"""


@pytest.fixture()
def bypass(tmp_path: Path) -> tuple[Path, Path]:
    return HOP / "domain.pddl", write(tmp_path / "bypass.pddl", BYPASS)


def _report(domain: Path, problem: Path, text: str, classical: bool = False) -> Any:
    task = load_task(domain, problem)
    kb = KnowledgeBase(task, bind_checks(task))
    return validate_plan(task, parse_plan(text), kb, classical=classical)


def test_feasible_plan(bypass: tuple[Path, Path]) -> None:
    r = _report(*bypass, "(hop c0 c1)\n(hop c1 c4)\n(hop c4 c3)\n")
    assert r.feasible and r.cost == 3 and not r.general_cost
    assert r.text().endswith("Plan valid\nFinal value: 3 (unit cost)\n")
    assert len(r.simulation.states) == 4 and ("at", "c3") in r.simulation.states[-1]


def test_false_check_in_precondition(bypass: tuple[Path, Path]) -> None:
    r = _report(*bypass, "(hop c0 c1)\n(hop c1 c2)\n(hop c2 c3)\n")
    assert not r.feasible
    assert r.failure.kind == "check" and r.failure.step == 1
    assert r.failure.check[:2] == ("can-hop", ("c1", "c2"))
    assert "Failing check: can-hop, arguments (c1 c2), at step 2 ((hop c1 c2)) in state S1" in r.text()
    assert r.text().endswith("Plan invalid\n")
    # the classical part alone is fine
    assert _report(*bypass, "(hop c0 c1)\n(hop c1 c2)\n(hop c2 c3)\n", classical=True).feasible


def test_violated_state_dependent_constraint(bypass: tuple[Path, Path]) -> None:
    r = _report(*bypass, "(toggle)\n(hop c0 c1)\n(hop c1 c4)\n(hop c4 c3)\n")
    assert r.failure.kind == "check" and r.failure.step == 2  # S2: at c1 (odd) with the flag up
    assert r.failure.check[0] == "safe"
    assert "Failing check: safe, arguments (), in state S2 (after step 2: (hop c0 c1)); " \
           "read atoms: {(at c1) (flag)}" in r.text()
    # the same plan with the flag lowered again before the odd cell is fine
    assert _report(*bypass, "(toggle)\n(toggle)\n(hop c0 c1)\n(hop c1 c4)\n(hop c4 c3)\n").feasible


def test_inapplicable_action_explained(bypass: tuple[Path, Path]) -> None:
    r = _report(*bypass, "(hop c0 c2)\n")
    assert r.failure.kind == "precondition" and r.failure.step == 0
    assert "Unsatisfied precondition of (hop c0 c2): (or (next c0 c2) (next c2 c0))" in r.text()
    r = _report(*bypass, "(hop c1 c4)\n")
    assert "Unsatisfied precondition of (hop c1 c4): (at c1)" in r.text()


def test_goal_not_reached(bypass: tuple[Path, Path]) -> None:
    r = _report(*bypass, "(hop c0 c1)\n")
    assert r.failure.kind == "goal"
    assert "Plan executed successfully - checking goal" in r.text() and "Unsatisfied goal: (at c3)" in r.text()


def test_unknown_action_and_object(bypass: tuple[Path, Path]) -> None:
    assert "unknown action (fly c0 c3)" in _report(*bypass, "(fly c0 c3)").failure.message
    assert "unknown object 'c9'" in _report(*bypass, "(hop c0 c9)").failure.message
    assert "unknown action (hop c0)" in _report(*bypass, "(hop c0)").failure.message


def test_parallel_plan(bypass: tuple[Path, Path]) -> None:
    ok = _report(*bypass, "0: (hop c0 c1)\n1: (hop c1 c4)\n2: (hop c4 c3)\n")
    assert ok.feasible and ok.plan.parallel
    r = _report(*bypass, "0: (toggle)\n0: (hop c0 c1)\n1: (hop c1 c4)\n")
    assert not r.feasible and r.failure.check[0] == "safe" and r.failure.step == 1


def test_parallel_interference(tmp_path: Path) -> None:
    """Two actions of one step may not delete what the other adds or needs (forall-step)."""
    d = write(tmp_path / "d.pddl", """
        (define (domain sw) (:requirements :strips)
          (:predicates (on) (off) (done))
          (:action up :precondition (off) :effect (and (on) (not (off))))
          (:action down :precondition (on) :effect (and (off) (not (on))))
          (:action finish :precondition (off) :effect (done)))
        """)
    p = write(tmp_path / "p.pddl", "(define (problem sw1) (:domain sw) (:init (off)) (:goal (done)))")
    task = load_task(d, p)
    r = validate_plan(task, parse_plan("0: (up)\n0: (finish)\n"))
    assert r.failure.kind == "interference" and "(finish) is not applicable after (up)" in r.failure.message
    assert validate_plan(task, parse_plan("0: (finish)\n")).feasible


def test_general_cost(tmp_path: Path) -> None:
    d = write(tmp_path / "d.pddl", """
        (define (domain c) (:requirements :strips :action-costs)
          (:predicates (a) (b)) (:functions (total-cost) (price))
          (:action x :effect (and (a) (increase (total-cost) (price))))
          (:action y :precondition (a) :effect (and (b) (increase (total-cost) 2))))
        """)
    p = write(tmp_path / "p.pddl", """
        (define (problem c1) (:domain c) (:init (= (total-cost) 0) (= (price) 1.5)) (:goal (b))
          (:metric minimize (total-cost)))
        """)
    r = validate_plan(load_task(d, p), parse_plan("(x)\n(y)\n"))
    assert r.feasible and r.cost == 3.5 and r.general_cost
    assert "Final value: 3.5 (general cost)" in r.text()
    assert format_plan(r.plan, r.cost, True) == "(x)\n(y)\n; cost = 3.5 (general cost)\n"


def test_cli_exit_codes(bypass: tuple[Path, Path], tmp_path: Path, run_cli: RunCli) -> None:
    text = "; a comment\n(hop c0 c1)\n\n(HOP c1 c4)\n(hop c4 c3)\n; cost = 3 (unit cost)\n"
    good = write(tmp_path / "good.plan", text)
    bad = write(tmp_path / "bad.plan", "(hop c0 c1)\n(hop c1 c2)\n(hop c2 c3)\n")
    broken = write(tmp_path / "broken.plan", "(hop c0 c1)\n(hop c1 c4\n")
    result = run_cli("validate", *bypass, good)
    assert result.code == 0 and "Plan valid" in result.out and result.out.startswith(f"Checking plan: {good}\n")
    result = run_cli("validate", *bypass, bad)
    assert result.code == 1 and "Plan invalid" in result.out and "check (can-hop c1 c2) is false" in result.out
    assert run_cli("validate", *bypass, bad, "--classical").code == 0
    result = run_cli("validate", *bypass, broken)
    assert result.code == 2 and result.err.startswith(f"{broken}:2:11: error: unexpected end of file")
    assert run_cli("validate", *bypass, tmp_path / "missing.plan").code == 2


def test_plan_format_round_trip() -> None:
    plan = parse_plan("0: (a x)\n0: (b)\n5: (c y z)\n")
    assert plan.parallel and [len(g) for g in plan.steps] == [2, 1]
    assert parse_plan(format_plan(plan, 3, False)) == plan
    seq = parse_plan("(a x) (b)\n")
    assert not seq.parallel and parse_plan(format_plan(seq, 2, False)) == seq
    assert parse_plan("; only comments\n\n") == m.Plan(())


# ---------------------------------------------------------------- agreement with unified-planning


@cache
def _up() -> Any:
    up = pytest.importorskip("unified_planning.shortcuts")
    up.get_environment().credits_stream = None
    return up


@cache
def _up_problem_and_plan(domain: str, problem: str) -> tuple[Any, list[m.PlanStep]]:
    """UP's reading of an IPC problem and a Fast Downward plan for it."""
    from unified_planning.io import PDDLReader

    up = _up()
    up_problem = PDDLReader().parse_problem(*(str(f) for f in ipc_files(domain, problem)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with up.OneshotPlanner(name="fast-downward") as planner:
            result = planner.solve(up_problem)
    why = f"{result.status} {result.log_messages}"
    assert result.plan is not None, f"Fast Downward found no plan for {domain}/{problem}: {why}"
    steps = [
        m.PlanStep(a.action.name.lower(), tuple(str(p).lower() for p in a.actual_parameters))
        for a in result.plan.actions
    ]
    return up_problem, steps


def _up_valid(up_problem: Any, steps: list[m.PlanStep]) -> bool:
    from unified_planning.engines import ValidationResultStatus
    from unified_planning.plans import ActionInstance, SequentialPlan

    up = _up()
    actions = {a.name.lower(): a for a in up_problem.actions}
    objects = {o.name.lower(): o for o in up_problem.all_objects}
    plan = SequentialPlan([ActionInstance(actions[s.name], [objects[a] for a in s.args]) for s in steps])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with up.PlanValidator(name="sequential_plan_validator") as validator:
            return bool(validator.validate(up_problem, plan).status == ValidationResultStatus.VALID)


def _corruptions(steps: list[m.PlanStep]) -> list[tuple[str, list[m.PlanStep]]]:
    """Deterministic corrupted copies: drops, swaps and a repeat at the start, middle and end."""
    n = len(steps)
    out: list[tuple[str, list[m.PlanStep]]] = []
    for i in sorted({0, n // 2, n - 1}):
        out.append((f"drop {i}", steps[:i] + steps[i + 1 :]))
    for i in sorted({0, n // 2, n - 2}):
        if 0 <= i < n - 1:
            swapped = list(steps)
            swapped[i], swapped[i + 1] = swapped[i + 1], swapped[i]
            out.append((f"swap {i}", swapped))
    out.append(("repeat 0", steps[:1] + steps))
    return out


def _check_agreement(domain: str, problem: str) -> None:
    up_problem, steps = _up_problem_and_plan(domain, problem)
    task: Task = load_task(*ipc_files(domain, problem))
    plan = m.Plan.sequential(steps)
    ours = validate_plan(task, plan, classical=True)
    assert ours.feasible, ours.text()
    assert _up_valid(up_problem, steps)
    verdicts = []
    for what, corrupted in _corruptions(steps):
        mine = validate_plan(task, m.Plan.sequential(corrupted), classical=True).feasible
        theirs = _up_valid(up_problem, corrupted)
        assert mine == theirs, f"{domain}/{problem} {what}: attachplan {mine}, unified-planning {theirs}"
        verdicts.append(mine)
    assert not all(verdicts), "no corruption made the plan invalid: the test would prove nothing"


UP_READABLE_FIRST = [(d, p) for d, p in ipc_problems(first_only=True) if ipc_name(d) not in UP_UNREADABLE]
UP_READABLE_REST = [(d, p) for d, p in ipc_problems() if ipc_name(d) not in UP_UNREADABLE and p != "p01"]


@pytest.mark.parametrize(("domain", "problem"), UP_READABLE_FIRST, ids=[d for d, _ in UP_READABLE_FIRST])
def test_agrees_with_unified_planning(domain: str, problem: str) -> None:
    _check_agreement(domain, problem)


@pytest.mark.slow
@pytest.mark.parametrize(("domain", "problem"), UP_READABLE_REST, ids=[f"{d}-{p}" for d, p in UP_READABLE_REST])
def test_agrees_with_unified_planning_all(domain: str, problem: str) -> None:
    _check_agreement(domain, problem)
