"""The planning model: frozen dataclasses for domains, problems and tasks.

The parser (:mod:`attachplan.syntax`) builds these objects directly from the
text; the checker (:mod:`attachplan.checker`) validates them and derives a
:class:`Task`.  Names are lower-cased (PDDL is case-insensitive).  Every node
has a ``span`` that does not take part in equality, so a model printed and
parsed again compares equal to the original.

Formulas (goal descriptions) are :class:`Atom` (a predicate or a check
atom), :class:`Equals`, :class:`Not`,
:class:`And`, :class:`Or`, :class:`Imply`, :class:`Exists`, :class:`Forall`.
Effects are :class:`Literal`, :class:`When`, :class:`ForallEffect` and
:class:`Increase`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Union

from attachplan.errors import NO_SPAN, Span

OBJECT = "object"
TOTAL_COST = "total-cost"


def _span() -> Span:
    return field(default=NO_SPAN, compare=False, repr=False)


# ---------------------------------------------------------------- terms


@dataclass(frozen=True)
class Var:
    """A variable ``?x`` (parameter or quantified)."""

    name: str
    span: Span = _span()


@dataclass(frozen=True)
class Obj:
    """An object or constant name."""

    name: str
    span: Span = _span()


Term = Union[Var, Obj]


@dataclass(frozen=True)
class Typed:
    """A typed name: a parameter ``?x - (either a b)``, object or constant."""

    name: str
    types: tuple[str, ...] = (OBJECT,)
    span: Span = _span()


# ---------------------------------------------------------------- formulas


@dataclass(frozen=True)
class Atom:
    """``(pred t1 ... tn)`` — a predicate atom, or a check atom when ``pred``
    names a check (``task.checks``)."""

    pred: str
    args: tuple[Term, ...] = ()
    span: Span = _span()


@dataclass(frozen=True)
class Equals:
    left: Term
    right: Term
    span: Span = _span()


@dataclass(frozen=True)
class Not:
    arg: Formula
    span: Span = _span()


@dataclass(frozen=True)
class And:
    args: tuple[Formula, ...] = ()
    span: Span = _span()


@dataclass(frozen=True)
class Or:
    args: tuple[Formula, ...] = ()
    span: Span = _span()


@dataclass(frozen=True)
class Imply:
    left: Formula
    right: Formula
    span: Span = _span()


@dataclass(frozen=True)
class Exists:
    params: tuple[Typed, ...]
    body: Formula
    span: Span = _span()


@dataclass(frozen=True)
class Forall:
    params: tuple[Typed, ...]
    body: Formula
    span: Span = _span()


Formula = Union[Atom, Equals, Not, And, Or, Imply, Exists, Forall]
TRUE: Formula = And(())


# ---------------------------------------------------------------- numbers and effects


@dataclass(frozen=True)
class Number:
    value: float
    span: Span = _span()


@dataclass(frozen=True)
class FuncTerm:
    """``(f t1 ... tn)`` — a static numeric function application."""

    name: str
    args: tuple[Term, ...] = ()
    span: Span = _span()


NumExpr = Union[Number, FuncTerm]


@dataclass(frozen=True)
class Literal:
    """An add (``positive``) or delete effect."""

    atom: Atom
    positive: bool = True
    span: Span = _span()


@dataclass(frozen=True)
class When:
    condition: Formula
    effects: tuple[Effect, ...]
    span: Span = _span()


@dataclass(frozen=True)
class ForallEffect:
    params: tuple[Typed, ...]
    effects: tuple[Effect, ...]
    span: Span = _span()


@dataclass(frozen=True)
class Increase:
    """``(increase (total-cost) amount)``."""

    amount: NumExpr
    span: Span = _span()


Effect = Union[Literal, When, ForallEffect, Increase]


# ---------------------------------------------------------------- declarations


@dataclass(frozen=True)
class TypeDecl:
    name: str
    parents: tuple[str, ...] = (OBJECT,)
    span: Span = _span()


@dataclass(frozen=True)
class PredicateDecl:
    name: str
    params: tuple[Typed, ...] = ()
    span: Span = _span()


@dataclass(frozen=True)
class FunctionDecl:
    name: str
    params: tuple[Typed, ...] = ()
    span: Span = _span()


@dataclass(frozen=True)
class CheckDecl:
    """``(:check (NAME params) :python "MODULE:FUNCTION" [:reads (PRED ...)])``."""

    name: str
    params: tuple[Typed, ...]
    python: str
    reads: tuple[str, ...] | None = None
    span: Span = _span()
    python_span: Span = _span()

    @property
    def state_dependent(self) -> bool:
        return self.reads is not None

    @property
    def module(self) -> str:
        return self.python.rpartition(":")[0]

    @property
    def function(self) -> str:
        return self.python.rpartition(":")[2]


@dataclass(frozen=True)
class Action:
    name: str
    params: tuple[Typed, ...] = ()
    precondition: Formula = TRUE
    effects: tuple[Effect, ...] = ()
    span: Span = _span()


@dataclass(frozen=True)
class Domain:
    name: str
    requirements: tuple[str, ...] = ()
    types: tuple[TypeDecl, ...] = ()
    constants: tuple[Typed, ...] = ()
    predicates: tuple[PredicateDecl, ...] = ()
    functions: tuple[FunctionDecl, ...] = ()
    checks: tuple[CheckDecl, ...] = ()
    constraints: tuple[Formula, ...] = ()
    actions: tuple[Action, ...] = ()
    span: Span = _span()

    @property
    def file(self) -> str:
        return self.span.file


@dataclass(frozen=True)
class FunctionValue:
    """``(= (f o1 ... on) value)`` in a problem's ``:init``."""

    term: FuncTerm
    value: float
    span: Span = _span()


@dataclass(frozen=True)
class Metric:
    """``(:metric minimize (total-cost))`` — the only metric supported."""

    direction: str = "minimize"
    span: Span = _span()


@dataclass(frozen=True)
class Problem:
    name: str
    domain_name: str
    requirements: tuple[str, ...] = ()
    objects: tuple[Typed, ...] = ()
    init: tuple[Atom, ...] = ()
    init_values: tuple[FunctionValue, ...] = ()
    goal: Formula = TRUE
    metric: Metric | None = None
    span: Span = _span()

    @property
    def file(self) -> str:
        return self.span.file


# ---------------------------------------------------------------- ground level

GroundAtom = tuple[str, ...]
"""A ground atom ``(pred, arg1, ..., argn)`` as a plain tuple of names."""


@dataclass(frozen=True)
class PlanStep:
    """One action occurrence of a plan: ``(name arg ...)``."""

    name: str
    args: tuple[str, ...] = ()

    def __str__(self) -> str:
        return "(" + " ".join((self.name, *self.args)) + ")"


@dataclass(frozen=True)
class Plan:
    """A plan: a sequence of steps; a parallel plan is a sequence of step sets.

    ``steps[t]`` holds the actions of time step t (one for a sequential plan).
    """

    steps: tuple[tuple[PlanStep, ...], ...]
    parallel: bool = False

    @staticmethod
    def sequential(actions: list[PlanStep] | tuple[PlanStep, ...]) -> Plan:
        return Plan(tuple((a,) for a in actions))

    @property
    def actions(self) -> tuple[PlanStep, ...]:
        """All actions in order (a serialization of a parallel plan)."""
        return tuple(a for group in self.steps for a in group)

    def __len__(self) -> int:
        return len(self.steps)
