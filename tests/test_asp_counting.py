"""The operator-counting bound (attachplan/analysis/counting.py; beside the asp loop: attachplan/asp/counting.py)
and the satisficing probe at the bound.

The bound is a claim about every plan, so it is checked against exact
shortest lengths: a breadth-first search written here over random
propositional tasks (negative preconditions and goals, conditional effects),
and the proven H* of the vendored IPC problems.  The values themselves are
exact artefacts (the integer program's optimum with deterministic cuts).  In
the horizon loop it must change nothing but the work: the same plans with
and without it, each re-validated.
"""

from __future__ import annotations

import random
import time
from collections import deque
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from conftest import ipc_files
from test_asp_scale import solve_validated

from attachplan.analysis.counting import Bound, _changes, _literals, _options, counting_bound, lmcut
from attachplan.analysis.h2 import landmarks, reachable_pairs
from attachplan.asp import backend
from attachplan.asp.backend import solve_with
from attachplan.asp.counting import CountingBound
from attachplan.asp.strategy import DEFAULT
from attachplan.attachments import KnowledgeBase, bind_checks
from attachplan.checker import load_task
from attachplan.grounding import GLit, ground
from attachplan.semantics import Semantics
from attachplan.solving import Deadline, SolveOptions, Status, parse_modes, quiet
from attachplan.task import Task
from attachplan.validate import validate_plan

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).parent / "data"
NO_ORACLE = DEFAULT.without("symk", "exhaustive").tuned("counting", after=0.0, wait=True)
"""(Without the exhaustive search too: after 1 s it refutes horizons as the machine's load lets it.)"""
NO_COUNTING = NO_ORACLE.without("counting")

# p01's counting bound and its proven shortest length (test_asp_ipc.py; barman's and fridge's H* are unknown)
IPC_BOUNDS = {
    "barman-opt14-strips": (32, None), "blocks": (22, 34), "briefcaseworld": (1, 1),
    "childsnack-opt14-strips": (21, 21), "depot": (10, 10), "driverlog": (7, 7), "elevators-opt11-strips": (15, 17),
    "ferry": (16, 18), "floortile-opt11-strips": (16, 23), "fridge": (120, None), "gripper": (9, 11),
    "hiking-opt14-strips": (10, 11), "logistics00": (25, 26), "miconic": (4, 4), "miconic-simpleadl": (3, 4),
    "rovers": (10, 10), "satellite": (9, 9), "storage": (3, 3), "termes-opt18": (25, 66),
    "tidybot-opt11-strips": (4, 4), "tpp": (5, 5), "transport-opt11-strips": (9, 17), "tyreworld": (19, 19),
    "visitall-opt11-strips": (3, 3), "zenotravel": (1, 1),
}


@pytest.mark.parametrize("domain", sorted(IPC_BOUNDS))
def test_the_bound_on_each_ipc_first_problem(domain: str) -> None:
    bound, hstar = IPC_BOUNDS[domain]
    found = counting_bound(load_task(*ipc_files(domain)))
    assert (found.status, found.bound) == ("ok", bound)
    assert hstar is None or found.bound <= hstar


def test_childsnack_counts_what_the_relaxation_cannot() -> None:
    task = load_task(*ipc_files("childsnack-opt14-strips"))
    found = counting_bound(task)
    # six children: a sandwich made, put on a tray and served each (18); a tray moved to each of three tables
    assert (found.bound, found.lp, found.milp_optimal) == (21, 21.0, True)
    ops = ground(task).operators
    cuts = lmcut(ops, task.fluent_init, [GLit(("served", f"child{i}")) for i in range(1, 7)], negative=False)
    assert cuts is not None
    moves = [{str(ops[i].action) for i in cut} for cut in cuts if all(ops[i].action.name == "move_tray" for i in cut)]
    assert sorted(sorted(c)[0] for c in moves) == ["(move_tray tray1 kitchen table1)",
                                                   "(move_tray tray1 kitchen table2)",
                                                   "(move_tray tray1 kitchen table3)"]


