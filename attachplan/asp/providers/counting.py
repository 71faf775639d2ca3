"""The operator-counting bound as a provider (attachplan/asp/counting.py), with its satisficing probe.

The bound is computed beside the loop after ``after`` seconds; the horizons
below it are refuted, and a solve call proving one of them empty is stopped
when it arrives (watch.py).  An infeasible counting program (or a goal the
relaxation cannot reach) proves that no horizon has a plan.

**The probe.** With one plan wanted, once the bound L refuted a horizon the
loop had reached: at most ``probe_s`` seconds (and a tenth of the time left)
of ``--satisficing``'s search.  A feasible plan of L actions is then a
shortest plan, and the loop stops (childsnack p01: L = H* = 21, which the
loop's own search at 21 does not reach in 60 s).  A longer plan is kept as
clasp's first guess at the horizon of its length, and the rest of the budget
goes to a second search whose plans have at most L actions (fridge: 130
actions first, then 120).  Once SymK has answered (providers/symk.py), its
bound and plan supersede the probe's: it does not start, or it stops.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from attachplan import model as m
from attachplan.analysis.counting import PAIRS_S
from attachplan.asp.counting import CountingBound
from attachplan.asp.horizon import Config, Decision, Loop, Proof, Provider, Session
from attachplan.solving import Deadline
from attachplan.stopping import POLL_S


class Counting(Provider):
    name = "counting"

    def __init__(self, loop: Loop, config: CountingConfig):
        self.loop, self.config = loop, config
        self.bound_ = CountingBound(loop.task, config.after, loop.progress, config.pairs_s)
        self.watcher = self.bound_
        self.jumped = False
        """Whether the bound refuted a horizon the loop had reached (then the probe may run)."""
        self.probe: dict[str, object] | None = None
        """The probe's figures; None: no probe ran."""
        self.probe_plan: m.Plan | None = None
        """The probe's plan when it is longer than the bound: clasp's first guess at the horizon of its length."""

    def start(self) -> None:
        self.bound_.start()
        if self.config.wait:
            self.bound_.join(self.loop.deadline.remaining())

    def proof(self, last: int) -> Proof | None:
        found = self.bound_.found
        if found is not None and found.status in ("infeasible", "no-goal"):
            what = ("the operator-counting program is infeasible" if found.status == "infeasible"
                    else "the goal is not reachable in the relaxation")
            return Proof(self.name, f"no feasible plan at any horizon: {what} (checks optimistic)", everywhere=True)
        if self.bound_.refutes(last):
            return Proof(self.name, f"no feasible plan up to horizon {last}: every plan has at least "
                                    f"{self.bound_.bound} actions (operator counting, checks optimistic)")
        return None

    def refutes(self, h: int, session: Session) -> str | None:
        if not self.bound_.refutes(h):
            return None
        self.jumped = True
        return f"below the operator-counting bound {self.bound_.bound}"

    def refuted(self, h: int) -> None:
        self.jumped = True

    def decide(self, h: int, session: Session) -> Decision | None:
        if (self.jumped and self.bound_.bound == h and self.probe is None and self.loop.options.plan_cap == 1
                and self._probe(h)):
            return Decision.SOLVED
        return None

    def hint(self, h: int) -> Sequence[m.PlanStep] | None:
        plan = self.probe_plan
        return plan.actions if plan is not None and len(plan.actions) == h else None

    def hinted(self, h: int) -> None:
        assert self.probe is not None
        self.probe["hinted"] = True
        self.loop.progress(f"asp: horizon {h}: the satisficing plan is clasp's first guess")

    def stop(self) -> None:
        self.bound_.stop()

    def stats(self, extra: dict[str, Any]) -> None:
        extra["counting_bound"] = {**self.bound_.as_json(), "probe": self.probe}

    # ---------------------------------------------------------------- the probe
    def _symk(self) -> Any:
        symk = self.loop.provider("symk")
        return symk.watcher if symk is not None else None

    def _probe(self, bound: int) -> bool:
        """One plan wanted: ``--satisficing``'s search for a few seconds; True if it found a shortest plan."""
        loop, oracle = self.loop, self._symk()
        remaining = loop.deadline.remaining()
        budget = self.config.probe_s if remaining is None else min(self.config.probe_s, 0.1 * remaining)
        if budget <= 0 or (oracle is not None and oracle.answered):
            return False
        started = time.perf_counter()
        plan, stopped = self._search(budget, None)
        length = len(plan.actions) if plan is not None else None
        capped: int | None = None
        left = budget - (time.perf_counter() - started)
        second = plan is not None and length != bound and stopped is None and left > 0
        if second:
            shorter, stopped = self._search(left, bound)
            if shorter is not None:
                capped = len(shorter.actions)
                if capped == bound:
                    plan, length = shorter, capped
        self.probe = {"budget_s": round(budget, 3), "seconds": round(time.perf_counter() - started, 4),
                      "length": length, "capped_length": capped, "shortest": length == bound, "stopped": stopped}
        if plan is not None and length == bound:
            loop.consider(plan)  # (kept even if the run's time is up: it is a shortest plan)
            if loop.plans:
                loop.progress(f"asp: a satisficing plan of {bound} actions, the operator-counting bound: it is a "
                              "shortest plan")
                return True
        if loop.deadline.expired():
            return False  # (the loop stops at its deadline)
        if plan is None:
            why = "SymK answered first" if stopped else f"within {budget:.1f} s"
            loop.progress(f"asp: no satisficing plan ({why}); the loop goes on at horizon {bound}")
            return False
        if length != bound:
            self.probe_plan = plan
            none = f", and none of {bound} in the probe's {budget:.1f} s" if second else ""
            loop.progress(f"asp: a satisficing plan of {length} actions, above the bound {bound}{none}: the loop "
                          f"goes on at horizon {bound}")
        return False

    def _search(self, budget: float, cap: int | None) -> tuple[m.Plan | None, str | None]:
        """One ``--satisficing`` sub-run (at most ``cap`` actions): its plan, and why it stopped early."""
        oracle = self._symk()
        sub = Deadline(budget)
        over = threading.Event()

        def until_symk_answers() -> None:
            while oracle is not None and not over.wait(POLL_S):
                if oracle.answered:
                    sub.stop("SymK answered")
                    return

        if oracle is not None:
            threading.Thread(target=until_symk_answers, name="attachplan-probe-watch", daemon=True).start()
        try:
            plan = self.loop.satisficing_plan(sub, cap)
        finally:
            over.set()
        return plan, sub.stopped


