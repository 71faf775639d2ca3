"""Invariants as redundant constraints on the states of the plan encoding (issue 16).

For every fluent predicate with a group that :mod:`attachplan.asp.groups`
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

from attachplan.asp.groups import Group, find_group
from attachplan.asp.names import NameMap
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
    found = rules(task, names)
    return "#program state(t).\n" + "\n".join(found) + "\n" if found else ""
