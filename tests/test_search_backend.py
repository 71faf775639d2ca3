"""The search backend: IPC problems, every level on hand-made domains, the same plan sets as
a brute-force oracle and as the asp backend, and ``attachplan-lazy`` through UP."""

from __future__ import annotations

import importlib.util
import itertools
from pathlib import Path

import pytest
from conftest import IPC_DOMAINS, UP_UNREADABLE, ipc_files, ipc_name, reference_plans

from attachplan import load_task
from attachplan import model as m
from attachplan.attachments import KnowledgeBase, bind_checks
from attachplan.semantics import Semantics
from attachplan.solving import Deadline, Level, SolveOptions, SolveResult, Status, load_backend, quiet
from attachplan.task import Task

HOP = Path(__file__).parent / "data" / "hop"
HAVE_ASP = importlib.util.find_spec("attachplan.asp.backend") is not None
"""Domains UP's own PDDLReader cannot read (docs/architecture.md#library-notes); attachplan must still solve them."""

HOP_PROBLEMS = {
    # c3 -> c0: H* = 3, no check stops the direct route; longer horizons add detours and toggles.
    "back": "(:init (at c3) {NEXT}) (:goal (at c0))",
    # c3 -> c2 with the flag up: toggling on c3 (odd) is unsafe, on c2 (even) safe.
    "flag": "(:init (at c3) {NEXT}) (:goal (and (at c2) (flag)))",
    # c0 -> c2 needs the forbidden hop c1 -> c2: no plan at any length.
    "blocked": "(:init (at c0) {NEXT}) (:goal (at c2))",
}
NEXT = "(next c0 c1) (next c1 c2) (next c2 c3) (= (pos c0) 0) (= (pos c1) 1) (= (pos c2) 2) (= (pos c3) 3)"

LEVEL_PAIRS = [
    {"can-hop": a, "safe": b}
    for a, b in itertools.product(("pre", "int", "filt", "repl"), ("int", "filt", "repl"))
    if {a, b} != {"filt", "repl"}
]


def hop_task(tmp: Path, name: str) -> Task:
    text = HOP_PROBLEMS[name].replace("{NEXT}", NEXT)
    path = tmp / f"hop-{name}.pddl"
    path.write_text(f"(define (problem hop-{name}) (:domain hop) (:objects c0 c1 c2 c3 - cell) {text})")
    return load_task(HOP / "domain.pddl", path)


def run(task: Task, backend: str = "search", **opts: object) -> tuple[SolveResult, KnowledgeBase]:
    kb = KnowledgeBase(task, bind_checks(task))
    modes = opts.pop("modes", {})
    levels = {c: Level(modes.get(c, "int")) for c in task.checks}  # type: ignore[union-attr]
    options = SolveOptions(modes=levels, **opts)  # type: ignore[arg-type]
    result = load_backend(backend)(task, kb, options, quiet, Deadline(120))
    return result, kb


def feasible(task: Task, plan: m.Plan) -> bool:
    """Re-validate with a fresh knowledge base (independent of the run's K)."""
    kb = KnowledgeBase(task, bind_checks(task))
    return Semantics(task).simulate(plan, lambda n, a, s: kb.holds(n, a, s)).ok


def plan_set(result: SolveResult) -> set[tuple[m.PlanStep, ...]]:
    return {p.actions for p in result.plans}


# ---------------------------------------------------------------- the oracle


def brute_force(task: Task, length: int) -> set[tuple[m.PlanStep, ...]]:
    """Every feasible plan of exactly ``length`` steps (the reference backend)."""
    return reference_plans(task, length)[1]


def brute_hstar(task: Task, max_length: int) -> tuple[int | None, set[tuple[m.PlanStep, ...]]]:
    return reference_plans(task, None, max_length)


# ---------------------------------------------------------------- IPC


def up_reader_plan(domain: str, plan: m.Plan) -> object | None:
    """The plan on UP's own reading of the files (None where UP's reader fails)."""
    from unified_planning.io import PDDLReader
    from unified_planning.plans import ActionInstance, SequentialPlan

    try:
        problem = PDDLReader().parse_problem(str(ipc_files(domain)[0]), str(ipc_files(domain)[1]))
    except Exception:  # noqa: BLE001 - UP's reader is the thing under suspicion here
        assert ipc_name(domain) in UP_UNREADABLE or domain.startswith("extra/"), f"UP's reader failed on {domain}"
        return None
    actions = {a.name.lower(): a for a in problem.actions}
    objects = {o.name.lower(): o for o in problem.all_objects}
    steps = [ActionInstance(actions[s.name], tuple(objects[a] for a in s.args)) for s in plan.actions]
    return problem, SequentialPlan(steps)


