"""What the horizon loop learns about horizons: the protocol of its bound providers (docs/architecture.md).

The asp backend's shortest-plan loop (backend.py, ``_Run.execute``) grounds
horizon h = 0, 1, ... and solves it, until a horizon has a feasible plan.
Everything that makes it faster than that, or makes it end, is a *provider*
(attachplan/asp/providers/): the relaxed reachability of the grounder, the
goal distances, the operator-counting bound, SymK's length, symmetry breaking,
the exhaustive search of the reachable states.  The loop asks each of them, in
the order of :attr:`Strategy.providers <attachplan.asp.strategy.Strategy.providers>`:

- :meth:`Provider.proof` before a horizon: is it known that no horizon up to
  the last one has a feasible plan (the run ends: exit 10 when no horizon at
  all has one, else a limit, exit 11, with a known plan beyond the limit);
- :meth:`Provider.shortest` before a horizon, one plan wanted: a plan whose
  length no feasible plan undercuts (SymK's plan of the task with its checks
  optimistic, the exhaustive search's first goal state); simulated with the
  real checks and feasible, it is a shortest plan and the run ends with it,
  without grounding the horizons up to its length;
- :meth:`Provider.refutes` once the horizon is grounded: is it known empty
  (it is then not solved), and why;
- :meth:`Provider.decide`: may it settle the horizon itself (a plan found,
  or proven empty another way) before the loop enumerates its models;
- :meth:`Provider.hint`: a plan of this length to give clasp as its first
  decisions (one plan wanted);
- and, while clasp solves, a provider's :attr:`Provider.watcher` may
  interrupt the solve call when a bound arrives that refutes the horizon
  (watch.py).

Between horizons the loop gives each provider a slice of its own thread's
time (:meth:`Provider.work`; checks need not be thread-safe, so a provider that
evaluates them does so there).  A provider has a small frozen :class:`Config`
that says, as data, when it does not apply (:meth:`Config.reason_off`: the
reason is in the statistics, ``extra.horizon_providers``) and builds it for a
run.  Every provider is sound: the plans are the same with and without it.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

from attachplan import model as m
from attachplan.asp.watch import Watcher
from attachplan.attachments import KnowledgeBase
from attachplan.solving import Deadline, Progress, SolveOptions
from attachplan.task import Task


class Decision(enum.Enum):
    """What :meth:`Provider.decide` settled about a horizon."""

    EMPTY = "empty"
    """No feasible plan at this horizon (the loop goes on)."""
    SOLVED = "solved"
    """The loop has its plan (it stops at this horizon)."""


@dataclass(frozen=True)
class Proof:
    """No feasible plan at any horizon up to the last (or, ``everywhere``, at any horizon at all).

    Only ``everywhere`` proves the problem unsolvable (exit 10).  Otherwise the proof shows that the shortest
    plan, if any, is longer than ``--max-horizon``: the horizon limit ends the run, a limit (exit 11), and
    the loop names the bound and the limit (backend.py, ``_Run.execute``).
    """

    provider: str
    message: str
    everywhere: bool = False
    bound: int | None = None
    """A lower bound on the length of every feasible plan, above the last horizon, when the proof rests on
    one: the limit's message names it ("the shortest plan needs at least N steps")."""
    plans: tuple[m.Plan, ...] = ()
    """Plans of ``bound`` steps the provider knows (SymK's plan of the task with its checks optimistic):
    candidates that the loop simulates with the real checks and returns if feasible."""

    def as_json(self) -> dict[str, object]:
        return {"provider": self.provider, "message": self.message, "any_horizon": self.everywhere,
                "bound": self.bound}


class Session(Protocol):
    """What a provider may use of one clingo control grounded up to a horizon (backend.py, ``_Session``)."""

    ctl: Any
    horizon: int

    def literal(self, sym: Any) -> int | None: ...

    def goal_possible(self, horizon: int) -> bool: ...


class Loop(Protocol):
    """What a provider may use of the run it serves (backend.py, ``_Run``)."""

    task: Task
    """The task as parsed."""
    encodable: Task
    """The task the encoding is compiled from, before the projection (pairs.py may have left actions out)."""
    kb: KnowledgeBase
    options: SolveOptions
    deadline: Deadline
    progress: Progress
    not_pre: tuple[str, ...]
    """The checks not at pre (each is optimistic in a relaxation)."""
    probed: frozenset[str]
    """The pure int checks the probe decides before grounding (probe.py): their values are real."""
    plans: list[m.Plan]
    last_solve_s: float
    """Seconds of the newest horizon the loop solved (grounding, solving and checks; 0: none yet)."""
    names: Any
    """The encoding's :class:`~attachplan.asp.names.NameMap`."""

    def provider(self, name: str) -> Provider | None: ...

    def consider(self, plan: m.Plan) -> None:
        """Simulate ``plan`` with the real checks; keep it if it is feasible."""

    def first_plan(self, session: Any) -> m.Plan | None:
        """The first model of the session's current horizon, decoded (None: the horizon has none)."""

    def satisficing_plan(self, deadline: Deadline, cap: int | None) -> m.Plan | None:
        """``--satisficing``'s first feasible plan (at most ``cap`` actions) within ``deadline``."""


