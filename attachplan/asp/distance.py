"""Goal distances on domain transition graphs, as constraints on the horizons below H* (issue 16).

Every proven at-most-one group (attachplan/asp/invariants.py: single-predicate
groups of attachplan/groups.py and multi-predicate groups) splits into
*variables*, one per partition (the atoms with the same key arguments). A
variable V has as values its atoms and ``None`` (no atom of V holds). In every
reachable state exactly one value holds. A fluent atom of the goal that is in
no group is a variable of its own (values: the atom, None).

Domain transition graph. A ground action a has an edge v -> w in V if a can
change V's value from v to w (v != w). Edges are over-approximated, so
distances are lower bounds:

- the sources: the atom of V that a's precondition requires as a top-level
  conjunct (only it can hold when a applies), else None if the precondition
  forbids V's guard atom (``p(f,*) -> g(f)``: no atom of V holds), else every
  value;
- the targets: if a adds an atom of V unconditionally, the atoms of V it adds
  (conditionally or not: add wins over delete, as in the encoding); otherwise
  None from every value it deletes (conditionally or not), and every atom it
  adds under a condition. ``forall`` effects are expanded over the objects of
  their types; every check counts as true (it can only remove edges);
  preconditions other than top-level atoms and negated guards are ignored.

The ground actions are those gringo grounded: every ``occurs(A,t)`` atom of
the control, heard by an observer. An action that can occur at some step of a
plan of length H is grounded at a step <= H, so at horizon H the graph over
the actions heard so far has every transition of every plan of that length
(monotone: it only grows with H, and distances only shrink).

Distances: ``d_V(v)`` is the length of a shortest path from v to a goal value
of V (the goal's top-level atoms and negated atoms fix the goal values;
unreachable: infinite). Every transition of V is made by one action; in a
sequential plan one action per step. In a ∀-step parallel step (encoding.lp)
the step's new value of V is made by one action of the step, from the old
value (each action applies in the state before the step; an added atom that
survives comes from one action, a removed atom without an add from one
deleting action), so it is one edge too. Hence at horizon H, in state t:

1. *latest time* (sequential and parallel): ``:- query(H), holds(v,t)`` for
   every value v with ``d_V(v) > H - t`` (for None: no atom of V holds);
2. *additive* (sequential only): for variables whose *changers* (the actions
   with an edge in them) are pairwise disjoint, each step changes at most one
   of them, so ``sum_V d_V(v_V(t)) <= H - t``: a weight constraint per t.
   The variables are chosen greedily, largest initial distance first, skipping
   one whose changers meet those already chosen (a maximum-weight set packing
   heuristic; any choice is sound).

At t = 0 the state is known, so the sum (sequential) or the maximum (parallel)
of the initial distances is a lower bound on H: a horizon below it is refuted
without solving (``refuted``), and the first horizon it does not refute is
reported as ``extra.distance_bound``. The constraints are conditioned on the
external ``query(H)``, which the horizon loop releases when it moves on, so
they hold for horizon H only. They remove no model of the program: every model
is a plan of length H of the encoding (check atoms whatever they are), and the
argument above holds for it; so every level's plan and candidate sets stay the
same.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass, field

import clingo

from attachplan import model as m
from attachplan.asp import invariants
from attachplan.asp.names import NameMap
from attachplan.groups import conjuncts
from attachplan.task import Task

Value = m.GroundAtom | None
"""A value of a variable: one of its atoms, or None (none of them holds)."""
INF = 1 << 30


@dataclass(frozen=True)
class Family:
    """A lifted group: members (predicate, key positions); the partition key names a variable."""

    members: tuple[tuple[str, tuple[int, ...]], ...]
    guard: str | None = None
    """Single-predicate groups: ``p(f,*) -> guard(f)`` (groups.Group.guard)."""


def families(task: Task) -> list[Family]:
    """The proven groups (the same ones invariants.py turns into constraints)."""
    out = [Family(((g.predicate, g.fixed),), g.guard) for g in invariants.groups(task)]
    out += [Family(tuple((x.pred, x.key) for x in g.members)) for g in invariants.multi_groups(task)]
    return out


LONE = -1
"""The family index of a goal atom in no group (its key is the atom itself)."""
VarId = tuple[int, tuple[str, ...]]
"""(family index, key arguments) of a group's partition; (LONE, atom) for a goal atom in no group."""


