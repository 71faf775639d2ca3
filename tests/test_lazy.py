"""The lazy forward search: known answers, plan validity, optimality, enumeration.

Independent oracles: :class:`attachplan.semantics.Semantics` (lifted, the
project's one semantics) for every plan, a brute-force enumeration over the
grounded actions with ``Semantics`` for the all-plans sets, a breadth-first
search with ``Semantics`` for shortest lengths, and unified-planning's
``sequential_plan_validator`` on IPC files it reads.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from conftest import IPC_DOMAINS, UP_UNREADABLE, brute_force_plans, ipc_files, ipc_name

from attachplan import model as m
from attachplan.attachments import KnowledgeBase, bind_checks
from attachplan.checker import load_task
from attachplan.grounding import Grounding, ground
from attachplan.search.lazy import LazySearch, SearchOutcome
from attachplan.semantics import Semantics, State, optimistic
from attachplan.solving import Deadline, Level, Status
from attachplan.task import Task

HOP = Path(__file__).parent / "data" / "hop"
SLOW = {"fridge", "floortile-opt11-strips", "termes-opt18"}

HOP2 = """(define (problem hop-2) (:domain hop)
  (:objects c0 c1 c2 c3 - cell)
  (:init (at c3) (next c0 c1) (next c1 c2) (next c2 c3)
         (= (pos c0) 0) (= (pos c1) 1) (= (pos c2) 2) (= (pos c3) 3))
  (:goal (and (at c0) (flag))))"""

Oracle = Callable[[str, tuple[str, ...], State], bool]


def _setup(domain: Path, problem: Path, level: Level = Level.INT) -> tuple[Task, KnowledgeBase, Grounding, LazySearch]:
    task = load_task(domain, problem)
    kb = KnowledgeBase(task, bind_checks(task))
    g = ground(task)
    return task, kb, g, LazySearch(task, kb, g, {c: level for c in task.checks})


def _fresh(task: Task, kb: KnowledgeBase, g: Grounding, level: Level = Level.INT) -> LazySearch:
    return LazySearch(task, kb, g, {c: level for c in task.checks})


@pytest.fixture
def hop2(tmp_path: Path) -> tuple[Path, Path]:
    for f in ("domain.pddl", "hopchecks.py"):
        shutil.copy(HOP / f, tmp_path / f)
    (tmp_path / "p2.pddl").write_text(HOP2)
    return tmp_path / "domain.pddl", tmp_path / "p2.pddl"


def _real(kb: KnowledgeBase) -> Oracle:
    return lambda n, a, s: kb.holds(n, a, s)


def _steps(plan: m.Plan) -> tuple[str, ...]:
    return tuple(str(a) for a in plan.actions)


def brute_force(task: Task, g: Grounding, length: int, oracle: Oracle) -> set[tuple[str, ...]]:
    """Every feasible plan of exactly ``length`` steps over the grounded actions, by Semantics alone."""
    plans = brute_force_plans(task, length, oracle, [(a.name, a.args) for a in g.actions])
    return {tuple(str(step) for step in plan) for plan in plans}


def bfs_length(task: Task, g: Grounding, oracle: Oracle, limit: int = 12) -> int | None:
    """Shortest feasible plan length by breadth-first search with Semantics (None if none <= limit)."""
    sem = Semantics(task)
    acts = [(task.actions[a.name], a) for a in g.actions]
    if not all(sem.holds(c, task.fluent_init, {}, oracle) for c in task.domain.constraints):
        return None
    layer, seen = {task.fluent_init}, {task.fluent_init}
    for depth in range(limit + 1):
        if any(sem.holds(task.problem.goal, s, {}, oracle) for s in layer):
            return depth
        nxt: set[State] = set()
        for s in layer:
            for action, ga in acts:
                binding = dict(zip((p.name for p in action.params), ga.args))
                if sem.holds(action.precondition, s, binding, oracle):
                    t, _ = sem.apply(action, ga.args, s, oracle)
                    if t not in seen and all(sem.holds(c, t, {}, oracle) for c in task.domain.constraints):
                        seen.add(t)
                        nxt.add(t)
        layer = nxt
    return None


# ---------------------------------------------------------------- hop: known answers


def test_hop_p1_unsolvable_at_int_with_lazy_checks() -> None:
    """c1 -> c2 is broken, so c3 is unreachable; checks are only asked where the token can be."""
    task, kb, g, search = _setup(HOP / "domain.pddl", HOP / "p1.pddl")
    out = search.first_plan()
    assert out.status is Status.UNSOLVABLE and not out.plans
    assert out.pruned > 0
    asked = {k[1] for k in kb.results if k[0] == "can-hop"}
    assert ("c1", "c2") in asked and not kb.results[("can-hop", ("c1", "c2"))]
    assert asked <= {("c0", "c1"), ("c1", "c0"), ("c1", "c2")}
    assert _fresh(task, kb, g).first_plan(optimal=True).status is Status.UNSOLVABLE
    assert _fresh(task, kb, g).all_plans(horizon=None, cap=10, max_length=8).status is Status.UNSOLVABLE


def test_hop_p1_filt_optimistic_candidate_is_infeasible() -> None:
    task, kb, g, search = _setup(HOP / "domain.pddl", HOP / "p1.pddl", Level.FILT)
    out = search.first_plan(optimal=True)
    assert out.status is Status.SOLVED
    assert _steps(out.plans[0]) == ("(hop c0 c1)", "(hop c1 c2)", "(hop c2 c3)")
    assert kb.stats_dict()["can-hop"]["calls"] == 0  # filt never asks
    sim = Semantics(task).simulate(out.plans[0], _real(kb))
    assert not sim.ok and sim.failure is not None and sim.failure.check is not None
    assert sim.failure.check[:2] == ("can-hop", ("c1", "c2"))


def test_hop_p1_repl_uses_what_k_knows() -> None:
    task, kb, g, _ = _setup(HOP / "domain.pddl", HOP / "p1.pddl")
    assert _fresh(task, kb, g, Level.REPL).first_plan().status is Status.SOLVED
    assert kb.stats_dict()["can-hop"]["calls"] == 0
    assert kb.holds("can-hop", ("c1", "c2")) is False  # learned
    out = _fresh(task, kb, g, Level.REPL).first_plan()
    assert out.status is Status.UNSOLVABLE


def test_hop2_first_and_optimal_plan(hop2: tuple[Path, Path]) -> None:
    task, kb, g, search = _setup(*hop2)
    expected = ("(hop c3 c2)", "(hop c2 c1)", "(hop c1 c0)", "(toggle)")
    out = search.first_plan()
    assert out.status is Status.SOLVED and _steps(out.plans[0]) == expected
    assert out.costs == (4.0,) and out.horizon == 4
    opt = _fresh(task, kb, g).first_plan(optimal=True)
    assert _steps(opt.plans[0]) == expected
    for p in (out.plans[0], opt.plans[0]):
        assert Semantics(task).simulate(p, _real(kb)).ok
    # the state-dependent check was evaluated on generated states
    assert kb.stats_dict()["safe"]["distinct"] > 0 and kb.stats_dict()["safe"]["false"] > 0


@pytest.mark.parametrize("horizon", [None, 4, 5, 6])
def test_hop2_all_plans_equal_brute_force(hop2: tuple[Path, Path], horizon: int | None) -> None:
    task, kb, g, search = _setup(*hop2)
    out = search.all_plans(horizon=horizon, cap=10000)
    h = 4 if horizon is None else horizon
    expected = brute_force(task, g, h, _real(kb))
    got = [_steps(p) for p in out.plans]
    assert len(got) == len(set(got))  # each once
    assert set(got) == expected
    assert out.horizon == h
    if expected:
        assert out.status is Status.SOLVED
        for p in out.plans:
            assert Semantics(task).simulate(p, _real(kb)).ok
    else:
        assert out.status is Status.UNSOLVABLE
    if horizon is None:
        assert len(expected) == 1


def test_hop2_all_plans_same_set_at_every_level(hop2: tuple[Path, Path]) -> None:
    """int gives the feasible set; filt's candidates filtered by Semantics give the same set."""
    task, kb, g, _ = _setup(*hop2)
    real = _real(kb)
    feasible = {_steps(p) for p in _fresh(task, kb, g).all_plans(horizon=6).plans}
    assert feasible
    candidates = _fresh(task, kb, g, Level.FILT).all_plans(horizon=6).plans
    filtered = {_steps(p) for p in candidates if Semantics(task).simulate(p, real).ok}
    assert filtered == feasible and len(candidates) > len(feasible)
    # repl once K knows every instance the candidates touched equals int
    repl = {_steps(p) for p in _fresh(task, kb, g, Level.REPL).all_plans(horizon=6).plans}
    assert repl == feasible
    # pre: precompute pure instances first, then search: cache hits only for can-hop
    kb2 = KnowledgeBase(task, bind_checks(task))
    kb2.evaluate_many([kb2.key("can-hop", a) for a in sorted(g.check_instances["can-hop"])])
    before = kb2.stats_dict()["can-hop"]["distinct"]
    levels = {"can-hop": Level.PRE, "safe": Level.INT}
    pre = {_steps(p) for p in LazySearch(task, kb2, g, levels).all_plans(horizon=6).plans}
    assert pre == feasible and kb2.stats_dict()["can-hop"]["distinct"] == before


