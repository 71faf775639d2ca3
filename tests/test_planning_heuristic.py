"""Rintanen's planning heuristic (attachplan/asp/planning_heuristic.py): consulted, plans valid, plan sets unchanged."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import DATA, asp_solve, ipc_files
from test_asp import FEAT, FEAT_P1

from attachplan.asp import planning_heuristic, satisficing
from attachplan.asp.satisficing import Schedule
from attachplan.asp.strategy import DEFAULT, Strategy
from attachplan.checker import load_task
from attachplan.solving import SolveResult, Status

SMALL = DATA / "ipc_small"
RINTANEN = sorted(satisficing.PLANNING)
"""The satisficing heuristic names that use the planning heuristic."""


def solve(domain: Path, problem: Path, strategy: Strategy, modes: list[str] | None = None,
          **kw: object) -> SolveResult:
    """Solve on asp with ``strategy``; every plan is validated with the real checks (conftest.asp_solve)."""
    result: SolveResult = asp_solve(load_task(domain, problem), strategy, modes, **kw)
    return result


def test_variants_are_the_ones_named() -> None:
    assert set(satisficing.PLANNING.values()) <= set(planning_heuristic.VARIANTS)
    assert set(satisficing.PLANNING) <= set(satisficing.HEURISTICS)
    with pytest.raises(ValueError):
        planning_heuristic.PlanningHeuristic(load_task(*ipc_files("gripper")), None, "nope")  # type: ignore[arg-type]


@pytest.mark.parametrize("heuristic", RINTANEN)
@pytest.mark.parametrize("domain", ["ferry", "gripper", "logistics00", "depot", "rovers"])
def test_satisficing_plans_are_valid_and_the_heuristic_decides(domain: str, heuristic: str) -> None:
    strategy = DEFAULT.with_(satisficing=Schedule(heuristic=heuristic))
    r = solve(*ipc_files(domain), strategy, plans=1, satisficing=True)
    assert r.status is Status.SOLVED and len(r.plans) == 1
    figures = r.extra["planning_heuristic"]
    assert figures["init_calls"] >= 1
    assert figures["decide_calls"] > 0 and figures["decided_calls"] > 0  # consulted, and its literal used
    assert figures["decided_calls"] <= figures["decide_calls"]


def test_on_for_satisficing_and_off_for_shortest_by_default() -> None:
    r = solve(*ipc_files("ferry"), DEFAULT, plans=1, satisficing=True)
    assert r.status is Status.SOLVED and r.extra["planning_heuristic"]["decide_calls"] > 0
    r = solve(*ipc_files("ferry"), DEFAULT, plans=1)
    assert "planning_heuristic" not in r.extra


CASES = [
    (ipc_files("ferry")[0], SMALL / "ferry-2.pddl", []),
    (ipc_files("blocks")[0], SMALL / "blocks-3.pddl", []),
    (ipc_files("miconic")[0], ipc_files("miconic")[1], []),
    (FEAT, FEAT_P1, ["int"]),
]


@pytest.mark.parametrize("variant", planning_heuristic.VARIANTS)
@pytest.mark.parametrize(("domain", "problem", "modes"), CASES, ids=lambda x: x.stem if isinstance(x, Path) else None)
def test_shortest_loop_same_plan_sets(domain: Path, problem: Path, modes: list[str], variant: str) -> None:
    """--plans all in the shortest loop: the same plans of length H* with and without the heuristic."""
    base = solve(domain, problem, DEFAULT, modes, plans=None)
    with_h = solve(domain, problem, DEFAULT.with_(planning_heuristic=variant), modes, plans=None)
    assert base.status is Status.SOLVED and with_h.status is Status.SOLVED
    assert base.horizon == with_h.horizon
    assert set(base.plans) == set(with_h.plans) and len(with_h.plans) == len(base.plans) > 0
    assert with_h.extra["planning_heuristic"]["init_calls"] >= 1


def test_shortest_loop_consults_it() -> None:
    r = solve(*ipc_files("ferry"), DEFAULT.with_(planning_heuristic="first"), plans=1)
    assert r.status is Status.SOLVED
    assert r.extra["planning_heuristic"]["decided_calls"] > 0


@pytest.mark.parametrize("heuristic", RINTANEN)
def test_satisficing_with_int_checks(heuristic: str) -> None:
    """With the int propagator registered beside it (two propagators on one control)."""
    r = solve(FEAT, FEAT_P1, DEFAULT.with_(satisficing=Schedule(heuristic=heuristic)), ["int"], plans=1,
              satisficing=True)
    assert r.status is Status.SOLVED and len(r.plans) == 1


def test_threads() -> None:
    r = solve(*ipc_files("logistics00"), DEFAULT.with_(satisficing=Schedule(heuristic="rintanen-random")),
              plans=1, satisficing=True, threads=2)
    assert r.status is Status.SOLVED and r.extra["planning_heuristic"]["decide_calls"] > 0
