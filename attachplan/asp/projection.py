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
p20: 40 275 solver variables at H* instead of 72 706, learnt lemmas of ~116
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
from attachplan.asp.compile import free_vars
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
    original: Task
    """The task the plans are judged on."""
    task: Task
    """The task the encoding is compiled from (``original`` where nothing is dropped)."""
    dropped: dict[str, Dropped]
    """Action name -> what was dropped; actions not listed are unchanged."""

    @classmethod
    def identity(cls, task: Task) -> Projection:
        return cls(task, task, {})

    def reduce(self, name: str, args: tuple[str, ...]) -> tuple[str, ...]:
        """The projected arguments of the original ground action ``name(args)``."""
        d = self.dropped.get(name)
        return args if d is None else tuple(args[i] for i in d.kept)

    def restore(self, name: str, args: tuple[str, ...], holds: Callable[[m.GroundAtom], bool]) -> tuple[str, ...]:
        """The original arguments of ``name(args)`` (projected), ``holds`` the state before it."""
        d = self.dropped.get(name)
        if d is None:
            return args
        params = self.original.actions[name].params
        full: list[str | None] = [None] * len(params)
        for i, a in zip(d.kept, args):
            full[i] = a
        for atom, positions in d.binders:
            choices = [self.original.objects_of(params[i].types) for i in positions]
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
    def group(p: str) -> Group | None:
        return find_group(task, p) if p in task.fluent_predicates else None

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
        return Projection.identity(task)
    domain = dataclasses.replace(task.domain, actions=tuple(actions))
    info = dataclasses.replace(task.info, domain=domain, actions={a.name: a for a in actions})
    return Projection(task, dataclasses.replace(task, info=info), dropped)


def _droppable(action: m.Action, group: Callable[[str], Group | None]) -> list[tuple[m.Atom, tuple[int, ...]]]:
    """Binder atoms and the parameter positions each determines (greedy, each parameter once).

    A binder is used only if its fixed positions hold constants or parameters that stay, and a
    parameter at a fixed position of a used binder stays, so every partition is named by kept ones.
    """
    index = {p.name: i for i, p in enumerate(action.params)}
    keep = _var_names(action.effects)
    out: list[tuple[m.Atom, tuple[int, ...]]] = []
    taken: set[str] = set()
    for c in conjuncts(action.precondition):
        g = group(c.pred) if isinstance(c, m.Atom) else None
        if g is None:
            continue
        assert isinstance(c, m.Atom)
        fixed = {a.name for i in g.fixed for a in (c.args[i],) if isinstance(a, m.Var)}
        if fixed & taken or not fixed <= set(index):
            continue
        keep |= fixed
        mine = sorted({a.name for a in c.args if isinstance(a, m.Var)} & set(index) - keep - taken,
                      key=index.__getitem__)
        if mine:
            out.append((c, tuple(index[n] for n in mine)))
            taken.update(mine)
    return out


def _rewrite(action: m.Action, kept: tuple[int, ...], names: set[str]) -> m.Action:
    inner: list[m.Formula] = []
    outer: list[m.Formula] = []
    for c in conjuncts(action.precondition):
        (inner if free_vars(c) & names else outer).append(c)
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
    """Every variable name anywhere in a model object, e.g. effects with their ``when`` conditions and
    costs, which compile.free_vars (formulas only) does not cover (conservative: bound ones count too)."""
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