@dataclass(frozen=True)
class Ground:
    """What matters of a ground action for the transition graphs (every check counted as true)."""

    required: frozenset[m.GroundAtom]
    forbidden: frozenset[m.GroundAtom]
    adds: frozenset[m.GroundAtom]
    dels: frozenset[m.GroundAtom]
    cond_adds: frozenset[m.GroundAtom]
    cond_dels: frozenset[m.GroundAtom]

    def written(self) -> frozenset[m.GroundAtom]:
        return self.adds | self.dels | self.cond_adds | self.cond_dels


def ground_action(task: Task, name: str, args: tuple[str, ...]) -> Ground:
    """The top-level fluent precondition literals and the (expanded) effects of ``name(args)``."""
    action = task.actions[name]
    binding = {p.name: a for p, a in zip(action.params, args)}
    fluents = task.fluent_predicates

    def ground(a: m.Atom, env: dict[str, str]) -> m.GroundAtom | None:
        out: list[str] = []
        for t in a.args:
            if isinstance(t, m.Var):
                if t.name not in env:
                    return None
                out.append(env[t.name])
            else:
                out.append(t.name)
        return (a.pred, *out)

    required: set[m.GroundAtom] = set()
    forbidden: set[m.GroundAtom] = set()
    for c in conjuncts(action.precondition):
        atom, positive = (c, True) if isinstance(c, m.Atom) else (
            (c.arg, False) if isinstance(c, m.Not) and isinstance(c.arg, m.Atom) else (None, True))
        if atom is None or atom.pred not in fluents:
            continue
        g = ground(atom, binding)
        if g is not None:
            (required if positive else forbidden).add(g)
    sets: dict[tuple[bool, bool], set[m.GroundAtom]] = {(c, p): set() for c in (False, True) for p in (False, True)}

    def effects(es: tuple[m.Effect, ...], env: dict[str, str], conditional: bool) -> None:
        for e in es:
            if isinstance(e, m.Literal):
                if e.atom.pred in fluents:
                    g = ground(e.atom, env)
                    assert g is not None, e  # every variable of an effect is bound (forall expanded)
                    sets[(conditional, e.positive)].add(g)
            elif isinstance(e, m.When):
                effects(e.effects, env, True)
            elif isinstance(e, m.ForallEffect):
                envs = [env]
                for p in e.params:
                    envs = [{**x, p.name: o} for x in envs for o in task.objects_of(p.types)]
                for x in envs:
                    effects(e.effects, x, conditional)

    effects(action.effects, binding, False)
    return Ground(frozenset(required), frozenset(forbidden), frozenset(sets[(False, True)]),
                  frozenset(sets[(False, False)]), frozenset(sets[(True, True)]), frozenset(sets[(True, False)]))