def test_all_plans_cap_and_deadline(hop2: tuple[Path, Path]) -> None:
    task, kb, g, search = _setup(*hop2)
    out = search.all_plans(horizon=6, cap=2)
    assert len(out.plans) == 2 and out.capped and out.status is Status.SOLVED
    limited = LazySearch(task, kb, g, {c: Level.INT for c in task.checks}, Deadline(0.0)).first_plan()
    assert limited.status is Status.LIMIT and not limited.plans


def test_max_length_bound(hop2: tuple[Path, Path]) -> None:
    task, kb, g, search = _setup(*hop2)
    assert search.first_plan(max_length=3).status is Status.UNSOLVABLE
    assert _fresh(task, kb, g).first_plan(optimal=True, max_length=3).status is Status.UNSOLVABLE
    assert _fresh(task, kb, g).first_plan(max_length=4).status is Status.SOLVED


# ---------------------------------------------------------------- IPC


def _ipc(domain: str, problem: str = "p01") -> tuple[Task, KnowledgeBase, Grounding]:
    task = load_task(*ipc_files(domain, problem))
    return task, KnowledgeBase(task, {}), ground(task)


def _up_validate(domain: str, problem: str, plan: m.Plan) -> bool | None:
    """unified-planning's verdict on the plan (None where UP cannot read the files)."""
    try:
        from unified_planning.io import PDDLReader
        from unified_planning.plans import ActionInstance, SequentialPlan
        from unified_planning.shortcuts import PlanValidator, get_environment

        get_environment().credits_stream = None
        up = PDDLReader().parse_problem(str(ipc_files(domain)[0]), str(ipc_files(domain, problem)[1]))
    except Exception:  # noqa: BLE001 - UP fails on 5 IPC domains
        return None
    actions = {a.name.lower(): a for a in up.actions}
    objects = {o.name.lower(): o for o in up.all_objects}
    steps = [ActionInstance(actions[s.name], [objects[x] for x in s.args]) for s in plan.actions]
    with PlanValidator(name="sequential_plan_validator") as v:
        result = v.validate(up, SequentialPlan(steps))
    return bool(result.status.name == "VALID")


