"""The normal form every compiler reads: formulas in negation normal form, built once per task.

A :class:`~attachplan.task.Task` carries its domain's and problem's formulas
(preconditions, ``when`` conditions, ``always`` constraints, the goal) in
this form (:func:`normal_domain`, :func:`normal_problem`, applied by the
checker when it builds the task):

- no ``imply``: ``(imply a b)`` is ``(or (not a) b)``;
- ``not`` only directly above an atom (predicate or check) or an equality:
  negations are pushed inwards by De Morgan's laws and quantifier duality;
- polarity is therefore on the literals, and ``and``/``or``/``exists``/``forall``
  mean what they say.

Spans are kept (each node keeps the span of the node it comes from, a pushed
negation the span of the ``not`` it came from), so errors still point at the
author's text.  The meaning is unchanged: :class:`~attachplan.semantics.Semantics`
gives a formula and its normal form the same value in every state.  The
compilers (asp, grounding, unified-planning) accept only this form and refuse
anything else with :func:`require` (an internal error: a task that skipped
normalisation).
"""

from __future__ import annotations

import dataclasses

from attachplan import model as m
from attachplan.errors import NO_SPAN, Span


def nnf(f: m.Formula, positive: bool = True, span: Span = NO_SPAN) -> m.Formula:
    """``f`` (or ``not f``) in negation normal form."""
    if isinstance(f, (m.Atom, m.Equals)):
        return f if positive else m.Not(f, span if span is not NO_SPAN else f.span)
    if isinstance(f, m.Not):
        return nnf(f.arg, not positive, f.span)
    if isinstance(f, m.Imply):
        return nnf(m.Or((m.Not(f.left, f.span), f.right), f.span), positive, span)
    if isinstance(f, (m.And, m.Or)):
        args = tuple(nnf(g, positive) for g in f.args)
        conj = isinstance(f, m.And) == positive
        return m.And(args, f.span) if conj else m.Or(args, f.span)
    if isinstance(f, (m.Exists, m.Forall)):
        body = nnf(f.body, positive)
        universal = isinstance(f, m.Forall) == positive
        return m.Forall(f.params, body, f.span) if universal else m.Exists(f.params, body, f.span)
    raise TypeError(f"not a formula: {f!r}")


def is_normal(f: m.Formula) -> bool:
    """Whether ``f`` is in the normal form above."""
    if isinstance(f, (m.Atom, m.Equals)):
        return True
    if isinstance(f, m.Not):
        return isinstance(f.arg, (m.Atom, m.Equals))
    if isinstance(f, (m.And, m.Or)):
        return all(is_normal(g) for g in f.args)
    if isinstance(f, (m.Exists, m.Forall)):
        return is_normal(f.body)
    return False


def require(f: m.Formula) -> None:
    """Refuse a formula outside the normal form (compilers call it on what they are given)."""
    if not is_normal(f):
        raise TypeError(f"internal error: a formula outside negation normal form reached a compiler: {f!r}")


def _effects(effects: tuple[m.Effect, ...]) -> tuple[m.Effect, ...]:
    out: list[m.Effect] = []
    for e in effects:
        if isinstance(e, m.When):
            out.append(dataclasses.replace(e, condition=nnf(e.condition), effects=_effects(e.effects)))
        elif isinstance(e, m.ForallEffect):
            out.append(dataclasses.replace(e, effects=_effects(e.effects)))
        else:
            out.append(e)
    return tuple(out)


def normal_action(a: m.Action) -> m.Action:
    return dataclasses.replace(a, precondition=nnf(a.precondition), effects=_effects(a.effects))


def normal_domain(d: m.Domain) -> m.Domain:
    return dataclasses.replace(
        d,
        actions=tuple(normal_action(a) for a in d.actions),
        constraints=tuple(nnf(c) for c in d.constraints),
    )


def normal_problem(p: m.Problem) -> m.Problem:
    return dataclasses.replace(p, goal=nnf(p.goal))