@dataclass
class Variable:
    """One partition of a group (or a lone goal atom): its atoms, goal values and transition graph."""

    ident: VarId
    atoms: set[m.GroundAtom]
    guard: m.GroundAtom | None
    goal_in: set[m.GroundAtom] = field(default_factory=set)
    goal_out: set[m.GroundAtom] = field(default_factory=set)
    into: dict[Value, set[Value]] = field(default_factory=dict)
    """Edges, reversed: target -> sources."""
    from_any: set[Value] = field(default_factory=set)
    """Targets with an edge from every value."""
    changers: set[int] = field(default_factory=set)
    """Ids of the ground actions with an edge in this variable."""

    def label(self) -> str:
        if self.ident[0] == LONE:
            return "(" + " ".join(self.ident[1]) + ")"
        return "{" + ", ".join("(" + " ".join(a) + ")" for a in sorted(self.atoms)) + "}"

    def goals(self) -> set[Value]:
        """The goal values (the goal constrains every variable built here)."""
        if self.goal_in:
            found: set[Value] = set(self.goal_in) if len(self.goal_in) == 1 else set()  # two goal atoms: none
            return {v for v in found if v not in self.goal_out}
        return {v for v in self.values() if v not in self.goal_out}

    def values(self) -> list[Value]:
        return [*sorted(self.atoms), None]

    def edge(self, sources: list[Value] | None, target: Value, action: int) -> None:
        """Add the edges from ``sources`` (None: from every value) to ``target``."""
        if sources is None:
            self.from_any.add(target)
            self.changers.add(action)
            return
        for s in sources:
            if s != target:
                self.into.setdefault(target, set()).add(s)
                self.changers.add(action)

    def distances(self) -> dict[Value, int]:
        """Shortest number of transitions from each value to a goal value (missing: infinite)."""
        dist: dict[Value, int] = {}
        queue: deque[Value] = deque()
        for g in self.goals():
            dist[g] = 0
            queue.append(g)
        any_done = False
        universe = self.values()
        while queue:
            r = queue.popleft()
            k = dist[r]
            for v in self.into.get(r, ()):
                if v not in dist:
                    dist[v] = k + 1
                    queue.append(v)
            if not any_done and r in self.from_any:
                any_done = True
                for v in universe:
                    if v not in dist:
                        dist[v] = k + 1
                        queue.append(v)
        return dist


