"""The horizon loop's bound providers (attachplan/asp/horizon.py): declared, reported, and without effect on plans."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import DATA, HOP, PDDL, asp_solve, ipc_files

from attachplan.asp.strategy import DEFAULT, NAIVE, ORDER
from attachplan.checker import load_task
from attachplan.solving import Status


def test_strategies_name_their_providers_in_the_loops_order() -> None:
    assert [c.name for c in DEFAULT.providers] == ["relaxed", "counting", "symk", "exhaustive"]
    both = DEFAULT.plus("symmetry", "distance")
    assert [c.name for c in both.providers] == [n for n in ORDER if n in {c.name for c in both.providers}]
    assert ORDER[-1] == "goal-count"
    assert DEFAULT.tuned("symk", after=0.0).config("symk").after == 0.0  # type: ignore[union-attr]
    assert DEFAULT.without("symk", "counting").config("symk") is None
    assert NAIVE.tuned("distance", parts="sum").config("distance").parts == "sum"  # type: ignore[union-attr]
    with pytest.raises(AssertionError):
        DEFAULT.without("no-such-provider")


def test_every_configured_provider_is_reported_on_or_why_it_is_off() -> None:
    task = load_task(*ipc_files("gripper"))
    seq = asp_solve(task, DEFAULT.plus("symmetry"), plans=1)
    assert seq.extra["horizon_providers"] == {"relaxed": "on", "counting": "on", "symk": "on", "exhaustive": "on",
                                              "symmetry": "on"}
    par = asp_solve(task, DEFAULT.plus("symmetry"), plans=1, parallel=True)
    assert par.extra["horizon_providers"] == {"relaxed": "on", "counting": "off: --parallel", "symk": "off: --parallel",
                                              "exhaustive": "off: --parallel", "symmetry": "off: parallel plans"}
    fixed = asp_solve(task, DEFAULT, plans=1, horizon=11)
    assert fixed.extra["horizon_providers"]["symk"] == "off: --horizon"


@pytest.mark.parametrize("files", [ipc_files("gripper"), ipc_files("miconic"), ipc_files("tidybot-opt11-strips"),
                                   (PDDL / "legged" / "domain.pddl", PDDL / "legged" / "p02.pddl")])
def test_the_plans_are_the_same_with_every_provider_and_with_none(files: tuple[Path, Path]) -> None:
    task = load_task(*files)
    plain = asp_solve(task, NAIVE, plans=None)
    full = asp_solve(task, DEFAULT.plus("symmetry", "distance").tuned("exhaustive", after=0.0), plans=None)
    assert plain.status is full.status is Status.SOLVED
    assert (plain.horizon, {p.actions for p in plain.plans}) == (full.horizon, {p.actions for p in full.plans})


LAYERS = DEFAULT.tuned("exhaustive", wait=True)
"""The exhaustive search complete before the first horizon: its layers constrain the plan's horizon in every run."""


@pytest.mark.parametrize("files", [ipc_files("gripper"), ipc_files("miconic"),
                                   (PDDL / "legged" / "domain.pddl", PDDL / "legged" / "p01.pddl"),
                                   (PDDL / "manipulation" / "domain.pddl", PDDL / "manipulation" / "p01.pddl"),
                                   (DATA / "asp_when" / "domain.pddl", DATA / "asp_when" / "p01.pddl")])
def test_the_exhaustive_layers_keep_every_shortest_plan(files: tuple[Path, Path]) -> None:
    task = load_task(*files)
    plain = asp_solve(task, NAIVE, plans=None)
    layered = asp_solve(task, LAYERS, plans=None)
    assert plain.status is layered.status is Status.SOLVED
    assert (plain.horizon, {p.actions for p in plain.plans}) == (layered.horizon, {p.actions for p in layered.plans})
    layers = layered.extra["exhaustive"]["layers"]
    assert layers["horizon"] == plain.horizon and layers["forbidden"] > 0