def test_fridge_needs_the_facts_that_atoms_are_false() -> None:
    # a compressor is attached only to a fridge with none, and removed only with its screws loose and
    # the fridge off: the relaxation sees that only with "false" as facts of their own (5 without them)
    task = load_task(*ipc_files("fridge"))
    ops = ground(task).operators
    goal = [GLit(("attached", f"c{i}-1", f"f{i}")) for i in range(5)]
    plain = lmcut(ops, task.fluent_init, goal, negative=False)
    rich = lmcut(ops, task.fluent_init, goal, negative=True)
    assert plain is not None and rich is not None and (len(plain), len(rich)) == (5, 65)
    loosen = [c for c in rich if {ops[i].action.name for i in c} == {"unfasten"}]
    assert len(loosen) == 50  # each screw of each old compressor
    # the state equation adds a start for each fridge stopped: 5 stops, 50 unfastens, 5 removals, 5 attaches, 5 starts
    assert counting_bound(task, pairs_s=0).bound == 70


def test_fridge_fastens_every_screw_again_by_the_landmarks_of_pairs() -> None:
    # "s fastened while the new compressor is attached" holds at the end, and only fasten(s) makes it
    # true (attaching needs s loose): 50 fastens more, 120 = 5 x (stop, 10 unfasten, remove, attach,
    # 10 fasten, start)
    task = load_task(*ipc_files("fridge"))
    ops = ground(task).operators
    found = counting_bound(task)
    assert (found.bound, found.milp_optimal) == (120, True)
    singles = sorted(str(ops[i].action) for lm in found.pair_landmarks if len(lm) == 1 for i in lm)
    fastens = [a for a in singles if a.startswith("(fasten ")]
    assert fastens == sorted(f"(fasten s{f}-{s})" for f in range(5) for s in range(10))


# ---------------------------------------------------------------- the changes one action can make

CHANGES = """(define (domain changes)
  (:predicates (p) (q) (r) (s) (at ?x) (spot ?x))
  (:action act
    :parameters ()
    :precondition (and (p) (not (q)) (at a))
    :effect (and (not (p)) (q) (not (r)) (when (s) (r)) (when (s) (not (s))) (not (at a)) (at b))))
"""


def test_each_atom_gets_its_most_and_least_change(tmp_path: Path) -> None:
    (tmp_path / "d.pddl").write_text(CHANGES)
    (tmp_path / "p.pddl").write_text("(define (problem c) (:domain changes) (:objects a b)"
                                     " (:init (p) (at a) (s)) (:goal (and (q))))")
    task = load_task(tmp_path / "d.pddl", tmp_path / "p.pddl")
    (op,) = ground(task).operators
    assert _changes(op, task) == {
        ("p",): (-1, -1),  # required true, deleted
        ("q",): (1, 1),  # required false, added
        ("r",): (1, -1),  # deleted unless the condition adds it back: either way
        ("s",): (0, -1),  # a conditional delete
        ("at", "a"): (-1, -1),
        ("at", "b"): (1, 1),  # at is an at-most-one group: at(a) true rules at(b) out
    }


# ---------------------------------------------------------------- random propositional tasks against BFS

N_ATOMS = 5


def _literal(rng: random.Random, atoms: int) -> tuple[int, bool]:
    return rng.randrange(atoms), rng.random() < 0.7


