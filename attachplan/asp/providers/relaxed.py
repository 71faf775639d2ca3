"""The grounder's relaxed reachability as a provider: horizons below the goal's level, and its fixpoint.

gringo grounds step by step what is reachable in the delete relaxation
(positive bodies; negative literals and free check atoms optimistic), so
``goal(h)`` is absent exactly when the goal's relaxed (planning-graph) level
exceeds h: no plan of length h exists, without solving (backend.py,
``_Session.goal_possible``).  The horizons below the first one whose goal atom
the grounder derived are refuted; that horizon is ``extra.relaxed_bound``.

**The fixpoint.** Step t's rules read state t-1 only through ``holds(F,t-1)``
(encoding.lp; check atoms are step-independent choices, the probe's and pre's
values are facts that do not depend on the step).  So when the ``holds``
atoms of state t have the same status as those of state t-1 (absent,
possible, fact), every later step is grounded alike, no later state differs,
and a goal not derivable now never is: no horizon has a plan, and the run
ends at once (exit 10; ``extra.proof``).  The possible atoms only grow and the
facts only shrink from step to step, so the fixpoint comes within twice the
number of fluent atoms.  Pure checks at pre and the pure int checks the probe
decides (probe.py) enter with their real values; the other checks are
optimistic, as the progress line says.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import clingo

from attachplan.asp.horizon import Config, Loop, Proof, Provider, Session
from attachplan.solving import Level


def wording(loop: Loop) -> str:
    """How the relaxation reads the checks: which are decided (real values) and which optimistic."""
    checks = sorted(loop.task.checks)
    if not checks:
        return "relaxed"
    decided = set(loop.options.levels(Level.PRE)) | set(loop.probed)
    optimistic = [c for c in checks if c not in decided]
    if not optimistic:
        return "relaxed, checks decided"
    if len(optimistic) == len(checks):
        return "relaxed, checks optimistic"
    shown = ", ".join(optimistic[:3]) + (", ..." if len(optimistic) > 3 else "")
    return f"relaxed, checks decided but {shown} optimistic"


class Relaxed(Provider):
    name = "relaxed"

    def __init__(self, loop: Loop, fixpoint: bool):
        self.loop = loop
        self.fixpoint = fixpoint
        self.bound: int | None = None
        """The first horizon whose goal atom the grounder derived."""
        self.how = wording(loop)
        self._last: frozenset[tuple[clingo.Symbol, bool]] | None = None
        self._fixed: int | None = None
        """The step whose state equals the one before (the fixpoint), None: not (yet) seen."""

    def on_session(self, session: Session) -> None:
        self._last = None  # (a new control is grounded again from step 0)

    def on_step(self, session: Session, t: int) -> None:
        if not self.fixpoint or self.bound is not None or self._fixed is not None:
            return
        if session.goal_possible(t):
            return
        state = _state(session.ctl, t)
        if self._last is not None and state == self._last:
            self._fixed = t
        self._last = state

    def proof(self, last: int) -> Proof | None:
        if self._fixed is None:
            return None
        return Proof(self.name, f"no feasible plan at any horizon: the states reachable in the relaxation are the "
                                f"same after {self._fixed - 1} and {self._fixed} steps, and the goal is not among "
                                f"them ({self.how})", everywhere=True)

    def refutes(self, h: int, session: Session) -> str | None:
        if self.bound is not None:
            return None
        if not session.goal_possible(h):
            return f"the goal is not reachable in {h} steps ({self.how})"
        self.bound = h
        if h > (self.loop.options.horizon or 0):
            self.loop.progress(f"asp: relaxed lower bound on the plan length: {h}")
        return None

    def stats(self, extra: dict[str, Any]) -> None:
        if self.bound is not None:
            extra["relaxed_bound"] = self.bound
        if self._fixed is not None:
            extra["relaxed_fixpoint"] = self._fixed


def _state(ctl: Any, t: int) -> frozenset[tuple[clingo.Symbol, bool]]:
    """The grounded ``holds(F,t)`` atoms of state ``t``: each fluent with whether it is a fact."""
    out = []
    for atom in ctl.symbolic_atoms.by_signature("holds", 2):
        f, ts = atom.symbol.arguments
        if ts.number == t and (atom.literal != 0 or atom.is_fact):
            out.append((f, atom.is_fact))
    return frozenset(out)


@dataclass(frozen=True)
class RelaxedConfig(Config):
    """Refute the horizons below the goal's relaxed level; with ``fixpoint``, end the run at the fixpoint."""

    name = "relaxed"
    serves_satisficing = True
    """Its fixpoint proves that no horizon has a plan in the ∀/∃-step encodings too: their steps read the state
    before them only through ``holds`` as well (the interference constraints ground nothing new)."""
    fixpoint: bool = True

    def build(self, loop: Loop) -> Provider:
        return Relaxed(loop, self.fixpoint)
