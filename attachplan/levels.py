"""The integration levels as one table: how each level reads a check while searching, and what follows.

docs/levels.md describes the levels; this module is where their rules live,
so that every backend applies the same ones:

- **reading** — how the search takes a check literal it is about to rely on:
  ``evaluate`` (its real value through K; ``pre`` instances are cache hits),
  ``optimistic`` (the literal holds, in either polarity), or
  ``known-or-optimistic`` (K's value if K knows the instance, else optimistic);
- **precomputes** — every instance the problem can need is evaluated first;
- **post-checks** — candidate plans are simulated with the real checks
  afterwards and the infeasible ones discarded;
- **learns** — what a failed candidate taught (now in K) shapes the next
  candidates.

:func:`literal_value` is the one place a search reads a check literal by its
level (the lazy search and the reference backend call it; the asp
propagator and the UP compiler implement the same readings in clingo and in
static fluents).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Any, Protocol


class Level(str, Enum):
    """The integration levels (docs/levels.md)."""

    PRE = "pre"
    INT = "int"
    FILT = "filt"
    REPL = "repl"
    AUTO = "auto"

    def __str__(self) -> str:
        return self.value


class Reading(str, Enum):
    EVALUATE = "evaluate"
    OPTIMISTIC = "optimistic"
    KNOWN_OR_OPTIMISTIC = "known-or-optimistic"


@dataclass(frozen=True)
class Policy:
    reading: Reading
    precomputes: bool
    post_checks: bool
    learns: bool


POLICY: dict[Level, Policy] = {
    Level.PRE: Policy(Reading.EVALUATE, precomputes=True, post_checks=False, learns=False),
    Level.INT: Policy(Reading.EVALUATE, precomputes=False, post_checks=False, learns=False),
    Level.FILT: Policy(Reading.OPTIMISTIC, precomputes=False, post_checks=True, learns=False),
    Level.REPL: Policy(Reading.KNOWN_OR_OPTIMISTIC, precomputes=False, post_checks=True, learns=True),
}
"""Every concrete level's rules (``auto`` resolves to one of them before planning)."""

POST_LEVELS = tuple(level for level, p in POLICY.items() if p.post_checks)
"""The levels that check candidate plans afterwards; at most one of them per run."""


class _Knowledge(Protocol):
    def evaluate(self, key: Any) -> bool: ...

    def known(self, key: Any) -> bool | None: ...


def literal_value(level: Level, kb: _Knowledge, key: Any, positive: bool) -> bool:
    """The value a search gives the check *atom* of a literal of polarity ``positive`` at ``level``.

    Optimism is about the literal: an optimistic negated literal holds, so the
    atom is read as false.
    """
    reading = POLICY[level].reading
    if reading is Reading.EVALUATE:
        return kb.evaluate(key)
    if reading is Reading.KNOWN_OR_OPTIMISTIC:
        known = kb.known(key)
        if known is not None:
            return known
    return positive
