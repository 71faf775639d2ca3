"""Invariants as redundant constraints on the states of the plan encoding (issue 16).

For every fluent predicate with a group that :mod:`attachplan.groups`
proves by induction (at most one true atom per partition of the fixed
argument positions, and, with a guard ``g``, ``p(f,*) → g(f)``), the states
``holds(F,t)`` get the same facts as constraints: pairwise at-most-one
clauses within a partition and the guard's implication.  They hold in every
reachable state of the classical task (checks only remove plans, ``always``
constraints only remove states, and a ∀-step parallel step reaches a state of
one of its serialisations), so they remove no plan; they give clasp short
nogoods that it would otherwise have to learn, per horizon, through the frame
axioms.  Multi-predicate invariants (Fast Downward's, e.g. blocks'
``on/ontable/holding``) are not synthesised.
"""

from __future__ import annotations

from dataclasses import dataclass

from attachplan import model as m
from attachplan.asp.names import NameMap
from attachplan.groups import Group, conjuncts, find_group, mentions
from attachplan.task import Task


def groups(task: Task) -> list[Group]:
    """Every provable group, one per fluent predicate that has one."""
    return [g for p in sorted(task.fluent_predicates) for g in (find_group(task, p),) if g is not None]


def rules(task: Task, names: NameMap) -> list[str]:
    """The constraints of every provable group, for the ``state(t)`` part."""
    out: list[str] = []
    for g in groups(task):
        arity = len(task.info.predicates[g.predicate].params)
        xs = [f"X{i}" for i in range(arity)]
        ys = [x if i in g.fixed else f"Y{i}" for i, x in enumerate(xs)]
        free_x = [xs[i] for i in range(arity) if i not in g.fixed]
        free_y = [ys[i] for i in range(arity) if i not in g.fixed]
        p = names.asp(g.predicate)
        left, right = f"{p}({','.join(xs)})", f"{p}({','.join(ys)})"
        order = f"({','.join(free_x)},) < ({','.join(free_y)},)"
        out.append(f":- holds({left},t), holds({right},t), {order}.")
        if g.guard is not None:
            guard = names.asp(g.guard) + (f"({','.join(xs[i] for i in g.fixed)})" if g.fixed else "")
            out.append(f":- holds({left},t), not holds({guard},t).")
    return out


def text(task: Task, names: NameMap) -> str:
    """The program text to add (empty if no group is provable)."""
    found = rules(task, names) + multi_rules(task, names)
    return "#program state(t).\n" + "\n".join(found) + "\n" if found else ""


# ---------------------------------------------------------------- multi-predicate groups


@dataclass(frozen=True)
class Member:
    """Atoms of ``pred`` whose arguments at ``key`` name the partition."""

    pred: str
    key: tuple[int, ...]


@dataclass(frozen=True)
class MultiGroup:
    """At most one true atom per partition among the atoms of all members (Fast Downward's mutex groups).

    Proved by induction: the initial state has at most one atom per partition,
    and every add effect of a member atom is balanced by a delete effect of a
    member atom with the same key terms that the precondition requires true
    (a top-level conjunct), deleting an atom that no other add of the action
    can re-add; the balancing deletes are pairwise distinct under every
    binding.  Members under ``when``/``forall`` effects refuse the group.
    """

    members: tuple[Member, ...]

    def member(self, pred: str) -> Member | None:
        return next((x for x in self.members if x.pred == pred), None)


def _unifiable(a: m.Atom, b: m.Atom) -> bool:
    """Whether two lifted atoms can denote the same ground atom under some binding (conservative)."""
    if a.pred != b.pred or len(a.args) != len(b.args):
        return False
    return all(isinstance(x, m.Var) or isinstance(y, m.Var) or x.name == y.name for x, y in zip(a.args, b.args))


def _key(atom: m.Atom, member: Member) -> tuple[str, ...]:
    return tuple(("?" if isinstance(atom.args[i], m.Var) else "") + atom.args[i].name for i in member.key)


