"""Rintanen's planning heuristic as a clingo decision heuristic (``decide`` of a propagator).

J. Rintanen, "Planning as satisfiability: Heuristics", Artificial Intelligence 193 (2012), the
heuristic of Madagascar M/Mp; docs/satisficing.md#rintanens-planning-heuristic has the measurements.

At every decision of the solver, :meth:`PlanningHeuristic.decide` walks the goal literals of the
queried horizon H backwards in time, in a fixed order (the goal's conjuncts, then the subgoals in
the order they are found: a FIFO queue):

- for a (sub)goal ``f`` at state t it looks at steps s = t, t-1, ..., 1: if an action adding ``f``
  occurs at step s (it is true in the assignment), ``f`` is supported there, and that action's
  preconditions become subgoals at state s-1 (backward chaining through the chosen actions);
- otherwise, if ``holds(f,s-1)`` is false, ``f`` must be made true at step s: the first achiever
  of ``f`` whose ``occurs(A,s)`` is unassigned is a candidate decision (decided true);
- otherwise (``holds(f,s-1)`` true or unassigned) it goes one step back; at state 0 the initial
  state decides.

``first`` (Rintanen's basic variant) decides the first candidate found; ``random`` collects up to
:data:`CANDIDATES` candidates and decides one chosen at random (per thread, seeded), as Mp does.
When every goal is supported (no candidate), the solver's own choice (``fallback``) is used.

It only chooses decisions and adds no clause or watch, so it cannot change which models (plans)
exist: every plan set is the same with and without it.  The achievers (unconditional and
conditional add effects) and preconditions (top-level positive fluent literals) of the ground
actions come from :func:`attachplan.asp.distance.ground_action`, for every ``occurs(A,t)`` atom the
grounder produced; the solver literals of ``occurs``, ``holds`` and ``add`` are read in ``init``
(once per solve call) into per-fluent and per-action arrays indexed by time, decoding only the atoms
grounded since the last call (:class:`_Scan`; :meth:`PlanningHeuristic.register` starts anew on a
new control).  ``add(F,t)`` is true
whenever an achiever of F occurs at t (the encoding derives it), so a step whose ``add`` atom is
not true needs no scan of the achievers.
"""

from __future__ import annotations

import itertools
import random
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import clingo

from attachplan import model as m
from attachplan.asp.distance import ground_action
from attachplan.asp.names import NameMap
from attachplan.asp.truth import FALSE, FREE, TRUE, reader
from attachplan.groups import conjuncts
from attachplan.task import Task

VARIANTS = ("first", "random", "latest")
CANDIDATES = 40
"""``random``: at most this many candidate actions are collected per decision (as in Mp)."""


@dataclass
class _Tables:
    """The per-solve-call arrays (solver literals; 0: the atom does not exist, i.e. it is false)."""

    horizon: int = 0
    goals: list[int] = field(default_factory=list)
    """Fluent indices of the goal's top-level positive atoms, in the goal's order."""
    holds: list[list[int]] = field(default_factory=list)
    """Fluent -> [literal of holds(F,t) for t = 0..H]."""
    add: list[list[int]] = field(default_factory=list)
    """Fluent -> [literal of add(F,s) for s = 0..H] (index 0 unused)."""
    achievers: list[list[int]] = field(default_factory=list)
    """Fluent -> the actions adding it."""
    occ: list[list[int]] = field(default_factory=list)
    """Action -> [literal of occurs(A,s) for s = 0..H] (index 0 unused)."""
    pre: list[list[int]] = field(default_factory=list)
    """Action -> its precondition fluents."""


@dataclass
class _Scan:
    """What :meth:`PlanningHeuristic.init` read of one control's symbolic atoms (program literals, which a
    control keeps), so that the next solve call reads only the atoms grounded since."""

    read: dict[str, int] = field(default_factory=lambda: {"holds": 0, "add": 0, "occurs": 0})
    """Per signature: how many of its atoms were read."""
    fluents: dict[clingo.Symbol, int] = field(default_factory=dict)
    holds: list[tuple[int, int, int]] = field(default_factory=list)
    """(fluent, t, program literal) of the ``holds`` atoms."""
    add: list[tuple[int, int, int]] = field(default_factory=list)
    occ: list[tuple[int, int, int]] = field(default_factory=list)
    """(action, s, program literal) of the ``occurs`` atoms."""
    actions: dict[clingo.Symbol, int] = field(default_factory=dict)
    pre: list[list[int]] = field(default_factory=list)
    """Action -> its precondition fluents."""
    achievers: list[list[int]] = field(default_factory=list)
    """Fluent -> the actions adding it."""
    pending: list[tuple[clingo.Symbol, int]] = field(default_factory=list)
    """``occurs`` atoms of actions with a precondition fluent not read yet."""


