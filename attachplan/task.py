"""The checked planning task: a domain and a problem with derived facts.

A :class:`Task` is what every later stage works on.  It is built by
:func:`attachplan.checker.check_task` and adds to the two model objects what
the stages need again and again: the type closure, the objects of each type,
the static/fluent split of predicates (a predicate no action changes is
static), the initial state, static facts, numeric values, and where each check
atom occurs.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field

from attachplan import model as m


@dataclass(frozen=True)
class Warning_:
    """A non-fatal diagnostic, printed as ``FILE:LINE:COL: warning: ...``."""

    message: str
    span: m.Span

    def render(self) -> str:
        return f"{self.span}: warning: {self.message}"


@dataclass(frozen=True, eq=False)
class DomainInfo:
    """A checked domain: lookup tables over its declarations."""

    domain: m.Domain
    ancestors: Mapping[str, frozenset[str]]
    """type -> the type and all its supertypes (always including ``object``)."""
    predicates: Mapping[str, m.PredicateDecl]
    functions: Mapping[str, m.FunctionDecl]
    checks: Mapping[str, m.CheckDecl]
    actions: Mapping[str, m.Action]
    fluent_predicates: frozenset[str]
    check_occurrences: Mapping[str, tuple[str, ...]]
    """check -> where its atoms occur: ``action NAME``, ``goal``, ``constraint``."""
    free_objects: tuple[m.Obj, ...] = ()
    """Names used in domain bodies that are not constants (resolved per problem)."""
    warnings: tuple[Warning_, ...] = ()

    @property
    def static_predicates(self) -> frozenset[str]:
        return frozenset(self.predicates) - self.fluent_predicates

    def is_subtype(self, sub: str, types: tuple[str, ...]) -> bool:
        """Whether an object of type ``sub`` fits a declared ``(either types)``."""
        anc = self.ancestors.get(sub, frozenset({sub, m.OBJECT}))
        return any(t in anc for t in types)


@dataclass(frozen=True, eq=False)
class Task:
    """A checked domain and problem."""

    info: DomainInfo
    problem: m.Problem
    object_types: Mapping[str, tuple[str, ...]]
    """object or constant -> its declared types."""
    objects_of_type: Mapping[str, tuple[str, ...]]
    """type -> every object of that type or a subtype, in declaration order."""
    init: frozenset[m.GroundAtom]
    values: Mapping[tuple[str, ...], float]
    """``(f, o1, ..., on)`` -> value, from ``(= (f o1 ... on) v)`` in :init."""
    check_occurrences: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    """check -> ``action NAME`` / ``constraint`` / ``goal`` places its atoms occur."""
    warnings: tuple[Warning_, ...] = ()
    problem_path: str = field(default="")

    # -- convenience views
    @property
    def domain(self) -> m.Domain:
        return self.info.domain

    @property
    def checks(self) -> Mapping[str, m.CheckDecl]:
        return self.info.checks

    @property
    def actions(self) -> Mapping[str, m.Action]:
        return self.info.actions

    @property
    def fluent_predicates(self) -> frozenset[str]:
        return self.info.fluent_predicates

    @property
    def static_facts(self) -> frozenset[m.GroundAtom]:
        return frozenset(a for a in self.init if a[0] not in self.info.fluent_predicates)

    @property
    def fluent_init(self) -> frozenset[m.GroundAtom]:
        return frozenset(a for a in self.init if a[0] in self.info.fluent_predicates)

    @property
    def uses_costs(self) -> bool:
        return self.problem.metric is not None or any(
            isinstance(e, m.Increase) for a in self.domain.actions for e in iter_effects(a.effects)
        )

    def objects(self, type_name: str = m.OBJECT) -> tuple[str, ...]:
        return self.objects_of_type.get(type_name, ())

    def objects_of(self, types: tuple[str, ...]) -> tuple[str, ...]:
        """Objects of any of ``types`` (an ``either``), in declaration order, once each."""
        if len(types) == 1:
            return self.objects(types[0])
        seen: dict[str, None] = {}
        for t in types:
            for o in self.objects(t):
                seen.setdefault(o, None)
        return tuple(seen)

    def value(self, function: str, *args: str) -> float:
        return self.values[(function, *args)]


def iter_effects(effects: tuple[m.Effect, ...]) -> Iterator[m.Effect]:
    """Every effect, descending into ``when`` and ``forall``."""
    for e in effects:
        yield e
        if isinstance(e, (m.When, m.ForallEffect)):
            yield from iter_effects(e.effects)


def iter_subformulas(f: m.Formula) -> Iterator[m.Formula]:
    """``f`` and all its subformulas, pre-order."""
    yield f
    if isinstance(f, m.Not):
        yield from iter_subformulas(f.arg)
    elif isinstance(f, (m.And, m.Or)):
        for g in f.args:
            yield from iter_subformulas(g)
    elif isinstance(f, m.Imply):
        yield from iter_subformulas(f.left)
        yield from iter_subformulas(f.right)
    elif isinstance(f, (m.Exists, m.Forall)):
        yield from iter_subformulas(f.body)


def effect_conditions(effects: tuple[m.Effect, ...]) -> Iterator[m.Formula]:
    """The conditions of every ``when`` among ``effects``."""
    for e in iter_effects(effects):
        if isinstance(e, m.When):
            yield e.condition
