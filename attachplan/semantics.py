"""The one semantics of plans and checks (docs/levels.md), on ground states.

A state is the frozenset of its true fluent atoms; static facts live in the
task.  :class:`Semantics` evaluates formulas under a variable binding, with
check atoms answered by a callback (normally the knowledge base), applies
actions (conditional effects evaluated in the old state; an atom both added
and deleted ends up true, as in Fast Downward), and simulates plans along
their history S0 ... Sn: preconditions and their checks in the state where the
action is applied, ``always`` constraints in every state, the goal in Sn.
The validator, the post-checking levels and the search backend all use it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field

from attachplan import model as m
from attachplan.task import Task

State = frozenset[m.GroundAtom]
CheckOracle = Callable[[str, tuple[str, ...], State], bool]
"""``oracle(check, args, state) -> bool``: the real (or assumed) value of a check atom."""


@dataclass(frozen=True)
class Failure:
    """Why a plan is not feasible: the first problem along its history."""

    kind: str
    """``unknown-action`` | ``precondition`` | ``check`` | ``constraint`` | ``goal``."""
    step: int
    """Index of the failing action (0-based), or of the state (constraint/goal)."""
    message: str
    check: tuple[str, tuple[str, ...], State] | None = None
    """For kind ``check``: the failing check instance (name, args, state)."""
    site: str = ""
    """Where the failure happened: ``precondition`` | ``constraint`` | ``goal`` (for a check, where the check
    was needed), or the kind itself."""


@dataclass
class Simulation:
    """The result of simulating a plan: its history, cost, and first failure."""

    states: list[State] = field(default_factory=list)
    cost: float = 0.0
    failure: Failure | None = None
    checks_used: list[tuple[str, tuple[str, ...], State, bool]] = field(default_factory=list)
    """Every check atom evaluated, in order: (name, args, state, value)."""

    @property
    def ok(self) -> bool:
        return self.failure is None


class Semantics:
    """Ground evaluation of one task's formulas and actions."""

    def __init__(self, task: Task):
        self.task = task
        self.static = task.static_facts
        self.fluents = task.fluent_predicates

    # -- formulas
    def holds(
        self,
        f: m.Formula,
        state: State,
        binding: Mapping[str, str],
        oracle: CheckOracle,
    ) -> bool:
        """Truth of ``f`` in ``state`` with variables bound by ``binding``."""
        if isinstance(f, m.Atom):
            args = tuple(binding[t.name] if isinstance(t, m.Var) else t.name for t in f.args)
            if f.pred in self.task.checks:
                return oracle(f.pred, args, state)
            atom = (f.pred, *args)
            return atom in state if f.pred in self.fluents else atom in self.static
        if isinstance(f, m.Equals):
            return self._term(f.left, binding) == self._term(f.right, binding)
        if isinstance(f, m.Not):
            return not self.holds(f.arg, state, binding, oracle)
        if isinstance(f, m.And):
            return all(self.holds(g, state, binding, oracle) for g in f.args)
        if isinstance(f, m.Or):
            return any(self.holds(g, state, binding, oracle) for g in f.args)
        if isinstance(f, m.Imply):
            return not self.holds(f.left, state, binding, oracle) or self.holds(f.right, state, binding, oracle)
        if isinstance(f, m.Exists):
            return any(self.holds(f.body, state, b, oracle) for b in self.bindings(f.params, binding))
        if isinstance(f, m.Forall):
            return all(self.holds(f.body, state, b, oracle) for b in self.bindings(f.params, binding))
        raise TypeError(f"not a formula: {f!r}")

    @staticmethod
    def _term(t: m.Term, binding: Mapping[str, str]) -> str:
        return binding[t.name] if isinstance(t, m.Var) else t.name

    def bindings(self, params: tuple[m.Typed, ...], base: Mapping[str, str]) -> Iterable[dict[str, str]]:
        """Every extension of ``base`` binding ``params`` to objects of their types."""
        results: list[dict[str, str]] = [dict(base)]
        for p in params:
            objs = self.task.objects_of(p.types)
            results = [{**b, p.name: o} for b in results for o in objs]
        return results

    # -- effects
    def apply(self, action: m.Action, args: tuple[str, ...], state: State, oracle: CheckOracle) -> tuple[State, float]:
        """The successor state and the cost of applying a ground action."""
        binding = dict(zip((p.name for p in action.params), args))
        adds: set[m.GroundAtom] = set()
        dels: set[m.GroundAtom] = set()
        cost = self._effects(action.effects, binding, state, oracle, adds, dels)
        return frozenset((state - dels) | adds), cost

    def _effects(
        self,
        effects: tuple[m.Effect, ...],
        binding: Mapping[str, str],
        state: State,
        oracle: CheckOracle,
        adds: set[m.GroundAtom],
        dels: set[m.GroundAtom],
    ) -> float:
        cost = 0.0
        for e in effects:
            if isinstance(e, m.Literal):
                atom = (e.atom.pred, *(self._term(t, binding) for t in e.atom.args))
                (adds if e.positive else dels).add(atom)
            elif isinstance(e, m.When):
                if self.holds(e.condition, state, binding, oracle):
                    cost += self._effects(e.effects, binding, state, oracle, adds, dels)
            elif isinstance(e, m.ForallEffect):
                for b in self.bindings(e.params, binding):
                    cost += self._effects(e.effects, b, state, oracle, adds, dels)
            elif isinstance(e, m.Increase):
                cost += self.amount(e.amount, binding)
        return cost

    def amount(self, e: m.NumExpr, binding: Mapping[str, str]) -> float:
        if isinstance(e, m.Number):
            return e.value
        return self.task.values.get((e.name, *(self._term(t, binding) for t in e.args)), 0.0)

    # -- plans
    def simulate(self, plan: m.Plan, oracle: CheckOracle, stop_at_failure: bool = True) -> Simulation:
        """Walk a plan's history, recording states, cost, and the first failure.

        ``oracle`` gives check values; the simulation wraps it to record every
        check atom it evaluates, and the failing instance when a check is what
        made a precondition, constraint or goal false.
        """
        sim = Simulation()
        record = _Recorder(oracle, sim)
        state: State = self.task.fluent_init
        sim.states.append(state)
        if not self._constraints_hold(state, record, sim, 0):
            return sim
        for t, group in enumerate(plan.steps):
            successors: list[tuple[State, float]] = []
            for step in group:
                action = self.task.actions.get(step.name)
                if action is None or len(step.args) != len(action.params):
                    sim.failure = Failure("unknown-action", t, f"step {t + 1}: unknown action {step}")
                    return sim
                bad = self._bad_argument(action, step)
                if bad:
                    sim.failure = Failure("unknown-action", t, f"step {t + 1}: {step}: {bad}")
                    return sim
                binding = dict(zip((p.name for p in action.params), step.args))
                record.reset()
                if not self.holds(action.precondition, state, binding, record):
                    sim.failure = self._explain(record, t, f"step {t + 1}: {step} is not applicable", "precondition")
                    return sim
                successors.append(self.apply(action, step.args, state, record))
            state = self._combine(state, successors) if plan.parallel else successors[0][0]
            sim.cost += sum(c for _, c in successors)
            sim.states.append(state)
            if not self._constraints_hold(state, record, sim, t + 1):
                return sim
        record.reset()
        if not self.holds(self.task.problem.goal, state, {}, record):
            sim.failure = self._explain(record, len(plan.steps), "the goal does not hold in the final state", "goal")
        return sim

    def _bad_argument(self, action: m.Action, step: m.PlanStep) -> str:
        for p, a in zip(action.params, step.args):
            types = self.task.object_types.get(a)
            if types is None:
                return f"unknown object '{a}'"
            if not any(self.task.info.is_subtype(t, p.types) for t in types):
                return f"object '{a}' does not have type {'/'.join(p.types)} of {p.name}"
        return ""

    @staticmethod
    def _combine(state: State, successors: list[tuple[State, float]]) -> State:
        adds: set[m.GroundAtom] = set()
        dels: set[m.GroundAtom] = set()
        for s, _ in successors:
            adds |= s - state
            dels |= state - s
        return frozenset((state - dels) | adds)

    def _constraints_hold(self, state: State, record: _Recorder, sim: Simulation, index: int) -> bool:
        for c in self.task.domain.constraints:
            record.reset()
            if not self.holds(c, state, {}, record):
                sim.failure = self._explain(record, index, f"state constraint violated in state S{index}", "constraint")
                return False
        return True

    @staticmethod
    def _explain(record: _Recorder, index: int, message: str, kind: str) -> Failure:
        false_checks = [c for c in record.current if not c[3]]
        if false_checks:
            name, args, state, _ = false_checks[-1]
            text = "(" + " ".join((name, *args)) + ")"
            return Failure("check", index, f"{message}: check {text} is false", (name, args, state), site=kind)
        return Failure(kind, index, message, site=kind)


class _Recorder:
    """An oracle wrapper that records the check atoms evaluated."""

    def __init__(self, oracle: CheckOracle, sim: Simulation):
        self.oracle, self.sim = oracle, sim
        self.current: list[tuple[str, tuple[str, ...], State, bool]] = []

    def reset(self) -> None:
        self.current = []

    def __call__(self, name: str, args: tuple[str, ...], state: State) -> bool:
        value = self.oracle(name, args, state)
        entry = (name, args, state, value)
        self.current.append(entry)
        self.sim.checks_used.append(entry)
        return value


def failure_cause(failure: Failure) -> str:
    """A candidate's infeasibility cause for statistics: the failing check's
    name, or the failure kind (``precondition``, ``goal``, ...) if no check
    was false."""
    return failure.check[0] if failure.check is not None else failure.kind


def optimistic(name: str, args: tuple[str, ...], state: State) -> bool:
    """The oracle of the classical part: every check atom true."""
    return True