@pytest.mark.parametrize("domain", IPC_DOMAINS)
def test_ipc_first_problem(domain: str) -> None:
    """p01 of every IPC domain: solved, feasible, valid for UP's validator (ours and UP's reading)."""
    from unified_planning.engines import ValidationResultStatus
    from unified_planning.shortcuts import PlanValidator

    from attachplan.search.up_compile import compile_task

    task = load_task(*ipc_files(domain))
    result, _ = run(task)
    assert result.status is Status.SOLVED, result.message
    (plan,) = result.plans
    assert feasible(task, plan)
    compiled = compile_task(task)
    with PlanValidator(name="sequential_plan_validator") as validator:
        assert validator.validate(compiled.problem, compiled.plan_to_up(plan)).status is ValidationResultStatus.VALID
        theirs = up_reader_plan(domain, plan)
        if theirs is not None:
            problem, up_plan = theirs  # type: ignore[misc]
            assert validator.validate(problem, up_plan).status is ValidationResultStatus.VALID
    sim = Semantics(task).simulate(plan, lambda n, a, s: True)
    assert result.costs[0] == (sim.cost if task.uses_costs else len(plan.actions))  # unit cost: the length


# ---------------------------------------------------------------- levels on hop


@pytest.mark.parametrize("modes", LEVEL_PAIRS, ids=lambda d: f"{d['can-hop']}-{d['safe']}")
@pytest.mark.parametrize("name,horizon", [("back", None), ("back", 5), ("flag", None)])
def test_hop_all_plans_every_level(tmp_path: Path, modes: dict[str, str], name: str, horizon: int | None) -> None:
    task = hop_task(tmp_path, name)
    if horizon is None:
        hstar, expected = brute_hstar(task, 6)
    else:
        hstar, expected = horizon, brute_force(task, horizon)
    assert expected
    result, _ = run(task, modes=modes, plans=None, horizon=horizon, max_horizon=8)
    assert result.status is Status.SOLVED, result.message
    assert result.horizon == hstar
    assert plan_set(result) == expected
    assert len(result.plans) == len(expected)
    assert all(feasible(task, p) for p in result.plans)


@pytest.mark.parametrize("modes", LEVEL_PAIRS, ids=lambda d: f"{d['can-hop']}-{d['safe']}")
def test_hop_first_plan_every_level(tmp_path: Path, modes: dict[str, str]) -> None:
    task = hop_task(tmp_path, "flag")
    result, kb = run(task, modes=modes, plans=1)
    assert result.status is Status.SOLVED, result.message
    (plan,) = result.plans
    assert feasible(task, plan)
    assert result.candidates_first is not None and result.candidates_first >= 1


@pytest.mark.parametrize("level", ["int", "filt", "repl"])
def test_hop_unsolvable(tmp_path: Path, level: str) -> None:
    task = hop_task(tmp_path, "blocked")
    for plans in (1, None):
        result, _ = run(task, modes={"can-hop": level, "safe": "int"}, plans=plans, max_horizon=5)
        assert result.status is Status.UNSOLVABLE, (plans, result.message)
        assert not result.plans


def test_lead_hop_problem_is_unsolvable() -> None:
    task = load_task(HOP / "domain.pddl", HOP / "p1.pddl")
    result, kb = run(task, modes={"can-hop": "repl", "safe": "repl"}, plans=1)
    assert result.status is Status.UNSOLVABLE
    assert result.learned_constraints == 1
    assert kb.known(kb.key("can-hop", ("c1", "c2"))) is False


def test_repl_learns_state_nogoods(tmp_path: Path) -> None:
    """flag: the first optimistic candidates toggle on c3; repl learns the unsafe state and replans."""
    task = hop_task(tmp_path, "flag")
    result, kb = run(task, modes={"can-hop": "pre", "safe": "repl"}, plans=None)
    assert result.status is Status.SOLVED
    assert plan_set(result) == {(m.PlanStep("hop", ("c3", "c2")), m.PlanStep("toggle"))}
    assert result.learned_constraints is not None and result.learned_constraints >= 1
    assert result.infeasible_all == result.learned_constraints
    assert kb.stats["safe"].false >= 1
    filt, _ = run(task, modes={"can-hop": "pre", "safe": "filt"}, plans=None)
    assert plan_set(filt) == plan_set(result)
    assert filt.candidates_all is not None and filt.candidates_all > len(filt.plans)
    assert filt.learned_constraints is None


def test_timeout_stops_cleanly(tmp_path: Path) -> None:
    task = hop_task(tmp_path, "back")
    kb = KnowledgeBase(task, bind_checks(task))
    options = SolveOptions(modes={"can-hop": Level.REPL, "safe": Level.REPL}, plans=None)
    result = load_backend("search")(task, kb, options, quiet, Deadline(0.0))
    assert result.status is Status.LIMIT
    assert "time limit" in result.message


def test_stats_json(tmp_path: Path) -> None:
    task = hop_task(tmp_path, "flag")
    result, kb = run(task, modes={"can-hop": "repl", "safe": "repl"}, plans=None)
    options = SolveOptions(modes={"can-hop": Level.REPL, "safe": Level.REPL}, plans=None)
    stats = result.stats_json(task, kb, options, "search", 1.0)
    assert stats["status"] == "solved" and stats["plans_found"] == 1
    assert stats["extra"]["solver_calls"] >= 1
    assert stats["time_first_s"] is not None and stats["time_all_s"] is not None


