"""The asp backend's satisficing mode (``--satisficing``, docs/satisficing.md).

Oracle: every returned plan is feasible (``run`` of test_asp.py re-simulates it
with the real checks and runs attachplan's validator), its length is at least
H* (the default, shortest mode's length), a plan reported as shortest has
length H* and is one of the plans ``--plans all`` gives at H*, and a problem
without a plan stays without one.  Refused combinations exit 2 with a message.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import RunCli, asp_solve, ipc_files
from test_asp import BYPASS, BYPASS_PLANS, FEAT, FEAT_MODES, FEAT_P1, HOP, HOP_P1, LAMP, run

from attachplan import model as m
from attachplan.asp import satisficing
from attachplan.asp.backend import solve_with
from attachplan.asp.satisficing import Outcome, Schedule
from attachplan.asp.strategy import DEFAULT, NAIVE
from attachplan.attachments import KnowledgeBase, bind_checks
from attachplan.checker import load_task
from attachplan.solving import Deadline, SolveOptions, SolveResult, Status, parse_modes, quiet

ROOT = Path(__file__).resolve().parent.parent
LEGGED = ROOT / "pddl" / "legged"
MANIP = ROOT / "pddl" / "manipulation"


def shortest_and_satisficing(domain: Path, problem: Path, modes: list[str], **kw: object) -> tuple[
        SolveResult, SolveResult]:
    """The default mode's plans of length H* (all of them) and the satisficing plan, both validated."""
    best, _, _ = run(domain, problem, modes, plans=None, **kw)
    sat, _, _ = run(domain, problem, modes, plans=1, satisficing=True, **kw)
    return best, sat


def assert_consistent(best: SolveResult, sat: SolveResult) -> None:
    assert best.status is Status.SOLVED and sat.status is Status.SOLVED
    assert len(sat.plans) == 1
    plan = sat.plans[0]
    assert best.horizon is not None and len(plan) >= best.horizon
    assert sat.horizon == len(plan)
    figures = sat.extra["satisficing"]
    assert figures["lower_bound"] <= best.horizon  # a sound lower bound
    assert sat.extra["shortest"] is figures["shortest"]
    if figures["shortest"]:
        assert len(plan) == best.horizon and plan in set(best.plans)
    if len(plan) == best.horizon and not plan.parallel:
        assert plan in set(best.plans)


# ---------------------------------------------------------------- the schedule, without clingo


class FakeHorizons:
    """Plans exist from horizon ``h_star`` on; horizon h takes ``cost(h)`` seconds to decide."""

    def __init__(self, h_star: int, bound: int, slow: set[int]):
        self.h_star, self.bound, self.slow = h_star, bound, slow
        self.calls: list[tuple[int, float | None]] = []

    def reachable(self, h: int) -> bool:
        return h >= self.bound

    def attempt(self, h: int, seconds: float | None) -> Outcome:
        self.calls.append((h, seconds))
        if h in self.slow and seconds is not None:
            return Outcome.OPEN
        return Outcome.PLAN if h >= self.h_star else Outcome.EMPTY


def test_sequence_grows_geometrically_and_stops_at_the_last() -> None:
    assert satisficing.sequence(4, 20, 1.5) == [4, 6, 9, 14, 20]
    assert satisficing.sequence(0, 3, 1.5) == [0, 1, 2, 3]
    assert satisficing.sequence(7, 7, 2.0) == [7]


@pytest.mark.parametrize("kind", satisficing.SCHEDULES)
def test_schedules_find_a_plan_and_keep_a_sound_lower_bound(kind: str) -> None:
    target = FakeHorizons(h_star=10, bound=3, slow={9, 14})
    report = satisficing.Report(kind)
    found = satisficing.run(target, Schedule(kind=kind), 0, 40, Deadline(None), quiet, report)
    assert found
    assert report.horizon is not None and report.horizon >= 10
    assert report.lower_bound <= 10  # only horizons proven empty raise it
    assert all(h >= 3 for h, _ in target.calls)  # below the relaxed bound nothing is solved