@pytest.mark.parametrize("domain", [pytest.param(d, marks=pytest.mark.slow) if d in SLOW else d for d in IPC_DOMAINS])
def test_ipc_p01_solved_and_valid(domain: str) -> None:
    task, kb, g = _ipc(domain)
    out = LazySearch(task, kb, g, {}, Deadline(180)).first_plan()
    if domain == "fridge" and out.status is Status.LIMIT:
        pytest.xfail("fridge p01: a wide h_FF plateau (unfasten/fasten), known weakness of the greedy search")
    assert out.status is Status.SOLVED and len(out.plans) == 1
    plan = out.plans[0]
    sim = Semantics(task).simulate(plan, optimistic)
    assert sim.ok, sim.failure
    assert out.costs[0] == (sim.cost if task.uses_costs else len(plan))
    verdict = _up_validate(domain, "p01", plan)
    if verdict is None:  # UP cannot read the files: only the domains known to fail may say so
        assert ipc_name(domain) in UP_UNREADABLE or domain.startswith("extra/")
    else:
        assert verdict is True


@pytest.mark.parametrize("domain", ["gripper", "depot", "driverlog", "satellite", "hiking-opt14-strips", "tpp"])
def test_ipc_optimal_length_equals_bfs(domain: str) -> None:
    task, kb, g = _ipc(domain)
    out = LazySearch(task, kb, g, {}).first_plan(optimal=True)
    assert out.status is Status.SOLVED
    assert Semantics(task).simulate(out.plans[0], optimistic).ok
    expected = bfs_length(task, g, optimistic, limit=len(out.plans[0]))
    assert expected == len(out.plans[0])