# ---------------------------------------------------------------- the same answers as the asp backend


@pytest.mark.skipif(not HAVE_ASP, reason="attachplan.asp.backend is not written yet")
@pytest.mark.parametrize("modes", LEVEL_PAIRS, ids=lambda d: f"{d['can-hop']}-{d['safe']}")
@pytest.mark.parametrize("name,horizon", [("back", None), ("back", 5), ("flag", None), ("flag", 4)])
def test_same_plans_as_asp(tmp_path: Path, modes: dict[str, str], name: str, horizon: int | None) -> None:
    task = hop_task(tmp_path, name)
    ours, _ = run(task, modes=modes, plans=None, horizon=horizon, max_horizon=8)
    theirs, _ = run(task, "asp", modes=modes, plans=None, horizon=horizon, max_horizon=8)
    assert ours.status is theirs.status is Status.SOLVED
    assert ours.horizon == theirs.horizon
    assert plan_set(ours) == plan_set(theirs)


@pytest.mark.skipif(not HAVE_ASP, reason="attachplan.asp.backend is not written yet")
@pytest.mark.parametrize("level", ["pre", "int", "filt", "repl"])
def test_same_answer_as_asp_when_unsolvable(tmp_path: Path, level: str) -> None:
    task = hop_task(tmp_path, "blocked")
    ours, _ = run(task, modes={"can-hop": level, "safe": "int"}, plans=None, max_horizon=5)
    theirs, _ = run(task, "asp", modes={"can-hop": level, "safe": "int"}, plans=None, max_horizon=5)
    assert ours.status is theirs.status is Status.UNSOLVABLE


@pytest.mark.skipif(not HAVE_ASP, reason="attachplan.asp.backend is not written yet")
@pytest.mark.parametrize("level", ["int", "filt", "repl"])
def test_negations_same_plans_as_asp(tmp_path: Path, level: str) -> None:
    """Checks in both polarities (pure and state-dependent), either types and clashing names."""
    from test_up_compile import write_neg

    task = write_neg(tmp_path)
    ours, _ = run(task, modes={"heavy": level, "crowded": level}, plans=None, max_horizon=6)
    theirs, _ = run(task, "asp", modes={"heavy": level, "crowded": level}, plans=None, max_horizon=6)
    assert ours.status is theirs.status is Status.SOLVED
    assert ours.horizon == theirs.horizon
    assert plan_set(ours) == plan_set(theirs)


@pytest.mark.parametrize("level", ["int", "filt", "repl"])
def test_negations_match_brute_force(tmp_path: Path, level: str) -> None:
    from test_up_compile import write_neg

    task = write_neg(tmp_path)
    hstar, expected = brute_hstar(task, 5)
    assert expected
    result, _ = run(task, modes={"heavy": level, "crowded": level}, plans=None, max_horizon=6)
    assert result.horizon == hstar
    assert plan_set(result) == expected


# ---------------------------------------------------------------- attachplan-lazy through UP


def test_attachplan_lazy_through_up_oneshot_planner(tmp_path: Path) -> None:
    from unified_planning.engines import PlanGenerationResultStatus as S
    from unified_planning.engines import ValidationResultStatus
    from unified_planning.shortcuts import OneshotPlanner, PlanValidator

    from attachplan.search.engine import register
    from attachplan.search.up_compile import compile_task, up_environment

    register(up_environment())
    task = hop_task(tmp_path, "flag")
    kb = KnowledgeBase(task, bind_checks(task))
    compiled = compile_task(task, kb)
    with OneshotPlanner(name="attachplan-lazy") as planner:
        result = planner.solve(compiled.problem)
    assert result.status in (S.SOLVED_SATISFICING, S.SOLVED_OPTIMALLY)
    plan = compiled.plan_back(result.plan)
    assert plan.actions == (m.PlanStep("hop", ("c3", "c2")), m.PlanStep("toggle"))
    assert feasible(task, plan)
    assert kb.stats["safe"].distinct >= 1  # the checks were evaluated lazily, through this K
    with PlanValidator(name="sequential_plan_validator") as validator:
        assert validator.validate(compiled.problem, result.plan).status is ValidationResultStatus.VALID
    with OneshotPlanner(name="attachplan-lazy", params={"optimal": True}) as planner:
        blocked = compile_task(hop_task(tmp_path, "blocked"))
        assert planner.solve(blocked.problem).status is S.UNSOLVABLE_PROVEN


def test_attachplan_lazy_refuses_foreign_problems() -> None:
    from unified_planning.engines import PlanGenerationResultStatus as S
    from unified_planning.io import PDDLReader
    from unified_planning.shortcuts import OneshotPlanner

    from attachplan.search.engine import register
    from attachplan.search.up_compile import up_environment

    register(up_environment())
    problem = PDDLReader().parse_problem(str(ipc_files("gripper")[0]), str(ipc_files("gripper")[1]))
    with OneshotPlanner(name="attachplan-lazy") as planner:
        result = planner.solve(problem)
    assert result.status is S.UNSUPPORTED_PROBLEM
    assert "compile_task" in result.log_messages[0].message
