"""Action parameters the state determines, projected out of the asp encoding (docs/asp-scaling.md).

A parameter ``?m`` of an action is *state-determined* when

- no effect mentions it (nor a ``when`` condition or a cost), and
- a top-level positive conjunct of the precondition is an atom of a fluent
  predicate with a proven at-most-one group (attachplan/groups.py) that has
  ``?m`` at a free position and only constants or other kept parameters at
  the group's fixed positions (legged: ``place ?l ?c ?m`` requires
  ``(cm-at ?m)``, and the CM is over at most one cell).

In every reachable state at most one value of ``?m`` makes the precondition
true, so the action ``a(P)`` with ``?m`` dropped and the precondition
``(and C (exists (?m) D))`` (``C`` the conjuncts without ``?m``, ``D`` those
with it) has exactly the transitions of the original actions, one for one:
the plans are the same, only the encoding's action atoms are fewer (legged
p20: 72 706 solver variables at H* instead of 40 275, learnt lemmas of ~116
literals instead of ~258). :class:`Projection` maps between the two: a model's
``occurs(a(P),t)`` gets back its dropped arguments from the binder atom true in
state t-1, and a plan is blocked through the projected terms.

Only the asp encoding sees the projected task; everything that judges a plan
(the semantics, the checks, the validator) works on the original one.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

from attachplan import model as m
from attachplan.groups import Group, conjuncts, find_group
from attachplan.task import Task


@dataclass(frozen=True)
class Dropped:
    """How the dropped parameters of one action are read back from the state before it."""

    kept: tuple[int, ...]
    """Positions of the original parameters that the projected action keeps."""
    binders: tuple[tuple[m.Atom, tuple[int, ...]], ...]
    """Per binder atom (lifted, over the original parameters): the dropped parameter positions it binds."""


@dataclass(frozen=True)
class Projection:
    task: Task
    """The task the encoding is compiled from (the original one where nothing is dropped)."""
    dropped: dict[str, Dropped]
    """Action name -> what was dropped; actions not listed are unchanged."""

    def reduce(self, name: str, args: tuple[str, ...]) -> tuple[str, ...]:
        """The projected arguments of the original ground action ``name(args)``."""
        d = self.dropped.get(name)
        return args if d is None else tuple(args[i] for i in d.kept)

    def restore(self, original: Task, name: str, args: tuple[str, ...],
                holds: Callable[[m.GroundAtom], bool]) -> tuple[str, ...]:
        """The original arguments of ``name(args)`` (projected), ``holds`` the state before it."""
        d = self.dropped.get(name)
        if d is None:
            return args
        params = original.actions[name].params
        full: list[str | None] = [None] * len(params)
        for i, a in zip(d.kept, args):
            full[i] = a
        for atom, positions in d.binders:
            choices = [original.objects_of(params[i].types) for i in positions]
            for values in itertools.product(*choices):
                for i, v in zip(positions, values):
                    full[i] = v
                if holds(_ground(atom, params, full)):
                    break
            else:
                raise AssertionError(f"no state-determined value of {name}{args} holds in its state")
        assert all(v is not None for v in full)
        return tuple(v for v in full if v is not None)


def project(task: Task) -> Projection:
    """Drop every state-determined parameter (module docstring); the task itself if there is none."""
    groups: dict[str, Group | None] = {}

    def group(p: str) -> Group | None:
        if p not in groups:
            groups[p] = find_group(task, p) if p in task.fluent_predicates else None
        return groups[p]

    actions: list[m.Action] = []
    dropped: dict[str, Dropped] = {}
    for action in task.domain.actions:
        found = _droppable(action, group)
        if not found:
            actions.append(action)
            continue
        names = {action.params[i].name for _, ps in found for i in ps}
        kept = tuple(i for i, p in enumerate(action.params) if p.name not in names)
        dropped[action.name] = Dropped(kept, tuple(found))
        actions.append(_rewrite(action, kept, names))
    if not dropped:
        return Projection(task, {})
    domain = dataclasses.replace(task.domain, actions=tuple(actions))
    info = dataclasses.replace(task.info, domain=domain, actions={a.name: a for a in actions})
    return Projection(dataclasses.replace(task, info=info), dropped)


def _droppable(action: m.Action, group: Callable[[str], Group | None]) -> list[tuple[m.Atom, tuple[int, ...]]]:
    """Binder atoms and the parameter positions each determines (greedy, each parameter once)."""
    index = {p.name: i for i, p in enumerate(action.params)}
    in_effects = _var_names(action.effects)
    out: list[tuple[m.Atom, tuple[int, ...]]] = []
    taken: set[str] = set()
    for c in conjuncts(action.precondition):
        if not isinstance(c, m.Atom):
            continue
        g = group(c.pred)
        if g is None:
            continue
        fixed = [c.args[i] for i in g.fixed]
        free = [a for i, a in enumerate(c.args) if i not in g.fixed]
        if any(isinstance(a, m.Var) and (a.name in taken or a.name not in index) for a in fixed):
            continue
        fixed_names = {a.name for a in fixed if isinstance(a, m.Var)}
        mine = sorted({a.name for a in free if isinstance(a, m.Var)
                       and a.name in index and a.name not in in_effects and a.name not in taken
                       and a.name not in fixed_names}, key=index.__getitem__)
        if mine:
            out.append((c, tuple(index[n] for n in mine)))
            taken.update(mine)
    # a parameter at a fixed position of a later binder must be kept: drop such binders
    return [(c, ps) for c, ps in out if not any(
        isinstance(a, m.Var) and a.name in taken for g in (group(c.pred),) if g is not None
        for a in (c.args[i] for i in g.fixed))]


def _rewrite(action: m.Action, kept: tuple[int, ...], names: set[str]) -> m.Action:
    inner = [c for c in conjuncts(action.precondition) if _var_names(c) & names]
    outer = [c for c in conjuncts(action.precondition) if not _var_names(c) & names]
    params = tuple(p for p in action.params if p.name in names)
    body: m.Formula = inner[0] if len(inner) == 1 else m.And(tuple(inner))
    pre = m.And((*outer, m.Exists(params, body)))
    return dataclasses.replace(action, params=tuple(action.params[i] for i in kept), precondition=pre)


def _ground(atom: m.Atom, params: tuple[m.Typed, ...], values: list[str | None]) -> m.GroundAtom:
    env = {p.name: v for p, v in zip(params, values)}
    out: list[str] = []
    for t in atom.args:
        v = env.get(t.name) if isinstance(t, m.Var) else t.name
        assert v is not None
        out.append(v)
    return (atom.pred, *out)


def _var_names(x: Any) -> set[str]:
    """Every variable name anywhere in a model object (conservative: bound ones count too)."""
    return {v.name for v in _walk(x) if isinstance(v, m.Var)}


def _walk(x: Any) -> Iterator[Any]:
    yield x
    if isinstance(x, (tuple, list)):
        for y in x:
            yield from _walk(y)
    elif dataclasses.is_dataclass(x) and not isinstance(x, type):
        for f in dataclasses.fields(x):
            if f.name != "span":
                yield from _walk(getattr(x, f.name))
