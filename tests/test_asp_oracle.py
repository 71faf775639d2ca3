"""The length oracle (attachplan/asp/oracle.py): SymK's optimal length of the task with its checks optimistic.

The oracle is the plan set again: with the bound (waited for, so that it
always applies) and without it, the same H* and the same plans, each
re-validated, and the reference backend's plans on the small tasks.  The
bound itself is asserted exactly: H* on a task without checks, at most H* on
one with checks.  The interrupt path is exercised on a real clingo control.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import clingo
import pytest
from test_asp_scale import solve_validated

from attachplan import model as m
from attachplan.asp import backend, pairs
from attachplan.asp.oracle import LengthOracle, Outcome, plan_outcome, reason_off, write_pddl
from attachplan.asp.strategy import DEFAULT
from attachplan.attachments import KnowledgeBase, bind_checks
from attachplan.checker import load_task
from attachplan.solving import Deadline, SolveOptions, Status, parse_modes, quiet
from attachplan.validate import validate_plan

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).parent / "data"
LEGGED = ROOT / "pddl" / "legged"
GRIPPER = DATA / "ipc" / "gripper"
LAMP = DATA / "asp_oracle"
WAIT = DEFAULT.tuned("symk", after=0.0, after_checked=0.0, wait=True).without("counting", "exhaustive")
"""(Without the providers whose answer could come first, as the machine's load lets them.)"""
OFF = DEFAULT.without("symk", "exhaustive")


class FakeControl:
    def __init__(self) -> None:
        self.interrupts = 0

    def interrupt(self) -> None:
        self.interrupts += 1


def oracle_for(domain: Path, problem: Path) -> LengthOracle:
    lines: list[str] = []
    oracle = LengthOracle(load_task(domain, problem), 0.0, lines.append)
    oracle.start()
    return oracle


def test_the_bound_of_a_task_without_checks_is_its_shortest_length() -> None:
    outcome = oracle_for(GRIPPER / "domain.pddl", GRIPPER / "p01.pddl").join()
    assert (outcome.status, outcome.length) == ("plan", 11)  # the asp backend's and Fast Downward's H*


def test_the_optimistic_task_keeps_the_facts_a_rewritten_task_added() -> None:
    # asp/pairs.py adds its reachable pairs to the task's initial atoms, not to the problem file: printed
    # from the problem file, the oracle's PDDL lacked them, and SymK called every task it rewrote unsolvable
    task = load_task(ROOT / "pddl" / "manipulation" / "domain.pddl", ROOT / "pddl" / "manipulation" / "p01.pddl")
    restricted = pairs.restrict(task).task
    assert restricted is not task
    oracle = LengthOracle(restricted, 0.0, lambda _: None)
    oracle.start()
    assert (oracle.join().status, oracle.bound) == ("plan", 5)  # H* 5 (the file's header), the checks not cutting it


def test_the_bound_of_a_task_with_checks_is_at_most_its_shortest_length() -> None:
    outcome = oracle_for(LEGGED / "domain.pddl", LEGGED / "p01.pddl").join()
    # the checks optimistic, the CM moves to the target in one step; balance makes H* 3
    assert (outcome.status, outcome.length) == ("plan", 1)


def test_an_unsolvable_classical_part_ends_the_run_at_once() -> None:
    on = solve_validated(LAMP / "domain.pddl", LAMP / "p01.pddl", [], WAIT, max_horizon=6)
    off = solve_validated(LAMP / "domain.pddl", LAMP / "p01.pddl", [], OFF, max_horizon=6)
    assert on.status is off.status is Status.UNSOLVABLE
    assert on.extra["length_oracle"]["status"] == "unsolvable"
    assert on.message == "no feasible plan at any horizon: the task has no plan with its checks optimistic (SymK)"
    assert on.extra["proof"] == {"provider": "symk", "message": on.message, "any_horizon": True, "bound": None}
    assert "horizons" not in on.extra  # no horizon was solved
    assert [e["h"] for e in off.extra["horizons"]] == list(range(1, 7))  # the relaxed bound refutes only h = 0


@pytest.mark.parametrize("modes", [["int"], ["reachable=pre", "balanced=int"],
                                   pytest.param(["reachable=filt", "balanced=int"], marks=pytest.mark.slow),
                                   pytest.param(["reachable=int", "balanced=repl"], marks=pytest.mark.slow)])
def test_legged_plans_are_the_same_with_and_without_the_bound(modes: list[str]) -> None:
    path = LEGGED / "p01.pddl"
    on = solve_validated(LEGGED / "domain.pddl", path, modes, WAIT)
    off = solve_validated(LEGGED / "domain.pddl", path, modes, OFF)
    assert on.status is Status.SOLVED
    assert (on.horizon, frozenset(on.plans)) == (off.horizon, frozenset(off.plans))
    oracle = on.extra["length_oracle"]
    assert (oracle["status"], oracle["length"], oracle["hinted"]) == ("plan", 1, False)  # all plans: no hint
    assert sorted(oracle) == ["hinted", "length", "seconds", "status"]


def test_gripper_skips_every_horizon_below_the_bound() -> None:
    on = solve_validated(GRIPPER / "domain.pddl", GRIPPER / "p01.pddl", [], WAIT)
    off = solve_validated(GRIPPER / "domain.pddl", GRIPPER / "p01.pddl", [], OFF)
    assert (on.horizon, frozenset(on.plans)) == (off.horizon, frozenset(off.plans))
    assert [e["h"] for e in on.extra["horizons"]] == [11]
    assert len(off.extra["horizons"]) > 1


def test_no_oracle_where_a_check_decides_an_effect() -> None:
    task = load_task(DATA / "asp_when" / "domain.pddl", DATA / "asp_when" / "p01.pddl")
    assert reason_off(task) == "the check bright decides an effect of walk"
    result = solve_validated(DATA / "asp_when" / "domain.pddl", DATA / "asp_when" / "p01.pddl", ["int"], WAIT)
    assert "length_oracle" not in result.extra


def test_no_oracle_for_parallel_plans_or_a_given_horizon() -> None:
    for kw in ({"parallel": True}, {"horizon": 11}):
        result = solve_validated(GRIPPER / "domain.pddl", GRIPPER / "p01.pddl", [], WAIT, **kw)
        assert result.status is Status.SOLVED and "length_oracle" not in result.extra


def test_an_oracle_stopped_before_its_delay_never_starts() -> None:
    oracle = LengthOracle(load_task(GRIPPER / "domain.pddl", GRIPPER / "p01.pddl"), 30.0, lambda _: None)
    oracle.start()
    oracle.stop()
    assert oracle.join(5.0).status == "not started"


def test_the_bound_interrupts_the_solve_call_of_a_lower_horizon() -> None:
    oracle = oracle_for(GRIPPER / "domain.pddl", GRIPPER / "p01.pddl")
    below, at = FakeControl(), FakeControl()
    with oracle.watching(10, below):
        oracle.join()  # the answer arrives while horizon 10 is being solved
    with oracle.watching(11, at):
        pass
    assert (below.interrupts, at.interrupts) == (1, 0)
    with oracle.watching(3, below):  # a lower horizon, once the bound is known: at once
        assert below.interrupts == 2


def _session_at(h: int, outcome: Outcome) -> tuple[Any, Any]:
    task = load_task(GRIPPER / "domain.pddl", GRIPPER / "p01.pddl")
    kb = KnowledgeBase(task, bind_checks(task))
    run = backend._Run(task, kb, SolveOptions(modes=parse_modes([], task), plans=1), quiet, Deadline(None),
                       DEFAULT.tuned("symk", after=3600.0))
    symk = run.provider("symk")
    assert symk is not None and isinstance(symk.watcher, LengthOracle)
    symk.watcher.outcome = outcome
    session = backend._Session(run)
    session.extend(h)
    return run, session


def test_an_interrupt_clingo_kept_from_before_does_not_lose_the_horizon() -> None:
    run, session = _session_at(11, Outcome("plan", 11))
    session.ctl.interrupt()  # as if the bound had come just after the solve call of horizon 10 ended
    models = [run.decode(mo) for mo in session.models(run.deadline)]
    assert len(models) >= 1 and all(len(p) == 11 for p in models)


def test_a_solve_call_the_bound_interrupted_is_refuted() -> None:
    run, session = _session_at(10, Outcome("plan", 11))
    with pytest.raises(backend._Refuted):
        list(session.models(run.deadline))


# ---------------------------------------------------------------- SymK's plan as clasp's first guess
NO_HINT = WAIT.tuned("symk", hint=False)
HINT_ONLY = WAIT.tuned("symk", at_once=False)
"""SymK's feasible plan not taken at once (Provider.shortest) but given to clasp as the hint at its horizon."""


def test_symks_plan_is_read_back_as_a_plan_of_the_task() -> None:
    task = load_task(GRIPPER / "domain.pddl", GRIPPER / "p01.pddl")
    outcome = oracle_for(GRIPPER / "domain.pddl", GRIPPER / "p01.pddl").join()
    assert outcome.plan is not None and len(outcome.plan) == outcome.length == 11
    kb = KnowledgeBase(task, bind_checks(task))
    assert validate_plan(task, m.Plan.sequential(list(outcome.plan)), kb).feasible


def test_a_plan_file_whose_names_do_not_map_back_still_gives_the_bound(tmp_path: Path) -> None:
    task = load_task(GRIPPER / "domain.pddl", GRIPPER / "p01.pddl")
    write_pddl(task, tmp_path)
    assert (tmp_path / "domain.pddl").is_file() and (tmp_path / "problem.pddl").is_file()
    good = plan_outcome("(move rooma roomb)\n(move roomb rooma)\n; cost = 2 (unit cost)\n", task)
    assert (good.status, good.length, good.plan) == ("plan", 2, (m.PlanStep("move", ("rooma", "roomb")),
                                                                 m.PlanStep("move", ("roomb", "rooma"))))
    for bad_text in ("(fly rooma roomb)\n(move roomb rooma)\n", "(move rooma)\n(move roomb rooma)\n",
                     "(move rooma attic)\n(move roomb rooma)\n"):
        bad = plan_outcome(bad_text, task)
        assert (bad.status, bad.length, bad.plan) == ("plan", 2, None)


def test_the_hinted_plan_is_clasps_first_model() -> None:
    plan = oracle_for(GRIPPER / "domain.pddl", GRIPPER / "p01.pddl").join().plan
    assert plan is not None
    run, session = _session_at(11, Outcome("plan", 11, plan=plan))
    assert session.hint(plan)
    first = next(iter(session.models(run.deadline)))
    assert run.decode(first).actions == plan
    session.unhint()


def test_one_plan_wanted_the_run_says_it_used_the_hint() -> None:
    task = load_task(GRIPPER / "domain.pddl", GRIPPER / "p01.pddl")
    kb = KnowledgeBase(task, bind_checks(task))
    lines: list[str] = []
    result = backend.solve_with(task, kb, SolveOptions(modes=parse_modes([], task), plans=1), lines.append,
                                Deadline(None), HINT_ONLY)
    oracle = result.extra["length_oracle"]
    assert (result.status, result.horizon, oracle["length"], oracle["hinted"]) == (Status.SOLVED, 11, 11, True)
    assert "asp: horizon 11: SymK's plan of the task with checks optimistic is clasp's first guess" in lines
    assert validate_plan(task, result.plans[0], kb).feasible


def solve_one(domain: Path, problem: Path, modes: list[str], strategy: Any) -> Any:
    task = load_task(domain, problem)
    kb = KnowledgeBase(task, bind_checks(task))
    result = backend.solve_with(task, kb, SolveOptions(modes=parse_modes(modes, task), plans=1), lambda _: None,
                                Deadline(None), strategy)
    assert all(validate_plan(task, plan, kb).feasible for plan in result.plans)
    return result


def test_with_all_plans_wanted_there_is_no_hint_and_the_plans_are_the_same() -> None:
    on = solve_validated(GRIPPER / "domain.pddl", GRIPPER / "p01.pddl", [], WAIT)
    off = solve_validated(GRIPPER / "domain.pddl", GRIPPER / "p01.pddl", [], NO_HINT)
    assert on.extra["length_oracle"]["hinted"] is False
    assert (on.horizon, frozenset(on.plans)) == (off.horizon, frozenset(off.plans))
    assert len(on.plans) > 1


def test_the_hinted_plan_is_one_of_the_feasible_plans() -> None:
    every = solve_validated(GRIPPER / "domain.pddl", GRIPPER / "p01.pddl", [], OFF)
    one = solve_one(GRIPPER / "domain.pddl", GRIPPER / "p01.pddl", [], HINT_ONLY)
    assert one.extra["length_oracle"]["hinted"] is True
    assert one.horizon == every.horizon and one.plans[0] in every.plans
    at_once = solve_one(GRIPPER / "domain.pddl", GRIPPER / "p01.pddl", [], WAIT)  # (the default)
    assert at_once.extra["shortest_plan_from"] == "symk" and at_once.extra["length_oracle"]["hinted"] is False
    assert at_once.horizon == every.horizon and at_once.plans[0] in every.plans


def test_a_hint_at_an_empty_horizon_is_taken_back() -> None:
    # legged p01: the optimistic plan has 1 step, balance makes H* 3, so horizon 1 gets a hint and no plan
    path = LEGGED / "p01.pddl"
    every = solve_validated(LEGGED / "domain.pddl", path, ["int"], OFF)
    one = solve_one(LEGGED / "domain.pddl", path, ["int"], WAIT)
    assert one.extra["length_oracle"]["hinted"] is True
    assert [(e["h"], e["plans"]) for e in one.extra["horizons"]][0] == (1, 0)
    assert (one.horizon, every.horizon) == (3, 3) and one.plans[0] in every.plans


def test_the_solvers_heuristics_come_back_as_they_were() -> None:
    ctl = clingo.Control(["--parallel-mode=2"])
    before = [str(ctl.configuration.solver[i].heuristic) for i in range(2)]  # type: ignore[index]
    old = backend._set_heuristic(ctl, None)
    assert old == before
    assert [str(ctl.configuration.solver[i].heuristic) for i in range(2)] == [  # type: ignore[index]
        "domain," + v.partition(",")[2] for v in before]
    backend._set_heuristic(ctl, old)
    assert [str(ctl.configuration.solver[i].heuristic) for i in range(2)] == before  # type: ignore[index]


def test_a_plan_with_a_step_the_program_does_not_have_is_no_hint() -> None:
    _, session = _session_at(11, Outcome("plan", 11))
    before = str(session.ctl.configuration.solver[0].heuristic)
    # the robot starts in rooma: the grounder has no pick in roomb at step 1
    assert not session.hint([m.PlanStep("pick", ("ball1", "roomb", "left"))] * 11)
    assert str(session.ctl.configuration.solver[0].heuristic) == before


UNDER_A_MEMORY_LIMIT = """\
import json, resource, sys
limit = 6000 * 2**20
resource.setrlimit(resource.RLIMIT_AS, (limit, limit))  # as a campaign's run or `ulimit -v` sets it
from attachplan.asp.oracle import LengthOracle, memory_limit
from attachplan.checker import load_task
oracle = LengthOracle(load_task(sys.argv[1], sys.argv[2]), 0.0, lambda _: None)
oracle.start()
outcome = oracle.join(300)
print(json.dumps({"limit": memory_limit(), "status": outcome.status, "length": outcome.length,
                  "detail": outcome.detail}))
"""


@pytest.mark.skipif(not hasattr(__import__("os"), "fork"), reason="POSIX address-space limits")
def test_symk_answers_under_an_address_space_limit_lower_than_its_own() -> None:
    """The driver cannot raise the limit it inherits: with 8 GB asked under a 6000 MB limit it exited with
    code 36 at once, so every memory-limited run (the campaign's, ipc_coverage --memory) went without SymK."""
    import json
    import subprocess
    import sys

    run = subprocess.run([sys.executable, "-c", UNDER_A_MEMORY_LIMIT, str(GRIPPER / "domain.pddl"),
                          str(GRIPPER / "p01.pddl")], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    got = json.loads(run.stdout.splitlines()[-1])
    assert got == {"limit": "6000M", "status": "plan", "length": 11, "detail": ""}, got
