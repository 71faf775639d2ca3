"""The asp backend's satisficing mode (``--satisficing``): the first feasible plan of any length.

docs/satisficing.md is the user's description; this module holds the parts
that do not need clingo's control: the schedule of horizons, the solver
heuristic, and the post-processing of the plan found.

- **Monotone horizons.** The program is compiled with idle steps
  (``CompileConfig.idle_steps``: a step may have no action, and the frame
  axioms then keep the state), so a plan of length L is a model of every
  horizon h >= L.  A model of horizon h is decoded without its idle steps.
  A horizon proven empty therefore proves that no feasible plan has at most
  h steps: the schedule keeps that as a lower bound, and a plan whose length
  equals it is reported as shortest after all.
- **One control, several horizons** (Rintanen's algorithms, on the query
  externals of the multi-shot encoding): :func:`run` asks a :class:`Horizons`
  object to try horizon h for a number of seconds.  ``geometric``: horizons
  b, ceil(b*g), ... (b the relaxed bound, g :attr:`Schedule.growth`), one
  after the other, each with a budget that grows by the same factor; a
  horizon whose budget runs out is left for the next, larger one (which has
  every plan it has).  ``interleaved`` (Rintanen's algorithm B): the open
  horizons of that sequence are tried round-robin, horizon i getting
  budget * rate**i in a round, and the round's budget doubling.
- **∀-step horizons for sequential plans** (:func:`serialisable`): where no
  ``always`` constraint and no state-dependent check reads the states inside
  a step, and every check is at ``pre``, a sequential plan is asked for with the ∀-step parallel encoding
  and its steps are serialised (the actions of a ∀-step step are
  independent, so every order is applicable and reaches the same state;
  the plan is simulated with the real checks all the same).  Horizons are
  then counted in parallel steps, which are far fewer; a sequential plan of
  L actions is a ∀-step plan of L steps, so an empty parallel horizon h
  still proves that no plan has at most h actions.
- **Post-processing** (:func:`drop_redundant`): an action whose removal
  leaves a feasible plan (simulated with the real checks) is removed, one at
  a time from the end, until none can be.
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

from attachplan import model as m
from attachplan.solving import Deadline, Progress
from attachplan.task import Task


class Outcome(enum.Enum):
    PLAN = "plan"
    """A feasible plan was found at this horizon."""
    EMPTY = "empty"
    """Proven: no feasible plan of at most h steps."""
    OPEN = "open"
    """The budget ran out first."""


class Horizons(Protocol):
    """What the backend offers the schedule: one multi-shot control, any horizon."""

    def reachable(self, h: int) -> bool:
        """Ground up to ``h``; whether the goal is relaxed-reachable in ``h`` steps."""
        ...

    def attempt(self, h: int, seconds: float | None) -> Outcome:
        """Solve horizon ``h`` for at most ``seconds`` (None: until the run's deadline)."""
        ...


SCHEDULES = ("geometric", "interleaved")


@dataclass(frozen=True)
class Schedule:
    """How the horizons are visited (the strategy's ingredients; docs/satisficing.md has the measurements)."""

    kind: str = "geometric"
    growth: float = 1.5
    """Horizon h is followed by max(h + 1, ceil(h * growth))."""
    budget: float = 2.0
    """Seconds of the first slice (geometric: it grows by ``growth`` per horizon; interleaved: doubles
    per round)."""
    rate: float = 0.8
    """interleaved: the i-th open horizon gets budget * rate**i in a round."""
    window: int = 4
    """interleaved: open horizons tried in one round."""
    heuristic: str = "rintanen-random"
    """Solver heuristic: a key of :data:`HEURISTICS`.  ``rintanen-random`` by default: on the 25 IPC first
    problems it solves blocks (23/25 within 60 s, against 22/25 with ``none``) and loses none
    (docs/satisficing.md, "Rintanen's planning heuristic")."""
    drop_redundant: bool = True
    """Remove actions the plan is feasible without (:func:`drop_redundant`)."""
    forall: bool = True
    """Sequential plans from ∀-step horizons, serialised, where :func:`serialisable` allows it."""
    exists: bool = False
    """Serialised horizons of ∃-steps (``mode(exists)`` in encoding.lp: an action may change what an action
    earlier in the order of the action terms reads, not what a later one reads) instead of ∀-steps.  Off: on
    the 28 problems of the public collection where the satisficing mode was weakest it solved 10, as the
    ∀-steps did (docs/satisficing.md, "∃-steps")."""
    linear: bool = True
    """The ∀-step interference constraints in their linear form (``mode(linear)`` in encoding.lp: one
    count aggregate per fluent and step instead of a rule per pair of actions) where the pairs are many
    (:data:`PAIRS_PER_STEP`; False: the pairs always).  The pairs grounded to
    2.4 million rules on organic-synthesis-split p01 at horizon 10 and 4.7 million on nomystery p02 at
    horizon 9, whose grounding and clasp's preprocessing took most of a 25 s run
    (docs/satisficing.md, "The ∀-step encoding's size")."""


_SIGN = "#heuristic occurs(A,t) : poss(A,t). [1,false]\n"
HEURISTICS: dict[str, str] = {
    "none": "",
    "sign": _SIGN,
    "rintanen": "",
    "rintanen-random": "",
    "rintanen-sign": _SIGN,
}
"""clingo ``#heuristic`` statements per name (``step(t)`` part; needs ``--heuristic=Domain``).
``sign``: decide action atoms first, to false (no action unless needed; Gebser et al., AAAI 2013).
The ``rintanen`` names add Rintanen's planning heuristic (:data:`PLANNING`)."""

PLANNING: dict[str, str] = {
    "rintanen": "first",
    "rintanen-random": "random",
    "rintanen-sign": "first",
}
"""Heuristic name -> the variant of Rintanen's planning heuristic it uses
(attachplan/asp/planning_heuristic.py; ``rintanen-sign``: with the ``sign`` statements for the
decisions it leaves to clasp)."""


def planning_variant(name: str) -> str | None:
    """The :mod:`~attachplan.asp.planning_heuristic` variant of a heuristic name; None: not used."""
    return PLANNING.get(name)


def heuristic_text(name: str) -> str:
    return HEURISTICS[name]


def base_text(linear: bool, exists: bool = False) -> str:
    """The satisficing mode's facts of the ``base`` part (``mode(linear)``: see :attr:`Schedule.linear`)."""
    return ("mode(linear).\n" if linear else "") + ("mode(exists).\n" if exists else "")


PAIRS_PER_STEP = 20_000
"""The pairwise ∀-step constraints are kept where a step has at most this many pairs (on average over the
steps up to the relaxed bound; :func:`pairs_per_step`): their propagation is stronger.  Measured
(docs/satisficing.md, "The ∀-step encoding's size"): blocks p01 (10 k pairs a step) found no plan in
60 s with the linear form, and in 2 of 3 runs of 25 s with the pairs; grid p01 (28 k), nomystery p02
(60 k) and mprime p02 (164 k) are runs the pairs stopped."""
SCAN_ATOMS = 200_000
"""More ``addby``/``delby``/``reads`` atoms than this up to the relaxed bound: the linear form, unread."""


def pairs_per_step(counts: Iterable[Sequence[int]], steps: int) -> float:
    """The pairwise form's constraints per step: ``counts`` has (adders, deleters, readers) per fluent
    and step (their atoms, grounded up to ``steps``); an upper bound (an action both adding and reading
    F counts once too often)."""
    total = sum(a * d + (a + d) * r for a, d, r in counts)
    return total / max(1, steps)


def clasp_options(schedule: Schedule) -> tuple[str, ...]:
    return ("--heuristic=Domain",) if HEURISTICS[schedule.heuristic] else ()


def serialisable(task: Task, unprecomputed: Sequence[str]) -> str | None:
    """Why sequential plans are not taken from ∀-step horizons; None if they are.

    ``unprecomputed``: the checks not at ``pre``.  A serialised ∀-step plan is feasible where its
    parallel plan is unless an ``always`` constraint or a state-dependent check reads the states
    inside a step.  Checks at int/filt/repl are refused as well, for cost: measured on manipulation
    p01 (pure checks at int), the ∀-step horizons took 572 s to reach horizon 8, against 0.9 s for
    a plan of length H* with sequential horizons.
    """
    if unprecomputed:
        return f"the check {sorted(unprecomputed)[0]} is not precomputed (pre)"
    if task.domain.constraints:
        return "an always constraint reads the states inside a step"
    state = sorted(c for c, d in task.checks.items() if d.state_dependent)
    if state:
        return f"the state-dependent check {state[0]} reads the states inside a step"
    return None


@dataclass
class Report:
    """What the schedule did: the figures of ``extra.satisficing`` (docs/statistics.md)."""

    schedule: str
    steps: str = "sequential"
    """How the horizons count: ``sequential``, ``forall`` (serialised ∀-step), ``exists`` (serialised ∃-step)
    or ``parallel`` (--parallel)."""
    tries: list[dict[str, object]] = field(default_factory=list)
    """Per solve call: horizon, budget (s), seconds, outcome."""
    lower_bound: int = 0
    """No feasible plan has fewer steps (the relaxed bound, or one more than the largest empty horizon)."""
    horizon: int | None = None
    """The horizon whose model gave the plan."""
    found_length: int | None = None
    """The plan's length before :func:`drop_redundant`."""
    dropped: int = 0
    interference: str = ""
    """∀-step horizons: ``linear`` or ``pairs``, the form of the interference constraints; '' otherwise."""

    def as_json(self, length: int | None) -> dict[str, object]:
        return {
            "schedule": self.schedule,
            "steps": self.steps,
            "horizon": self.horizon,
            "lower_bound": self.lower_bound,
            "found_length": self.found_length,
            "dropped_actions": self.dropped,
            "interference": self.interference,
            "shortest": length is not None and length <= self.lower_bound,
            "tries": self.tries,
        }


def sequence(first: int, last: int, growth: float) -> list[int]:
    """The horizons of the schedule: ``first``, then ``max(h + 1, ceil(h * growth))``, up to ``last``."""
    out = [first]
    while out[-1] < last:
        out.append(min(last, max(out[-1] + 1, math.ceil(out[-1] * growth))))
    return out


def run(target: Horizons, schedule: Schedule, first: int, last: int, deadline: Deadline,
        progress: Progress, report: Report) -> bool:
    """Visit horizons ``first``..``last`` by ``schedule`` until one gives a plan; whether one did.

    Raises whatever ``target.attempt`` raises when the run's deadline passes.
    """
    h0 = first
    while h0 <= last and not target.reachable(h0):
        h0 += 1  # below the relaxed bound: proven empty without solving
    report.lower_bound = h0
    if h0 > last:
        return False
    horizons = sequence(h0, last, schedule.growth)
    progress(f"asp: satisficing, relaxed lower bound {h0}; horizons {', '.join(map(str, horizons))}")
    if schedule.kind == "interleaved":
        return _interleaved(target, schedule, horizons, deadline, progress, report)
    return _geometric(target, schedule, horizons, deadline, progress, report)


def _try(target: Horizons, h: int, budget: float | None, progress: Progress, report: Report) -> Outcome:
    started = time.perf_counter()
    if not target.reachable(h):  # grounds up to h (counted in the try's seconds)
        outcome = Outcome.EMPTY
    else:
        outcome = target.attempt(h, budget)
    seconds = time.perf_counter() - started
    report.tries.append({"h": h, "budget_s": None if budget is None else round(budget, 3),
                         "time_s": round(seconds, 4), "outcome": outcome.value})
    if outcome is Outcome.EMPTY:
        report.lower_bound = max(report.lower_bound, h + 1)
    elif outcome is Outcome.PLAN:
        report.horizon = h
    progress(f"asp: satisficing horizon {h}: {outcome.value} ({seconds:.2f} s"
             + ("" if budget is None else f" of {budget:.2f} s") + ")")
    return outcome


def _no_time_to_grow(deadline: Deadline, report: Report) -> bool:
    """Whether the rest of the run is too short to ground and start a larger horizon.

    A larger horizon costs at least the last try (grounding, then clasp's preparation of the new
    program part, which does not answer an interrupt: termes p01 at horizon 100 took 30 s to stop).
    Started too late, it would outlast the time limit; the last horizon gets the rest instead.
    """
    remaining = deadline.remaining()
    if remaining is None or not report.tries:
        return False
    return remaining < 2 * float(report.tries[-1]["time_s"])  # type: ignore[arg-type]


def _geometric(target: Horizons, schedule: Schedule, horizons: list[int], deadline: Deadline,
               progress: Progress, report: Report) -> bool:
    budget = schedule.budget
    for i, h in enumerate(horizons):
        if i > 0 and report.tries[-1]["outcome"] == Outcome.OPEN.value and _no_time_to_grow(deadline, report):
            # the rest of the run for the last horizon (None: until the deadline, or a proof either way)
            if _try(target, horizons[i - 1], None, progress, report) is Outcome.PLAN:
                return True
        last = i == len(horizons) - 1
        outcome = _try(target, h, None if last else budget, progress, report)
        if outcome is Outcome.PLAN:
            return True
        if outcome is Outcome.OPEN:
            budget *= schedule.growth
    return False


def _interleaved(target: Horizons, schedule: Schedule, horizons: list[int], deadline: Deadline,
                 progress: Progress, report: Report) -> bool:
    open_ = list(horizons)
    budget = schedule.budget
    grounded = horizons[0]
    while open_:
        candidates = open_
        if _no_time_to_grow(deadline, report) and any(x <= grounded for x in open_):
            candidates = [x for x in open_ if x <= grounded]  # the horizons grounded so far get the rest
        for i, h in enumerate(candidates[: schedule.window]):
            if h not in open_:
                continue
            if h > grounded and _no_time_to_grow(deadline, report) and any(x <= grounded for x in open_):
                break
            grounded = max(grounded, h)
            only = len(candidates) == 1
            outcome = _try(target, h, None if only else budget * schedule.rate ** i, progress, report)
            if outcome is Outcome.PLAN:
                return True
            if outcome is Outcome.EMPTY:  # every smaller horizon is empty as well
                open_ = [x for x in open_ if x > h]
        budget *= 2
    return False


def drop_redundant(plan: m.Plan, feasible: Callable[[m.Plan], bool], deadline: Deadline) -> m.Plan:
    """Remove single actions, from the last to the first, as long as the plan stays feasible.

    ``feasible`` simulates a plan with the real checks; the result is feasible
    (it is the input or a plan ``feasible`` accepted).  Stops early at the deadline.
    """
    groups = [list(g) for g in plan.steps]
    t = len(groups) - 1
    while t >= 0:
        k = len(groups[t]) - 1
        while k >= 0 and t < len(groups):
            if deadline.expired():
                return _plan(groups, plan.parallel)
            trial = [list(g) for g in groups]
            del trial[t][k]
            if not trial[t]:
                del trial[t]
            if feasible(_plan(trial, plan.parallel)):
                groups = trial
            k -= 1
        t -= 1
    return _plan(groups, plan.parallel)


def _plan(groups: list[list[m.PlanStep]], parallel: bool) -> m.Plan:
    return m.Plan(tuple(tuple(g) for g in groups if g), parallel=parallel)