def test_the_exhaustive_search_leaves_the_candidates_of_filt_alone() -> None:
    """At filt the candidates are the plans without the check, infeasible ones too: the exhaustive search's
    real checks may cut none of them (no horizon refuted, no layer), only prove that there is no plan."""
    task = load_task(PDDL / "legged" / "domain.pddl", PDDL / "legged" / "p01.pddl")
    modes = [f"{c}=filt" for c in task.checks]
    filt = asp_solve(task, LAYERS, modes, plans=None)
    plain = asp_solve(task, DEFAULT.without("exhaustive"), modes, plans=None)
    assert filt.extra["exhaustive"]["status"] == "plan" and filt.extra["exhaustive"]["layers"] is None
    assert [e["h"] for e in filt.extra["horizons"]] == [e["h"] for e in plain.extra["horizons"]]
    assert filt.infeasible_all == plain.infeasible_all > 0 and filt.candidates_all == plain.candidates_all
    assert {p.actions for p in filt.plans} == {p.actions for p in plain.plans}


def test_a_new_bound_is_one_module_and_one_entry() -> None:
    # providers/goalcount.py: 4 balls to carry to room b, and a drop delivers one: at least 4 steps
    task = load_task(*ipc_files("gripper"))
    alone = asp_solve(task, NAIVE.plus("goal-count"), plans=None)
    plain = asp_solve(task, NAIVE, plans=None)
    assert alone.extra["goal_count_bound"] == 4
    assert [e["h"] for e in alone.extra["horizons"]] == list(range(4, 12))  # 0-3 refuted without solving
    assert [e["h"] for e in plain.extra["horizons"]] == list(range(0, 12))
    assert {p.actions for p in alone.plans} == {p.actions for p in plain.plans}


SYMK_AT_ONCE = DEFAULT.tuned("symk", after=0.0, after_checked=0.0, wait=True)
"""SymK's answer there before the first horizon (its bound and plan in every run, not only in slow ones)."""


def test_a_providers_shortest_plan_ends_the_run_before_its_horizon_is_grounded() -> None:
    """Gripper has no check: SymK's plan is a shortest feasible plan, returned before any horizon is solved."""
    task = load_task(*ipc_files("gripper"))
    every = asp_solve(task, NAIVE, plans=None)
    one = asp_solve(task, SYMK_AT_ONCE, plans=1)
    assert one.status is Status.SOLVED and one.extra["shortest_plan_from"] == "symk"
    assert one.horizon == every.horizon == 11 and one.extra.get("horizons", []) == []
    assert len(one.plans) == 1 and one.plans[0].actions in {p.actions for p in every.plans}


DETOUR = """\
(define (problem hop-detour) (:domain hop)
  (:objects c0 c1 c2 c3 c4 c5 - cell)
  (:init (at c0) (next c0 c1) (next c1 c2) (next c2 c3) (next c1 c4) (next c4 c5) (next c5 c3)
         (= (pos c0) 0) (= (pos c1) 1) (= (pos c2) 2) (= (pos c3) 3) (= (pos c4) 4) (= (pos c5) 5))
  (:goal (at c3)))
"""
"""The hop c1 -> c2 is forbidden (tests/data/hop/hopchecks.py): the 3-step way is cut, the detour has 4."""


def test_a_providers_plan_that_the_checks_reject_is_not_returned(tmp_path: Path) -> None:
    """SymK's plan of the task with the checks optimistic (3 steps) hops c1 -> c2: infeasible, it is not
    returned, and the loop goes on to H* = 4."""
    problem = tmp_path / "detour.pddl"
    problem.write_text(DETOUR)
    task = load_task(HOP / "domain.pddl", problem)
    every = asp_solve(task, NAIVE, plans=None)
    one = asp_solve(task, SYMK_AT_ONCE, plans=1)
    assert one.extra["length_oracle"]["length"] == 3 and every.horizon == one.horizon == 4
    assert "shortest_plan_from" not in one.extra
    assert one.plans[0].actions in {p.actions for p in every.plans}
