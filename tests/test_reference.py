"""The reference backend, and the backend registry it proves.

The reference backend is the tests' oracle (conftest.reference_plans), so it
is checked here once against a brute force over the semantics alone, with no
grounding in between; then every backend that enumerates all plans must give
its plan sets, at every level.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import pytest
from conftest import PDDL, ROOT, RunCli, brute_force_plans, header_counts, reference_plans
from test_search_backend import LEVEL_PAIRS, hop_task, plan_set, run

from attachplan import load_task
from attachplan import model as m
from attachplan.registry import BACKENDS, with_capability
from attachplan.solving import Status
from attachplan.task import Task


def semantics_brute_force(task: Task, length: int) -> set[tuple[m.PlanStep, ...]]:
    """Every feasible sequential plan of exactly ``length`` steps, by depth-first search with Semantics."""
    return brute_force_plans(task, length)


@pytest.mark.parametrize("name", ["back", "flag", "blocked"])
def test_reference_equals_brute_force_over_the_semantics(tmp_path: Path, name: str) -> None:
    task = hop_task(tmp_path, name)
    for h in range(6):
        assert reference_plans(task, h)[1] == semantics_brute_force(task, h), h


def test_reference_equals_brute_force_with_negated_checks(tmp_path: Path) -> None:
    from test_up_compile import write_neg

    task = write_neg(tmp_path)
    for h in range(5):
        assert reference_plans(task, h)[1] == semantics_brute_force(task, h), h


@pytest.mark.parametrize("level", ["pre-int", "int", "filt", "repl"])
def test_every_level_on_negated_checks(tmp_path: Path, level: str) -> None:
    """Optimism is about the literal: a negated check literal holds under filt (the atom reads false)."""
    from test_up_compile import write_neg

    task = write_neg(tmp_path)
    modes = {"heavy": "pre", "crowded": "int"} if level == "pre-int" else {"heavy": level, "crowded": level}
    hstar = next(h for h in range(6) if semantics_brute_force(task, h))
    result, _ = run(task, "reference", modes=modes, plans=None, max_horizon=6)
    assert result.status is Status.SOLVED and result.horizon == hstar
    assert plan_set(result) == semantics_brute_force(task, hstar)


def test_the_level_table() -> None:
    from attachplan.levels import POLICY, POST_LEVELS, Level, Reading, literal_value

    assert POST_LEVELS == (Level.FILT, Level.REPL)
    assert [lv for lv, p in POLICY.items() if p.learns] == [Level.REPL]

    class K:
        def __init__(self, known: bool | None, real: bool):
            self._known, self._real = known, real

        def evaluate(self, key: object) -> bool:
            return self._real

        def known(self, key: object) -> bool | None:
            return self._known

    for positive in (True, False):
        assert literal_value(Level.FILT, K(False, False), "k", positive) is positive  # optimistic literal
        assert literal_value(Level.REPL, K(None, False), "k", positive) is positive
        assert literal_value(Level.REPL, K(False, True), "k", positive) is False  # what K learned
        assert literal_value(Level.INT, K(None, False), "k", positive) is False  # the real value
    assert POLICY[Level.PRE].reading is Reading.EVALUATE and POLICY[Level.PRE].precomputes


ALL_PLANS = with_capability("all_plans")


@pytest.mark.parametrize("backend", ALL_PLANS)
@pytest.mark.parametrize("modes", LEVEL_PAIRS, ids=lambda d: f"{d['can-hop']}-{d['safe']}")
@pytest.mark.parametrize("name,horizon", [("back", None), ("back", 5), ("flag", None)])
def test_every_backend_every_level_same_plans(tmp_path: Path, backend: str, modes: dict[str, str], name: str,
                                              horizon: int | None) -> None:
    task = hop_task(tmp_path, name)
    hstar, expected = reference_plans(task, horizon, 8)
    assert expected
    result, _ = run(task, backend, modes=modes, plans=None, horizon=horizon, max_horizon=8)
    assert result.status is Status.SOLVED, result.message
    assert result.horizon == hstar and plan_set(result) == expected and len(result.plans) == len(expected)


@pytest.mark.parametrize("level", ["pre", "int", "filt", "repl"])
def test_reference_levels_on_an_unsolvable_problem(tmp_path: Path, level: str) -> None:
    task = hop_task(tmp_path, "blocked")
    result, _ = run(task, "reference", modes={"can-hop": level, "safe": "int"}, plans=None, max_horizon=5)
    assert result.status is Status.UNSOLVABLE and not result.plans


def test_reference_repl_learns_and_filt_does_not(tmp_path: Path) -> None:
    task = hop_task(tmp_path, "flag")
    repl, kb = run(task, "reference", modes={"can-hop": "pre", "safe": "repl"}, plans=None)
    filt, _ = run(task, "reference", modes={"can-hop": "pre", "safe": "filt"}, plans=None)
    assert plan_set(repl) == plan_set(filt) == {(m.PlanStep("hop", ("c3", "c2")), m.PlanStep("toggle"))}
    assert repl.learned_constraints is not None and repl.learned_constraints >= 1 and filt.learned_constraints is None
    assert filt.candidates_all is not None and repl.candidates_all is not None
    assert repl.candidates_all <= filt.candidates_all  # what repl learned pruned later candidates


def test_reference_on_legged_p01_matches_the_generator() -> None:
    problem = PDDL / "legged" / "p01.pddl"
    hstar, count = header_counts(problem)
    task = load_task(PDDL / "legged" / "domain.pddl", problem)
    h, plans = reference_plans(task, None, hstar)
    assert h == hstar and len(plans) == count


def test_options_a_backend_lacks_are_bad_usage(run_cli: RunCli) -> None:
    domain, problem = PDDL / "legged" / "domain.pddl", PDDL / "legged" / "p01.pddl"
    result = run_cli("solve", domain, problem, "--backend", "reference", "--parallel")
    assert result.code == 2
    assert "--parallel: the reference backend plans sequentially; parallel plans come from --backend asp" \
        in result.err


def test_cli_choices_come_from_the_registry(run_cli: RunCli) -> None:
    text = " ".join(run_cli("solve", "--help").out.split()).replace("- ", "-")  # argparse wraps at hyphens
    assert "{" + ",".join(BACKENDS) + "}" in text
    for b in BACKENDS.values():
        assert f"{b.name} = {b.summary}" in text


def test_the_registry_is_the_only_place_outside_its_package_that_names_the_reference_backend() -> None:
    files = sorted(str(p.relative_to(ROOT)) for d in ("attachplan", "experiments") for p in (ROOT / d).rglob("*.py"))
    naming = [f for f in files if not f.startswith("attachplan/reference/")
              and any(w in (ROOT / f).read_text() for w in ("attachplan.reference", '"reference"'))]
    assert naming == ["attachplan/registry.py"]


def test_level_pairs_cover_every_allowed_combination() -> None:
    allowed = {(a, b) for a, b in itertools.product(("pre", "int", "filt", "repl"), ("int", "filt", "repl"))
               if {a, b} != {"filt", "repl"}}
    assert {(d["can-hop"], d["safe"]) for d in LEVEL_PAIRS} == allowed
