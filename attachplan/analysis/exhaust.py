"""Every reachable state with the real checks, breadth first and in slices: no plan, or the shortest length.

A *feasible* plan (docs/levels.md) is a sequence of ground actions whose
preconditions, ``always`` constraints (in every state, the initial one too)
and goal hold with every check at its real value.  Two analyses answer
questions about all of them, on the ground operators of
:func:`attachplan.grounding.ground` and a check-value function (no clingo, no
backend):

1. :func:`relaxed_reachable`: the delete relaxation with the real values of
   the pure checks (state-dependent checks and negative literals optimistic).
   If it does not reach the goal, no plan exists at all.
2. :class:`Exhaust`: breadth-first search by layers with duplicate detection,
   the checks evaluated in each state.  When layer d is complete and no state
   in it or above satisfies the goal, no plan has d steps or fewer
   (:attr:`Exhaust.complete`); when the next layer is empty, no plan exists
   (:attr:`Exhaust.no_plan`); a goal state first generated at depth d gives a
   shortest feasible plan (:attr:`Exhaust.plan`).  It then completes layer d:
   :meth:`Exhaust.on_path` gives, per step, the states of *every* shortest
   feasible plan.  It stops at ``max_states`` (``status`` ``too-large``).

Why the layers hold every shortest plan: in a feasible plan of length d, the
state after t steps is first generated at depth exactly t.  Not later (it is
reached in t steps), and not earlier: from a state reached in fewer steps the
plan's remaining d - t steps would make a feasible plan shorter than d (a
check reads only its arguments and the current state, so the suffix stays
feasible).  Each step of the plan is an edge between two consecutive layers,
and every such edge is recorded.

:meth:`Exhaust.steps` is a generator that yields every few expansions, so
that a caller can run it in slices of its own thread's time (check functions
need not be thread-safe).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

from attachplan import model as m
from attachplan.grounding import (
    GTRUE,
    GAnd,
    GCheck,
    GFormula,
    GLit,
    GOr,
    Grounding,
    GroundOperator,
    GroundState,
    Test,
    compiled,
)

CheckValue = Callable[[GCheck, GroundState], bool]
"""The real value of a check atom (polarity aside) in a state (the state is ignored for pure checks)."""

YIELD_EVERY = 32
"""Expansions between two yields of :meth:`Exhaust.steps`."""


def relaxed_reachable(g: Grounding, init: GroundState, pure: frozenset[str], value: CheckValue) -> bool:
    """Whether the goal holds in the delete relaxation from ``init``, the pure checks (``pure``) at their
    real values and everything else optimistic (a sound test: False means no plan exists)."""
    reached = set(init)
    empty: GroundState = frozenset()

    def ok(f: GFormula) -> bool:  # optimistic truth in the relaxation
        if isinstance(f, GLit):
            return not f.positive or f.atom in reached
        if isinstance(f, GCheck):
            return f.name not in pure or value(f, empty) == f.positive
        if isinstance(f, GAnd):
            return all(ok(x) for x in f.args)
        assert isinstance(f, GOr)
        return any(ok(x) for x in f.args)

    todo = list(g.operators)
    changed = True
    while changed:
        changed = False
        rest: list[GroundOperator] = []
        for op in todo:
            if op.pre_pos <= reached and all(ok(c) for c in op.pre_checks) and all(ok(r) for r in op.pre_rest):
                done = True
                for e in op.effects:
                    if ok(e.condition):
                        new = e.adds - reached
                        if new:
                            reached |= new
                            changed = True
                    else:
                        done = False  # a condition may become true later
                if not done:
                    rest.append(op)
            else:
                rest.append(op)
        todo = rest
    return ok(g.goal)


@dataclass
class Exhaust:
    """Breadth-first search of the reachable states with the real checks (see the module's docstring)."""

    grounding: Grounding
    init: GroundState
    value: CheckValue
    max_states: int = 50_000
    status: str = "running"
    """``running``, ``no-plan`` (every reachable state seen, none a goal state), ``plan`` (a shortest feasible
    plan found and its layer complete), ``too-large`` (``max_states`` reached first)."""
    complete: int = -1
    """No feasible plan has this many steps or fewer (-1: nothing known yet)."""
    plan: tuple[m.PlanStep, ...] | None = None
    """A shortest feasible plan (status ``plan``)."""
    states: int = 0
    """States generated (distinct)."""
    depth: int = 0
    """The layer being expanded."""
    goals: list[GroundState] = field(default_factory=list)
    """The goal states of the plan's layer, once it is complete (status ``plan``)."""
    _parent: dict[GroundState, tuple[GroundState, GroundOperator] | None] = field(default_factory=dict)
    _depth: dict[GroundState, int] = field(default_factory=dict)
    """The depth of every generated state whose constraints hold."""
    _into: dict[GroundState, list[tuple[GroundState, GroundOperator]]] = field(default_factory=dict)
    """Per state of depth t > 0: every edge into it from depth t - 1."""

    @property
    def no_plan(self) -> bool:
        return self.status == "no-plan"

    @property
    def done(self) -> bool:
        return self.status != "running"

    def __post_init__(self) -> None:
        self._constraints = compiled(GAnd(self.grounding.constraints))
        self._goal_test = compiled(self.grounding.goal)

    def _ok(self, state: GroundState) -> bool:
        return self._constraints(state, self.value)

    def _goal(self, state: GroundState) -> bool:
        return self._goal_test(state, self.value)

    def steps(self) -> Iterator[None]:
        """Run the search, yielding every :data:`YIELD_EVERY` expansions until it is done."""
        g, value = self.grounding, self.value
        init = self.init
        self._parent[init] = None
        self.states = 1
        if not self._ok(init):
            self.status = "no-plan"
            return
        self._depth[init] = 0
        if self._goal(init):
            self._found(init)
            self.goals = [init]
            self.status = "plan"
            return
        self.complete = 0
        frontier = [init]
        count = 0
        candidates = _Candidates(g.operators)
        into, depth_of = self._into, self._depth
        while frontier:
            layer: list[GroundState] = []
            below = self.depth + 1
            for state in frontier:
                for op in candidates(state):
                    succ = op.successor(state, value)
                    if succ is None:
                        continue
                    if succ in self._parent:
                        if depth_of.get(succ) == below:  # another edge into the next layer
                            into[succ].append((state, op.operator))
                        continue
                    self._parent[succ] = (state, op.operator)
                    self.states += 1
                    if self._ok(succ):  # (else a dead state, its constraints fail: remembered, never expanded)
                        depth_of[succ] = below
                        into[succ] = [(state, op.operator)]
                        if self._goal(succ):
                            if self.plan is None:
                                self._found(succ)
                            self.goals.append(succ)
                        else:
                            layer.append(succ)
                    if self.states >= self.max_states:
                        self.status = "too-large"
                        return
                count += 1
                if count % YIELD_EVERY == 0:
                    yield
            if self.goals:
                self.status = "plan"
                return
            self.depth += 1
            self.complete = self.depth
            frontier = layer
        self.status = "no-plan"

    def on_path(self) -> tuple[list[set[GroundState]], list[set[GroundOperator]]] | None:
        """Status ``plan`` (the goal layer complete): per step t = 0..d, the states after t steps of the
        shortest feasible plans, and per step t = 1..d (index t - 1) the operators of their t-th step; every
        shortest feasible plan passes through exactly these (see the module's docstring)."""
        if self.status != "plan" or self.plan is None:
            return None
        d = len(self.plan)
        states: list[set[GroundState]] = [set() for _ in range(d + 1)]
        ops: list[set[GroundOperator]] = [set() for _ in range(d)]
        states[d] = set(self.goals)
        for t in range(d, 0, -1):
            for s in states[t]:
                for parent, op in self._into[s]:
                    states[t - 1].add(parent)
                    ops[t - 1].add(op)
        return states, ops

    def _found(self, state: GroundState) -> None:
        steps: list[m.PlanStep] = []
        link = self._parent[state]
        while link is not None:
            state, op = link
            steps.append(m.PlanStep(op.action.name, op.action.args))
            link = self._parent[state]
        self.plan = tuple(reversed(steps))
        self.complete = len(self.plan) - 1


class _Candidates:
    """The operators whose positive precondition may hold in a state, in the grounding's order.

    Each operator with a positive precondition is filed under one of its atoms, the one that the fewest
    operators need (the most specific: a leg's cell rather than the centre of mass's); a state's candidates
    are those filed under its atoms, plus the operators with no positive precondition.  Legged p21: about
    1 % of the 6 900 operators per state instead of all of them.
    """

    def __init__(self, operators: tuple[GroundOperator, ...]):
        need: dict[m.GroundAtom, int] = {}
        for op in operators:
            for a in op.pre_pos:
                need[a] = need.get(a, 0) + 1
        self.free = [i for i, op in enumerate(operators) if not op.pre_pos]
        self.filed: dict[m.GroundAtom, list[int]] = {}
        for i, op in enumerate(operators):
            if op.pre_pos:
                self.filed.setdefault(min(op.pre_pos, key=lambda a: (need[a], a)), []).append(i)
        self.operators = [_Op(op) for op in operators]

    def __call__(self, state: GroundState) -> list[_Op]:
        found = list(self.free)
        for a in state:
            found += self.filed.get(a, ())
        found.sort()
        return [self.operators[i] for i in found]


class _Op:
    """A ground operator with its formulas compiled (:func:`attachplan.grounding.compiled`)."""

    __slots__ = ("operator", "pos", "neg", "_rest", "checks", "_effects")

    def __init__(self, op: GroundOperator):
        self.operator = op
        self.pos, self.neg = op.pre_pos, op.pre_neg
        self.checks = op.pre_checks
        self._rest: Test | None = None
        self._effects: list[tuple[Test | None, frozenset[m.GroundAtom], frozenset[m.GroundAtom]]] | None = None
        """Compiled when first needed (most operators never are: their atoms are never all true)."""

    def successor(self, state: GroundState, value: CheckValue) -> GroundState | None:
        """The state after this operator (conditions in the old state), None where it is not applicable
        (the classical part first, the checks last, as :func:`attachplan.grounding.applicable`)."""
        if not self.pos <= state or not self.neg.isdisjoint(state):
            return None
        if self._effects is None:
            op = self.operator
            self._rest = compiled(GAnd(op.pre_rest))
            self._effects = [(None if e.condition == GTRUE else compiled(e.condition), e.adds, e.dels)
                             for e in op.effects]
        if self._rest is not None and not self._rest(state, value):
            return None
        if not all(value(c, state) == c.positive for c in self.checks):
            return None
        adds: set[m.GroundAtom] = set()
        dels: set[m.GroundAtom] = set()
        for condition, a, d in self._effects:
            if condition is None or condition(state, value):
                adds |= a
                dels |= d
        return (state - dels) | adds
