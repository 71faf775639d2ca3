"""The asp backend on the first problem of each IPC domain (no checks: the classical core).

Each plan is re-validated with attachplan's semantics and, where
unified-planning's PDDLReader reads the files, with UP's
``sequential_plan_validator``.  Domains whose p01 needs a long horizon run
only with ``-m slow``.
"""

from __future__ import annotations

import pytest
from conftest import IPC_DOMAINS, UP_UNREADABLE, ipc_files, ipc_name

from attachplan import model as m
from attachplan.asp.backend import solve
from attachplan.attachments import KnowledgeBase, bind_checks
from attachplan.checker import load_task
from attachplan.semantics import Semantics, optimistic
from attachplan.solving import Deadline, SolveOptions, Status, quiet

# p01's shortest plan length (found by this backend; cross-checked by UP's validator)
FAST = {
    "briefcaseworld": 1,
    "depot": 10,
    "driverlog": 7,
    "ferry": 18,  # < 1 s since the invariants (asp/invariants.py); timed out at 60 s before
    "gripper": 11,
    "hiking-opt14-strips": 11,
    "miconic": 4,
    "miconic-simpleadl": 4,
    "rovers": 10,
    "satellite": 9,
    "storage": 3,
    "tidybot-opt11-strips": 4,
    "tpp": 5,
    "visitall-opt11-strips": 3,
    "zenotravel": 1,
}
SLOW = ["blocks", "fridge", "tyreworld", "logistics00", "barman-opt14-strips", "termes-opt18",
        "floortile-opt11-strips", "elevators-opt11-strips", "childsnack-opt14-strips", "transport-opt11-strips"]


def up_validate(domain: str, plan: m.Plan) -> bool:
    from unified_planning.engines.results import ValidationResultStatus
    from unified_planning.io import PDDLReader
    from unified_planning.plans import ActionInstance, SequentialPlan
    from unified_planning.shortcuts import PlanValidator, get_environment

    get_environment().credits_stream = None
    problem = PDDLReader().parse_problem(str(ipc_files(domain)[0]), str(ipc_files(domain)[1]))
    actions = {a.name.lower(): a for a in problem.actions}
    objects = {o.name.lower(): o for o in problem.all_objects}
    up_plan = SequentialPlan(
        [ActionInstance(actions[s.name], [objects[a] for a in s.args]) for s in plan.actions]
    )
    # (through the factory, as the other tests: a problem kind it is unsure of, action costs here, is a
    # warning there, where the engine's own constructor makes it an error)
    with PlanValidator(name="sequential_plan_validator") as validator:
        result = validator.validate(problem, up_plan)
    return result.status == ValidationResultStatus.VALID


def solve_p01(domain: str, max_horizon: int, timeout: float) -> tuple[Status, list[m.Plan], int | None]:
    task = load_task(*ipc_files(domain))
    kb = KnowledgeBase(task, bind_checks(task))
    result = solve(task, kb, SolveOptions(max_horizon=max_horizon), quiet, Deadline(timeout))
    sem = Semantics(task)
    for plan in result.plans:
        assert sem.simulate(plan, optimistic).ok
        if ipc_name(domain) not in UP_UNREADABLE:
            assert up_validate(domain, plan), plan
    return result.status, result.plans, result.horizon


@pytest.mark.parametrize("domain", sorted(FAST))
def test_ipc_first_problem(domain: str) -> None:
    status, plans, horizon = solve_p01(domain, FAST[domain], 120)
    assert status is Status.SOLVED and horizon == FAST[domain] and len(plans) == 1


def test_ipc_shorter_horizon_is_unsolvable() -> None:
    status, plans, _ = solve_p01("driverlog", FAST["driverlog"] - 1, 120)
    assert status is Status.UNSOLVABLE and not plans


# the slow ones' H* where known (SymK, or the counting bound and a plan of its length); above 40, the bound
# that proves it (termes: SymK's 66; fridge: the operator-counting bound 120 = H*; barman: the loop itself,
# horizons 32 (the counting bound) to 40 proven empty in 74 s here, where Fast Downward's plan has 63 actions)
SLOW_HSTAR = {"blocks": 34, "tyreworld": 19, "logistics00": 26, "floortile-opt11-strips": 23,
              "elevators-opt11-strips": 17, "childsnack-opt14-strips": 21, "transport-opt11-strips": 17}
ABOVE_40 = {"termes-opt18", "fridge", "barman-opt14-strips"}


@pytest.mark.slow
@pytest.mark.parametrize("domain", SLOW)
def test_ipc_first_problem_slow(domain: str) -> None:
    status, plans, horizon = solve_p01(domain, 40, 300)
    if domain in ABOVE_40:  # proven: no plan of at most 40 steps (unless the bound is late)
        assert status in (Status.UNSOLVABLE, Status.LIMIT) and not plans
    else:
        assert status in (Status.SOLVED, Status.LIMIT)
    if status is Status.SOLVED:
        assert len(plans) == 1 and horizon == SLOW_HSTAR.get(domain, horizon)


PARALLEL = {"gripper": 7, "depot": 5, "driverlog": 6, "logistics00": 9}


@pytest.mark.parametrize("domain", sorted(PARALLEL))
def test_ipc_parallel_plans_validate(domain: str) -> None:
    from attachplan.validate import validate_plan

    task = load_task(*ipc_files(domain))
    kb = KnowledgeBase(task, bind_checks(task))
    result = solve(task, kb, SolveOptions(parallel=True, max_horizon=PARALLEL[domain]), quiet, Deadline(120))
    assert result.status is Status.SOLVED and result.horizon == PARALLEL[domain]
    plan = result.plans[0]
    assert plan.parallel and len(plan.steps) == PARALLEL[domain]
    assert len(plan.actions) > len(plan.steps)  # some step really has several actions
    report = validate_plan(task, plan, kb)
    assert report.feasible, report.text()


@pytest.mark.parametrize("domain", [d for d in IPC_DOMAINS if ipc_files(d)[1].is_file()])
def test_ipc_every_domain_compiles_and_grounds(domain: str) -> None:
    # every construct of every IPC domain compiles to a program gringo grounds; horizon 1 is cheap
    task = load_task(*ipc_files(domain))
    kb = KnowledgeBase(task, bind_checks(task))
    result = solve(task, kb, SolveOptions(horizon=1), quiet, Deadline(120))
    assert result.status in (Status.SOLVED, Status.UNSOLVABLE)
    name = ipc_name(domain)
    if name in FAST or name in SLOW:  # a known domain: horizon 1 solves it exactly when its H* is 1
        assert (result.status is Status.SOLVED) == (FAST.get(name) == 1)
