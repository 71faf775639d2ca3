"""The exhaustive search of the reachable states as a provider (attachplan/analysis/exhaust.py).

After ``after`` seconds (5), between two horizons and between two models the
loop reads, it gets ``share`` of the loop's time since its last slice (in the loop's own thread: check
functions need not be thread-safe).  It first runs the delete relaxation with
the real values of the pure checks, then a breadth-first search with every
check at its real value, up to ``max_states`` states.  What it proves:

- the relaxation misses the goal, or every reachable state was seen and none
  satisfies the goal: no horizon has a plan (the run ends, exit 10);
- layer d is complete without a goal state: the horizons up to d are empty;
- a goal state first generated at depth d: the horizons below d are empty,
  and (one plan wanted) its plan, simulated again, is the run's plan
  (:meth:`~attachplan.asp.horizon.Provider.shortest`: before the loop grounds horizon d);
- layer d complete (``layers``): the states after t steps of every shortest
  feasible plan (:meth:`~attachplan.analysis.exhaust.Exhaust.on_path`).  When
  the loop grounds horizon d, every ``holds(f,t)`` that no such state has is
  forbidden, and every one that all of them have is required, on ``query(d)``
  (``extra.exhaustive.layers``): the models at horizon d are still every
  shortest feasible plan, and clasp no longer searches the rest of the state
  space for them.  When the search has just completed layer d - 1 as the
  loop reaches horizon d, it finishes layer d first, for at most as long as
  it has run so far.

Before any horizon it has not refuted, the search also runs for as long as
clasp took for the one before (``race``).

With a check at filt or repl only the first of these: the levels' candidates
are plans of the task without (some) checks, infeasible ones too, and the
paper's figures count them (``candidates_*``, ``infeasible_*``); a horizon it
refuted, its plan or its layers would leave some of them out.

Its check values come from the run's K where K knows them; the others are
evaluated through a knowledge base of its own, so that the run's figures
(``checks`` in the statistics) stay those of the levels: its own are in
``extra.exhaustive``.  A check that fails in it only ends the provider.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Any

import clingo

from attachplan import model as m
from attachplan.analysis.exhaust import Exhaust, relaxed_reachable
from attachplan.asp.horizon import Config, Loop, Proof, Provider, Session
from attachplan.attachments import KnowledgeBase
from attachplan.errors import AttachmentFailure
from attachplan.grounding import MAX_ANALYSED_ACTIONS, GCheck, Grounding, GroundState, ground_within

MIN_SLICE_S = 0.02
"""No slice shorter than this (the loop asks between any two models it reads)."""


class Exhaustive(Provider):
    name = "exhaustive"

    def __init__(self, loop: Loop, config: ExhaustiveConfig):
        self.loop, self.config = loop, config
        self.own = KnowledgeBase(loop.kb.task, loop.kb.functions, loop.kb.isolated, loop.kb.use_refutations)
        self.search: Exhaust | None = None
        self._steps: Any = None
        self.status = "not started"
        self.seconds = 0.0
        self.started = 0.0
        self._mark = 0.0
        """The end of the last slice (``time.monotonic()``)."""
        self._reported = -1
        self._grounded = threading.Event()
        self._grounding: Grounding | None = None
        self._failure = ""
        self.pure_only = all(d.reads is None for d in loop.task.checks.values())
        """Every check is pure (the relaxation then reads every check at its real value)."""
        self._reading = frozenset(n for n, d in loop.task.checks.items() if d.reads is not None)
        self._values: dict[tuple[str, tuple[str, ...], GroundState | None], bool] = {}
        """Every value it read, by check, arguments and (state-dependent checks) state: the search asks for the
        same ones again and again (legged p21: 225 000 reads of 22 000 values), and K's lookup passes its
        refutations each time."""
        self.layers: dict[str, object] | None = None
        """What the layers constrained at the plan's horizon (``extra.exhaustive.layers``)."""

    def start(self) -> None:
        self.started = self._mark = time.monotonic()

    @property
    def pending(self) -> bool:
        return self.status in ("not started", "grounding") or self._steps is not None

    def value(self, c: GCheck, state: GroundState) -> bool:
        at = (c.name, c.args, state if c.name in self._reading else None)
        found = self._values.get(at)
        if found is None:
            key = self.own.key(c.name, c.args, at[2])
            known = self.loop.kb.known(key)
            found = self._values[at] = known if known is not None else self.own.evaluate(key)
        return found

    def work(self) -> None:
        if self.config.wait and self.status == "not started":
            self._ground()
            self._begin()
            self._run(float("inf"))
            self._report()
            return
        now = time.monotonic()
        if self.status == "not started" and now - self.started >= self.config.after:
            self.status = "grounding"  # in a thread: it evaluates no check, and may take seconds (legged: ~1 s)
            self._mark = now  # (the first slice shares the loop's time from here)
            threading.Thread(target=self._ground, name="attachplan-exhaustive-ground", daemon=True).start()
        if self.status == "grounding" and self._grounded.is_set():
            self._begin()
            end = time.monotonic()
            self.seconds += end - now
            now = end
        if self.status != "running" or self._steps is None:
            self._report()
            return
        states = self.search.states if self.search is not None else 0
        budget = self.config.share * (now - self._mark) * min(1.0, self.config.knee / max(states, 1))
        if budget < MIN_SLICE_S:
            return  # (between two models of a long enumeration: the loop's time adds up for a later slice)
        self._run(budget)
        self._report()

    def _run(self, budget: float) -> None:
        """Run the search for at most ``budget`` seconds (in this thread), or until it is done."""
        if self._steps is None:
            return
        now = time.monotonic()
        try:
            until = now + budget
            for _ in self._steps:
                if time.monotonic() >= until or self.loop.deadline.expired():
                    break
            else:
                self._steps = None
            assert self.search is not None
            if self.search.done:
                self.status = self.search.status
        except AttachmentFailure as exc:
            self.status = f"failed: {exc}"
            self._steps = None
        finally:
            end = time.monotonic()
            self.seconds += end - now
            self._mark = end

    def on_query(self, session: Session, h: int) -> None:
        s = self.search
        if s is None or self.counts_candidates:
            return
        if self.status == "running" and not s.done and s.complete < h:
            self._run(self._race(s, h))
            self._report()
        if self.config.layers and s.status == "plan" and s.plan is not None and len(s.plan) == h:
            self._restrict(session, h)

    def _race(self, s: Exhaust, h: int) -> float:
        """Seconds the search runs before clasp solves horizon ``h``: as long as clasp took for the horizon
        before (``race``; past ``knee`` states in proportion less), and, with ``layers``, when only layer ``h``
        is missing (its goal states may be there, then the layers), at least as long as it has run so far."""
        budget = self.config.race * self.loop.last_solve_s * min(1.0, self.config.knee / max(s.states, 1))
        return max(budget, self.seconds if self.config.layers and s.complete == h - 1 else 0.0)

    def _restrict(self, session: Session, h: int) -> None:
        """Forbid, on ``query(h)``, every fluent value at a step that no shortest feasible plan has there."""
        assert self.search is not None
        found = self.search.on_path()
        query = session.ctl.symbolic_atoms[clingo.Function("query", [clingo.Number(h)])]
        if found is None or query is None:
            return
        started = time.perf_counter()
        states, _ = found
        some = [frozenset().union(*layer) for layer in states]
        every = [frozenset.intersection(*layer) if layer else frozenset() for layer in states]
        g = self.search.grounding
        # the predicates the actions change (not a derived one, not a static one: the states do not hold them)
        changed = {a[0] for op in g.operators for e in op.effects for a in e.adds | e.dels}
        names = self.loop.names
        forbidden = required = 0
        with session.ctl.backend() as backend:
            for atom in session.ctl.symbolic_atoms.by_signature("holds", 2):
                t = atom.symbol.arguments[1].number
                if atom.is_fact or atom.literal == 0 or not 0 < t <= h:
                    continue
                name, args = names.decode(atom.symbol.arguments[0])
                if name not in changed:
                    continue
                fluent = (name, *args)
                if fluent not in some[t]:
                    backend.add_rule([], [query.literal, atom.literal])
                    forbidden += 1
                elif fluent in every[t]:
                    backend.add_rule([], [query.literal, -atom.literal])
                    required += 1
        self.layers = {"horizon": h, "states": sum(len(layer) for layer in states), "forbidden": forbidden,
                       "required": required, "seconds": round(time.perf_counter() - started, 4)}
        self.loop.progress(f"asp: exhaustive: horizon {h}: the {self.layers['states']} states of every shortest "
                           f"feasible plan forbid {forbidden} and require {required} fluent values")

    def _ground(self) -> None:
        try:
            # the pairs-restricted task: no reachable state is lost (pairs.py), fewer ground actions
            self._grounding = ground_within(self.loop.encodable, MAX_ANALYSED_ACTIONS)
        except Exception as exc:  # noqa: BLE001 - a failed grounding only means no search
            self._failure = f"failed: grounding: {type(exc).__name__}: {exc}"
        finally:
            self._grounded.set()

    def _begin(self) -> None:
        """The grounding is there: the relaxation with the pure checks' values, then the search's generator."""
        self.status = "running"
        if self._failure:
            self.status = self._failure
            return
        g = self._grounding
        if g is None:
            self.status = "too-large"
            return
        pure = frozenset(n for n, d in self.loop.task.checks.items() if d.reads is None)
        init = self.loop.task.fluent_init
        try:
            if not relaxed_reachable(g, init, pure, self.value):
                self.status = "relaxed"
                return
        except AttachmentFailure as exc:
            self.status = f"failed: {exc}"
            return
        self.search = Exhaust(g, init, self.value, self.config.max_states)
        self._steps = self.search.steps()

    def _report(self) -> None:
        s = self.search
        if self.status == "relaxed":
            self.loop.progress(f"asp: exhaustive: the goal is not reachable in the relaxation ({self._how()})")
        elif s is not None and s.complete > self._reported and not s.no_plan:
            self._reported = s.complete
            self.loop.progress(f"asp: exhaustive: no feasible plan of at most {s.complete} steps ({s.states} states, "
                               f"{self.evaluations()} check evaluations of its own)")

    def _how(self) -> str:
        return ("every check at its real value" if self.pure_only
                else "the pure checks at their real values, the state-dependent ones optimistic")

    def evaluations(self) -> int:
        return sum(st.distinct for st in self.own.stats.values())

    def proof(self, last: int) -> Proof | None:
        s = self.search
        if self.status == "relaxed":
            return Proof(self.name, "no feasible plan at any horizon: the goal is not reachable in the relaxation "
                                    f"({self._how()})", everywhere=True)
        if s is None:
            return None
        if s.no_plan:
            return Proof(self.name, f"no feasible plan at any horizon: none of the {s.states} reachable states "
                                    "satisfies the goal (exhaustive search, real checks)", everywhere=True)
        if s.complete >= last and not self.counts_candidates:
            return Proof(self.name, f"no feasible plan up to horizon {last}: no state within {s.complete} steps "
                                    "satisfies the goal (exhaustive search, real checks)")
        return None

    @property
    def counts_candidates(self) -> bool:
        """A check at filt or repl: the levels' candidates include infeasible plans, which its real checks would
        leave out; so it only proves that no horizon has a plan (everything else it knows changes the figures)."""
        return self.loop.options.post_level is not None

    def refutes(self, h: int, session: Session) -> str | None:
        s = self.search
        if s is not None and s.complete >= h and not self.counts_candidates:
            return f"no state within {h} steps satisfies the goal (exhaustive search, real checks)"
        return None

    def shortest(self) -> m.Plan | None:
        s = self.search
        if s is None or s.plan is None or self.counts_candidates:
            return None
        return m.Plan.sequential(list(s.plan))

    def stats(self, extra: dict[str, Any]) -> None:
        s = self.search
        extra["exhaustive"] = {
            "status": self.status, "seconds": round(self.seconds, 4),
            "states": s.states if s is not None else 0,
            "complete": s.complete if s is not None else None,
            "check_evaluations": self.evaluations(), "layers": self.layers,
        }