def _random_task(rng: random.Random) -> tuple[str, str, list[dict[str, object]], set[int], list[tuple[int, bool]]]:
    actions: list[dict[str, object]] = []
    for i in range(rng.randint(2, 6)):
        pre = dict(_literal(rng, N_ATOMS) for _ in range(rng.randint(0, 2)))
        adds = {rng.randrange(N_ATOMS) for _ in range(rng.randint(0, 2))}
        dels = {rng.randrange(N_ATOMS) for _ in range(rng.randint(0, 2))} - adds
        when = []
        if rng.random() < 0.4:
            cond = dict([_literal(rng, N_ATOMS)])
            when.append((cond, {rng.randrange(N_ATOMS)}, {rng.randrange(N_ATOMS)}))
        alternatives = [dict([_literal(rng, N_ATOMS), _literal(rng, N_ATOMS)]) for _ in range(2)] \
            if rng.random() < 0.3 else []
        actions.append({"name": f"a{i}", "pre": pre, "adds": adds, "dels": dels, "when": when, "or": alternatives})
    init = {i for i in range(N_ATOMS) if rng.random() < 0.4}
    goal = list(dict(_literal(rng, N_ATOMS) for _ in range(rng.randint(1, 3))).items())

    def lits(d: dict[int, bool]) -> str:
        return " ".join(f"(p{a})" if v else f"(not (p{a}))" for a, v in d.items())

    def effect(adds: set[int], dels: set[int]) -> str:
        return " ".join([f"(p{a})" for a in sorted(adds)] + [f"(not (p{a}))" for a in sorted(dels)])

    text = ["(define (domain rand) (:requirements :adl)",
            " (:predicates " + " ".join(f"(p{i})" for i in range(N_ATOMS)) + ")"]
    for a in actions:
        whens = " ".join(f"(when (and {lits(c)}) (and {effect(ad, de)}))" for c, ad, de in a["when"])  # type: ignore
        ors = " ".join(f"(and {lits(d)})" for d in a["or"])  # type: ignore[attr-defined]
        disjunction = f"(or {ors})" if ors else ""
        text.append(f" (:action {a['name']} :parameters () :precondition (and {lits(a['pre'])} {disjunction})"  # type: ignore
                    f" :effect (and {effect(a['adds'], a['dels'])} {whens}))")  # type: ignore
    text.append(")")
    problem = ("(define (problem r) (:domain rand) (:init " + " ".join(f"(p{i})" for i in sorted(init))
               + ") (:goal (and " + lits(dict(goal)) + ")))")
    return "\n".join(text), problem, actions, init, goal


def _distances(actions: list[dict[str, object]], init: set[int]) -> dict[frozenset[int], int]:
    """Every reachable state and its distance from ``init`` (breadth-first, :func:`_successors`)."""
    start = frozenset(init)
    seen = {start: 0}
    queue = deque([start])
    while queue:
        state = queue.popleft()
        for nxt in _successors(actions, state):
            if nxt not in seen:
                seen[nxt] = seen[state] + 1
                queue.append(nxt)
    return seen


def _shortest(actions: list[dict[str, object]], init: set[int], goal: list[tuple[int, bool]]) -> int | None:
    """The shortest plan's length, with PDDL's semantics; None: no plan."""
    lengths = [d for state, d in _distances(actions, init).items() if all((a in state) == v for a, v in goal)]
    return min(lengths, default=None)


def _successors(actions: list[dict[str, object]], state: frozenset[int]) -> list[frozenset[int]]:
    """The states the applicable actions reach: conditions in the old state, deletes, then adds."""
    def holds(lits: dict[int, bool]) -> bool:
        return all((a in state) == v for a, v in lits.items())

    out = []
    for a in actions:
        if not holds(a["pre"]) or (a["or"] and not any(holds(d) for d in a["or"])):  # type: ignore
            continue
        adds, dels = set(a["adds"]), set(a["dels"])  # type: ignore[call-overload]
        for cond, ad, de in a["when"]:  # type: ignore[attr-defined]
            if holds(cond):
                adds |= ad
                dels |= de
        out.append(frozenset((state - dels) | adds))
    return out


def _loaded_tasks(seed: int, n: int, folder: Path) -> Iterator[tuple[int, str, str, Task, list[dict[str, object]],
                                                                       set[int], list[tuple[int, bool]]]]:
    """``n`` random tasks (:func:`_random_task`), each written to ``folder`` and loaded."""
    rng = random.Random(seed)
    for k in range(n):
        domain, problem, actions, init, goal = _random_task(rng)
        (folder / "d.pddl").write_text(domain)
        (folder / "p.pddl").write_text(problem)
        yield k, domain, problem, load_task(folder / "d.pddl", folder / "p.pddl"), actions, init, goal


def test_the_bound_never_exceeds_the_shortest_length_of_random_tasks(tmp_path: Path) -> None:
    tight = solvable = 0
    for k, domain, problem, task, actions, init, goal in _loaded_tasks(16, 160, tmp_path):
        found = counting_bound(task)
        shortest = _shortest(actions, init, goal)
        if shortest is None:
            continue
        solvable += 1
        assert found.status == "ok" and found.bound is not None, (k, domain, problem)
        assert found.bound <= shortest, (k, found.as_json(), shortest, domain, problem)
        tight += found.bound == shortest
    assert solvable >= 60 and tight >= solvable // 2  # a real test: most tasks solvable, the bound often exact


