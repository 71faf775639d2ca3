"""The plan validator (``attachplan validate``): classical validity and every check.

A plan is simulated with the one semantics (:class:`attachplan.semantics.Semantics`)
and the knowledge base as the oracle for check atoms, so the validator agrees
by construction with every planning level.  The first problem along the
plan's history is reported, as VAL does: an unknown action or object, an
inapplicable action (with the unsatisfied part of its precondition, grounded),
a violated ``always`` constraint (with the state index), an unmet goal, or a
check atom that evaluated the wrong way (which check, which arguments, which
step, and the check's refutation when it gave one: docs/api.md#refutations).
With ``classical=True`` check atoms are assumed true (the classical part
alone, which is what other validators see).

Parallel plans (``STEP:`` format) follow ∀-step semantics: besides each
action being applicable in the state where its step starts, no two actions
of one step may interfere — neither may delete what the other adds, and each
must stay applicable after the other alone.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from attachplan import model as m
from attachplan.attachments import KnowledgeBase
from attachplan.printer import formula_text, number_text
from attachplan.semantics import CheckOracle, Failure, Semantics, Simulation, optimistic
from attachplan.task import Task

State = frozenset[m.GroundAtom]


@dataclass(frozen=True)
class Report:
    """The verdict on one plan and the reasons for it."""

    plan: m.Plan
    simulation: Simulation
    failure: Failure | None
    """The first problem (from the simulation or the interference check), None if feasible."""
    detail: str
    """A grounded explanation of the failure ('' when feasible)."""
    cost: float
    general_cost: bool

    @property
    def feasible(self) -> bool:
        return self.failure is None

    def text(self, plan_file: str = "") -> str:
        """A VAL-like report for the terminal."""
        lines = []
        if plan_file:
            lines.append(f"Checking plan: {plan_file}")
        steps = f" in {len(self.plan)} steps" if self.plan.parallel else ""
        lines.append(f"Plan size: {len(self.plan.actions)}{steps}")
        if self.failure is None:
            lines += ["Plan executed successfully - checking goal", "Plan valid"]
            kind = "general" if self.general_cost else "unit"
            lines.append(f"Final value: {number_text(self.cost)} ({kind} cost)")
            return "\n".join(lines) + "\n"
        executed = self.failure.kind == "goal"
        lines.append("Plan executed successfully - checking goal" if executed else "Plan failed to execute")
        lines.append(self.failure.message)
        if self.detail:
            lines.append(self.detail)
        lines.append("Plan invalid")
        return "\n".join(lines) + "\n"


def kb_oracle(kb: KnowledgeBase) -> CheckOracle:
    """Check atoms answered by the knowledge base (evaluated, cached, counted)."""
    return lambda name, args, state: kb.holds(name, args, state)


def validate_plan(task: Task, plan: m.Plan, kb: KnowledgeBase | None = None, classical: bool = False) -> Report:
    """Simulate ``plan`` and explain the first failure; see the module docstring.

    Without a knowledge base (or with ``classical``) check atoms count as true.
    """
    sem = Semantics(task)
    oracle: CheckOracle = optimistic if classical or kb is None else kb_oracle(kb)
    sim = sem.simulate(plan, oracle)
    failure = sim.failure
    if plan.parallel:
        clash = _interference(sem, plan, sim, oracle)
        if clash is not None and (failure is None or clash.step <= failure.step):
            failure = clash
    detail = "" if failure is None else _detail(sem, task, plan, sim, failure, oracle, None if classical else kb)
    cost = sim.cost if task.uses_costs else float(len(plan.actions))
    return Report(plan, sim, failure, detail, cost, task.uses_costs)


# ---------------------------------------------------------------- explanations


def _detail(
    sem: Semantics, task: Task, plan: m.Plan, sim: Simulation, failure: Failure, oracle: CheckOracle,
    kb: KnowledgeBase | None = None,
) -> str:
    """The grounded reason of a failure: unsatisfied precondition / goal / constraint, or the false check."""
    if failure.kind == "check" and failure.check is not None:
        name, args, state = failure.check
        decl = task.checks[name]
        where = _where(plan, sim, failure)
        text = f"Failing check: {name}, arguments ({' '.join(args)}), {where}"
        if decl.reads is not None:
            read = sorted(a for a in state if a[0] in set(decl.reads))
            text += "; read atoms: {" + " ".join("(" + " ".join(a) + ")" for a in read) + "}"
        refuted = None if kb is None else kb.refutation(kb.key(name, args, state))
        if refuted is not None:
            if refuted.args is not None:
                text += "; refutation: " + refuted.text(tuple(p.name for p in decl.params))
            else:
                text += "; refutation: false in every state with " + refuted.text()
        return text
    if failure.kind == "precondition":
        group = plan.steps[failure.step] if failure.step < len(plan.steps) else ()
        state = sim.states[failure.step] if failure.step < len(sim.states) else sim.states[-1]
        for a in group:
            action = task.actions[a.name]
            binding = dict(zip((p.name for p in action.params), a.args))
            if not sem.holds(action.precondition, state, binding, oracle):
                why = _unsatisfied(sem, action.precondition, state, binding, oracle)
                return f"Unsatisfied precondition of {a}: {why}"
    if failure.kind == "goal":
        return "Unsatisfied goal: " + _unsatisfied(sem, task.problem.goal, sim.states[-1], {}, oracle)
    if failure.kind == "constraint":
        state = sim.states[failure.step]
        for c in task.domain.constraints:
            if not sem.holds(c, state, {}, oracle):
                return f"Violated constraint (always {formula_text(c)}): {_unsatisfied(sem, c, state, {}, oracle)}"
    return ""


def _where(plan: m.Plan, sim: Simulation, failure: Failure) -> str:
    if failure.site == "constraint":
        if failure.step == 0:
            return "in the initial state S0"
        done = ", ".join(str(a) for a in plan.steps[failure.step - 1])
        return f"in state S{failure.step} (after step {failure.step}: {done})"
    if failure.site == "goal":
        return f"in the final state S{failure.step}"
    if failure.step < len(plan.steps):
        actions = ", ".join(str(a) for a in plan.steps[failure.step])
        return f"at step {failure.step + 1} ({actions}) in state S{failure.step}"
    return f"in state S{failure.step}"


def _unsatisfied(sem: Semantics, f: m.Formula, state: State, binding: Mapping[str, str], oracle: CheckOracle) -> str:
    """The smallest false part of ``f`` that explains why it is false, grounded."""
    if isinstance(f, m.And):
        for g in f.args:
            if not sem.holds(g, state, binding, oracle):
                return _unsatisfied(sem, g, state, binding, oracle)
    if isinstance(f, m.Forall):
        for b in sem.bindings(f.params, binding):
            if not sem.holds(f.body, state, b, oracle):
                return _unsatisfied(sem, f.body, state, b, oracle)
    return formula_text(substitute(f, binding))


def substitute(f: m.Formula, binding: Mapping[str, str]) -> m.Formula:
    """``f`` with its free variables replaced by the objects of ``binding``."""

    def term(t: m.Term, b: Mapping[str, str]) -> m.Term:
        return m.Obj(b[t.name]) if isinstance(t, m.Var) and t.name in b else t

    def go(g: m.Formula, b: Mapping[str, str]) -> m.Formula:
        if isinstance(g, m.Atom):
            return m.Atom(g.pred, tuple(term(t, b) for t in g.args))
        if isinstance(g, m.Equals):
            return m.Equals(term(g.left, b), term(g.right, b))
        if isinstance(g, m.Not):
            return m.Not(go(g.arg, b))
        if isinstance(g, m.And):
            return m.And(tuple(go(x, b) for x in g.args))
        if isinstance(g, m.Or):
            return m.Or(tuple(go(x, b) for x in g.args))
        if isinstance(g, m.Imply):
            return m.Imply(go(g.left, b), go(g.right, b))
        inner = {k: v for k, v in b.items() if k not in {p.name for p in g.params}}
        return type(g)(g.params, go(g.body, inner))

    return go(f, binding)


# ---------------------------------------------------------------- parallel steps


def _raw_effects(
    sem: Semantics, step: m.PlanStep, state: State, oracle: CheckOracle
) -> tuple[set[m.GroundAtom], set[m.GroundAtom]]:
    """The add and delete sets of a ground action in ``state`` (before resolving conflicts)."""
    action = sem.task.actions[step.name]
    binding = dict(zip((p.name for p in action.params), step.args))
    adds: set[m.GroundAtom] = set()
    dels: set[m.GroundAtom] = set()
    sem._effects(action.effects, binding, state, oracle, adds, dels)  # noqa: SLF001 - the shared semantics
    return adds, dels


def _interference(sem: Semantics, plan: m.Plan, sim: Simulation, oracle: CheckOracle) -> Failure | None:
    """The first parallel step whose actions interfere (∀-step semantics), if any."""
    for t, group in enumerate(plan.steps):
        if t >= len(sim.states) or len(group) < 2:
            continue
        if sim.failure is not None and sim.failure.step <= t:
            return None
        state = sim.states[t]
        effects = [_raw_effects(sem, a, state, oracle) for a in group]
        for i, a in enumerate(group):
            for j, b in enumerate(group):
                if i == j:
                    continue
                clash = effects[i][0] & effects[j][1]
                if clash:
                    atom = "(" + " ".join(sorted(clash)[0]) + ")"
                    message = f"step {t + 1}: {a} adds {atom}, which {b} deletes in the same step"
                    return Failure("interference", t, message)
                after_a = frozenset((state - effects[i][1]) | effects[i][0])
                action = sem.task.actions[b.name]
                binding = dict(zip((p.name for p in action.params), b.args))
                if not sem.holds(action.precondition, after_a, binding, oracle):
                    return Failure(
                        "interference", t, f"step {t + 1}: {b} is not applicable after {a} of the same step"
                    )
    return None
