"""The satisficing mode's linear ∀-step interference constraints (``mode(linear)`` in encoding.lp).

Oracle: the pairwise constraints of the default ``--parallel`` encoding.  At a fixed horizon, the
∀-step plans (the ``occurs`` atoms of every model, enumerated) are the same with either form, on
problems with several actions per fluent, conditional effects, and idle steps or none.
"""

from __future__ import annotations

from pathlib import Path

import clingo
import pytest
from conftest import DATA, ipc_files

from attachplan import model as m
from attachplan.asp import satisficing
from attachplan.asp.backend import solve_with
from attachplan.asp.compile import CompileConfig, compile_program
from attachplan.asp.strategy import DEFAULT
from attachplan.attachments import KnowledgeBase, bind_checks
from attachplan.checker import load_task
from attachplan.semantics import Semantics, optimistic
from attachplan.solving import Deadline, SolveOptions, parse_modes, quiet

SMALL = DATA / "ipc_small"
CASES = [
    (ipc_files("ferry")[0], SMALL / "ferry-2.pddl", 3, False),  # one ferry, one car at a time: no two actions
    (ipc_files("blocks")[0], SMALL / "blocks-3.pddl", 3, False),  # every action uses the hand
    (*ipc_files("gripper"), 2, True),  # two grippers
    (*ipc_files("miconic-simpleadl"), 3, False),  # conditional effects
]
"""(domain, problem, horizon, whether some step has two actions)."""


def step_models(domain: Path, problem: Path, horizon: int, linear: bool, idle: bool, exists: bool = False
                ) -> list[tuple[list[clingo.Symbol], list[clingo.Symbol]]]:
    """Every model of ``horizon`` parallel steps from the initial state (the goal not asked for: query(h)
    stays false): its ``occurs`` atoms and its ``holds`` atoms of the last state."""
    task = load_task(domain, problem)
    program = compile_program(task, CompileConfig(parallel=True, idle_steps=idle))
    ctl = clingo.Control(["--warn=none", "0"])
    ctl.add("base", [], program.text())
    ctl.add("base", [], satisficing.base_text(linear, exists))
    ctl.add("base", [], "#show holds/2.")
    for t in range(horizon + 1):
        n = clingo.Number(t)
        ctl.ground([("base", []) if t == 0 else ("step", [n]), ("state", [n]), ("check", [n])])
    models: list[tuple[list[clingo.Symbol], list[clingo.Symbol]]] = []
    with ctl.solve(yield_=True) as handle:
        for model in handle:
            shown = model.symbols(shown=True)
            models.append(([s for s in shown if s.name == "occurs"],
                           [s.arguments[0] for s in shown if s.name == "holds" and s.arguments[1].number == horizon]))
            assert len(models) < 20000, "too many plans for a test"
    return models


def forall_runs(domain: Path, problem: Path, horizon: int, linear: bool, idle: bool, exists: bool = False
                ) -> set[frozenset[str]]:
    """Every ∀-step (``exists``: ∃-step) action sequence of ``horizon`` steps from the initial state, as its
    set of ``occurs`` atoms."""
    return {frozenset(str(s) for s in occurs)
            for occurs, _ in step_models(domain, problem, horizon, linear, idle, exists)}


@pytest.mark.parametrize("idle", [False, True])
@pytest.mark.parametrize(("domain", "problem", "horizon", "parallel"), CASES,
                         ids=[f"{p.parent.name}-{p.stem}" for _, p, _, _ in CASES])
def test_linear_interference_constraints_keep_the_runs(domain: Path, problem: Path, horizon: int,
                                                       parallel: bool, idle: bool) -> None:
    pairwise = forall_runs(domain, problem, horizon, linear=False, idle=idle)
    linear = forall_runs(domain, problem, horizon, linear=True, idle=idle)
    assert len(pairwise) > 1
    assert linear == pairwise
    steps = [[a for a in run if a.endswith(f",{t})")] for run in pairwise for t in range(1, horizon + 1)]
    assert any(len(step) > 1 for step in steps) is parallel


def test_base_text_only_when_linear() -> None:
    assert satisficing.base_text(True) == "mode(linear).\n"
    assert satisficing.base_text(False) == ""
    assert satisficing.base_text(False, exists=True) == "mode(exists).\n"


EXISTS_CASES = [
    (ipc_files("ferry")[0], SMALL / "ferry-2.pddl", 3, True),  # board, then sail (board < sail)
    (ipc_files("blocks")[0], SMALL / "blocks-3.pddl", 3, False),  # every action needs the hand before the step
    (ipc_files("logistics00")[0], SMALL / "logistics-1.pddl", 3, True),  # load-truck/3, then drive-truck/4
    (*ipc_files("miconic-simpleadl"), 2, True),  # conditional effects; stop (who boards, who leaves), then up/down
]
"""(domain, problem, horizon, whether some ∃-step run is not a ∀-step run)."""


@pytest.mark.parametrize(("domain", "problem", "horizon", "more"), EXISTS_CASES,
                         ids=[f"{p.parent.name}-{p.stem}" for _, p, _, _ in EXISTS_CASES])
def test_exists_steps_run_in_the_order_of_their_terms(domain: Path, problem: Path, horizon: int, more: bool) -> None:
    """Oracle: the sequential semantics.  Every ∃-step run, each step's actions put in the order of their
    action terms (as ``decode`` does), is applicable from the initial state and ends in the state of the
    model; every ∀-step run is one of them, and where an action may change what a later one reads, some
    are not ∀-step runs."""
    task = load_task(domain, problem)
    names = compile_program(task, CompileConfig(parallel=True, idle_steps=True)).names
    sem = Semantics(task)
    models = step_models(domain, problem, horizon, linear=False, idle=True, exists=True)
    for occurs, last in models:
        ordered = sorted(occurs, key=lambda s: (s.arguments[1].number, s.arguments[0]))
        plan = m.Plan.sequential([m.PlanStep(*names.decode(s.arguments[0])) for s in ordered])
        sim = sem.simulate(plan, optimistic)
        assert sim.failure is None or sim.failure.kind == "goal", sim.failure
        assert sim.states[-1] == frozenset((n, *args) for n, args in map(names.decode, last))
    exists = {frozenset(str(s) for s in occurs) for occurs, _ in models}
    forall = forall_runs(domain, problem, horizon, linear=False, idle=True)
    assert forall <= exists
    assert (forall != exists) is more


def test_pairs_per_step_counts_each_pair_kind() -> None:
    # 2 adders x 3 deleters, and (2 + 3) changers x 4 readers, over 2 steps; a fluent only read: none
    assert satisficing.pairs_per_step([(2, 3, 4), (0, 0, 7)], 2) == (6 + 20) / 2
    assert satisficing.pairs_per_step([], 0) == 0


@pytest.mark.parametrize(("domain", "form"), [("blocks", "pairs"), ("childsnack-opt14-strips", "linear")])
def test_the_run_names_the_form_it_chose(domain: str, form: str) -> None:
    task = load_task(*ipc_files(domain, "p01"))
    options = SolveOptions(modes=parse_modes([], task), plans=1, satisficing=True)
    r = solve_with(task, KnowledgeBase(task, bind_checks(task)), options, quiet, Deadline(10), DEFAULT)
    assert r.extra["satisficing"]["steps"] == "forall"
    assert r.extra["satisficing"]["interference"] == form