@pytest.mark.parametrize("kind", satisficing.SCHEDULES)
def test_schedules_prove_unsolvable_up_to_the_last_horizon(kind: str) -> None:
    target = FakeHorizons(h_star=99, bound=2, slow=set())
    report = satisficing.Report(kind)
    assert not satisficing.run(target, Schedule(kind=kind), 0, 12, Deadline(None), quiet, report)
    assert report.lower_bound == 13
    assert target.calls[-1][0] == 12


def test_the_last_horizon_gets_the_rest_of_the_run() -> None:
    target = FakeHorizons(h_star=6, bound=1, slow={6})
    report = satisficing.Report("geometric")
    assert satisficing.run(target, Schedule(), 0, 6, Deadline(None), quiet, report)
    assert target.calls[-1] == (6, None)


def step(text: str) -> m.PlanStep:
    name, *args = text.split()
    return m.PlanStep(name, tuple(args))


def test_drop_redundant_keeps_a_feasible_plan() -> None:
    # feasible: a plan containing "b" after "a"; everything else is redundant
    def feasible(plan: m.Plan) -> bool:
        names = [a.name for a in plan.actions]
        return "a" in names and "b" in names[names.index("a"):]

    plan = m.Plan.sequential([step(x) for x in ("x", "a", "y", "a", "b", "z")])
    out = satisficing.drop_redundant(plan, feasible, Deadline(None))
    assert feasible(out) and [a.name for a in out.actions] == ["a", "b"]
    assert satisficing.drop_redundant(plan, lambda p: p == plan, Deadline(None)) == plan


# ---------------------------------------------------------------- the backend


def test_hop_bypass_at_every_level() -> None:
    for modes in (["int"], ["can-hop=pre"], ["filt"], ["repl"], ["can-hop=pre", "safe=repl"]):
        sat, _, _ = run(HOP, BYPASS, modes, plans=1, satisficing=True)
        assert sat.status is Status.SOLVED, modes
        assert sat.plans[0] in BYPASS_PLANS  # H* = 2 and no shorter plan exists
        assert sat.extra["shortest"] is (sat.extra["satisficing"]["lower_bound"] == 2)


@pytest.mark.parametrize(("modes", "proof"), [(["int"], "relaxed"), (["can-hop=pre"], "relaxed"), (["filt"], None),
                                             (["repl"], "relaxed")])
def test_hop_p1_stays_unsolvable(modes: list[str], proof: str | None) -> None:
    """Proven by the relaxed fixpoint at once where it sees the checks' values; with filt, whose encoding has
    no check, by every horizon up to --max-horizon."""
    r, _, _ = run(HOP, HOP_P1, modes, plans=1, satisficing=True, max_horizon=6)
    assert r.status is Status.UNSOLVABLE and not r.plans
    if proof is None:
        assert "proof" not in r.extra and r.extra["satisficing"]["lower_bound"] == 7
    else:
        assert r.extra["proof"]["provider"] == proof and r.extra["proof"]["any_horizon"] is True
        assert r.message == r.extra["proof"]["message"]


@pytest.mark.parametrize("modes", FEAT_MODES, ids=lambda ms: ",".join(ms))
def test_feat_every_level(modes: list[str]) -> None:
    best, sat = shortest_and_satisficing(FEAT, FEAT_P1, modes)
    assert_consistent(best, sat)


@pytest.mark.parametrize("modes", [["int"], ["pre"], ["filt"], ["repl"], ["bright=pre", "cursed=repl"]])
def test_conditional_effects_and_always(modes: list[str]) -> None:
    best, sat = shortest_and_satisficing(LAMP / "domain.pddl", LAMP / "p01.pddl", modes)
    assert_consistent(best, sat)


def pure_hop(tmp_path: Path) -> Path:
    """The hop domain without its state-dependent check and ``always``: plans may come from ∀-step horizons
    when its check is at pre."""
    text = HOP.read_text().replace('(:check (safe) :reads (at flag) :python "hopchecks:safe"))', ")")
    text = text.replace("(:constraints (always (safe)))", "")
    assert "safe" not in text
    (tmp_path / "domain.pddl").write_text(text)
    (tmp_path / "hopchecks.py").write_text((HOP.parent / "hopchecks.py").read_text())
    return tmp_path / "domain.pddl"