@dataclass(frozen=True)
class ExhaustiveConfig(Config):
    """Sequential shortest plans: the reachable states with the real checks, in slices between horizons."""

    name = "exhaustive"
    needs_free_horizon = True
    needs_sequential = True
    serves_satisficing = True
    """Its first goal state's plan is a shortest feasible plan, and its proofs that no horizon has one hold
    whatever the horizons count; with ``--satisficing`` only those are used (not its horizons or layers)."""
    after: float = 5.0
    """Seconds the loop runs alone before the search starts.  Its grounding (in a thread, but the loop's
    propagator holds the interpreter too: legged p20 +2.6 s of CPU while it grounds 6 000 actions) costs the
    loop where the search never helps: started after 3 s it made legged p20 at INT all plans 1.7x slower
    (6.5 -> 9-12 s, measured), so the tasks the loop solves within 5 s never pay."""
    share: float = 0.5
    """Each slice: this share of the loop's time since the previous one (0.5: at most a third of the run)."""
    knee: int = 20_000
    """Past this many states the share shrinks in proportion (100 000 states: a fifth of it): a search that
    is still growing there rarely ends before the loop does.  Legged p21's 23 767 states take about 6 s
    (analysis/exhaust.py's candidate index and compiled formulas; 44 s before them)."""
    max_states: int = 50_000
    """The search stops after this many states (status ``too-large``)."""
    race: float = 1.0
    """Before clasp solves a horizon the search has not refuted, it runs for this share of the previous horizon's
    time: from where clasp's horizons take longer than its layers, it refutes them first (legged p24: 14-67 s per
    horizon from H 17 on for clasp, 3-8 s per layer for the search).  0: only the slices (and, with ``layers``,
    the goal layer's finish)."""
    layers: bool = True
    """At the plan's horizon, constrain the fluents to the layers of the shortest feasible plans."""
    wait: bool = False
    """Run the whole search before the first horizon (tests: its answers in every run, whatever the load)."""

    def build(self, loop: Loop) -> Provider:
        return Exhaustive(loop, self)
