"""SymK's length as a provider (attachplan/asp/oracle.py): a bound beside the loop, and its plan as a hint.

SymK's optimal search runs on the task with every check optimistic after
``after`` seconds (``after_checked`` when a check is not at pre); its plan
length is a lower bound on H*, so the horizons below it are refuted, and a
solve call proving one of them empty is stopped when the bound arrives.
SymK proving the optimistic task unsolvable proves that no horizon has a plan;
a bound above ``--max-horizon`` ends the run as a limit, and SymK's plan, if
feasible with the real checks, is returned (a shortest plan: its length is
the bound).

**Its plan, at once.** With one plan wanted, SymK's plan is offered as
:meth:`~attachplan.asp.horizon.Provider.shortest`: its length is a lower
bound on H*, so if the real checks find it feasible it is a shortest plan,
and the run ends with it before grounding the horizons up to its length
(spider, H* 67: the loop had reached horizon 20 when SymK answered).

**The hint.** With one plan wanted, at the horizon of SymK's plan length,
clasp decides that plan's actions first (clasp's domain heuristic; backend.py,
``_Session.hint``).  Only the order of clasp's decisions changes, not the
program: the plans are the same.  Not with more plans wanted: the enumeration
visits every model anyway, and it was slower with the hint (transport p01,
all plans: 9 536 within 150 s with it, all 10 000 in 87 s without).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from attachplan import model as m
from attachplan.asp import oracle
from attachplan.asp.horizon import Config, Loop, Proof, Provider, Session


class SymK(Provider):
    name = "symk"

    def __init__(self, loop: Loop, config: SymKConfig):
        self.loop, self.config = loop, config
        delay = config.after_checked if loop.not_pre else config.after
        self.oracle = oracle.LengthOracle(loop.encodable, delay, loop.progress, loop.deadline.remaining())
        self.watcher = self.oracle

    def start(self) -> None:
        self.oracle.start()
        if self.config.wait:
            self.oracle.join(self.loop.deadline.remaining())

    @property
    def pending(self) -> bool:
        return self.oracle.working

    def proof(self, last: int) -> Proof | None:
        o = self.oracle
        if o.unsolvable:
            return Proof(self.name, "no feasible plan at any horizon: the task has no plan with its checks "
                                    "optimistic (SymK)", everywhere=True)
        if o.refutes(last):
            plan = o.outcome.plan
            return Proof(self.name, f"no feasible plan up to horizon {last}: the shortest plan needs at least "
                                    f"{o.bound} steps (SymK, checks optimistic)", bound=o.bound,
                         plans=(m.Plan.sequential(plan),) if plan else ())
        return None

    def shortest(self) -> m.Plan | None:
        o = self.oracle
        plan = o.outcome.plan if o.bound is not None and self.config.at_once else None
        return m.Plan.sequential(list(plan)) if plan and len(plan) == o.bound else None

    def refutes(self, h: int, session: Session) -> str | None:
        return f"below SymK's bound {self.oracle.bound}" if self.oracle.refutes(h) else None

    def hint(self, h: int) -> Sequence[m.PlanStep] | None:
        o = self.oracle
        if not self.config.hint or o.bound != h:
            return None
        return o.outcome.plan or None

    def hinted(self, h: int) -> None:
        self.oracle.outcome.hinted = True
        self.loop.progress(f"asp: horizon {h}: SymK's plan of the task with checks optimistic is clasp's "
                           "first guess")

    def stop(self) -> None:
        self.oracle.stop()

    def stats(self, extra: dict[str, Any]) -> None:
        extra["length_oracle"] = self.oracle.outcome.as_json()


@dataclass(frozen=True)
class SymKConfig(Config):
    """Sequential shortest plans: SymK's optimal search on the task with every check optimistic."""

    name = "symk"
    needs_free_horizon = True
    needs_sequential = True
    serves_satisficing = True
    """Its plan is a shortest plan of the task and its proof of no plan holds at every horizon, whatever
    the horizons count: with ``--satisficing`` (sequential plans), a feasible plan of SymK's ends the run
    as it does the shortest loop's (spider p01 and p02: plans of 67 and 108 steps)."""
    after: float = 2.0
    """Seconds the loop runs alone before SymK starts.  SymK competes with the loop for this machine's two
    cores (legged p14, where its bound is useless: 2.2 s alone, 4.0 s with the oracle started after 1 s), so
    the many tasks the loop solves within seconds never pay for it (docs/asp-scaling.md)."""
    after_checked: float = 20.0
    """The same when a check is not at pre: the bound then ignores that check and can be far below H*
    (legged: 1-7 against 11-25), where SymK only slows the loop (legged p18: 11.5 s with it after 2 s, under
    10 s without); manipulation's is H*, and its long runs still get it (p16: horizons 18 and 19 skipped)."""
    at_once: bool = True
    """With one plan wanted, SymK's plan, feasible with the real checks, ends the run at once (a shortest plan);
    off: the loop grounds the horizons up to its length and solves the last (with the hint)."""
    hint: bool = True
    """With one plan wanted, SymK's plan as clasp's first decisions at the horizon of its length (where it is
    there: the plan was infeasible, or ``at_once`` is off)."""
    wait: bool = False
    """Wait for SymK's answer before the first horizon (tests and benchmarks of the bound itself)."""

    def reason_off(self, loop: Loop) -> str | None:
        return super().reason_off(loop) or oracle.reason_off(loop.task)

    def build(self, loop: Loop) -> Provider:
        return SymK(loop, self)
