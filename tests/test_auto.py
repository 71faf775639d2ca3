"""``--mode auto`` decides by measurement (docs/levels.md#the-auto-rule).

A cheap check with few instances is precomputed; the same domain with a
check that costs milliseconds on many instances is evaluated lazily; a
state-dependent check is always ``int``.  Whatever it chooses, the plans are
those of every fixed level (the reference backend's set).
"""

from __future__ import annotations

import json
from pathlib import Path

from conftest import HOP, RunCli, reference_plans, write

from attachplan import KnowledgeBase, load_task
from attachplan.attachments import bind_checks
from attachplan.auto import AutoChooser
from attachplan.levels import Level

SOLVABLE = HOP.parent / "asp_hop" / "p-back.pddl"

SLOW = """\
import time
from attachplan import check


@check
def can_hop(world, a, b):
    time.sleep(0.005)
    return not (a == "c1" and b == "c2")


@check
def safe(world, *, state):
    return True
"""


PICKY = """\
from attachplan import check


@check
def can_hop(world, a, b):
    if abs(int(a[1:]) - int(b[1:])) != 1:
        raise ValueError(f"{a} and {b} are not neighbours")
    return not (a == "c1" and b == "c2")


@check
def safe(world, *, state):
    return True
"""


def _domain_with(tmp_path: Path, module: str, text: str) -> Path:
    write(tmp_path / f"{module}.py", text)
    return write(tmp_path / "domain.pddl", (HOP / "domain.pddl").read_text().replace('"hopchecks:', f'"{module}:'))


def _slow_domain(tmp_path: Path) -> Path:
    return _domain_with(tmp_path, "slowhop", SLOW)


def test_cheap_check_is_precomputed_state_dependent_is_int() -> None:
    task = load_task(HOP / "domain.pddl", SOLVABLE)
    chooser = AutoChooser(task, KnowledgeBase(task, bind_checks(task)), budget_s=10.0)
    assert chooser.decide("can-hop") is Level.PRE
    assert chooser.decide("safe") is Level.INT
    choice = chooser.choices["can-hop"]
    assert choice.instances is not None and choice.instances > 0 and choice.estimate_s is not None
    assert choice.estimate_s <= 10.0 and "within the 10 s budget" in choice.reason


def test_expensive_check_over_the_budget_is_int(tmp_path: Path) -> None:
    task = load_task(_slow_domain(tmp_path), SOLVABLE)
    chooser = AutoChooser(task, KnowledgeBase(task, bind_checks(task)), budget_s=0.001)
    assert chooser.decide("can-hop") is Level.INT
    choice = chooser.choices["can-hop"]
    assert choice.per_call_s is not None and choice.per_call_s >= 0.004  # the sleep was measured
    assert "over the 0.001 s budget" in choice.reason


def test_solve_auto_reports_its_choice_and_finds_the_same_plans(tmp_path: Path, run_cli: RunCli) -> None:
    domain = _slow_domain(tmp_path)
    task = load_task(domain, SOLVABLE)
    _, expected = reference_plans(task, None)
    for budget, level in (("0.001", "int"), ("60", "pre")):
        stats = tmp_path / f"s{budget}.json"
        out = tmp_path / f"plans{budget}"
        result = run_cli("solve", domain, SOLVABLE, "--mode", "auto", "--auto-budget", budget, "--plans", "all",
                         "--stats", stats, "--out", out)
        assert result.code == 0, result.err
        data = json.loads(stats.read_text())
        assert data["modes"] == {"can-hop": level, "safe": "int"}
        assert data["auto"]["can-hop"]["level"] == level and data["auto"]["safe"]["level"] == "int"
        assert f"auto: can-hop -> {level} (pure:" in result.err
        assert data["plans_found"] == len(expected)


def test_check_prints_the_choice_without_planning(run_cli: RunCli) -> None:
    result = run_cli("check", HOP / "domain.pddl", SOLVABLE, "--auto")
    assert result.code == 0
    assert "auto: can-hop -> pre (pure:" in result.out and "auto: safe -> int (state-dependent" in result.out
    assert run_cli("check", HOP / "domain.pddl", "--auto").code == 2  # no problem: no instances to measure


def test_precomputing_overhead_alone_over_the_budget_is_int_without_calling_the_check() -> None:
    task = load_task(HOP / "domain.pddl", SOLVABLE)
    kb = KnowledgeBase(task, bind_checks(task))
    chooser = AutoChooser(task, kb, budget_s=0.0001)  # 4 x 4 cells x 30 µs = 0.48 ms > 0.1 ms
    assert chooser.decide("can-hop") is Level.INT
    choice = chooser.choices["can-hop"]
    assert choice.instances == 16 and choice.per_call_s is None and kb.stats["can-hop"].calls == 0
    assert choice.reason.startswith("pure: at most 16 instance(s) can be needed, and precomputing costs 30 µs")


def test_a_check_failing_on_an_unneeded_tuple_is_sampled_on_the_needed_ones(tmp_path: Path,
                                                                             run_cli: RunCli) -> None:
    domain = _domain_with(tmp_path, "pickyhop", PICKY)
    task = load_task(domain, SOLVABLE)
    chooser = AutoChooser(task, KnowledgeBase(task, bind_checks(task)), budget_s=10.0)
    assert chooser.decide("can-hop") is Level.PRE
    choice = chooser.choices["can-hop"]
    # the relaxed problem needs the 6 hops between neighbours (the precondition's `next`), not all 16 pairs
    assert choice.instances == 6 and choice.reason.startswith("pure: 6 instance(s) can be needed")
    _, expected = reference_plans(task, None)
    stats = tmp_path / "s.json"
    result = run_cli("solve", domain, SOLVABLE, "--mode", "auto", "--auto-budget", "10", "--plans", "all",
                     "--stats", stats)
    assert result.code == 0, result.err
    assert json.loads(stats.read_text())["plans_found"] == len(expected)