class PlanningHeuristic(clingo.Propagator):
    """Rintanen's heuristic; register it with ``register_propagator`` and set :attr:`horizon` before solving."""

    def __init__(self, task: Task, names: NameMap, variant: str = "first", seed: int = 1):
        if variant not in VARIANTS:
            raise ValueError(f"unknown planning heuristic variant {variant!r}")
        self.task, self.names, self.variant, self.seed = task, names, variant, seed
        self.horizon = 0
        """The queried horizon of the next solve call (the goal's state)."""
        self.tables = _Tables()
        self._scan = _Scan()
        self._actions: dict[clingo.Symbol, tuple[list[clingo.Symbol], list[clingo.Symbol]] | None] = {}
        """Action term -> (precondition fluent terms, added fluent terms), computed once per action."""
        self._goal_terms = self._goals()
        self._rngs: list[random.Random] = [random.Random(seed)]
        self.seconds = {"init": 0.0, "decide": 0.0}
        self.calls = {"init": 0, "decide": 0, "decided": 0}
        """decide: calls; decided: calls that returned the heuristic's own literal (not the fallback)."""

    # ---------------------------------------------------------------- figures
    def timing(self) -> dict[str, float]:
        out = {f"{k}_s": round(v, 4) for k, v in self.seconds.items()}
        out.update({f"{k}_calls": float(v) for k, v in self.calls.items()})
        return out

    # ---------------------------------------------------------------- init
    def _goals(self) -> list[clingo.Symbol]:
        out: list[clingo.Symbol] = []
        for c in conjuncts(self.task.problem.goal):
            if isinstance(c, m.Atom) and c.pred in self.task.fluent_predicates and \
                    not any(isinstance(t, m.Var) for t in c.args):
                out.append(self.names.term(c.pred, tuple(t.name for t in c.args)))
        return out

    def _action(self, a: clingo.Symbol) -> tuple[list[clingo.Symbol], list[clingo.Symbol]]:
        known = self._actions.get(a)
        if known is None:
            name, args = self.names.decode(a)
            g = ground_action(self.task, name, args)
            known = ([self.names.term(x[0], x[1:]) for x in sorted(g.required)],
                     [self.names.term(x[0], x[1:]) for x in sorted(g.adds | g.cond_adds)])
            self._actions[a] = known
        return known

    def init(self, init: clingo.PropagateInit) -> None:
        started = time.perf_counter()
        try:
            self._init(init)
        finally:
            self.seconds["init"] += time.perf_counter() - started
            self.calls["init"] += 1

    def register(self, ctl: clingo.Control) -> None:
        """Register on a new control: what :meth:`init` read of another control's atoms is dropped."""
        self._scan = _Scan()
        ctl.register_propagator(self)

    def _init(self, init: clingo.PropagateInit) -> None:
        horizon = self.horizon
        sc = self._scan
        self._read(init.symbolic_atoms, sc)
        tb = _Tables(horizon)
        lit = init.solver_literal
        nf = len(sc.fluents)
        tb.holds = [[0] * (horizon + 1) for _ in range(nf)]
        tb.add = [[0] * (horizon + 1) for _ in range(nf)]
        for f, t, pl in sc.holds:
            if t <= horizon:
                tb.holds[f][t] = lit(pl)
        for f, t, pl in sc.add:
            if 0 < t <= horizon:
                tb.add[f][t] = lit(pl)
        tb.occ = [[0] * (horizon + 1) for _ in sc.pre]
        for a, t, pl in sc.occ:
            if 0 < t <= horizon:
                tb.occ[a][t] = lit(pl)
        tb.pre = sc.pre
        tb.achievers = sc.achievers
        tb.goals = [sc.fluents[g] for g in self._goal_terms if g in sc.fluents]
        self.tables = tb
        n = init.number_of_threads
        self._rngs = [random.Random(self.seed + k) for k in range(n)]

    def _read(self, sa: clingo.SymbolicAtoms, sc: _Scan) -> None:
        """Read the ``holds``, ``add`` and ``occurs`` atoms grounded since the last call into ``sc``.

        A signature's atoms come in the order they were grounded, the earlier ones first and unchanged
        (a step's atoms are complete once it is grounded), so only the atoms after the ones already read
        are decoded: on grid p01 (∀-step horizons 9 to 32) reading every atom again took 8.7 s of 25.
        """
        fluents = sc.fluents

        def index(f: clingo.Symbol) -> int:
            i = fluents.get(f)
            if i is None:
                i = fluents[f] = len(sc.achievers)
                sc.achievers.append([])
            return i

        for atom in itertools.islice(sa.by_signature("holds", 2), sc.read["holds"], None):
            sc.read["holds"] += 1
            if atom.literal != 0 or atom.is_fact:
                f, ts = atom.symbol.arguments
                sc.holds.append((index(f), ts.number, atom.literal))
        for atom in itertools.islice(sa.by_signature("add", 2), sc.read["add"], None):
            sc.read["add"] += 1
            if atom.literal != 0 or atom.is_fact:
                f, ts = atom.symbol.arguments
                if f in fluents:
                    sc.add.append((fluents[f], ts.number, atom.literal))
        pending, sc.pending = sc.pending, []
        for atom in itertools.islice(sa.by_signature("occurs", 2), sc.read["occurs"], None):
            sc.read["occurs"] += 1
            if atom.literal != 0 or atom.is_fact:
                pending.append((atom.symbol, atom.literal))
        for sym, pl in pending:
            a, ts = sym.arguments
            i = sc.actions.get(a)
            if i is None:
                pre, adds = self._action(a)
                if any(p not in fluents for p in pre):
                    sc.pending.append((sym, pl))  # a precondition not grounded (yet): the action cannot occur
                    continue
                i = sc.actions[a] = len(sc.pre)
                sc.pre.append([fluents[p] for p in pre])
                for f in adds:
                    if f in fluents:
                        sc.achievers[fluents[f]].append(i)
            sc.occ.append((i, ts.number, pl))

    # ---------------------------------------------------------------- search
    def decide(self, thread_id: int, assignment: clingo.Assignment, fallback: int) -> int:
        started = time.perf_counter()
        try:
            chosen = self._choose(thread_id, assignment)
        finally:
            self.seconds["decide"] += time.perf_counter() - started
            self.calls["decide"] += 1
        if chosen == 0:
            return fallback
        self.calls["decided"] += 1
        return chosen

    def _choose(self, thread_id: int, assignment: clingo.Assignment) -> int:
        """The literal to decide, 0 when every goal is supported (or has no free achiever)."""
        tb = self.tables
        value = reader(assignment)
        stride = tb.horizon + 1
        occ, pre, holds_, add_, achievers = tb.occ, tb.pre, tb.holds, tb.add, tb.achievers
        latest = self.variant == "latest"
        first = self.variant != "random"
        queue = [(g, tb.horizon) for g in (reversed(tb.goals) if latest else tb.goals)]
        seen: set[int] = set()
        candidates: list[int] = []
        i = 0
        while i < len(queue):
            if latest:  # depth first: the subgoals of the last action found come next
                f, t = queue.pop()
            else:
                f, t = queue[i]
                i += 1
            key = f * stride + t
            if key in seen:
                continue
            seen.add(key)
            holds, add, ach = holds_[f], add_[f], achievers[f]
            s = t
            while s > 0:
                al = add[s]
                if al and value(al) == TRUE:
                    for a in ach:
                        ol = occ[a][s]
                        if ol and value(ol) == TRUE:
                            queue.extend((p, s - 1) for p in (reversed(pre[a]) if latest else pre[a]))
                            break
                    else:
                        pick = _free(occ, ach, s, value)
                        if pick:
                            if first:
                                return pick
                            candidates.append(pick)
                    break
                if latest:
                    pick = _free(occ, ach, s, value)
                    if pick:
                        return pick
                hl = holds[s - 1]
                if not hl or value(hl) == FALSE:
                    pick = 0 if latest else _free(occ, ach, s, value)
                    if pick:
                        if first:
                            return pick
                        candidates.append(pick)
                    break
                s -= 1
            if len(candidates) >= CANDIDATES:
                break
        if not candidates:
            return 0
        return candidates[self._rngs[thread_id].randrange(len(candidates))] if len(candidates) > 1 else candidates[0]


def _free(occ: list[list[int]], ach: list[int], s: int, value: Callable[[int], int]) -> int:
    """The literal of the first achiever in ``ach`` whose occurrence at step ``s`` is unassigned; 0 if none."""
    for a in ach:
        ol = occ[a][s]
        if ol and value(ol) == FREE:
            return ol
    return 0