SATISFICING_CALL_S = 1.0
"""``--satisficing``: the longest solve call while a provider is :attr:`Provider.pending` (its plan or proof
ends the run between two calls)."""


class Provider:
    """A provider for one run: every hook is optional (the defaults do nothing)."""

    name: ClassVar[str] = "provider"
    watcher: Watcher | None = None
    """A bound computed beside the loop that may interrupt a solve call (watch.py); None: none."""

    def start(self) -> None:
        """The loop starts (a background thread may start here)."""

    def on_session(self, session: Session) -> None:
        """A new control was built (the first, or one of ``--restart``): add program parts, observers."""

    def on_step(self, session: Session, t: int) -> None:
        """Step ``t`` was grounded on ``session``."""

    def on_query(self, session: Session, h: int) -> None:
        """``h`` became the queried horizon of ``session``."""

    def proof(self, last: int) -> Proof | None:
        """Whether no horizon up to ``last`` (or none at all) has a feasible plan."""
        return None

    def shortest(self) -> m.Plan | None:
        """A plan whose length is a lower bound on the length of every feasible plan (if the real checks find
        it feasible, it is a shortest feasible plan); None: none known."""
        return None

    def refutes(self, h: int, session: Session) -> str | None:
        """Why horizon ``h``, grounded, has no feasible plan (a phrase for the progress line); None: unknown."""
        return None

    def decide(self, h: int, session: Session) -> Decision | None:
        """Settle horizon ``h`` before the loop enumerates it; None: the loop solves it."""
        return None

    def hint(self, h: int) -> Sequence[m.PlanStep] | None:
        """A plan of ``h`` steps as clasp's first decisions (one plan wanted); None: none."""
        return None

    def hinted(self, h: int) -> None:
        """The loop gave this provider's hint to clasp."""

    def refuted(self, h: int) -> None:
        """This provider's watcher stopped the solve call of horizon ``h``."""

    def work(self) -> None:
        """Between two horizons: a slice of the loop's own thread (a provider keeps its own share)."""

    @property
    def pending(self) -> bool:
        """Whether a plan or a proof may still come from a background thread (``--satisficing`` then asks
        between short solve calls, :data:`SATISFICING_CALL_S`)."""
        return False

    def figures(self, session: Session, h: int) -> dict[str, object]:
        """This provider's figures for horizon ``h``'s entry in ``extra.horizons``."""
        return {}

    def stop(self) -> None:
        """The loop ended (a background thread stops here)."""

    def stats(self, extra: dict[str, Any]) -> None:
        """Write this provider's statistics into ``extra`` (docs/statistics.md)."""


@dataclass(frozen=True)
class Config:
    """A provider's settings; :meth:`build` makes it for a run.  Subclasses are frozen dataclasses."""

    name: ClassVar[str] = "provider"
    reads_preconditions: ClassVar[bool] = False
    """It reads the actions' top-level preconditions in the encoding: the projection of state-determined
    parameters (projection.py) is then off."""
    needs_free_horizon: ClassVar[bool] = False
    """Off with ``--horizon`` (it bounds which horizon has the shortest plan)."""
    needs_sequential: ClassVar[bool] = False
    """Off with ``--parallel``."""
    serves_satisficing: ClassVar[bool] = False
    """On with ``--satisficing`` too.  Its schedule counts its horizons in ∀/∃-steps and has its own solve
    calls, so only a provider whose plans and whose proof that no horizon at all has a plan do not depend
    on the horizons serves it (backend.py, ``_Run._satisficing``)."""

    def reason_off(self, loop: Loop) -> str | None:
        """Why this provider does not apply to the run (None: it does)."""
        if self.needs_free_horizon and loop.options.horizon is not None:
            return "--horizon"
        if self.needs_sequential and loop.options.parallel:
            return "--parallel"
        if loop.options.satisficing and not self.serves_satisficing:
            return "--satisficing"
        return None

    def build(self, loop: Loop) -> Provider:
        raise NotImplementedError


def build(configs: Sequence[Config], loop: Loop) -> tuple[list[Provider], dict[str, str]]:
    """The providers of a run, in order, and per configured provider ``on`` or why it is off."""
    out: list[Provider] = []
    report: dict[str, str] = {}
    for c in configs:
        why = c.reason_off(loop)
        if why is None:
            out.append(c.build(loop))
            report[c.name] = "on"
        else:
            report[c.name] = f"off: {why}"
    return out, report