@pytest.mark.parametrize("modes", [["int"], ["pre"], ["filt"], ["repl"]])
def test_serialised_forall_steps_with_pure_checks(tmp_path: Path, modes: list[str]) -> None:
    domain = pure_hop(tmp_path)
    best, sat = shortest_and_satisficing(domain, BYPASS, modes)
    assert_consistent(best, sat)
    # serialised forall-step horizons only when every check is precomputed (satisficing.serialisable)
    assert sat.extra["satisficing"]["steps"] == ("forall" if modes == ["pre"] else "sequential")
    assert not sat.plans[0].parallel
    none, _, _ = run(domain, HOP_P1, modes, plans=1, satisficing=True, max_horizon=6)
    assert none.status is Status.UNSOLVABLE  # the broken bridge c1 -> c2 is the only way to c3
    seq_only = DEFAULT.with_(satisficing=Schedule(forall=False))
    task = load_task(domain, BYPASS)
    kb = KnowledgeBase(task, bind_checks(task))
    r = solve_with(task, kb, SolveOptions(modes=parse_modes(modes, task), satisficing=True), quiet,
                   Deadline(None), seq_only)
    assert r.extra["satisficing"]["steps"] == "sequential" and r.status is Status.SOLVED


def test_parallel_and_threads() -> None:
    best, sat = shortest_and_satisficing(FEAT, FEAT_P1, ["int"], parallel=True)
    assert_consistent(best, sat)
    assert sat.plans[0].parallel
    _, sat2 = shortest_and_satisficing(FEAT, FEAT_P1, ["int"], threads=2)
    assert sat2.status is Status.SOLVED


def test_restart_repl() -> None:
    best, sat = shortest_and_satisficing(FEAT, FEAT_P1, ["repl"], restart=True)
    assert_consistent(best, sat)


@pytest.mark.parametrize("kind", satisficing.SCHEDULES)
@pytest.mark.parametrize("heuristic", sorted(satisficing.HEURISTICS))
def test_every_schedule_and_heuristic_on_ipc(kind: str, heuristic: str) -> None:
    domain, problem = ipc_files("gripper")
    task = load_task(domain, problem)
    kb = KnowledgeBase(task, bind_checks(task))
    strategy = DEFAULT.with_(satisficing=Schedule(kind=kind, heuristic=heuristic))
    options = SolveOptions(modes=parse_modes([], task), satisficing=True)
    sat = solve_with(task, kb, options, quiet, Deadline(None), strategy)
    best, _, _ = run(domain, problem, [], plans=1)
    assert sat.status is Status.SOLVED and len(sat.plans[0]) >= best.horizon  # type: ignore[operator]
    again, _, _ = run(domain, problem, [], plans=1, satisficing=True)  # validated
    assert again.status is Status.SOLVED


def test_stats_fields(run_cli: RunCli, tmp_path: Path) -> None:
    import json

    domain, problem = ipc_files("gripper")
    stats = tmp_path / "s.json"
    r = run_cli("solve", domain, problem, "--satisficing", "--stats", stats, "-q")
    assert r.code == 0 and r.out.strip()
    data = json.loads(stats.read_text())
    extra = data["extra"]
    assert extra["shortest"] in (True, False)
    assert data["horizon"] == extra["satisficing"]["found_length"] - extra["satisficing"]["dropped_actions"]
    assert extra["satisficing"]["tries"][-1]["outcome"] == "plan"


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--plans", "all"], "--plans N/all and --horizon"),
        (["--plans", "2"], "--plans N/all and --horizon"),
        (["--horizon", "3"], "--plans N/all and --horizon"),
        (["--optimal"], "contradict"),
        (["--backend", "reference"], "only finds shortest plans"),
    ],
)
def test_refused_combinations(run_cli: RunCli, extra: list[str], message: str) -> None:
    r = run_cli("solve", FEAT, FEAT_P1, "--satisficing", *extra)
    assert r.code == 2 and message in r.err and "Traceback" not in r.err


