"""∀-step parallel steps as the asp backend's ``--parallel`` encoding defines them.

``attachplan/asp/encoding.lp`` (mode ``par``) lets a step hold any non-empty
set of actions, each applicable in the state where the step starts, such that
for two different actions A and B of the step

- A adds no atom that B deletes, and
- A adds or deletes no atom that B *reads* (an atom of B's precondition:
  ``reads(B,F,t)`` is emitted for every fluent atom occurring in it, for each
  binding of the precondition's own quantified variables; and an action with
  a state-dependent check in its precondition reads every atom of the check's
  ``:reads`` predicates),

and the ``always`` constraints hold in the state after the step (the
intermediate states of a serialisation are not constrained).  The generators
describe each applicable ground action by its add and delete atoms and the
atoms it reads (patterns, ``None`` matching any argument), and
:func:`steps` enumerates every such set.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

Atom = tuple[str, ...]
Pattern = tuple[str | None, ...]
"""A read atom; ``None`` stands for every object (a quantified variable of the precondition)."""


@dataclass(frozen=True)
class Occurrence:
    """One ground action applicable in the step's start state."""

    action: tuple[str, ...]
    adds: frozenset[Atom]
    dels: frozenset[Atom]
    reads: tuple[Pattern, ...]


def _matches(atom: Atom, pattern: Pattern) -> bool:
    return len(atom) == len(pattern) and all(p is None or p == a for a, p in zip(atom, pattern))


def _reads_any(b: Occurrence, atoms: frozenset[Atom]) -> bool:
    return any(_matches(f, p) for f in atoms for p in b.reads)


def interfere(a: Occurrence, b: Occurrence) -> bool:
    """Whether two different actions may not share a step (either direction)."""
    if a.adds & b.dels or b.adds & a.dels:
        return True
    return _reads_any(b, a.adds | a.dels) or _reads_any(a, b.adds | b.dels)


def steps(applicable: Sequence[Occurrence]) -> Iterator[tuple[Occurrence, ...]]:
    """Every non-empty set of pairwise non-interfering actions, each once, in a fixed order."""
    n = len(applicable)
    compatible = [
        {j for j in range(n) if j != i and not interfere(applicable[i], applicable[j])} for i in range(n)
    ]

    def extend(chosen: tuple[int, ...], candidates: list[int]) -> Iterator[tuple[Occurrence, ...]]:
        for k, j in enumerate(candidates):
            group = chosen + (j,)
            yield tuple(applicable[i] for i in group)
            yield from extend(group, [c for c in candidates[k + 1 :] if c in compatible[j]])

    yield from extend((), list(range(n)))


def apply(state_atoms: frozenset[Atom], group: Sequence[Occurrence]) -> frozenset[Atom]:
    """The state after a step (no two actions of a step disagree on an atom)."""
    dels = frozenset().union(*(o.dels for o in group))
    adds = frozenset().union(*(o.adds for o in group))
    return (state_atoms - dels) | adds