def _unbalanced(task: Task, group: MultiGroup) -> tuple[m.Action, m.Atom] | None | bool:
    """The first add effect that breaks the induction (action, atom); True if unfixable; None if proved."""
    preds = {x.pred for x in group.members}
    for action in task.domain.actions:
        nested = [e for e in action.effects if isinstance(e, (m.When, m.ForallEffect))]
        if any(mentions(e.effects, preds) for e in nested):
            return True
        lits = [e for e in action.effects if isinstance(e, m.Literal) and e.atom.pred in preds]
        adds = [e.atom for e in lits if e.positive]
        required = {c for c in conjuncts(action.precondition) if isinstance(c, m.Atom)}
        dels = [e.atom for e in lits if not e.positive and e.atom in required]
        used: list[m.Atom] = []
        for add in adds:
            ma = group.member(add.pred)
            assert ma is not None
            match = next(
                (d for d in dels if d not in used and _key(d, group.member(d.pred) or ma) == _key(add, ma)
                 and not any(_unifiable(d, other) for other in adds if other is not add)
                 and not any(_unifiable(d, u) for u in used)),
                None,
            )
            if match is None:
                return action, add
            used.append(match)
    return None


def _init_ok(task: Task, group: MultiGroup) -> bool:
    seen: set[tuple[str, ...]] = set()
    for atom in task.fluent_init:
        member = group.member(atom[0])
        if member is None:
            continue
        key = tuple(atom[1 + i] for i in member.key)
        if key in seen:
            return False
        seen.add(key)
    return True


MAX_MEMBERS = 4


def multi_groups(task: Task) -> list[MultiGroup]:
    """Groups of two or more predicates, grown from each (predicate, key) as Fast Downward does:
    an unbalanced add is fixed by adding a member for an atom the action requires and deletes."""
    found: list[MultiGroup] = []
    seen: set[frozenset[Member]] = set()
    starts: list[Member] = []
    for p in sorted(task.fluent_predicates):
        arity = len(task.info.predicates[p].params)
        starts += [Member(p, (i,)) for i in range(arity)] + [Member(p, ())]
    queue = [MultiGroup((s,)) for s in starts]
    while queue:
        group = queue.pop(0)
        ident = frozenset(group.members)
        if ident in seen:
            continue
        seen.add(ident)
        verdict = _unbalanced(task, group)
        if verdict is None:
            if len(group.members) > 1 and _init_ok(task, group):
                found.append(group)
            continue
        if verdict is True or len(group.members) >= MAX_MEMBERS:
            continue
        assert not isinstance(verdict, bool)
        action, add = verdict
        ma = group.member(add.pred)
        assert ma is not None
        terms = [add.args[i] for i in ma.key]
        required = {c for c in conjuncts(action.precondition) if isinstance(c, m.Atom)}
        for e in action.effects:
            if not (isinstance(e, m.Literal) and not e.positive and e.atom in required):
                continue
            if e.atom.pred in {x.pred for x in group.members} or e.atom.pred not in task.fluent_predicates:
                continue
            positions = [next((i for i, a in enumerate(e.atom.args) if a == t), -1) for t in terms]
            if -1 in positions or len(set(positions)) != len(positions):
                continue
            queue.append(MultiGroup(group.members + (Member(e.atom.pred, tuple(positions)),)))
    return _maximal(found)


def _maximal(groups: list[MultiGroup]) -> list[MultiGroup]:
    sets = [frozenset(g.members) for g in groups]
    return [g for g, s in zip(groups, sets) if not any(s < o for o in sets)]


def multi_rules(task: Task, names: NameMap) -> list[str]:
    """Pairwise at-most-one constraints per partition of every multi-predicate group."""
    out: list[str] = []
    for g in multi_groups(task):
        terms: list[str] = []
        for j, member in enumerate(g.members):
            arity = len(task.info.predicates[member.pred].params)
            p = names.asp(member.pred)

            def term(suffix: str, member: Member = member, arity: int = arity, p: str = p, j: int = j) -> str:
                args = [f"K{member.key.index(i)}" if i in member.key else f"Z{j}_{i}{suffix}" for i in range(arity)]
                return p + (f"({','.join(args)})" if args else "")

            terms.append(term(""))
            free = [f"Z{j}_{i}" for i in range(arity) if i not in member.key]
            if free:  # two atoms of the same member in one partition
                order = f"({','.join(free)},) < ({','.join(x + 'b' for x in free)},)"
                out.append(f":- holds({term('')},t), holds({term('b')},t), {order}.")
        for i in range(len(terms)):
            for j in range(i + 1, len(terms)):
                out.append(f":- holds({terms[i]},t), holds({terms[j]},t).")
    return out