def test_h2_and_the_landmarks_of_pairs_hold_in_random_tasks(tmp_path: Path) -> None:
    # stage 1: every pair of literals of every reachable state is an h^2-reachable pair; stage 2: every
    # landmark is a set of actions without which the task has no plan
    landmarks_checked = mutexes = 0
    for k, domain, problem, task, actions, init, goal in _loaded_tasks(2, 320, tmp_path):
        grounding = ground(task)
        ops = grounding.operators
        goal_lits = _literals(grounding.goal)  # (static atoms simplified away, as counting.py does)
        pairs = reachable_pairs(ops, [_options(op.pre_rest) for op in ops], task.fluent_init, goal_lits,
                                time.perf_counter() + 10)
        assert pairs is not None
        lits = [(atom, value) for atom, value in pairs.index]
        for state in _distances(actions, init):
            true = [pairs.index[lit] for lit in lits if (int(lit[0][0][1:]) in state) == lit[1]]
            assert all(pairs.reach[p, q] for p in true for q in true), (k, domain, problem, sorted(state))
        mutexes += sum(1 for p in range(len(lits)) for q in range(len(lits)) if not pairs.reach[p, q])
        if _shortest(actions, init, goal) is None or not grounding.goal_reachable:
            continue
        for lm in landmarks(pairs, goal_lits, time.perf_counter() + 10):
            names = {ops[i].action.name for i in lm}
            rest = [a for a in actions if a["name"] not in names]
            assert _shortest(rest, init, goal) is None, (k, sorted(names), domain, problem)
            landmarks_checked += 1
    assert landmarks_checked >= 80 and mutexes >= 1000  # a real test: both stages have much to say


# ---------------------------------------------------------------- in the horizon loop


def _one(domain: Path, problem: Path, strategy: object, modes: tuple[str, ...] = ()) -> tuple[object, object]:
    task = load_task(domain, problem)
    kb = KnowledgeBase(task, bind_checks(task))
    options = SolveOptions(modes=parse_modes(list(modes), task), plans=1)
    result = solve_with(task, kb, options, quiet, Deadline(None), strategy)  # type: ignore[arg-type]
    sem = Semantics(task)
    for plan in result.plans:
        assert sem.simulate(plan, lambda n, a, s: kb.holds(n, a, s)).ok
        assert validate_plan(task, plan, kb).feasible
    return result, task


def test_childsnack_is_solved_by_the_probe_at_the_bound() -> None:
    result, _ = _one(*ipc_files("childsnack-opt14-strips"), NO_ORACLE.tuned("counting", probe_s=120))
    assert (result.status, result.horizon, len(result.plans[0].actions)) == (Status.SOLVED, 21, 21)  # type: ignore
    figures = result.extra["counting_bound"]  # type: ignore[attr-defined]
    assert (figures["bound"], figures["probe"]["length"], figures["probe"]["shortest"]) == (21, 21, True)
    assert "horizons" not in result.extra  # type: ignore[attr-defined]  # no horizon was solved


def test_a_longer_probe_plan_is_the_first_guess_at_its_horizon() -> None:
    # gripper p01: bound 9, H* 11; the probe's plan has 11 actions, so it is the hint at horizon 11
    result, _ = _one(*ipc_files("gripper"), NO_ORACLE.tuned("counting", probe_s=120))
    figures = result.extra["counting_bound"]  # type: ignore[attr-defined]
    assert (result.status, result.horizon) == (Status.SOLVED, 11)  # type: ignore[attr-defined]
    assert (figures["bound"], figures["probe"]["length"], figures["probe"].get("hinted")) == (9, 11, True)
    assert [h["h"] for h in result.extra["horizons"]] == [9, 10, 11]  # type: ignore[attr-defined]


@pytest.mark.parametrize("domain", ["driverlog", "depot", "storage"])
def test_all_plans_are_the_same_with_and_without_the_bound(domain: str) -> None:
    with_bound = solve_validated(*ipc_files(domain), [], NO_ORACLE)
    without = solve_validated(*ipc_files(domain), [], NO_COUNTING)
    assert with_bound.horizon == without.horizon and with_bound.status is Status.SOLVED
    assert {str(p) for p in with_bound.plans} == {str(p) for p in without.plans}
    assert with_bound.extra["counting_bound"]["probe"] is None  # all plans: no probe
    first = with_bound.extra["horizons"][0]["h"]
    assert first == IPC_BOUNDS[domain][0] and "counting_bound" not in without.extra