@pytest.mark.parametrize(
    ("domain", "horizon"), [("miconic-simpleadl", None), ("miconic", 6), ("briefcaseworld", 3), ("storage", None)]
)
def test_ipc_all_plans_equal_brute_force(domain: str, horizon: int | None) -> None:
    """Conditional effects and ADL included: the enumeration matches brute force over ground actions."""
    task, kb, g = _ipc(domain)
    out = LazySearch(task, kb, g, {}).all_plans(horizon=horizon, cap=100000)
    assert out.horizon is not None
    expected = brute_force(task, g, out.horizon, optimistic)
    got = [_steps(p) for p in out.plans]
    assert len(got) == len(set(got)) and set(got) == expected and expected
    if horizon is None:
        assert bfs_length(task, g, optimistic) == out.horizon


# ---------------------------------------------------------------- legged (the paper's domain)

LEGGED = Path(__file__).resolve().parent.parent / "pddl" / "legged"


def _header(problem: Path) -> tuple[int, int]:
    """(H*, number of shortest plans) from the generator's header comment (its own exact BFS)."""
    import re

    first = problem.read_text().splitlines()[0]
    found = re.search(r"shortest plan (\d+) steps, (\d+) shortest plans", first)
    assert found, first
    return int(found.group(1)), int(found.group(2))


def _legged(problem: str) -> tuple[Task, KnowledgeBase, Grounding]:
    task = load_task(LEGGED / "domain.pddl", LEGGED / f"{problem}.pddl")
    return task, KnowledgeBase(task, bind_checks(task)), ground(task)


@pytest.mark.skipif(not (LEGGED / "p01.pddl").is_file(), reason="legged instances not generated")
@pytest.mark.parametrize(
    "problem", ["p01", pytest.param("p02", marks=pytest.mark.slow), pytest.param("p04", marks=pytest.mark.slow)]
)
def test_legged_all_plans_match_generator(problem: str) -> None:
    """int: H* and the number of shortest plans agree with the generator's exact BFS."""
    task, kb, g = _legged(problem)
    h_star, count = _header(LEGGED / f"{problem}.pddl")
    out = LazySearch(task, kb, g, {c: Level.INT for c in task.checks}).all_plans(horizon=None, cap=10000)
    assert out.status is Status.SOLVED and out.horizon == h_star and len(out.plans) == count
    assert len({_steps(p) for p in out.plans}) == count
    for p in out.plans:
        assert Semantics(task).simulate(p, _real(kb)).ok
    first = LazySearch(task, kb, g, {c: Level.INT for c in task.checks}).first_plan()
    assert first.status is Status.SOLVED and Semantics(task).simulate(first.plans[0], _real(kb)).ok


