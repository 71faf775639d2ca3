"""Symmetry breaking for the existence proofs of sequential horizons (issue 16).

In a sequential plan, two adjacent actions ``b; a`` that are *independent*
(neither writes — adds or deletes — a fluent atom the other reads or writes)
can be swapped: ``a; b`` is applicable in the same state, passes through the
other intermediate state and ends in the same state.  Fix a total order on the
ground actions (an id per ground action, given when gringo first grounds it).
Every plan can be sorted by such swaps (each swap removes one inversion) into
a plan of the same length in which no adjacent independent pair is out of
order.  So for deciding *whether* a plan of length h exists it is sound to
forbid ``occurs(b,t-1), occurs(a,t)`` with ``id(a) < id(b)`` and the two
independent.  The backend keeps this constraint behind the external
``sy_on`` while it proves horizons empty; at the first satisfiable horizon
(H*, since existence is preserved) it switches it off before the plans are
enumerated, so ``--plans all`` still gets every plan of length H*.

Soundness needs the swapped plan to be as feasible as the original, which
holds when nothing but preconditions, effect conditions and the goal is read:
:func:`reason_off` refuses domains with ``always`` constraints or
state-dependent checks (they read the intermediate state that a swap
changes), post levels (``filt``/``repl`` enumerate candidates, not plans),
and parallel plans.  Pure checks do not depend on the state, so a swap keeps
their instances.  Conditional effects are handled by counting the
atoms of every effect condition as read: then neither action's conditions
change under the swap, so both produce the same effects.

Encoding: for every pair of ground actions a, b of steps t and t-1 with
id(a) < id(b) and the two independent, the clause
``:- sy_on, occurs(a,t), occurs(b,t-1)``, added through clingo's backend
after gringo has grounded step t (binary clauses once ``sy_on`` is set, so
choosing an action at once excludes every later-ordered independent action
before it).  Any subset of these clauses is sound too (a swap still lowers
the number of inversions), so their number is capped (:data:`MAX_CLAUSES`).
Independence is computed on the ground actions: reads are the fluent atoms
of the precondition and of every effect condition, writes the add and delete
effects; an atom with a quantified variable stands for its whole predicate.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import clingo

from attachplan import model as m
from attachplan.asp.names import NameMap
from attachplan.solving import SolveOptions
from attachplan.task import Task

SWITCH = clingo.Function("sy_on")
MAX_CLAUSES = 2_000_000
"""At most this many symmetry clauses per control (they are a sound subset whatever their number)."""


def reason_off(task: Task, options: SolveOptions) -> str | None:
    """Why symmetry breaking would be unsound for this run; None if it is sound."""
    if options.parallel:
        return "parallel plans"
    if task.domain.constraints:
        return "always constraints read intermediate states"
    if any(d.state_dependent for d in task.checks.values()):
        return "a state-dependent check reads intermediate states"
    if options.post_level is not None:
        return f"post level {options.post_level} enumerates candidates"
    return None


@dataclass(frozen=True)
class Touch:
    """What a ground action reads and writes: ground atoms, and predicates touched as a whole."""

    reads: frozenset[m.GroundAtom]
    reads_any: frozenset[str]
    writes: frozenset[m.GroundAtom]
    writes_any: frozenset[str]


def _hits(atoms: frozenset[m.GroundAtom], anys: frozenset[str], other: Touch, with_writes: bool) -> bool:
    """Whether atoms/anys (writes of one action) meet the reads (and writes) of ``other``."""
    o_atoms = other.reads | other.writes if with_writes else other.reads
    o_anys = other.reads_any | other.writes_any if with_writes else other.reads_any
    if not atoms.isdisjoint(o_atoms) or not anys.isdisjoint(o_anys):
        return True
    return any(a[0] in o_anys for a in atoms) or any(a[0] in anys for a in o_atoms)


def independent(x: Touch, y: Touch) -> bool:
    """Neither writes what the other reads or writes (so ``x; y`` and ``y; x`` do the same)."""
    return not _hits(x.writes, x.writes_any, y, True) and not _hits(y.writes, y.writes_any, x, False)


class _Collector:
    def __init__(self, task: Task, binding: dict[str, str]):
        self.fluents = task.fluent_predicates
        self.binding = binding
        self.reads: set[m.GroundAtom] = set()
        self.reads_any: set[str] = set()
        self.writes: set[m.GroundAtom] = set()
        self.writes_any: set[str] = set()

    def ground(self, a: m.Atom, bound: frozenset[str]) -> m.GroundAtom | None:
        args: list[str] = []
        for t in a.args:
            if isinstance(t, m.Var):
                if t.name in bound or t.name not in self.binding:
                    return None
                args.append(self.binding[t.name])
            else:
                args.append(t.name)
        return (a.pred, *args)

    def formula(self, f: m.Formula, bound: frozenset[str]) -> None:
        if isinstance(f, m.Atom):
            if f.pred in self.fluents:
                g = self.ground(f, bound)
                if g is None:
                    self.reads_any.add(f.pred)
                else:
                    self.reads.add(g)
        elif isinstance(f, m.Not):
            self.formula(f.arg, bound)
        elif isinstance(f, (m.And, m.Or)):
            for h in f.args:
                self.formula(h, bound)
        elif isinstance(f, m.Imply):
            self.formula(f.left, bound)
            self.formula(f.right, bound)
        elif isinstance(f, (m.Exists, m.Forall)):
            self.formula(f.body, bound | {p.name for p in f.params})

    def effects(self, effects: tuple[m.Effect, ...], bound: frozenset[str]) -> None:
        for e in effects:
            if isinstance(e, m.Literal):
                g = self.ground(e.atom, bound)
                if g is None:
                    self.writes_any.add(e.atom.pred)
                else:
                    self.writes.add(g)
            elif isinstance(e, m.When):
                self.formula(e.condition, bound)
                self.effects(e.effects, bound)
            elif isinstance(e, m.ForallEffect):
                self.effects(e.effects, bound | {p.name for p in e.params})


def touch(task: Task, name: str, args: tuple[str, ...]) -> Touch:
    """The reads and writes of the ground action ``name(args)``."""
    action = task.actions[name]
    c = _Collector(task, {p.name: a for p, a in zip(action.params, args)})
    c.formula(action.precondition, frozenset())
    c.effects(action.effects, frozenset())
    return Touch(frozenset(c.reads), frozenset(c.reads_any), frozenset(c.writes), frozenset(c.writes_any))


@dataclass
class Symmetry:
    """The symmetry-breaking clauses of one control, and the ids of its ground actions."""

    task: Task
    names: NameMap
    ids: dict[clingo.Symbol, int] = field(default_factory=dict)
    touches: dict[clingo.Symbol, Touch] = field(default_factory=dict)
    later: dict[clingo.Symbol, list[clingo.Symbol]] = field(default_factory=dict)
    """action -> the independent actions with a higher id."""
    on: bool = True
    clauses: int = 0
    ground_s: float = 0.0

    def text(self) -> str:
        return "#program sy_base.\n#external sy_on.\n"

    def _add_action(self, action: clingo.Symbol) -> None:
        name, args = self.names.decode(action)
        mine = touch(self.task, name, args)
        self.later[action] = []
        for other, theirs in self.touches.items():
            if independent(mine, theirs):
                self.later[other].append(action)  # the newcomer has the highest id
        self.ids[action] = len(self.ids)
        self.touches[action] = mine

    def ground_step(self, ctl: clingo.Control, t: int) -> None:
        """After step ``t`` is grounded: ids for its new actions, then the step's clauses."""
        started = time.perf_counter()
        if t == 0:
            ctl.ground([("sy_base", [])])
            ctl.assign_external(SWITCH, self.on)
            self.ground_s += time.perf_counter() - started
            return
        steps: dict[int, dict[clingo.Symbol, int]] = {t: {}, t - 1: {}}
        for atom in ctl.symbolic_atoms.by_signature("occurs", 2):
            action, step = atom.symbol.arguments
            if step.number in steps and atom.literal != 0:
                steps[step.number][action] = atom.literal
        for action in steps[t]:
            if action not in self.ids:
                self._add_action(action)
        switch = ctl.symbolic_atoms[SWITCH]
        assert switch is not None
        on = switch.literal
        now, before = steps[t], steps[t - 1]
        with ctl.backend() as backend:
            for a, la in now.items():
                for b in self.later[a]:
                    lb = before.get(b)
                    if lb is not None and self.clauses < MAX_CLAUSES:
                        backend.add_rule([], [on, la, lb])
                        self.clauses += 1
        self.ground_s += time.perf_counter() - started
    def switch_off(self, ctl: clingo.Control) -> None:
        """From now on every plan counts (the satisfiable horizon)."""
        if self.on:
            self.on = False
            ctl.assign_external(SWITCH, False)