def test_no_bound_with_a_check_at_int_and_the_same_plans_at_pre() -> None:
    # checks in conditional effects: at pre the bound counts those effects as possible, and holds
    lamp = DATA / "asp_when"
    at_int = solve_validated(lamp / "domain.pddl", lamp / "p01.pddl", ["int"], NO_ORACLE)
    assert "counting_bound" not in at_int.extra
    at_pre = solve_validated(lamp / "domain.pddl", lamp / "p01.pddl", ["pre"], NO_ORACLE)
    assert (at_pre.extra["counting_bound"]["status"], at_pre.extra["counting_bound"]["bound"]) == ("ok", 3)
    assert at_pre.horizon == at_int.horizon == 3 and len(at_int.plans) == 2
    assert {str(p) for p in at_int.plans} == {str(p) for p in at_pre.plans}


# ---------------------------------------------------------------- beside the loop (watch.py)


class FakeControl:
    def __init__(self) -> None:
        self.interrupts = 0

    def interrupt(self) -> None:
        self.interrupts += 1


def test_the_bound_interrupts_the_solve_call_of_a_lower_horizon() -> None:
    counting = CountingBound(load_task(*ipc_files("gripper")), 0.0, lambda _: None)
    below, at = FakeControl(), FakeControl()
    with counting.watching(8, below):
        counting.start()
        counting.join()  # the bound (9) arrives while horizon 8 is being solved
    with counting.watching(9, at):
        pass
    assert (counting.bound, below.interrupts, at.interrupts) == (9, 1, 0)


def test_a_bound_stopped_before_its_delay_never_starts() -> None:
    counting = CountingBound(load_task(*ipc_files("gripper")), 30.0, lambda _: None)
    counting.start()
    counting.stop()
    assert counting.join(5.0) is None and counting.as_json() == {"bound": None, "status": "not started"}


def test_a_solve_call_the_counting_bound_interrupted_is_refuted() -> None:
    task = load_task(*ipc_files("gripper"))
    kb = KnowledgeBase(task, bind_checks(task))
    run = backend._Run(task, kb, SolveOptions(modes=parse_modes([], task), plans=1), quiet, Deadline(None),
                       DEFAULT.tuned("symk", after=3600.0))
    counting, symk = run.provider("counting"), run.provider("symk")
    assert counting is not None and symk is not None and run.watchers == [counting.watcher, symk.watcher]
    assert isinstance(counting.watcher, CountingBound)
    counting.watcher.found = Bound(bound=9)
    session = backend._Session(run)
    session.extend(8)
    with pytest.raises(backend._Refuted):
        list(session.models(run.deadline))
    session.extend(9)  # horizon 9 is not refuted: solved (gripper has no plan of 9 steps)
    assert list(session.models(run.deadline)) == []


def test_a_bound_above_the_horizon_limit_ends_the_run_as_a_limit() -> None:
    """The limit, not the problem, ends the run (issue 30: exit 11, not 10; tests/test_horizon_limit.py)."""
    task = load_task(*ipc_files("childsnack-opt14-strips"))
    kb = KnowledgeBase(task, bind_checks(task))
    options = SolveOptions(modes=parse_modes([], task), plans=1, max_horizon=15)
    result = solve_with(task, kb, options, quiet, Deadline(None), NO_ORACLE)
    assert result.status is Status.LIMIT and not result.plans
    assert result.message == ("every plan has at least 21 actions (operator counting, checks optimistic): the "
                              "shortest feasible plan, if any, is longer than --max-horizon 15")
    assert result.extra["proof"]["any_horizon"] is False
    assert "horizons" not in result.extra  # not one horizon solved


