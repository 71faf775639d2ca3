"""attachplan's own forward search over the grounded problem, with lazy checks.

:class:`LazySearch` searches the state space of a :class:`~attachplan.grounding.Grounding`
(relevant ground operators, formulas in negation normal form), evaluating
check atoms as the level of their check says:

- ``pre`` and ``int``: the real value, through the knowledge base
  (``kb.evaluate``; ``pre`` instances were precomputed, so they are cache
  hits, ``int`` ones are computed the first time they are needed and
  remembered: a false instance prunes every branch that needs it);
- ``filt``: optimistic — the check *literal* is true, in either polarity;
- ``repl``: the value K already knows (``kb.known``), else optimistic.

**When checks are evaluated.**  Lazily, when a successor is *generated*: an
operator's precondition is tested in the state where it is applied, fluent
literals first, its check literals only once the classical part holds (and,
inside ``or``, only while the value still depends on them); a ``when``
condition's checks are tested in that same state; then every ``always``
constraint is evaluated on the new state (state-dependent checks are thus
evaluated on each generated state), and a successor that violates one is never
generated.  The goal, checks included, is tested on generated states (best
first and breadth first) or on expanded states (A*).

Search modes:

- :meth:`LazySearch.first_plan` ``optimal=False``: greedy best-first search
  with h_FF (unit costs) on the delete relaxation with optimistic checks, and
  helpful actions in a second open list (``greedy="lazy"``: deferred
  evaluation with preferred-operator boosts, as Fast Downward's
  ``lazy_greedy``; ``"eager"``: evaluation at generation); duplicate states
  are pruned.
- ``optimal=True``: A* with h_max (admissible: checks, delete effects and
  ``always`` constraints relaxed) — a shortest plan in number of steps.

The relaxation (:class:`_Relaxation`) gives atoms that conditions need false a
fact of their own, and computes h_max and h_FF on a relaxed planning graph
built with numpy (``heuristic="rpg"``, the default) or by Dijkstra's
algorithm in Python (``"dijkstra"``: h_max and the h_add-based h_FF).
- :meth:`LazySearch.all_plans`: every feasible plan of length exactly H (the
  given horizon, or H* = the shortest feasible length found by A*), each once,
  up to ``cap``: depth-first enumeration with a memo of "the goal is reachable
  in exactly k steps from state s" and h_max pruning (h_max(s) > k).  An A*
  that runs longer than :attr:`LazySearch.counting_after_s` takes the
  operator-counting bound L (:mod:`attachplan.analysis.counting`): every plan
  of the task with its checks optimistic has at least L actions, so at every
  level every plan through a node has at least max(g + h_max, L) steps, and
  that is the node's f from then on.  The nodes below L are then taken
  deepest first, and once a plan of L steps is found no node of a lower f is
  left to expand (childsnack p01, L = H* = 21).  Only H* is taken from A*, so
  the plans are the same with or without the bound.

Plans are sequential :class:`attachplan.model.Plan` objects; their cost is the
sum of ``increase (total-cost)`` effects when the task uses costs, else their
length.
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from attachplan import model as m
from attachplan.analysis.counting import Bound, counting_bound
from attachplan.attachments import KnowledgeBase
from attachplan.grounding import (
    GTRUE,
    GCheck,
    GEffect,
    GFormula,
    GLit,
    GOr,
    GroundAtom,
    Grounding,
    GroundOperator,
    evaluate,
    paused_gc,
)
from attachplan.levels import POLICY, Level, Reading, literal_value
from attachplan.solving import Deadline, Progress, Status, quiet
from attachplan.task import Task

INF = float("inf")
COUNTING_AFTER_S = 1.0
"""Seconds of all_plans' A* before it computes the operator-counting bound (:attr:`LazySearch.counting_after_s`):
importing SciPy alone takes half a second, and most tasks need less than one."""
IState = frozenset[int]
"""A search state: the ids of its true fluent atoms."""


# ---------------------------------------------------------------- outcome


@dataclass(frozen=True)
class SearchOutcome:
    """What a search returns: plans (sequential), status and figures.

    ``status``: SOLVED (at least one plan), UNSOLVABLE (the search space, or
    the length bound, was exhausted without a plan), LIMIT (the deadline
    stopped it; ``plans`` holds what was found).  ``horizon`` is the plan
    length searched for (all_plans) or the length of the first plan.
    ``pruned`` counts successors rejected because a check literal was false.
    """

    plans: tuple[m.Plan, ...]
    costs: tuple[float, ...]
    status: Status
    horizon: int | None
    expansions: int
    generated: int
    pruned: int
    evaluations: int
    time_first_s: float | None
    time_all_s: float | None
    time_search_s: float
    message: str = ""
    capped: bool = False
    """all_plans: True when ``cap`` stopped the enumeration (more plans may exist)."""
    counting: Mapping[str, object] | None = None
    """all_plans: the operator-counting bound its A* took (:meth:`Bound.as_json
    <attachplan.analysis.counting.Bound.as_json>` and ``used``: whether it was above A*'s f then); None: not
    computed (A* was faster than :attr:`LazySearch.counting_after_s`)."""


# ---------------------------------------------------------------- the compiled ground task


class _Op:
    """A ground operator with atoms as integer ids (internal; a plain slotted class, cheap to build)."""

    __slots__ = (
        "index",
        "step",
        "pre_pos",
        "pre_neg",
        "rest",
        "checks",
        "uncond_adds",
        "uncond_dels",
        "uncond_cost",
        "cond",
    )

    def __init__(
        self,
        index: int,
        step: m.PlanStep,
        pre_pos: frozenset[int],
        pre_neg: frozenset[int],
        rest: tuple[GFormula, ...],
        checks: tuple[GCheck, ...],
        uncond_adds: frozenset[int],
        uncond_dels: frozenset[int],
        uncond_cost: float,
        cond: tuple[tuple[GFormula, frozenset[int], frozenset[int], float], ...],
    ):
        self.index, self.step, self.pre_pos, self.pre_neg = index, step, pre_pos, pre_neg
        self.rest, self.checks, self.uncond_adds, self.uncond_dels = rest, checks, uncond_adds, uncond_dels
        self.uncond_cost, self.cond = uncond_cost, cond


class _Compiled:
    """The grounding with atoms as integers and formulas as nested tuples."""

    def __init__(self, task: Task, grounding: Grounding):
        atoms = set(grounding.reachable_atoms) | set(task.fluent_init)
        self.atoms: list[m.GroundAtom] = sorted(atoms)
        self.index: dict[m.GroundAtom, int] = {a: i for i, a in enumerate(self.atoms)}
        self.init: IState = frozenset(self.index[a] for a in task.fluent_init)
        self.ops = [self._op(i, o) for i, o in enumerate(grounding.operators)]
        self.goal = grounding.goal
        self.constraints = grounding.constraints
        self.goal_g = grounding.goal
        self.by_atom: dict[int, list[_Op]] = {}
        self.free_ops: list[_Op] = []
        for op in self.ops:
            if op.pre_pos:
                self.by_atom.setdefault(min(op.pre_pos), []).append(op)
            else:
                self.free_ops.append(op)

    def _op(self, i: int, o: GroundOperator) -> _Op:
        get = self.index.get

        def ids(atoms: frozenset[m.GroundAtom]) -> frozenset[int]:
            if not atoms:
                return frozenset()
            found = [get(a) for a in atoms]
            return frozenset(i for i in found if i is not None)

        uncond = [e for e in o.effects if e.condition == GTRUE]
        cond = tuple((e.condition, ids(e.adds), ids(e.dels), e.cost) for e in o.effects if e.condition != GTRUE)
        return _Op(
            index=i,
            step=m.PlanStep(o.action.name, o.action.args),
            pre_pos=ids(o.pre_pos),
            pre_neg=ids(o.pre_neg),
            rest=o.pre_rest,
            checks=o.pre_checks,
            uncond_adds=frozenset().union(*(ids(e.adds) for e in uncond)) if uncond else frozenset(),
            uncond_dels=frozenset().union(*(ids(e.dels) for e in uncond)) if uncond else frozenset(),
            uncond_cost=sum(e.cost for e in uncond),
            cond=cond,
        )


# ---------------------------------------------------------------- the relaxation (h_add / h_FF / h_max)

_DNF_CAP = 16


_Lit = tuple[m.GroundAtom, bool]
"""A relaxed literal: a fluent atom and its required polarity."""
_EMPTY: frozenset[_Lit] = frozenset()


def _dnf(f: GFormula) -> list[frozenset[_Lit]] | None:
    """DNF over fluent literals of ``f`` with check literals true; None if bigger than the cap."""
    if isinstance(f, GLit):
        return [frozenset({(f.atom, f.positive)})]
    if isinstance(f, GCheck):
        return [frozenset()]
    if isinstance(f, GOr):
        if any(type(g) is GCheck for g in f.args):
            return [_EMPTY]  # a check literal is true in the relaxation
        out: list[frozenset[_Lit]] = []
        for g in f.args:
            d = _dnf(g)
            if d is None:
                return None
            out += d
            if len(out) > _DNF_CAP:
                return None
        return _minimal(out)
    clauses: list[frozenset[_Lit]] = [_EMPTY]
    for g in f.args:
        if type(g) is GCheck:
            continue
        d = _dnf(g)
        if d is None or d == [_EMPTY]:
            continue  # dropping a conjunct keeps it a relaxation
        clauses = [c | e for c in clauses for e in d]
        if len(clauses) > _DNF_CAP:
            return None
    return _minimal(clauses)


def _minimal(clauses: list[frozenset[_Lit]]) -> list[frozenset[_Lit]]:
    if len(clauses) == 1:
        return clauses
    uniq = list(dict.fromkeys(clauses))
    if frozenset() in uniq:
        return [frozenset()]
    return [c for c in uniq if not any(o < c for o in uniq)]


def _rows(lists: list[list[int]] | list[tuple[int, ...]]) -> tuple[np.ndarray, np.ndarray]:
    """Compressed rows of integer lists: row i is ``flat[ptr[i]:ptr[i + 1]]``."""
    ptr = np.zeros(len(lists) + 1, dtype=np.int64)
    ptr[1:] = np.cumsum([len(x) for x in lists])
    return ptr, np.fromiter((v for x in lists for v in x), dtype=np.int64, count=int(ptr[-1]))


def _gather(ptr: np.ndarray, flat: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The concatenated rows ``rows`` of compressed rows (:func:`_rows`)."""
    starts = ptr[rows]
    lens = ptr[rows + 1] - starts
    total = int(lens.sum())
    if total == 0:
        return flat[:0]
    ends = np.cumsum(lens)
    return flat[np.repeat(starts - (ends - lens), lens) + np.arange(total)]


class _Relaxation:
    """The delete relaxation over literals, with check literals true.

    As Fast Downward's translator compiles negative conditions away, a fluent
    atom that some condition needs *false* gets a second, "negated" fact,
    true initially where the atom is false and added by the operators that
    delete the atom; relaxed operators (one per precondition-DNF clause ×
    effect-condition clause) have pre facts, add facts and their source
    operator.  Conditions too large to expand into DNF are dropped, which
    keeps this a relaxation (h_max stays admissible).
    """

    def __init__(self, comp: _Compiled, grounding: Grounding, negative_facts: bool = True):
        idx = comp.index
        n = len(comp.atoms)
        negated: dict[int, int] = {}
        # STRIPS-like operators (conjunctive precondition, unconditional effects) take a fast path
        simple = [not o.pre_rest and o.unconditional for o in grounding.operators]
        dnfs: dict[int, tuple[list[frozenset[_Lit]], list[tuple[list[frozenset[_Lit]], GEffect]]]] = {}
        for i, o in enumerate(grounding.operators):
            if not simple[i]:
                pre = _dnf(o.precondition) or [frozenset((a, True) for a in o.pre_pos)]
                dnfs[i] = (pre, [(_dnf(e.condition) or [frozenset()], e) for e in o.effects])
        goal = _dnf(grounding.goal)
        goal_clauses = goal if goal is not None else [frozenset()]
        if negative_facts:
            for i, o in enumerate(grounding.operators):
                if simple[i]:
                    for a in o.pre_neg:
                        if a in idx:
                            negated.setdefault(idx[a], n + len(negated))
            clauses = [c for pre, effs in dnfs.values() for c in [*pre, *(c for cond, _ in effs for c in cond)]]
            for c in clauses + goal_clauses:
                for a, positive in c:
                    if not positive and a in idx:
                        negated.setdefault(idx[a], n + len(negated))

        def fact(lit: _Lit) -> int | None:
            a, positive = lit
            if a not in idx:
                return None if positive else -1  # an unreachable atom: false / its negation true
            return idx[a] if positive else negated.get(idx[a], -1)

        def facts(clause: frozenset[_Lit]) -> tuple[int, ...] | None:
            out = [fact(x) for x in clause]
            if any(x is None for x in out):
                return None
            return tuple(sorted({x for x in out if x is not None and x >= 0}))

        pres: list[tuple[int, ...]] = []
        adds: list[tuple[int, ...]] = []
        source: list[int] = []
        get = idx.get
        for i, o in enumerate(grounding.operators):
            if simple[i]:
                found = [get(a) for a in o.pre_pos]
                pos_ids = [j for j in found if j is not None]
                if len(pos_ids) < len(found):
                    continue  # a precondition atom never reachable
                neg_ids = [negated.get(j, -1) for j in (get(a) for a in o.pre_neg) if j is not None]
                add_set = {j for j in (get(a) for e in o.effects for a in e.adds) if j is not None}
                add_set |= {negated[j] for j in (get(a) for e in o.effects for a in e.dels) if j in negated}
                if add_set:
                    pres.append(tuple(sorted({*pos_ids, *(j for j in neg_ids if j >= 0)})))
                    adds.append(tuple(sorted(add_set)))
                    source.append(i)
                continue
            pre, effs = dnfs[i]
            for cond, e in effs:
                add = {idx[a] for a in e.adds if a in idx} | {negated[idx[a]] for a in e.dels if idx.get(a) in negated}
                if not add:
                    continue
                for p in pre:
                    for c in cond:
                        pf = facts(p | c)
                        if pf is not None:
                            pres.append(pf)
                            adds.append(tuple(sorted(add)))
                            source.append(i)
        self.pres, self.adds, self.source = pres, adds, source
        self.negated = sorted(negated.items())
        self.n_atoms = n + len(negated)
        self.triggers: list[list[int]] = [[] for _ in range(self.n_atoms)]
        for r, pre_ids in enumerate(pres):
            for atom_id in pre_ids:
                self.triggers[atom_id].append(r)
        self.pre_len = [len(x) for x in pres]
        self.free = [r for r, x in enumerate(pres) if not x]
        self.goal: list[tuple[int, ...]] = [g for g in (facts(c) for c in goal_clauses) if g is not None]
        self._init_rpg()

    def _init_rpg(self) -> None:
        """Arrays for the relaxed planning graph (see :meth:`layers`): per fact the relaxed operators it
        triggers, per relaxed operator its add facts, both in compressed rows."""
        self._pre_count = np.array(self.pre_len, dtype=np.int32)
        self._free_ops = np.array(self.free, dtype=np.int64)
        self._trig_ptr, self._trig_ops = _rows(self.triggers)
        self._add_ptr, self._add_facts = _rows(self.adds)
        self._goal_arrays = [np.array(g, dtype=np.int64) for g in self.goal]
        self.achievers: list[list[int]] = [[] for _ in range(self.n_atoms)]
        for r, a in enumerate(self.adds):
            for b in a:
                self.achievers[b].append(r)

    def layers(self, state: IState) -> tuple[np.ndarray, np.ndarray, int, int]:
        """The relaxed planning graph from ``state``, built layer by layer with numpy.

        Returns (first layer of each fact, first layer each relaxed operator
        is applicable, the layer where a goal clause is first complete — or
        -1 —, and that clause's index).  With unit costs, a fact's layer is its
        h_max value.  Only the facts new in a layer are followed: each counts
        down the unmet preconditions of the operators it triggers, and an
        operator whose count reaches 0 is new in that layer, so the whole graph
        costs the triggers and adds of what it reaches once, not once per layer.
        """
        nf, nr = self.n_atoms, len(self.pres)
        never = np.iinfo(np.int32).max
        fact_layer = np.full(nf, never, dtype=np.int32)
        op_layer = np.full(nr, never, dtype=np.int32)
        unmet = self._pre_count.copy()
        new_facts = np.unique(np.array(self.start(state), dtype=np.int64))
        fact_layer[new_facts] = 0
        layer = 0
        while True:
            for i, g in enumerate(self._goal_arrays):
                if g.size == 0 or (fact_layer[g] <= layer).all():
                    return fact_layer, op_layer, layer, i
            touched = _gather(self._trig_ptr, self._trig_ops, new_facts)
            if touched.size * 16 < nr:  # few: count them sorted
                ops, hits = np.unique(touched, return_counts=True)
                unmet[ops] -= hits.astype(np.int32)
                new_ops = ops[unmet[ops] == 0]
            else:
                hits = np.bincount(touched, minlength=nr)
                unmet -= hits.astype(np.int32)
                new_ops = np.flatnonzero((unmet == 0) & (hits > 0))
            if layer == 0 and self._free_ops.size:
                new_ops = np.concatenate((self._free_ops, new_ops))
            if new_ops.size == 0:
                return fact_layer, op_layer, -1, -1
            op_layer[new_ops] = layer
            added = _gather(self._add_ptr, self._add_facts, new_ops)
            added = added[fact_layer[added] == never]
            if added.size == 0:
                return fact_layer, op_layer, -1, -1
            layer += 1
            fact_layer[added] = layer
            new_facts = np.flatnonzero(fact_layer == layer)

    def h_max_rpg(self, state: IState) -> float:
        _, _, layer, _ = self.layers(state)
        return INF if layer < 0 else float(layer)

    def h_ff_rpg(self, state: IState) -> tuple[float, set[int]]:
        """FF's heuristic on the relaxed planning graph: a relaxed plan by backchaining, and helpful ops."""
        fact_layer_a, op_layer_a, layer, clause = self.layers(state)
        if layer < 0:
            return INF, set()
        fact_layer = fact_layer_a.tolist()
        op_layer = op_layer_a.tolist()
        marked: set[int] = set()
        achieved: set[int] = set()
        agenda = [a for a in self.goal[clause] if fact_layer[a] > 0]
        while agenda:
            f = agenda.pop()
            if f in achieved:
                continue
            want = fact_layer[f] - 1
            best, best_cost = -1, INF
            for r in self.achievers[f]:
                if op_layer[r] == want:
                    c = sum(fact_layer[b] for b in self.pres[r])
                    if c < best_cost:
                        best, best_cost = r, c
            marked.add(best)
            achieved.update(self.adds[best])
            agenda.extend(b for b in self.pres[best] if fact_layer[b] > 0 and b not in achieved)
        helpful = {self.source[r] for r in marked if op_layer[r] == 0}
        return float(len({self.source[r] for r in marked})), helpful

    def start(self, state: IState) -> list[int]:
        """The relaxed facts true in ``state``: its atoms and the negated facts of absent atoms."""
        return [*state, *(nid for aid, nid in self.negated if aid not in state)]

    def costs(self, state: IState, use_max: bool) -> tuple[list[float], list[int]]:
        """Atom costs (h_add or h_max, unit operator costs) and best supporters from ``state``.

        Costs are integers, so a bucket queue replaces the heap of Dijkstra's
        algorithm; exploration stops once a single goal clause is fully costed.
        """
        cost: list[float] = [INF] * self.n_atoms
        supporter = [-1] * self.n_atoms
        closed = bytearray(self.n_atoms)
        unsat = self.pre_len.copy()
        acc = [0] * len(self.pres)
        adds, triggers = self.adds, self.triggers
        initial = self.start(state)
        buckets: list[list[int]] = [initial, []]
        for a in initial:
            cost[a] = 0
        for r in self.free:
            for b in adds[r]:
                if 1 < cost[b]:
                    cost[b] = 1
                    supporter[b] = r
                    buckets[1].append(b)
        goal_atoms = set(self.goal[0]) if len(self.goal) == 1 else None
        pending = len(goal_atoms) if goal_atoms is not None else -1
        c = 0
        while c < len(buckets) and pending != 0:
            for a in buckets[c]:
                if closed[a] or cost[a] != c:
                    continue
                closed[a] = 1
                if goal_atoms is not None and a in goal_atoms:
                    pending -= 1
                    if pending == 0:
                        break
                for r in triggers[a]:
                    unsat[r] -= 1
                    if use_max:
                        if c > acc[r]:
                            acc[r] = c
                    else:
                        acc[r] += c
                    if unsat[r] == 0:
                        nc = acc[r] + 1
                        for b in adds[r]:
                            if nc < cost[b]:
                                cost[b] = nc
                                supporter[b] = r
                                while len(buckets) <= nc:
                                    buckets.append([])
                                buckets[nc].append(b)
            c += 1
        return cost, supporter

    def h_max(self, state: IState) -> float:
        cost, _ = self.costs(state, use_max=True)
        return min((max((cost[a] for a in g), default=0.0) for g in self.goal), default=INF)

    def h_ff(self, state: IState) -> tuple[float, set[int]]:
        """h_FF (distinct operators of a relaxed plan) and the helpful operators."""
        cost, supporter = self.costs(state, use_max=False)
        best, best_g = INF, cast(tuple[int, ...], ())
        for g in self.goal:
            c = sum(cost[a] for a in g)
            if c < best:
                best, best_g = c, g
        if best == INF:
            return INF, set()
        marked: set[int] = set()
        seen: set[int] = set()
        stack = [a for a in best_g if cost[a] != 0]
        while stack:
            a = stack.pop()
            if a in seen:
                continue
            seen.add(a)
            r = supporter[a]
            if r < 0 or r in marked:
                continue
            marked.add(r)
            stack.extend(b for b in self.pres[r] if cost[b] != 0 and b not in seen)
        ops = {self.source[r] for r in marked}
        helpful = {self.source[r] for r in marked if all(cost[b] == 0 for b in self.pres[r])}
        return float(len(ops)), helpful


# ---------------------------------------------------------------- the search


class _Limit(Exception):
    """The deadline expired."""


@dataclass
class _Counters:
    expansions: int = 0
    generated: int = 0
    pruned: int = 0
    evaluations: int = 0


@dataclass(frozen=True)
class _Node:
    state: IState
    parent: _Node | None
    op: _Op | None
    g: int
    cost: float


CheckFn = Callable[[GCheck, IState], bool]


@dataclass
class LazySearch:
    """Forward search over a grounding with checks evaluated lazily (see module doc).

    ``levels`` maps every check to its level (pre/int/filt/repl); a check not
    listed is treated as ``int``.  ``deadline`` stops the search (status
    LIMIT); ``progress`` receives a line every few seconds.
    """

    task: Task
    kb: KnowledgeBase
    grounding: Grounding
    levels: Mapping[str, Level]
    deadline: Deadline = field(default_factory=lambda: Deadline(None))
    progress: Progress = quiet
    progress_every_s: float = 5.0
    greedy: str = "lazy"
    negative_facts: bool = True
    heuristic: str = "rpg"
    """``rpg``: h_max and h_FF on a numpy relaxed planning graph; ``dijkstra``: h_max and h_add-based h_FF."""
    counting_after_s: float | None = COUNTING_AFTER_S
    """all_plans without a horizon: seconds of A* before the operator-counting bound raises every node's f to
    at least the bound (module doc); None: never."""
    """Whether the relaxation gives atoms needed false a fact of their own (see :class:`_Relaxation`)."""
    """First-plan strategy when not optimal: ``lazy`` (deferred evaluation) or ``eager`` GBFS."""

    def __post_init__(self) -> None:
        with paused_gc():
            self.comp = _Compiled(self.task, self.grounding)
            self.relax = _Relaxation(self.comp, self.grounding, self.negative_facts)
        self.counters = _Counters()
        self._read_ids: dict[str, frozenset[int]] = {}
        for name, decl in self.task.checks.items():
            if decl.reads is not None:
                reads = set(decl.reads)
                self._read_ids[name] = frozenset(i for i, a in enumerate(self.comp.atoms) if a[0] in reads)
        self._succ: dict[IState, list[tuple[_Op, IState, float]]] = {}
        self._atom_id = self.comp.index.get
        self._reopen, self._cut = False, False
        self._last_report = time.monotonic()
        self._start = time.monotonic()
        self._pruned_now = False
        self.uses_costs = self.task.uses_costs
        self._counting: dict[str, object] | None = None
        self._bound_found: Bound | None = None  # (the task's: computed once for every run of a repl loop)

    def forget(self) -> None:
        """Drop what depends on K's current knowledge (the successor cache), keeping the compiled task and the
        relaxation: the next search of a repl loop sees what the last candidate taught, without rebuilding."""
        self._succ.clear()

    # -- checks
    def check_value(self, c: GCheck, state: IState) -> bool:
        """The truth of check atom ``c`` in ``state`` by its level (the literal's polarity aside)."""
        level = self.levels.get(c.name, Level.INT)
        if POLICY[level].reading is Reading.OPTIMISTIC:
            return c.positive  # no key needed
        return literal_value(level, self.kb, self._key(c, state), c.positive)

    def _key(self, c: GCheck, state: IState) -> tuple[object, ...]:
        ids = self._read_ids.get(c.name)
        if ids is None:
            return self.kb.key(c.name, c.args)
        atoms = self.comp.atoms
        return self.kb.key(c.name, c.args, [atoms[i] for i in state & ids])

    def _holds(self, f: GFormula, state: IState) -> bool:
        """Truth of a ground NNF formula in ``state`` (:func:`attachplan.grounding.evaluate`), checks by level;
        a check literal that fails marks the state's expansion as pruned."""

        def atom(a: GroundAtom) -> bool:
            i = self._atom_id(a)
            return i is not None and i in state

        def check(c: GCheck) -> bool:
            value = self.check_value(c, state)
            if value != c.positive:
                self._pruned_now = True
            return value

        return evaluate(f, atom, check)

    # -- successors
    def _candidates(self, state: IState) -> Iterator[_Op]:
        by_atom = self.comp.by_atom
        seen: list[_Op] = list(self.comp.free_ops)
        for a in state:
            ops = by_atom.get(a)
            if ops:
                seen.extend(ops)
        seen.sort(key=lambda o: o.index)
        return iter(seen)

    def successors(self, state: IState) -> list[tuple[_Op, IState, float]]:
        """Feasible successors of ``state`` (checks by level, constraints on the new state); cached."""
        cached = self._succ.get(state)
        if cached is not None:
            return cached
        self.counters.expansions += 1
        self._tick()
        out: list[tuple[_Op, IState, float]] = []
        for op in self._candidates(state):
            if not op.pre_pos <= state or not op.pre_neg.isdisjoint(state):
                continue
            self._pruned_now = False
            if not all(self._holds(f, state) for f in op.rest) or not all(
                self._check_literal(c, state) for c in op.checks
            ):
                if self._pruned_now:
                    self.counters.pruned += 1
                continue
            succ, cost = self._apply(op, state)
            self._pruned_now = False
            if not all(self._holds(f, succ) for f in self.comp.constraints):
                self.counters.pruned += 1
                continue
            self.counters.generated += 1
            out.append((op, succ, cost))
        self._succ[state] = out
        return out

    def _check_literal(self, c: GCheck, state: IState) -> bool:
        ok = self.check_value(c, state) == c.positive
        if not ok:
            self._pruned_now = True
        return ok

    def _apply(self, op: _Op, state: IState) -> tuple[IState, float]:
        if not op.cond:
            return (state - op.uncond_dels) | op.uncond_adds, op.uncond_cost
        adds, dels, cost = set(op.uncond_adds), set(op.uncond_dels), op.uncond_cost
        for cond, a, d, c in op.cond:
            if self._holds(cond, state):
                adds |= a
                dels |= d
                cost += c
        return (state - dels) | adds, cost

    def is_goal(self, state: IState) -> bool:
        return self._holds(self.comp.goal, state)

    def initial_ok(self) -> bool:
        """Whether S0 satisfies every ``always`` constraint."""
        return all(self._holds(f, self.comp.init) for f in self.comp.constraints)

    def _tick(self) -> None:
        if self.deadline.expired():
            raise _Limit
        now = time.monotonic()
        if now - self._last_report >= self.progress_every_s:
            self._last_report = now
            c = self.counters
            self.progress(
                f"lazy search: {c.expansions} expansions, {c.generated} generated, {c.pruned} pruned by checks, "
                f"{now - self._start:.1f} s"
            )

    # -- plans
    def _plan(self, ops: list[_Op], cost: float) -> tuple[m.Plan, float]:
        plan = m.Plan.sequential([o.step for o in ops])
        return plan, (cost if self.uses_costs else float(len(ops)))

    @staticmethod
    def _path(node: _Node) -> list[_Op]:
        ops: list[_Op] = []
        n: _Node | None = node
        while n is not None and n.op is not None:
            ops.append(n.op)
            n = n.parent
        return ops[::-1]

    def _outcome(
        self,
        status: Status,
        plans: list[tuple[m.Plan, float]],
        horizon: int | None,
        t_first: float | None,
        t_all: float | None,
        message: str = "",
        capped: bool = False,
    ) -> SearchOutcome:
        c = self.counters
        return SearchOutcome(
            plans=tuple(p for p, _ in plans),
            costs=tuple(x for _, x in plans),
            status=status,
            horizon=horizon,
            expansions=c.expansions,
            generated=c.generated,
            pruned=c.pruned,
            evaluations=c.evaluations,
            time_first_s=t_first,
            time_all_s=t_all,
            time_search_s=time.monotonic() - self._start,
            message=message,
            capped=capped,
            counting=self._counting,
        )

    def first_plan(self, optimal: bool = False, max_length: int | None = None) -> SearchOutcome:
        """One feasible plan: greedy (h_FF) or, if ``optimal``, a shortest one (A*, h_max).

        ``max_length`` bounds the plan length (UNSOLVABLE means: no feasible
        plan of at most that length).
        """
        self._start = time.monotonic()
        try:
            if not self.grounding.goal_reachable or not self.initial_ok():
                return self._outcome(Status.UNSOLVABLE, [], None, None, None, "no plan: goal not reachable")
            node = self._astar(max_length) if optimal else self._gbfs(max_length)
        except _Limit:
            return self._outcome(Status.LIMIT, [], None, None, None, "time limit reached in the lazy search")
        if node is None:
            bound = f" of length <= {max_length}" if max_length is not None else ""
            return self._outcome(Status.UNSOLVABLE, [], None, None, None, f"no feasible plan{bound}")
        ops = self._path(node)
        t = time.monotonic() - self._start
        return self._outcome(Status.SOLVED, [self._plan(ops, node.cost)], len(ops), t, t)

    def _h_ff(self, state: IState) -> tuple[float, set[int]]:
        self.counters.evaluations += 1
        return self.relax.h_ff_rpg(state) if self.heuristic == "rpg" else self.relax.h_ff(state)

    def _h_max(self, state: IState) -> float:
        self.counters.evaluations += 1
        return self.relax.h_max_rpg(state) if self.heuristic == "rpg" else self.relax.h_max(state)

    def _gbfs(self, max_length: int | None) -> _Node | None:
        """Greedy best-first search with h_FF and helpful actions (see :attr:`greedy`)."""
        root = _Node(self.comp.init, None, None, 0, 0.0)
        if self.is_goal(root.state):
            return root
        search = self._lazy_gbfs if self.greedy == "lazy" else self._eager_gbfs
        self._reopen, self._cut = False, False
        node = search(root, max_length)
        if node is None and self._cut:
            # the bound cut some path: search again, reopening states reached by shorter paths,
            # so that "no plan" means none of length <= max_length
            self._reopen = True
            node = search(root, max_length)
        return node

    def _eager_gbfs(self, root: _Node, max_length: int | None) -> _Node | None:
        """Eager GBFS: h_FF computed for each generated state; helpful successors in a second list."""
        h0, helpful0 = self._h_ff(root.state)
        if h0 == INF:
            return None
        counter = itertools.count()
        opens: list[list[tuple[float, int, _Node, set[int]]]] = [[], []]
        heapq.heappush(opens[0], (h0, next(counter), root, helpful0))
        best_g: dict[IState, int] = {root.state: 0}
        expanded: set[tuple[IState, int]] = set()
        turn = 0
        while opens[0] or opens[1]:
            turn = 1 - turn
            q = opens[turn] if opens[turn] else opens[1 - turn]
            _, _, node, helpful = heapq.heappop(q)
            if best_g.get(node.state, -1) < node.g or (node.state, node.g) in expanded:
                continue
            expanded.add((node.state, node.g))
            if max_length is not None and node.g >= max_length:
                self._cut = True
                continue
            for op, succ, cost in self.successors(node.state):
                child = self._visit(best_g, node, op, succ, cost, max_length)
                if child is None:
                    continue
                if self.is_goal(succ):
                    return child
                h, child_helpful = self._h_ff(succ)
                if h == INF:
                    continue
                entry = (h, next(counter), child, child_helpful)
                heapq.heappush(opens[0], entry)
                if op.index in helpful:
                    heapq.heappush(opens[1], entry)
        return None

    def _visit(
        self, best_g: dict[IState, int], node: _Node, op: _Op, succ: IState, cost: float, max_length: int | None
    ) -> _Node | None:
        """The child node if ``succ`` is new (or, when reopening, reached by a shorter path)."""
        g = node.g + 1
        old = best_g.get(succ)
        if old is not None and (not self._reopen or old <= g):
            return None
        best_g[succ] = g
        return _Node(succ, node, op, g, node.cost + cost)

    def _lazy_gbfs(self, root: _Node, max_length: int | None) -> _Node | None:
        """Lazy GBFS (deferred evaluation, as Fast Downward's ``lazy_greedy`` with preferred operators).

        Successors enter the open lists with their parent's h_FF and are
        evaluated when popped; successors by helpful actions also enter the
        preferred list, which gets 1000 extra turns whenever h improves.
        Successors (and so their checks) are still generated eagerly at
        expansion.
        """
        counter = itertools.count()
        opens: list[list[tuple[float, int, _Node]]] = [[(0.0, next(counter), root)], []]
        best_g: dict[IState, int] = {root.state: 0}
        expanded: set[tuple[IState, int]] = set()
        best_h, boost, turn = INF, 0, 0
        while opens[0] or opens[1]:
            if boost > 0 and opens[1]:
                boost -= 1
                q = opens[1]
            else:
                turn = 1 - turn
                q = opens[turn] if opens[turn] else opens[1 - turn]
            _, _, node = heapq.heappop(q)
            if best_g.get(node.state, -1) < node.g or (node.state, node.g) in expanded:
                continue
            expanded.add((node.state, node.g))
            h, helpful = self._h_ff(node.state)
            if h == INF:
                continue
            if h < best_h:
                best_h, boost = h, boost + 1000
            if max_length is not None and node.g >= max_length:
                self._cut = True
                continue
            succs = self.successors(node.state)
            for op, succ, cost in sorted(succs, key=lambda x: x[0].index not in helpful):
                child = self._visit(best_g, node, op, succ, cost, max_length)
                if child is None:
                    continue
                if self.is_goal(succ):
                    return child
                entry = (h, next(counter), child)
                heapq.heappush(opens[0], entry)
                if op.index in helpful:
                    heapq.heappush(opens[1], entry)
        return None

    def _astar(self, max_length: int | None, counting_after_s: float | None = None) -> _Node | None:
        """A* on plan length with h_max; goal test at expansion.

        ``counting_after_s``: after that many seconds, every f is at least the operator-counting bound from
        then on (module doc; all_plans only: the shortest plan it then returns may be another one).
        """
        root = _Node(self.comp.init, None, None, 0, 0.0)
        h0 = self._h_max(root.state)
        if h0 == INF:
            return None
        counter = itertools.count()
        heap: list[tuple[float, int, int, _Node]] = [(h0, 0, next(counter), root)]
        best_g: dict[IState, int] = {root.state: 0}
        hcache: dict[IState, float] = {root.state: h0}
        floor = 0.0  # every plan has at least this many steps
        bound_at = INF if counting_after_s is None else time.monotonic() + counting_after_s
        while heap:
            if time.monotonic() >= bound_at:
                bound_at = INF
                least = self._counting_floor(heap[0][0])
                if max_length is not None and least > max_length:
                    return None
                if least > floor:
                    floor = least
                    heap = [(max(e[0], floor), e[1], e[2], e[3]) for e in heap]
                    heapq.heapify(heap)
            f, _, _, node = heapq.heappop(heap)
            if best_g.get(node.state, -1) < node.g:
                continue
            if self.is_goal(node.state):
                return node
            if max_length is not None and node.g >= max_length:
                continue
            for op, succ, cost in self.successors(node.state):
                g = node.g + 1
                old = best_g.get(succ)
                if old is not None and old <= g:
                    continue
                best_g[succ] = g
                h = hcache.get(succ)
                if h is None:
                    h = self._h_max(succ)
                    hcache[succ] = h
                if h == INF or (max_length is not None and g + h > max_length):
                    continue
                heapq.heappush(heap, (max(g + h, floor), -g, next(counter), _Node(succ, node, op, g, node.cost + cost)))
        return None

    def _counting_floor(self, f: float) -> float:
        """The operator-counting bound (checks optimistic, so a lower bound at every level), or 0; its figures
        in :attr:`SearchOutcome.counting`."""
        found = self._bound_found
        if found is None or found.status == "cancelled":
            found = self._bound_found = counting_bound(self.task, cancelled=self.deadline.expired)
        used = found.bound is not None and found.bound > f
        self._counting = {**found.as_json(), "used": used}
        if found.bound is None:
            self.progress(f"lazy search: no operator-counting bound ({found.status}, {found.seconds:.2f} s)")
            return 0.0
        self.progress(f"lazy search: every plan has at least {found.bound} steps (operator counting, checks "
                      f"optimistic; {found.seconds:.2f} s){'' if used else f', not above f = {f:g}'}")
        return float(found.bound)

    # -- enumeration
    def all_plans(self, horizon: int | None = None, cap: int = 10000, max_length: int | None = None) -> SearchOutcome:
        """Every feasible plan of length exactly H, each once, at most ``cap``.

        H is ``horizon`` if given, else H* — the length of a shortest feasible
        plan (A*, bounded by ``max_length`` if given).  Plans come in the
        order of the ground operators (lexicographic by action and arguments
        at each step).
        """
        self._start = time.monotonic()
        self._counting = None
        t_first: float | None = None
        if not self.grounding.goal_reachable:
            return self._outcome(Status.UNSOLVABLE, [], horizon, None, None, "no plan: goal not reachable")
        try:
            if not self.initial_ok():
                return self._outcome(Status.UNSOLVABLE, [], horizon, None, None, "S0 violates a constraint")
            if horizon is None:
                node = self._astar(max_length, self.counting_after_s)
                if node is None:
                    bound = f" of length <= {max_length}" if max_length is not None else ""
                    return self._outcome(Status.UNSOLVABLE, [], None, None, None, f"no feasible plan{bound}")
                horizon = node.g
                t_first = time.monotonic() - self._start
                optimistic = sorted(c for c, lv in self.levels.items() if lv in (Level.FILT, Level.REPL))
                if optimistic:  # their candidates are checked after: H* may be longer, or no plan exist at all
                    self.progress(f"lazy search: shortest candidate length {horizon} (optimistic at "
                                  f"filt/repl: {', '.join(optimistic)}; the candidates are checked next)")
                else:
                    self.progress(f"lazy search: shortest feasible plan length H* = {horizon}")
        except _Limit:
            return self._outcome(Status.LIMIT, [], horizon, None, None, "time limit reached in the lazy search")
        plans: list[tuple[m.Plan, float]] = []
        self._reach: dict[tuple[IState, int], bool] = {}
        self._hmax: dict[IState, float] = {}
        try:
            for ops, cost in self._enumerate(self.comp.init, horizon):
                plans.append(self._plan(ops, cost))
                if t_first is None:
                    t_first = time.monotonic() - self._start
                if len(plans) >= cap:
                    t = time.monotonic() - self._start
                    return self._outcome(Status.SOLVED, plans, horizon, t_first, t, capped=True)
        except _Limit:
            status = Status.SOLVED if plans else Status.LIMIT
            return self._outcome(status, plans, horizon, t_first, None, "time limit reached while enumerating plans")
        t = time.monotonic() - self._start
        if not plans:
            return self._outcome(Status.UNSOLVABLE, [], horizon, None, t, f"no feasible plan of length {horizon}")
        return self._outcome(Status.SOLVED, plans, horizon, t_first, t)

    def _bound(self, state: IState) -> float:
        h = self._hmax.get(state)
        if h is None:
            h = self._h_max(state)
            self._hmax[state] = h
        return h

    def reachable_in(self, state: IState, k: int) -> bool:
        """Whether some feasible path of exactly ``k`` steps leads from ``state`` to a goal state.

        Memoised on (state, k); iterative (an explicit stack), so long
        horizons never hit Python's recursion limit.
        """
        memo = self._reach
        cached = memo.get((state, k))
        if cached is not None:
            return cached
        # frames: [state, steps left, successor states or None (not yet expanded), next index]
        stack: list[list[Any]] = [[state, k, None, 0]]
        ret = False
        while stack:
            frame = stack[-1]
            s, j, succs = frame[0], frame[1], frame[2]
            if succs is None:
                known = memo.get((s, j))
                if known is None and j == 0:
                    known = memo[(s, j)] = self.is_goal(s)
                elif known is None and self._bound(s) > j:
                    known = memo[(s, j)] = False
                if known is not None:
                    stack.pop()
                    ret = known
                    continue
                frame[2] = succs = [t for _, t, _ in self.successors(s)]
            elif ret:
                memo[(s, j)] = True
                stack.pop()
                continue
            else:
                frame[3] += 1
            if frame[3] < len(succs):
                stack.append([succs[frame[3]], j - 1, None, 0])
            else:
                memo[(s, j)] = False
                stack.pop()
                ret = False
        return memo[(state, k)]

    def _viable(self, state: IState, k: int) -> list[tuple[_Op, IState, float]]:
        """Successors of ``state`` from which the goal is reachable in exactly ``k - 1`` steps."""
        return [x for x in self.successors(state) if self.reachable_in(x[1], k - 1)]

    def _enumerate(self, state: IState, k: int) -> Iterator[tuple[list[_Op], float]]:
        """Every feasible path of exactly ``k`` steps from ``state`` to a goal, depth first, iteratively."""
        if not self.reachable_in(state, k):
            return
        if k == 0:
            yield [], 0.0
            return
        path: list[tuple[_Op, float]] = []
        frames: list[list[Any]] = [[self._viable(state, k), 0]]
        while frames:
            frame = frames[-1]
            succs, i = frame
            if i >= len(succs):
                frames.pop()
                if frames:
                    path.pop()
                continue
            frame[1] += 1
            op, succ, cost = succs[i]
            path.append((op, cost))
            if len(path) == k:
                yield [o for o, _ in path], sum(c for _, c in path)
                path.pop()
                continue
            frames.append([self._viable(succ, k - len(path)), 0])
