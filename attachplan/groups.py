"""At-most-one groups of fluent atoms, for short state-dependent nogoods (docs/levels.md).

A group is a fluent predicate ``p`` with a set of *fixed* argument positions:
in every reachable state, at most one atom of ``p`` with given fixed
arguments is true (``cm-at ?c`` with no fixed position: the CM is over at most
one cell).  A nogood that forbids a read state S then needs, for each
partition of the group, only its true atom in S (which implies the others
false); partitions with no true atom in S still list all their atoms as false.

The invariant is proved by a simple sufficient induction, in the style of
Fast Downward's invariant synthesis restricted to one predicate:

- the initial state has at most one atom per partition;
- every action has at most one add effect on ``p``, it is unconditional (not
  under ``when`` or ``forall``), and it comes with an unconditional delete of
  an atom ``p(args')`` with the same fixed arguments that the precondition
  requires true as a top-level conjunct (so the partition's only true atom is
  the one deleted, and the add leaves exactly one).

Parallel (∀-step) plans keep the invariant: two actions of a step that both
replace the partition's atom both read and delete it, which the encoding's
interference constraints forbid.
"""

from __future__ import annotations

import itertools
import weakref
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from attachplan import model as m
from attachplan.task import Task


@dataclass(frozen=True)
class Group:
    predicate: str
    fixed: tuple[int, ...]
    """Argument positions that identify a partition."""
    guard: str | None = None
    """A fluent ``g`` over the fixed arguments with ``p(f,*) true → g(f) true`` (proved together)."""

    def partition(self, atom: m.GroundAtom) -> tuple[str, ...]:
        return tuple(atom[1 + i] for i in self.fixed)


def conjuncts(f: m.Formula) -> list[m.Formula]:
    if isinstance(f, m.And):
        out: list[m.Formula] = []
        for g in f.args:
            out += conjuncts(g)
        return out
    return [f]


def _holds_for(task: Task, group: Group) -> bool:
    seen: set[tuple[str, ...]] = set()
    for atom in task.fluent_init:
        if atom[0] == group.predicate:
            key = group.partition(atom)
            if key in seen:
                return False
            if group.guard is not None and (group.guard, *key) not in task.fluent_init:
                return False
            seen.add(key)
    for action in task.domain.actions:
        if not _action_keeps(action, group):
            return False
    return True


def _guard_atom(group: Group, a: m.Atom) -> m.Atom:
    assert group.guard is not None
    return m.Atom(group.guard, tuple(a.args[i] for i in group.fixed))


def _action_keeps(action: m.Action, group: Group) -> bool:
    """The induction step for one action (see the module docstring)."""
    p, g = group.predicate, group.guard
    watched = {p} if g is None else {p, g}
    if any(isinstance(e, (m.When, m.ForallEffect)) and mentions(e.effects, watched) for e in action.effects):
        return False
    top = [e for e in action.effects if isinstance(e, m.Literal) and e.atom.pred == p]
    adds = [e.atom for e in top if e.positive]
    conj = conjuncts(action.precondition)
    required = {c for c in conj if isinstance(c, m.Atom)}
    forbidden = {c.arg for c in conj if isinstance(c, m.Not) and isinstance(c.arg, m.Atom)}
    deleted = {e.atom for e in action.effects if isinstance(e, m.Literal) and not e.positive}
    added = {e.atom for e in action.effects if isinstance(e, m.Literal) and e.positive}
    if len(adds) > 1:
        return False
    replaced = [d for d in deleted if d.pred == p and d in required]
    for add in adds:
        same_partition = [d for d in replaced if all(d.args[i] == add.args[i] for i in group.fixed)]
        empty = g is not None and _guard_atom(group, add) in forbidden
        if not same_partition and not empty:
            return False
        if g is not None:
            ga = _guard_atom(group, add)
            if ga not in added and not (ga in required and ga not in deleted):
                return False
    if g is not None:
        for d in deleted:
            if d.pred != g:
                continue
            # the guard goes: the partition's (only) atom must go too, and none may come
            if not any(_guard_atom(group, r) == d for r in replaced) or any(
                _guard_atom(group, a) == d for a in adds
            ):
                return False
    return True


def mentions(effects: tuple[m.Effect, ...], preds: set[str]) -> bool:
    for e in effects:
        if isinstance(e, m.Literal) and e.atom.pred in preds:
            return True
        if isinstance(e, (m.When, m.ForallEffect)) and mentions(e.effects, preds):
            return True
    return False


_FOUND: weakref.WeakKeyDictionary[Task, dict[str, Group | None]] = weakref.WeakKeyDictionary()
"""Per task, :func:`find_group`'s answers (asked at start-up by the projection, the pairs, the invariants
and the nogood shortener)."""


def find_group(task: Task, p: str) -> Group | None:
    """The strongest provable group of the fluent predicate ``p`` (fewest fixed positions), or None."""
    found = _FOUND.setdefault(task, {})
    if p not in found:
        found[p] = _find_group(task, p)
    return found[p]


def _find_group(task: Task, p: str) -> Group | None:
    arity = len(task.info.predicates[p].params)
    if arity == 0:
        return None
    candidates = [()] + [c for c in itertools.combinations(range(arity), arity - 1) if c]
    guards = [None] + sorted(task.fluent_predicates - {p})
    return next(
        (
            grp
            for fixed in candidates
            for guard in guards
            if guard is None or len(task.info.predicates[guard].params) == len(fixed)
            for grp in (Group(p, tuple(fixed), guard),)
            if _holds_for(task, grp)
        ),
        None,
    )


def find_groups(task: Task) -> dict[str, Group]:
    """For each fluent predicate read by a state-dependent check, its strongest provable group."""
    reads = {r for d in task.checks.values() for r in (d.reads or ())}
    out: dict[str, Group] = {}
    for p in sorted(reads):
        found = find_group(task, p)
        if found is not None:
            out[p] = found
    return out


Literals = list[int]


class Shortener:
    """Builds the literals of 'the read state is S' using the groups."""

    def __init__(self, groups: Mapping[str, Group]):
        self.groups = dict(groups)

    def for_reads(
        self, reads: frozenset[str]
    ) -> Callable[[frozenset[m.GroundAtom], Mapping[m.GroundAtom, int]], Literals]:
        def same(state: frozenset[m.GroundAtom], atoms: Mapping[m.GroundAtom, int]) -> Literals:
            covered: set[tuple[str, tuple[str, ...]]] = set()
            for a in state:
                g = self.groups.get(a[0])
                if g is not None:
                    covered.add((a[0], g.partition(a)))
            out: Literals = []
            for a, lit in atoms.items():
                if a in state:
                    out.append(lit)
                    continue
                g = self.groups.get(a[0])
                if g is not None and (a[0], g.partition(a)) in covered:
                    continue
                out.append(-lit)
            return out

        return same