class GoalDistance(clingo.Observer):
    """Goal-distance constraints for one control (``Strategy.distance``); register it as an observer."""

    def __init__(self, task: Task, names: NameMap, parallel: bool, latest: bool = True, sums: bool = True):
        self.task, self.names, self.parallel = task, names, parallel
        self.latest, self.sums = latest, sums
        """Which per-state constraints to add (the bound at t = 0 is always used)."""
        self.families = families(task)
        self.pending: list[clingo.Symbol] = []
        self.action_ids: dict[clingo.Symbol, int] = {}
        self.vars: dict[VarId, Variable] = {}
        self._by_atom: dict[str, list[tuple[int, tuple[int, ...]]]] = {}
        for i, fam in enumerate(self.families):
            for pred, key in fam.members:
                self._by_atom.setdefault(pred, []).append((i, key))
        self._goal_vars()
        self.init: dict[VarId, Value] = {}
        for ident, var in self.vars.items():
            inside = sorted(a for a in task.fluent_init if self._contains(ident, a))
            var.atoms.update(inside)
            self.init[ident] = inside[0] if inside else None
        self._none: dict[tuple[VarId, int], int] = {}
        """(variable, t) -> the aux atom 'no atom of the variable holds at t'."""
        self.dist: dict[VarId, dict[Value, int]] = {}
        self.packing: list[VarId] = []
        self.bound_at: dict[int, int] = {}
        """Horizon -> the lower bound at t = 0 with the actions grounded to that horizon."""
        self.clauses = 0
        self.seconds = 0.0
        self.forbidden: list[tuple[int, Value]] = []
        """The last horizon's latest-time clauses: (state t, value) pairs."""

    # ---------------------------------------------------------------- variables
    def _ids_of(self, atom: m.GroundAtom) -> list[VarId]:
        return [(i, tuple(atom[1 + j] for j in key)) for i, key in self._by_atom.get(atom[0], ())]

    def _contains(self, ident: VarId, atom: m.GroundAtom) -> bool:
        if ident[0] == LONE:
            return ident[1] == atom
        return ident in self._ids_of(atom)

    def _goal_vars(self) -> None:
        """The variables the goal's top-level literals constrain."""
        for c in conjuncts(self.task.problem.goal):
            atom, positive = (c, True) if isinstance(c, m.Atom) else (
                (c.arg, False) if isinstance(c, m.Not) and isinstance(c.arg, m.Atom) else (None, True))
            if atom is None or atom.pred not in self.task.fluent_predicates:
                continue
            if any(isinstance(t, m.Var) for t in atom.args):
                continue
            g: m.GroundAtom = (atom.pred, *(t.name for t in atom.args))
            ids = self._ids_of(g) or [(LONE, g)]
            for ident in ids:
                var = self.vars.get(ident)
                if var is None:
                    guard = None
                    if ident[0] != LONE:
                        fam = self.families[ident[0]]
                        if fam.guard is not None:
                            guard = (fam.guard, *ident[1])
                    var = self.vars[ident] = Variable(ident, set(), guard)
                var.atoms.add(g)
                (var.goal_in if positive else var.goal_out).add(g)

    # ---------------------------------------------------------------- the observer
    def output_atom(self, symbol: clingo.Symbol, atom: int) -> None:
        if symbol.name == "occurs" and len(symbol.arguments) == 2:
            self.pending.append(symbol.arguments[0])

    def _take_actions(self) -> bool:
        """Analyse the newly grounded actions; whether any transition graph changed."""
        changed = False
        for sym in self.pending:
            if sym in self.action_ids:
                continue
            aid = self.action_ids[sym] = len(self.action_ids)
            name, args = self.names.decode(sym)
            changed |= self._add_action(aid, ground_action(self.task, name, args))
        self.pending.clear()
        return changed

    def _add_action(self, aid: int, g: Ground) -> bool:
        touched: set[VarId] = set()
        for a in g.written():
            for ident in self._ids_of(a) or [(LONE, a)]:
                if ident in self.vars:
                    touched.add(ident)
        for ident in touched:
            var = self.vars[ident]
            mine = [a for a in (g.adds | g.cond_adds) if self._contains(ident, a)]
            var.atoms.update(mine)
            self._edges(var, aid, g)
        return bool(touched)

    def _edges(self, var: Variable, aid: int, g: Ground) -> None:
        inside = var.ident
        req = {a for a in g.required if self._contains(inside, a)}
        if len(req) > 1:
            return  # never applicable in a reachable state (at most one atom of the variable holds)
        sources: list[Value] | None
        if req:
            sources = list(req)
        elif var.guard is not None and var.guard in g.forbidden:
            sources = [None]
        else:
            sources = None  # every value
        adds = {a for a in g.adds if self._contains(inside, a)}
        cadds = {a for a in g.cond_adds if self._contains(inside, a)}
        dels = {a for a in g.dels | g.cond_dels if self._contains(inside, a)}
        if adds:
            for w in adds | cadds:
                var.edge(sources, w, aid)
            return
        for w in cadds:
            var.edge(sources, w, aid)
        for d in dels:
            if sources is None or d in sources:
                var.edge([d], None, aid)

    # ---------------------------------------------------------------- per horizon
    def _pack(self) -> list[VarId]:
        """Variables with pairwise disjoint changers, largest initial distance first (greedy)."""
        weights = {i: self.dist[i].get(self.init[i], INF) for i in self.vars}
        order = sorted((i for i in self.vars if weights[i] > 0), key=lambda i: (-weights[i], len(self.vars[i].changers),
                                                                                 str(i)))
        used: set[int] = set()
        out: list[VarId] = []
        for i in order:
            ch = self.vars[i].changers
            if used.isdisjoint(ch):
                out.append(i)
                used |= ch
        return out

    def lower_bound(self, horizon: int) -> int:
        """The bound on the plan length at t = 0, with the actions grounded up to ``horizon``."""
        return self.bound_at[horizon]

    def constrain(self, ctl: clingo.Control, horizon: int) -> bool:
        """After grounding ``horizon``: add its constraints; whether the initial state refutes it."""
        started = time.perf_counter()
        if self._take_actions() or not self.dist:
            self.dist = {i: v.distances() for i, v in self.vars.items()}
            self.packing = [] if self.parallel else self._pack()
        init_d = {i: self.dist[i].get(self.init[i], INF) for i in self.vars}
        if self.parallel or not self.packing:
            bound = max(init_d.values(), default=0)
        else:
            bound = max(sum(init_d[i] for i in self.packing), max(init_d.values(), default=0))
        self.bound_at[horizon] = min(bound, INF)
        query = ctl.symbolic_atoms[clingo.Function("query", [clingo.Number(horizon)])]
        refuted = bound > horizon
        with ctl.backend() as backend:
            if query is None:
                pass  # no goal check grounded at this horizon
            elif refuted:
                backend.add_rule([], [query.literal])
                self.clauses += 1
            else:
                self._add(ctl, backend, horizon, query.literal)
        self.seconds += time.perf_counter() - started
        return refuted

    def _lit(self, ctl: clingo.Control, atom: m.GroundAtom, t: int) -> int | None:
        """The literal of holds(atom,t): None if false (absent), 0 if a fact."""
        sym = clingo.Function("holds", [self.names.term(atom[0], atom[1:]), clingo.Number(t)])
        found = ctl.symbolic_atoms[sym]
        if found is None:
            return None
        if found.is_fact:
            return 0
        return None if found.literal == 0 else found.literal

    def _value_lit(self, ctl: clingo.Control, backend: clingo.Backend, var: Variable, v: Value, t: int) -> int | None:
        """The literal of 'var has value v at t': None if false, 0 if certainly true."""
        if v is not None:
            return self._lit(ctl, v, t)
        key = (var.ident, t)
        if key in self._none:
            return self._none[key]
        lits = [self._lit(ctl, a, t) for a in sorted(var.atoms)]
        if any(x == 0 for x in lits):
            out: int | None = None  # an atom of the variable is a fact: None cannot hold
        else:
            body = [-x for x in lits if x is not None]
            if not body:
                out = 0
            else:
                out = backend.add_atom()
                backend.add_rule([out], body)
        if out is not None:
            self._none[key] = out
        return out

    def _add(self, ctl: clingo.Control, backend: clingo.Backend, horizon: int, q: int) -> None:
        self.forbidden = []
        for t in range(1, horizon + 1):
            left = horizon - t
            for ident, var in self.vars.items() if self.latest else ():
                d = self.dist[ident]
                far = [v for v in var.values() if d.get(v, INF) > left]
                for v in far:
                    lit = self._value_lit(ctl, backend, var, v, t)
                    if lit is None:
                        continue
                    backend.add_rule([], [q] if lit == 0 else [q, lit])
                    self.forbidden.append((t, v))
                    self.clauses += 1
            if self.sums and len(self.packing) >= 2 and left > 0:
                self._add_sum(ctl, backend, t, left, q)

    def _add_sum(self, ctl: clingo.Control, backend: clingo.Backend, t: int, left: int, q: int) -> None:
        """``:- query(H), #sum{ d_V(v) : holds(v,t), V in the packing } > left``."""
        body: list[tuple[int, int]] = []
        const = 0
        for ident in self.packing:
            var, d = self.vars[ident], self.dist[ident]
            for v in var.values():
                w = min(d.get(v, INF), left + 1)
                if w <= 0:
                    continue
                lit = self._value_lit(ctl, backend, var, v, t)
                if lit is None:
                    continue
                if lit == 0:
                    const += w
                else:
                    body.append((lit, w))
        need = left + 1 - const
        if need <= 0:
            backend.add_rule([], [q])
            self.clauses += 1
            return
        if sum(w for _, w in body) < need or len({lit for lit, _ in body}) < 2:
            return  # cannot exceed (a single literal is covered by the latest-time clauses)
        over = backend.add_atom()
        backend.add_weight_rule([over], need, body)
        backend.add_rule([], [q, over])
        self.clauses += 1

    # ---------------------------------------------------------------- reporting
    def figures(self) -> dict[str, float]:
        return {"variables": float(len(self.vars)), "packed": float(len(self.packing)),
                "actions": float(len(self.action_ids)), "clauses": float(self.clauses),
                "seconds": round(self.seconds, 4)}

    def table(self) -> list[tuple[str, list[tuple[Value, int]]]]:
        """Every variable's finite distances (for tests and explanations), by label."""
        out = []
        for ident, var in sorted(self.vars.items(), key=lambda x: str(x[0])):
            d = self.dist.get(ident, {})
            out.append((var.label(), [(v, d[v]) for v in var.values() if v in d]))
        return out


def describe(values: Iterable[Value]) -> str:
    return ", ".join("none" if v is None else "(" + " ".join(v) + ")" for v in values)