def test_a_stop_request_during_the_probe_ends_the_run(monkeypatch: pytest.MonkeyPatch) -> None:
    # barman p01: bound 32, and the probe finds no plan in 20 s.  The run is asked to stop as soon as the
    # probe's search is inside clasp (its first solve call), an event rather than a timer: the request must
    # reach the probe's search through the run's deadline
    import contextlib

    task = load_task(*ipc_files("barman-opt14-strips"))
    kb = KnowledgeBase(task, bind_checks(task))
    deadline = Deadline(None)
    entered: list[int] = []
    original = backend._Run.satisficing_plan

    def stopped_once_solving(run: backend._Run, sub: Deadline, cap: int | None) -> object:
        inner = sub.interrupting

        @contextlib.contextmanager
        def interrupting(interrupt: Callable[[], None]) -> Iterator[None]:
            with inner(interrupt):
                entered.append(1)
                deadline.stop("stopped by the test")
                yield

        sub.interrupting = interrupting  # type: ignore[method-assign]
        return original(run, sub, cap)

    monkeypatch.setattr(backend._Run, "satisficing_plan", stopped_once_solving)
    result = solve_with(task, kb, SolveOptions(modes=parse_modes([], task), plans=1), quiet, deadline,
                        NO_ORACLE.tuned("counting", probe_s=600.0))
    assert entered  # the probe's search reached clasp
    assert result.status is Status.LIMIT and not result.plans
    # the probe's budget was 600 s: it is the run's stop that ended it
    assert result.extra["counting_bound"]["probe"]["stopped"] == "stopped by the test"


def test_the_probe_cap_admits_exactly_the_plans_of_at_most_that_many_actions() -> None:
    # gripper p01: H* = 11.  --satisficing with a cap of 10 actions finds nothing on any horizon up to 7
    # (∀-step steps: 7 hold a plan of 11 actions); with 11 it finds a plan of 11
    task = load_task(*ipc_files("gripper"))
    kb = KnowledgeBase(task, bind_checks(task))
    options = SolveOptions(modes=parse_modes([], task), plans=1, satisficing=True, max_horizon=7)
    lengths = []
    for cap in (10, 11):
        found = backend._Run(task, kb, options, quiet, Deadline(None), NO_ORACLE, action_cap=cap).execute()
        for plan in found.plans:
            assert validate_plan(task, plan, kb).feasible
        lengths.append((found.status, [len(p.actions) for p in found.plans]))
    assert lengths == [(Status.UNSOLVABLE, []), (Status.SOLVED, [11])]


def test_fridge_is_solved_by_the_capped_probe_at_the_bound() -> None:
    # bound 120 (the landmarks of pairs); clasp finds no plan at sequential horizon 120 in a minute, and
    # the probe's first satisficing plan is longer; its second search, capped at 120 actions, finds one
    task = load_task(*ipc_files("fridge"))
    kb = KnowledgeBase(task, bind_checks(task))
    # (a generous probe budget for a slow machine, and a deadline the probe's budget does not depend on: the
    # probe gets at most a tenth of the time left, here 60 s of 1200; the loop alone would not end)
    result = solve_with(task, kb, SolveOptions(modes=parse_modes([], task), plans=1), quiet, Deadline(1200),
                        DEFAULT.without("symk").tuned("counting", probe_s=60.0))
    for plan in result.plans:
        assert validate_plan(task, plan, kb).feasible
    probe = result.extra["counting_bound"]["probe"]
    assert result.status is Status.SOLVED and result.horizon == 120 and len(result.plans[0].actions) == 120
    assert probe["shortest"] and probe["length"] == 120


def test_a_bound_still_computing_when_the_run_ends_is_left_behind(monkeypatch: pytest.MonkeyPatch) -> None:
    """The integer program's solver cannot be interrupted, and an interpreter that finalised around its
    C++ threads aborted a solved run ('terminate called without an active exception', exit 134): at the
    run's end a bound still computing is abandoned (attachplan.stopping), so the command line exits
    with os._exit and a library user's interpreter waits for it."""
    import threading

    from attachplan import stopping
    from attachplan.asp import counting

    inside, release = threading.Event(), threading.Event()

    def native(*_: object, **__: object) -> object:  # an uninterruptible solve, as HiGHS's
        inside.set()
        release.wait(60)
        return counting.Bound(status="released")

    monkeypatch.setattr(counting, "counting_bound", native)
    task = load_task(*ipc_files("gripper"))
    bound = CountingBound(task, 0.0, lambda _: None)
    bound.start()
    assert inside.wait(60)
    bound.stop()
    assert stopping.abandoned()
    release.set()
    assert bound.join(60) is not None and not stopping.abandoned()
