"""The cross-level oracle of the asp backend on the robotics domains (pddl/legged, pddl/manipulation).

``plans=None`` must give the same set of plans at every level and
combination; pre and int never produce an infeasible candidate.  Every plan is
re-validated by ``run`` in test_asp.py (semantics with the real checks and
attachplan's validator).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from test_asp import run

from attachplan.checker import load_task
from attachplan.groups import find_groups
from attachplan.solving import Status

ROOT = Path(__file__).resolve().parent.parent
LEGGED = ROOT / "pddl" / "legged"
MANIP = ROOT / "pddl" / "manipulation"
DATA = Path(__file__).parent / "data"

needs_legged = pytest.mark.skipif(not (LEGGED / "p01.pddl").is_file(), reason="pddl/legged not present")
needs_manip = pytest.mark.skipif(not (MANIP / "p01.pddl").is_file(), reason="pddl/manipulation not present")


@needs_legged
def test_legged_groups_give_short_nogoods() -> None:
    groups = find_groups(load_task(LEGGED / "domain.pddl", LEGGED / "p01.pddl"))
    assert groups["cm-at"].fixed == ()  # the CM is over at most one cell
    assert groups["leg-at"].fixed == (0,) and groups["leg-at"].guard == "on-ground"  # a foot on at most one cell
    assert "on-ground" not in groups


def test_groups_are_only_what_is_provable() -> None:
    groups = find_groups(load_task(DATA / "asp_feat" / "domain.pddl", DATA / "asp_feat" / "p01.pddl"))
    assert groups["at"].fixed == ()
    assert "painted" not in groups  # several rooms can be painted
    assert "holding" not in groups  # at most one is held, but only a forall says so: not proved


@needs_legged
def test_legged_p01_int_and_repl_agree() -> None:
    a, _, _ = run(LEGGED / "domain.pddl", LEGGED / "p01.pddl", ["int"])
    b, _, _ = run(LEGGED / "domain.pddl", LEGGED / "p01.pddl", ["repl"])
    assert a.status is Status.SOLVED and b.status is Status.SOLVED and a.horizon == b.horizon == 3
    assert set(a.plans) == set(b.plans) and len(a.plans) == 4
    assert a.infeasible_all == 0
    assert b.learned_constraints is not None and b.learned_constraints > 0


LEGGED_MODES = [
    ["reachable=pre", "balanced=int"],
    ["reachable=pre", "balanced=filt"],
    ["reachable=pre", "balanced=repl"],
    ["filt"],
    ["reachable=int", "balanced=repl"],
    ["reachable=repl", "balanced=int"],
]


@pytest.mark.slow
@needs_legged
def test_legged_cross_level_oracle() -> None:
    base, _, _ = run(LEGGED / "domain.pddl", LEGGED / "p01.pddl", ["int"])
    for modes in LEGGED_MODES:
        r, _, _ = run(LEGGED / "domain.pddl", LEGGED / "p01.pddl", modes)
        assert set(r.plans) == set(base.plans), modes
        if "filt" not in " ".join(modes) and "repl" not in " ".join(modes):
            assert r.infeasible_all == 0
    restart, _, _ = run(LEGGED / "domain.pddl", LEGGED / "p01.pddl", ["repl"], restart=True)
    assert set(restart.plans) == set(base.plans)


@pytest.mark.slow
@needs_manip
def test_manipulation_cross_level_oracle() -> None:
    base, task, _ = run(MANIP / "domain.pddl", MANIP / "p01.pddl", ["int"], timeout=600)
    assert base.status is Status.SOLVED
    pure = [c for c, d in task.checks.items() if not d.state_dependent]
    for modes in (["pre"] if len(pure) == len(task.checks) else [f"{c}=pre" for c in pure], ["filt"], ["repl"]):
        r, _, _ = run(MANIP / "domain.pddl", MANIP / "p01.pddl", modes, timeout=600)
        assert set(r.plans) == set(base.plans), modes


@pytest.mark.slow
def test_int_never_yields_an_infeasible_candidate_legged_regression() -> None:
    # A frozen legged instance on which an early version of the propagator lost clauses
    # after a conflict and produced an infeasible plan at int; its checks bind to the
    # bundled domains/legged.py (no copy beside the domain file).
    d = DATA / "asp_legged"
    r, _, _ = run(d / "domain.pddl", d / "p03.pddl", ["int"])
    assert r.status is Status.SOLVED and r.horizon == 5
    assert r.infeasible_all == 0 and r.candidates_all == len(r.plans) == 1
