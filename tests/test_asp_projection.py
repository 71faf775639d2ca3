"""State-determined action parameters dropped from the asp encoding (attachplan/asp/projection.py).

What is dropped is asserted exactly; the oracle is the plan set: with the
projection and without it, sequential and parallel, at every level, the same
plans, each re-validated, and (sequential) the reference backend's plans.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import header_counts, reference_plans
from test_asp_scale import solve_validated

from attachplan import model as m
from attachplan.asp.projection import Dropped, project
from attachplan.asp.strategy import DEFAULT
from attachplan.checker import load_task
from attachplan.solving import Status

ROOT = Path(__file__).resolve().parent.parent
LEGGED = ROOT / "pddl" / "legged"
SCAN = Path(__file__).parent / "data" / "asp_scan"
OFF = DEFAULT.with_(project_params=False)


def test_legged_place_drops_the_cm_cell_and_nothing_else() -> None:
    task = load_task(LEGGED / "domain.pddl", LEGGED / "p01.pddl")
    projection = project(task)
    assert set(projection.dropped) == {"place"}  # lift's and move-cm's parameters are in their effects
    dropped = projection.dropped["place"]
    assert dropped.kept == (0, 1)
    ((binder, positions),) = dropped.binders
    assert (binder.pred, [a.name for a in binder.args], positions) == ("cm-at", ["?m"], (2,))
    place = projection.task.actions["place"]
    assert [p.name for p in place.params] == ["?l", "?c"]
    (exists,) = [c for c in place.precondition.args if isinstance(c, m.Exists)]  # type: ignore[attr-defined]
    assert [p.name for p in exists.params] == ["?m"]
    assert [p.name for p in task.actions["place"].params] == ["?l", "?c", "?m"]  # the task is untouched
    assert projection.reduce("place", ("rf", "c1_1", "c2_2")) == ("rf", "c1_1")
    assert projection.reduce("lift", ("rf", "c1_1")) == ("rf", "c1_1")


def test_a_group_with_a_fixed_position_binds_through_the_kept_parameter() -> None:
    task = load_task(SCAN / "domain.pddl", SCAN / "p01.pddl")
    projection = project(task)
    assert set(projection.dropped) == {"scan"}  # go's ?a is deleted by go
    ((binder, positions),) = projection.dropped["scan"].binders
    assert projection.dropped["scan"] == Dropped((0, 2), ((binder, (1,)),))
    assert (binder.pred, [a.name for a in binder.args]) == ("at", ["?r", "?p"])
    state = {("at", "r1", "a"), ("at", "r2", "b")}
    assert projection.restore("scan", ("r2", "i1"), state.__contains__) == ("r2", "b", "i1")
    with pytest.raises(AssertionError):
        projection.restore("scan", ("r1", "i1"), set().__contains__)


@pytest.mark.parametrize("parallel", [False, True])
def test_scan_plans_are_the_same_with_and_without_the_projection(parallel: bool) -> None:
    on = solve_validated(SCAN / "domain.pddl", SCAN / "p01.pddl", [], DEFAULT, parallel=parallel)
    off = solve_validated(SCAN / "domain.pddl", SCAN / "p01.pddl", [], OFF, parallel=parallel)
    assert on.status is Status.SOLVED and on.extra.get("horizons")
    assert (on.horizon, frozenset(on.plans)) == (off.horizon, frozenset(off.plans))
    assert len(on.plans) > 1 and any(s.name == "scan" for p in on.plans for s in p.actions)
    if not parallel:
        task = load_task(SCAN / "domain.pddl", SCAN / "p01.pddl")
        assert (on.horizon, {p.actions for p in on.plans}) == reference_plans(task, None, on.horizon or 0)


LEGGED_CASES = [(modes, False) for modes in (["int"], ["reachable=int", "balanced=repl"],
                                              ["reachable=int", "balanced=filt"], ["reachable=pre", "balanced=int"])]
LEGGED_CASES += [(["int"], True), (["reachable=pre", "balanced=int"], True)]
# (parallel plans with balanced at filt enumerate every balance-blind parallel plan: minutes, with or without)


@pytest.mark.parametrize("modes,parallel", LEGGED_CASES)
def test_legged_plans_are_the_same_with_and_without_the_projection(modes: list[str], parallel: bool) -> None:
    problem = LEGGED / "p02.pddl"
    on = solve_validated(LEGGED / "domain.pddl", problem, modes, DEFAULT, parallel=parallel)
    off = solve_validated(LEGGED / "domain.pddl", problem, modes, OFF, parallel=parallel)
    assert on.status is Status.SOLVED
    assert (on.horizon, frozenset(on.plans)) == (off.horizon, frozenset(off.plans))
    if not parallel:
        assert (on.horizon, len(on.plans)) == header_counts(problem)