@dataclass(frozen=True)
class CountingConfig(Config):
    """Sequential shortest plans, every check at pre: the operator-counting lower bound (state equation,
    LM-cut landmarks and those of pairs of facts, checks optimistic), computed beside the loop.  Not with a
    check at int or a post level: the bound then ignores that check and, measured on legged (1-7 against
    H* 11-25) and manipulation (grounding and the program: 10-30 s), does not pay."""

    name = "counting"
    needs_free_horizon = True
    needs_sequential = True
    after: float = 1.0
    """Seconds the loop runs alone before the bound is computed (in a thread): importing SciPy alone takes
    most of a second, which the many tasks solved within one never pay."""
    probe_s: float = 5.0
    """At most this many seconds of the probe (0: no probe)."""
    pairs_s: float = PAIRS_S
    """Seconds the bound may spend on the landmarks of pairs of facts (h2.py; fridge p01: 70 without, 120 =
    H* with them, in 0.15 s).  0: without them."""
    wait: bool = False
    """Wait for the bound before the first horizon (tests and benchmarks of the bound itself)."""

    def reason_off(self, loop: Loop) -> str | None:
        if loop.not_pre:
            return f"the check {loop.not_pre[0]} is not at pre"
        return super().reason_off(loop)

    def build(self, loop: Loop) -> Provider:
        return Counting(loop, self)
