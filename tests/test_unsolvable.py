"""Problems whose classical part has plans but whose checks cut every one: the asp backend proves it (issue 33).

The bundled ``u01`` problems (experiments/generate_unsolvable.py): legged's corridor, cut by the
state-dependent ``balanced`` with ``reachable``; manipulation's wall, cut by its pure checks.  Each
level must end with exit 10 at once, the statistics naming the provider that proved it, the search
backend agreeing; and the exhaustive search of the reachable states (attachplan/analysis/exhaust.py)
must agree with the backends where plans exist.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import PDDL, ROOT, header_counts

from attachplan import model as m
from attachplan.analysis.exhaust import Exhaust, relaxed_reachable
from attachplan.attachments import KnowledgeBase, bind_checks
from attachplan.checker import load_task
from attachplan.grounding import GCheck, GroundState, ground
from attachplan.validate import validate_plan

LEGGED, MANIP = PDDL / "legged", PDDL / "manipulation"


def _solve(domain: Path, problem: Path, tmp_path: Path, *args: str) -> tuple[int, dict[str, object], str]:
    stats = tmp_path / "stats.json"
    proc = subprocess.run([sys.executable, "-m", "attachplan", "solve", str(domain), str(problem), "--timeout", "120",
                           "--stats", str(stats), *args], capture_output=True, text=True, cwd=ROOT)
    return proc.returncode, json.loads(stats.read_text()), proc.stderr


@pytest.mark.parametrize(("domain", "mode", "provider"), [
    (LEGGED, "int", "exhaustive"),
    (LEGGED, "filt", "exhaustive"),
    (LEGGED, "repl", "exhaustive"),
    (MANIP, "pre", "relaxed"),  # the pure checks' values are facts: the grounder's fixpoint misses the goal
    (MANIP, "int", "relaxed"),  # (decided by the probe before grounding, as at pre)
    (MANIP, "filt", "exhaustive"),  # optimistic in the encoding: the relaxation with their real values
    (MANIP, "repl", "exhaustive"),
])
def test_asp_proves_that_checks_cut_every_plan(domain: Path, mode: str, provider: str, tmp_path: Path) -> None:
    code, stats, err = _solve(domain / "domain.pddl", domain / "u01.pddl", tmp_path, "--backend", "asp",
                              "--mode", mode)
    assert code == 10, err
    assert stats["status"] == "unsolvable" and stats["plans_found"] == 0
    extra = stats["extra"]
    assert isinstance(extra, dict)
    proof = extra["proof"]
    assert proof["provider"] == provider and proof["any_horizon"] is True
    assert proof["message"].startswith("no feasible plan at any horizon: ")
    assert proof["message"] in err  # the progress line and the final message say it
    assert extra["horizon_providers"][provider] == "on"
    assert "horizons" not in extra or len(extra["horizons"]) < 200  # it did not walk to --max-horizon (1000)


@pytest.mark.parametrize(("domain", "mode", "provider"), [(LEGGED, "int", "exhaustive"), (MANIP, "pre", "relaxed")])
def test_satisficing_ends_with_the_same_proofs(domain: Path, mode: str, provider: str, tmp_path: Path) -> None:
    """--satisficing's schedule asks the providers that serve it: the same proof, instead of every horizon up to
    --max-horizon (it ran to its time limit before)."""
    code, stats, err = _solve(domain / "domain.pddl", domain / "u01.pddl", tmp_path, "--backend", "asp",
                              "--mode", mode, "--satisficing")
    assert code == 10, err
    assert stats["status"] == "unsolvable" and stats["horizon"] is None
    extra = stats["extra"]
    assert isinstance(extra, dict)
    assert extra["proof"]["provider"] == provider and extra["proof"]["any_horizon"] is True
    assert extra["proof"]["message"] in err
    assert len(extra["satisficing"]["tries"]) < 20


def test_the_search_backend_agrees_that_the_corridor_has_no_plan(tmp_path: Path) -> None:
    code, stats, err = _solve(LEGGED / "domain.pddl", LEGGED / "u01.pddl", tmp_path, "--backend", "search",
                              "--mode", "int")
    assert code == 10 and stats["status"] == "unsolvable", err


def test_the_relaxed_fixpoint_reads_the_checks_as_the_progress_line_says(tmp_path: Path) -> None:
    code, stats, err = _solve(MANIP / "domain.pddl", MANIP / "u01.pddl", tmp_path, "--backend", "asp",
                              "--mode", "int")
    assert code == 10
    assert "(relaxed, checks decided)" in err  # every check pure and probed: no "checks optimistic" here
    assert stats["extra"]["relaxed_fixpoint"] >= 1  # type: ignore[index]


def _real(task: object, kb: KnowledgeBase) -> object:
    def value(c: GCheck, state: GroundState) -> bool:
        decl = kb.task.checks[c.name]
        return kb.holds(c.name, c.args, state if decl.reads is not None else None)
    return value


@pytest.mark.parametrize("problem", ["p01", "p02", "p03"])
def test_the_exhaustive_search_finds_the_shortest_feasible_length(problem: str) -> None:
    for domain in (LEGGED, MANIP):
        task = load_task(domain / "domain.pddl", domain / f"{problem}.pddl")
        kb = KnowledgeBase(task, bind_checks(task))
        value = _real(task, kb)
        g = ground(task)
        assert relaxed_reachable(g, task.fluent_init, frozenset(task.checks), value)  # type: ignore[arg-type]
        search = Exhaust(g, task.fluent_init, value)  # type: ignore[arg-type]
        for _ in search.steps():
            pass
        hstar, _ = header_counts(domain / f"{problem}.pddl")  # (the generator's exact search, both backends agree)
        assert search.status == "plan" and search.plan is not None
        assert len(search.plan) == hstar and search.complete == hstar - 1
        assert validate_plan(task, m.Plan.sequential(list(search.plan)), kb).feasible


@pytest.mark.parametrize("problem", ["p01", "p02", "p03"])
def test_the_exhaustive_searchs_layers_hold_every_shortest_plan(problem: str) -> None:
    """The paths through :meth:`Exhaust.on_path`'s layers, counted edge by edge, are the header's shortest plans
    (the generator's exact count): none is lost, and every path is a plan (an edge is one action)."""
    for domain in (LEGGED, MANIP):
        task = load_task(domain / "domain.pddl", domain / f"{problem}.pddl")
        kb = KnowledgeBase(task, bind_checks(task))
        search = Exhaust(ground(task), task.fluent_init, _real(task, kb))  # type: ignore[arg-type]
        for _ in search.steps():
            pass
        found = search.on_path()
        assert found is not None and search.status == "plan"
        states, ops = found
        hstar, count = header_counts(domain / f"{problem}.pddl")
        assert len(states) == hstar + 1 and len(ops) == hstar and states[0] == {task.fluent_init}
        paths = {task.fluent_init: 1}
        for t in range(1, hstar + 1):
            paths = {s: sum(paths.get(parent, 0) for parent, _ in search._into[s]) for s in states[t]}
        assert sum(paths.values()) == count
        assert all(search._goal(s) for s in states[hstar])


def test_the_exhaustive_search_stops_at_its_state_budget() -> None:
    task = load_task(LEGGED / "domain.pddl", LEGGED / "u01.pddl")
    kb = KnowledgeBase(task, bind_checks(task))
    search = Exhaust(ground(task), task.fluent_init, _real(task, kb), max_states=100)  # type: ignore[arg-type]
    for _ in search.steps():
        pass
    assert search.status == "too-large" and search.states == 100 and not search.no_plan
    full = Exhaust(ground(task), task.fluent_init, _real(task, kb))  # type: ignore[arg-type]
    for _ in full.steps():
        pass
    assert full.no_plan and full.states > 100 and search.complete < full.complete