def test_cli_plan_is_valid(run_cli: RunCli, tmp_path: Path) -> None:
    out = tmp_path / "plans"
    r = run_cli("solve", FEAT, FEAT_P1, "--satisficing", "--out", out, "-q")
    assert r.code == 0
    v = run_cli("validate", FEAT, FEAT_P1, out / "plan.1")
    assert v.code == 0 and "Plan valid" in v.out


# ---------------------------------------------------------------- robotics (known H*)


@pytest.mark.skipif(not (LEGGED / "p02.pddl").is_file(), reason="pddl/legged not present")
@pytest.mark.parametrize("problem", ["p01", "p02"])
@pytest.mark.parametrize("modes", [["int"], ["reachable=pre", "balanced=int"]], ids=["int", "pre-int"])
def test_legged(problem: str, modes: list[str]) -> None:
    best, sat = shortest_and_satisficing(LEGGED / "domain.pddl", LEGGED / f"{problem}.pddl", modes)
    assert_consistent(best, sat)


@pytest.mark.slow
@pytest.mark.skipif(not (MANIP / "p01.pddl").is_file(), reason="pddl/manipulation not present")
@pytest.mark.parametrize("modes", [["int"], ["pre"]])
def test_manipulation_p01(modes: list[str]) -> None:
    best, sat = shortest_and_satisficing(MANIP / "domain.pddl", MANIP / "p01.pddl", modes, timeout=600)
    assert_consistent(best, sat)


@pytest.mark.slow
@pytest.mark.skipif(not (LEGGED / "p02.pddl").is_file(), reason="pddl/legged not present")
def test_legged_filt_repl() -> None:
    for modes in (["reachable=pre", "balanced=repl"], ["reachable=pre", "balanced=filt"]):
        best, sat = shortest_and_satisficing(LEGGED / "domain.pddl", LEGGED / "p01.pddl", modes)
        assert_consistent(best, sat)


# ---------------------------------------------------------------- the providers that serve the schedule

SYMK_FIRST = DEFAULT.tuned("symk", after=0.0, after_checked=0.0, wait=True)
"""SymK's answer there before the first horizon (in every run, not only in slow ones)."""


def test_the_providers_that_serve_the_schedule_are_on_and_the_others_off() -> None:
    task = load_task(*ipc_files("gripper"))
    sat = asp_solve(task, DEFAULT, plans=1, satisficing=True)
    assert sat.extra["horizon_providers"] == {"relaxed": "on", "counting": "off: --satisficing", "symk": "on",
                                              "exhaustive": "on"}
    par = asp_solve(task, DEFAULT, plans=1, satisficing=True, parallel=True)
    assert par.extra["horizon_providers"] == {"relaxed": "on", "counting": "off: --parallel",
                                              "symk": "off: --parallel", "exhaustive": "off: --parallel"}


def test_a_providers_shortest_plan_ends_the_schedule() -> None:
    """Gripper has no check: SymK's plan is a shortest feasible plan, and the run's before any horizon is solved."""
    task = load_task(*ipc_files("gripper"))
    every = asp_solve(task, NAIVE, plans=None)
    sat = asp_solve(task, SYMK_FIRST, plans=1, satisficing=True)
    assert sat.status is Status.SOLVED and sat.extra["shortest_plan_from"] == "symk"
    figures = sat.extra["satisficing"]
    assert figures["horizon"] is None and figures["dropped_actions"] == 0
    assert figures["lower_bound"] == every.horizon == sat.horizon == 11 and figures["shortest"] is True
    assert sat.plans[0].actions in {p.actions for p in every.plans}


def test_a_bound_on_actions_does_not_cut_the_forall_step_horizons() -> None:
    """SymK's bound (11 actions) is known before the first horizon, its plan not used: the ∀-step horizons
    below 11 (two grippers move two balls in one step) are still solved, not refuted."""
    task = load_task(*ipc_files("gripper"))
    sat = asp_solve(task, SYMK_FIRST.tuned("symk", at_once=False), plans=1, satisficing=True)
    assert sat.status is Status.SOLVED and "shortest_plan_from" not in sat.extra
    assert sat.extra["length_oracle"]["length"] == 11
    figures = sat.extra["satisficing"]
    assert figures["steps"] in ("forall", "exists") and figures["horizon"] < 11
    assert len(sat.plans[0]) >= 11