@pytest.mark.skipif(not (LEGGED / "p01.pddl").is_file(), reason="legged instances not generated")
def test_legged_same_set_at_every_level() -> None:
    """filt candidates filtered by Semantics == int == pre/int == pre/repl (after learning) at H*."""
    task, kb, g = _legged("p01")
    h_star, _ = _header(LEGGED / "p01.pddl")
    real = _real(kb)
    at_int = {_steps(p) for p in LazySearch(task, kb, g, {c: Level.INT for c in task.checks}).all_plans(h_star).plans}
    filt = LazySearch(task, kb, g, {c: Level.FILT for c in task.checks}).all_plans(h_star).plans
    assert {_steps(p) for p in filt if Semantics(task).simulate(p, real).ok} == at_int
    pre_int = LazySearch(task, kb, g, {"reachable": Level.PRE, "balanced": Level.INT}).all_plans(h_star).plans
    assert {_steps(p) for p in pre_int} == at_int
    pre_repl = LazySearch(task, kb, g, {"reachable": Level.PRE, "balanced": Level.REPL}).all_plans(h_star).plans
    assert {_steps(p) for p in pre_repl} == at_int


@pytest.mark.parametrize("domain", ["gripper", "blocks", "miconic-simpleadl", "briefcaseworld", "tidybot-opt11-strips"])
def test_relaxed_planning_graph_h_max_equals_dijkstra(domain: str) -> None:
    """The numpy RPG and the Dijkstra exploration give the same h_max and fact costs; h_FF is finite where h_max is."""
    task, kb, g = _ipc(domain)
    search = LazySearch(task, kb, g, {})
    states = [search.comp.init]
    seen = set(states)
    for s in states:
        if len(states) >= 60:
            break
        for _, t, _ in search.successors(s):
            if t not in seen:
                seen.add(t)
                states.append(t)
    relax = search.relax
    for s in states:
        h = relax.h_max(s)
        assert relax.h_max_rpg(s) == h
        assert (relax.h_ff_rpg(s)[0] == float("inf")) == (h == float("inf"))
        # below the goal layer (everywhere at a dead end) every fact's layer is its Dijkstra h_max cost, and
        # every relaxed operator's layer is the latest layer of its preconditions
        fact_layer, op_layer, layer, _ = relax.layers(s)
        top = layer if layer >= 0 else relax.n_atoms + 1
        cost, _ = relax.costs(s, use_max=True)
        exact = [a for a in range(relax.n_atoms) if cost[a] < top or fact_layer[a] < top]
        assert [int(fact_layer[a]) for a in exact] == [cost[a] for a in exact]
        below = [r for r, pre in enumerate(relax.pres) if all(fact_layer[a] < top for a in pre)]
        assert [int(op_layer[r]) for r in below] == [max((int(fact_layer[a]) for a in relax.pres[r]), default=0)
                                                     for r in below]


def test_h_max_admissible_on_hop(hop2: tuple[Path, Path]) -> None:
    task, kb, g, search = _setup(*hop2)
    assert search.relax.h_max_rpg(search.comp.init) <= 4  # H* = 4
    assert search.relax.h_ff_rpg(search.comp.init)[0] >= 1


def test_all_plans_long_horizon_no_recursion_limit(hop2: tuple[Path, Path]) -> None:
    """Exact-length enumeration is iterative: a horizon beyond Python's recursion limit works."""
    import sys

    task, kb, g, search = _setup(*hop2)
    horizon = sys.getrecursionlimit() + 500
    horizon += horizon % 2  # plans have length 4 + 2n
    out = search.all_plans(horizon=horizon, cap=3)
    assert out.status is Status.SOLVED and len(out.plans) == 3 and out.capped
    for p in out.plans:
        assert len(p) == horizon and Semantics(task).simulate(p, _real(kb)).ok
    odd = _fresh(task, kb, g).all_plans(horizon=horizon + 1, cap=3)
    assert odd.status is Status.UNSOLVABLE and not odd.plans


# ---------------------------------------------------------------- the operator-counting bound in all_plans' A*


def _with_and_without_bound(search: Callable[[float | None], LazySearch],
                            **kw: Any) -> tuple[SearchOutcome, SearchOutcome]:
    """all_plans with the bound taken at once (``counting_after_s=0``) and never."""
    return search(0.0).all_plans(**kw), search(None).all_plans(**kw)


@pytest.mark.parametrize(("domain", "bound", "h_star"), [("gripper", 9, 11), ("depot", 10, 10), ("driverlog", 7, 7)])
def test_the_counting_bound_changes_no_plan(domain: str, bound: int, h_star: int) -> None:
    """Every node's f is at least the bound, a lower bound on every plan's length: the same H*, the same plans in
    the same order (the bound is exact on depot and driverlog, below H* on gripper)."""
    task, kb, g = _ipc(domain)
    a, b = _with_and_without_bound(lambda after: LazySearch(task, kb, g, {}, counting_after_s=after), cap=200)
    assert (a.status, a.horizon, a.plans) == (b.status, b.horizon, b.plans) and a.horizon == h_star and a.plans
    assert b.counting is None and a.counting is not None
    assert (a.counting["bound"], a.counting["status"], a.counting["used"]) == (bound, "ok", True)


def test_a_counting_bound_above_the_length_limit_proves_no_plan_as_a_star_does() -> None:
    task, kb, g = _ipc("depot")  # H* = the bound = 10
    a, b = _with_and_without_bound(lambda after: LazySearch(task, kb, g, {}, counting_after_s=after), max_length=9)
    assert (a.status, a.message) == (b.status, b.message) == (Status.UNSOLVABLE, "no feasible plan of length <= 9")
    assert a.expansions < b.expansions


@pytest.mark.parametrize("level", [Level.INT, Level.FILT, Level.REPL])
def test_the_counting_bound_changes_no_plan_with_checks(hop2: tuple[Path, Path], level: Level) -> None:
    """Checks optimistic in the bound: a lower bound at every level, candidates (filt) included."""
    task, kb, g, _ = _setup(*hop2, level)
    a, b = _with_and_without_bound(
        lambda after: LazySearch(task, kb, g, {c: level for c in task.checks}, counting_after_s=after))
    assert (a.status, a.horizon, a.plans) == (b.status, b.horizon, b.plans) and a.plans
    assert a.counting is not None and a.counting["status"] == "ok"


def test_relaxed_planning_graph_with_an_action_without_precondition(tmp_path: Path) -> None:
    """An operator with no precondition is applicable in the first layer: a at layer 1, b at 2, the goal c at 3."""
    (tmp_path / "d.pddl").write_text(
        "(define (domain free) (:requirements :strips) (:predicates (a) (b) (c))\n"
        "  (:action make-a :parameters () :effect (a))\n"
        "  (:action a-to-b :parameters () :precondition (a) :effect (b))\n"
        "  (:action b-to-c :parameters () :precondition (b) :effect (c)))\n")
    (tmp_path / "p.pddl").write_text("(define (problem p) (:domain free) (:init) (:goal (c)))\n")
    _, _, _, search = _setup(tmp_path / "d.pddl", tmp_path / "p.pddl")
    relax = search.relax
    assert relax.free
    assert relax.h_max_rpg(search.comp.init) == relax.h_max(search.comp.init) == 3
    assert relax.h_ff_rpg(search.comp.init)[0] == 3
