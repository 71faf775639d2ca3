"""The asp backend: incremental clingo solving with the four integration levels.

Pipeline (docs/architecture.md#data-flow): ``pre`` checks are evaluated first through K and
become facts; the program is compiled once and grounded step by step
(``#program step(t)``, ``state(t)``, ``check(t)``; ``#external query(t)``
selects the horizon); ``int`` checks are fixed by
:class:`~attachplan.asp.propagator.CheckPropagator`; the post level decides
what happens with each candidate plan, in the shared post-level driver
(:mod:`attachplan.driver`), to which this module supplies the candidates of
one horizon (:class:`_Source`):

- none / ``filt``: every model, projected onto ``occurs`` (so each plan is one
  candidate, whatever its free check atoms), is simulated with the shared
  semantics and the real check values; feasible ones are kept.
- ``repl``: ``--repl-batch`` models per solve call (default 1); an infeasible
  candidate's wrong check assumptions are learned (pure: a constraint on
  ``chk(X)``; state-dependent: a step-independent nogood over the read atoms,
  added for every step) and added to the running control, a feasible plan is
  kept and blocked; then the control solves again.  ``--restart`` rebuilds
  the control each time.

The horizon grows from 0 (or is fixed by ``--horizon``); the first horizon
with a feasible plan is H*, and ``--plans all`` returns every feasible plan of
length H*.  Every returned plan has been simulated with the real checks, and
its cost is the semantics' cost.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import threading
import time
from collections.abc import Callable, Generator, Iterator, Sequence
from typing import TypeVar

import clingo

from attachplan import model as m
from attachplan.asp import horizon as hz
from attachplan.asp import invariants, pairs, satisficing
from attachplan.asp.compile import Program, compile_program, config_for, precompute
from attachplan.asp.names import NameMap
from attachplan.asp.planning_heuristic import PlanningHeuristic
from attachplan.asp.probe import PureProbe, probe_checks
from attachplan.asp.projection import Projection, project
from attachplan.asp.propagator import CheckPropagator
from attachplan.asp.strategy import DEFAULT, NAIVE, Strategy
from attachplan.asp.watch import Watcher
from attachplan.attachments import KnowledgeBase
from attachplan.driver import Candidate, CandidateLimit, Lesson, PostDriver
from attachplan.errors import UsageError
from attachplan.groups import Shortener, find_groups
from attachplan.registry import BACKENDS
from attachplan.solving import CandidateLog, Deadline, Level, Progress, SolveOptions, SolveResult, Status, quiet
from attachplan.stopping import GRACE, POLL_S, RunStopped, abandon
from attachplan.task import Task


class _Interrupted(Exception):
    """The deadline passed (or, with a message, another limit was reached)."""


class _SliceOver(Exception):
    """--satisficing: the budget of one horizon's slice ran out (the run goes on)."""


class _Proven(Exception):
    """--satisficing: a provider proved that no horizon at all has a feasible plan."""

    def __init__(self, proof: hz.Proof):
        super().__init__(proof.message)
        self.proof = proof


class _Refuted(Exception):
    """A bound beside the loop refuted the horizon being solved (watch.py): the loop moves on."""


_T = TypeVar("_T")


class _Session:
    """One clingo control grounded up to a horizon, with the learned knowledge applied."""

    def __init__(self, run: _Run):
        self.run = run
        self.messages: list[str] = []
        args = ["--warn=none", *run.strategy.clasp] + (["--stats"] if run.strategy.clingo_stats else [])
        if run.strategy.enum_mode and run.options.plan_cap != 1 and not any(
                a.startswith("--enum-mode") for a in run.strategy.clasp):
            args.append(f"--enum-mode={run.strategy.enum_mode}")
        if run.options.satisficing:
            args += satisficing.clasp_options(run.strategy.satisficing)
        if run.options.threads > 1:
            args.append(f"--parallel-mode={run.options.threads}")
        self.ctl = clingo.Control(args, logger=self._log)
        try:
            self.ctl.add("base", [], run.program.text())
        except RuntimeError as exc:
            raise UsageError(f"internal error: the compiled ASP program does not parse: {self.messages}") from exc
        for p in run.providers:
            p.on_session(self)
        if run.strategy.invariants:
            self.ctl.add("base", [], invariants.text(run.task, run.program.names))
        if run.options.satisficing and (run.satisficing_linear or run.exists):
            self.ctl.add("base", [], satisficing.base_text(run.satisficing_linear, run.exists))
        if run.options.satisficing and satisficing.heuristic_text(run.strategy.satisficing.heuristic):
            self.ctl.add("step", ["t"], satisficing.heuristic_text(run.strategy.satisficing.heuristic))
        if run.propagator is not None:
            run.propagator.reset_program()
            self.ctl.register_observer(run.propagator)
            self.ctl.register_propagator(run.propagator)
        if run.heuristic is not None:
            run.heuristic.register(self.ctl)
        self.probe: PureProbe | None = None
        if run.program.probed:
            self.probe = PureProbe(run.kb, run.program.names)
            self.ctl.register_observer(self.probe)
        self.ctl.configuration.solve.models = 0  # type: ignore[union-attr]
        self.ctl.configuration.solve.project = "auto"  # type: ignore[union-attr]
        self.horizon = -1
        self.ground_s = 0.0
        """Seconds spent in clingo's grounder so far."""
        self.read_atoms: dict[int, dict[m.GroundAtom, int]] = {}
        self._heuristics: list[str] = []
        """The solvers' heuristics while a hint is on (:meth:`hint`), to restore."""
        self._capped: set[int] = set()
        """The horizons :meth:`_cap` capped."""

    def _log(self, code: clingo.MessageCode, message: str) -> None:
        self.messages.append(message)

    def extend(self, horizon: int) -> None:
        """Ground up to ``horizon`` and make it the query horizon."""
        self.ground_to(horizon)
        if self.run.heuristic is not None:
            self.run.heuristic.horizon = horizon
        for t in range(horizon):
            self.ctl.release_external(clingo.Function("query", [clingo.Number(t)]))
        self.ctl.assign_external(clingo.Function("query", [clingo.Number(horizon)]), True)
        for p in self.run.providers:
            p.on_query(self, horizon)

    def select(self, horizon: int) -> None:
        """--satisficing: ground up to ``horizon`` and query it, keeping the other horizons for later."""
        self.ground_to(horizon)
        if self.run.heuristic is not None:
            self.run.heuristic.horizon = horizon
        for t in range(self.horizon + 1):
            self.ctl.assign_external(clingo.Function("query", [clingo.Number(t)]), t == horizon)
        if self.run.action_cap is not None and horizon not in self._capped:
            self._cap(horizon, self.run.action_cap)

    def _cap(self, horizon: int, cap: int) -> None:
        """No model of ``horizon`` has more than ``cap`` actions (``_Run.action_cap``): a weight rule over
        its steps' ``occurs`` atoms, true only with ``query(horizon)``."""
        self._capped.add(horizon)
        query = self.literal(clingo.Function("query", [clingo.Number(horizon)]))
        lits: list[tuple[int, int]] = []
        fixed = 0
        for atom in self.ctl.symbolic_atoms.by_signature("occurs", 2):
            if atom.symbol.arguments[1].number <= horizon:
                if atom.is_fact:
                    fixed += 1
                else:
                    lits.append((atom.literal, 1))
        with self.ctl.backend() as b:
            over = b.add_atom()
            b.add_weight_rule([over], cap + 1 - fixed, lits)
            b.add_rule([], [over] + ([query] if query else []))

    def ground_to(self, horizon: int) -> None:
        """Ground the steps up to ``horizon``."""
        while self.horizon < horizon:
            t = self.horizon + 1
            n = clingo.Number(t)
            first = ("base", []) if t == 0 else ("step", [n])
            rest: list[tuple[str, list[clingo.Symbol]]] = [("state", [n]), ("check", [n])]
            if self.probe is None:
                self._ground([first, *rest])
            else:
                # pure int instances are decided before the rules that rely on them are grounded
                if t > 0:
                    self._ground([("pstep", [n])])
                    self.probe.decide(self.ctl, t, "p")
                self._ground([first])
                self._ground([("pstate", [n])])
                self.probe.decide(self.ctl, t, "s")
                self._ground(rest)
            for p in self.run.providers:
                p.on_step(self, t)
            self.horizon = t
            prop = self.run.propagator
            if prop is not None and self.run.strategy.eager_pure:
                prop.resolve_pure(self.ctl)
            self._index_reads(t)
            self.run.apply_learned_step(self, t)

    def _ground(self, parts: list[tuple[str, list[clingo.Symbol]]]) -> None:
        """One grounding call; gringo cannot be interrupted, so it runs in a worker (:meth:`_native`)."""
        started = time.perf_counter()
        try:
            self._native(lambda: self.ctl.ground(parts), "gringo", grace=0.0,
                         label=f"asp: horizon {self.horizon + 1}: grounding")
        except RuntimeError as exc:
            raise UsageError(f"internal error: grounding the ASP program failed: {self.messages}") from exc
        self.ground_s += time.perf_counter() - started

    def _index_reads(self, t: int) -> None:
        preds = self.run.program.read_predicates
        if not preds:
            return
        names = self.run.program.names
        out: dict[m.GroundAtom, int] = {}
        for atom in self.ctl.symbolic_atoms.by_signature("holds", 2):
            f, ts = atom.symbol.arguments
            if ts.number != t:
                continue
            pred = names.pddl(f.name)
            if pred in preds and (atom.literal != 0 or atom.is_fact):
                out[(pred, *(names.pddl(a.name) for a in f.arguments))] = atom.literal
        self.read_atoms[t] = out

    def hint(self, plan: Sequence[m.PlanStep]) -> bool:
        """Make clasp decide ``occurs(a_t, t)`` true first for the plan's steps (clasp's domain heuristic,
        modifier ``true``), until :meth:`unhint`; False (and nothing changed) if a step is not grounded."""
        names, projection = self.run.program.names, self.run.projection
        lits: list[int] = []
        for t, step in enumerate(plan, start=1):
            try:
                term = names.term(step.name, projection.reduce(step.name, step.args))
            except KeyError:
                return False
            lit = self.literal(clingo.Function("occurs", [term, clingo.Number(t)]))
            if lit is None:
                return False  # the grounder or the invariants ruled the step out: the plan is not for this program
            if lit != 0:
                lits.append(lit)
        with self.ctl.backend() as b:
            for lit in lits:
                b.add_heuristic(lit, clingo.backend.HeuristicType.True_, 1, 1, [])
        self._heuristics = _set_heuristic(self.ctl, None)
        return True

    def unhint(self) -> None:
        """Back to clasp's own decisions (the heuristic statements stay, and Vsids ignores them)."""
        if self._heuristics:
            _set_heuristic(self.ctl, self._heuristics)
            self._heuristics = []

    def goal_possible(self, horizon: int) -> bool:
        """Whether the grounder derived ``goal(horizon)`` as possible.

        gringo grounds step by step what is reachable in the delete relaxation
        (positive bodies; negative literals and check atoms optimistic), so
        ``goal(h)`` is absent exactly when the goal's relaxed (planning-graph)
        level exceeds h: no plan of length h exists, without solving.
        """
        return self.literal(clingo.Function("goal", [clingo.Number(horizon)])) is not None

    def literal(self, sym: clingo.Symbol) -> int | None:
        """The program literal of an atom; None if it is false (absent, or simplified away: literal 0)."""
        atom = self.ctl.symbolic_atoms[sym]
        if atom is None or (atom.literal == 0 and not atom.is_fact):
            return None
        return atom.literal

    def add_nogood(self, positive: Sequence[clingo.Symbol | int], negative: Sequence[clingo.Symbol | int]) -> bool:
        """Forbid: all ``positive`` true and all ``negative`` false; False if vacuous."""
        body: list[int] = []
        for s in positive:
            lit = s if isinstance(s, int) else self.literal(s)
            if lit is None:
                return False  # a false atom: the nogood can never fire
            if lit != 0:  # 0: a fact, always true
                body.append(lit)
        for s in negative:
            lit = s if isinstance(s, int) else self.literal(s)
            if lit == 0:
                return False  # a fact is never false
            if lit is not None:
                body.append(-lit)
        with self.ctl.backend() as b:
            b.add_rule([], body)
        return True

    def _native(self, call: Callable[[], _T], name: str, grace: float, label: str | None = None) -> _T:
        """``call()`` — clingo's native work that does not answer interrupts — in a worker thread.

        gringo grounding a step, and clingo preparing a large ground program
        for clasp inside ``solve()``, can each take longer than the rest of the
        time limit.  The main thread waits :data:`POLL_S` at a time (a
        ``label`` line every :data:`HEARTBEAT_S`); at the deadline it
        interrupts the control (if ``grace`` > 0), and ``grace`` seconds later it raises
        _Interrupted and leaves the worker behind (:func:`stopping.abandon`):
        the command line exits without waiting for it (docs/cli.md, "Limits
        and signals").  The call's exception, if any, is raised here.
        """
        box: list[tuple[bool, object]] = []
        done = threading.Event()  # not Thread.join: a signal's exception inside join marks the thread stopped

        def work() -> None:
            try:
                box.append((True, call()))
            except BaseException as exc:  # noqa: BLE001 - handed to the main thread
                box.append((False, exc))
            finally:
                done.set()

        worker = threading.Thread(target=work, name=f"attachplan-{name}", daemon=True)
        worker.start()
        deadline = self.run.deadline
        started = beat = time.monotonic()
        stopped: float | None = None
        try:
            while not done.wait(POLL_S):
                now = time.monotonic()
                if deadline.expired():
                    if stopped is None:
                        stopped = now
                        if grace > 0:  # the work may still notice (clasp, once the program is prepared)
                            self.ctl.interrupt()
                    if now - stopped >= grace:
                        raise _Interrupted
                elif label is not None and now - beat >= HEARTBEAT_S:
                    beat = now
                    self.run.progress(f"{label} for {now - started:.0f} s")
        except BaseException:
            if not done.is_set():
                abandon(worker)
            raise
        ok, value = box[0]
        if not ok:
            raise value  # type: ignore[misc]
        return value  # type: ignore[return-value]

    def models(self, deadline: Deadline, until: float | None = None) -> Generator[clingo.Model, None, None]:
        """The models of the current horizon; raises _Interrupted at the deadline.

        ``until`` (``time.monotonic()``; --satisficing): the end of this horizon's slice, at which
        _SliceOver is raised instead.
        """
        remaining = deadline.remaining()
        if remaining is not None and remaining <= 0:
            raise _Interrupted
        if until is not None:
            left = until - time.monotonic()
            if left <= 0:
                raise _SliceOver
            remaining = left if remaining is None else min(remaining, left)
        timer = threading.Timer(remaining, self.ctl.interrupt) if remaining is not None else None
        if timer is not None:
            timer.daemon = True
            timer.start()
        beat = _Heartbeat(self.run, self.horizon)
        prop = self.run.propagator
        assumptions: list[int] = []
        if prop is not None and self.run.strategy.eager_pure:
            assumptions = prop.unneeded_false(self.ctl)
        watchers = self.run.watchers
        try:
            for _ in range(2):  # a second time only after an interrupt clingo kept from before (oracle.py)
                yielded = False
                # a stop request (signal, time limit) interrupts clingo instead of raising through its callbacks;
                # clingo prepares the program for clasp inside solve(), deaf to interrupts: in a worker
                # (_native); the search answers them, so its models are taken here, synchronously (an
                # asynchronous handle costs ~25 µs more per model, measured)
                with deadline.interrupting(self.ctl.interrupt), _watching(watchers, self.horizon, self.ctl), \
                        self._native(lambda: self.ctl.solve(yield_=True, assumptions=assumptions),
                                     "clasp-prepare", grace=GRACE) as handle:
                    for model in handle:
                        yielded = True
                        yield model
                    result = handle.get()
                if not self._kept_interrupt(result, yielded, deadline, until):
                    break
        finally:
            beat.stop()
            if timer is not None:
                timer.cancel()
        if prop is not None and prop.error is not None:
            raise prop.error
        if deadline.expired():
            raise _Interrupted
        if result.interrupted:
            if until is None and any(w.refutes(self.horizon) for w in watchers):
                raise _Refuted
            raise _SliceOver if until is not None else _Interrupted

    def _kept_interrupt(self, result: clingo.SolveResult, yielded: bool, deadline: Deadline,
                        until: float | None) -> bool:
        """Whether an interrupted solve call was stopped by an interrupt clingo kept from the call before.

        A bound beside the loop interrupts a call when it refutes the horizon (watch.py, ``watching``); one
        that arrives just after a call ended stays for the next.  Nothing else can have stopped a call that
        yielded no model, before the deadline and outside a --satisficing slice, on a horizon no bound
        refutes.
        """
        watchers = self.run.watchers
        return (result.interrupted and bool(watchers) and until is None and not yielded
                and not deadline.expired() and not any(w.refutes(self.horizon) for w in watchers))


@contextlib.contextmanager
def _watching(watchers: Sequence[Watcher], horizon: int, ctl: clingo.Control) -> Iterator[None]:
    """Every bound beside the loop watches the solve call of ``horizon`` (watch.py)."""
    with contextlib.ExitStack() as stack:
        for w in watchers:
            stack.enter_context(w.watching(horizon, ctl))
        yield


class _Heartbeat:
    """A progress line every :data:`HEARTBEAT_S` seconds while one solve call runs."""

    def __init__(self, run: _Run, horizon: int):
        self.run, self.horizon = run, horizon
        self.started = time.perf_counter()
        self.done = threading.Event()
        self.thread = threading.Thread(target=self._beat, daemon=True)
        self.thread.start()

    def _beat(self) -> None:
        while not self.done.wait(HEARTBEAT_S):
            run = self.run
            self.run.progress(
                f"asp: horizon {self.horizon}: solving for {time.perf_counter() - self.started:.0f} s, "
                f"{run.log.candidates} candidates, {len(run.plans)} plans so far"
            )

    def stop(self) -> None:
        self.done.set()
        self.thread.join()


HEARTBEAT_S = 5.0
"""Seconds between two heartbeat lines during a long solve call (docs/cli.md: at least every 5 s)."""


class _Run:
    def __init__(
        self,
        task: Task,
        kb: KnowledgeBase,
        options: SolveOptions,
        progress: Progress,
        deadline: Deadline,
        strategy: Strategy = DEFAULT,
        action_cap: int | None = None,
    ):
        self.task, self.kb, self.options, self.progress, self.deadline = task, kb, options, progress, deadline
        self.strategy = strategy
        self.action_cap = action_cap
        """--satisficing in the counting provider's probe (providers/counting.py): at most this many actions."""
        self.unsat_s = 0.0
        """Seconds spent on horizons that had no feasible plan."""
        self.last_solve_s = 0.0
        """Seconds of the newest horizon the loop solved (horizon.Loop)."""
        self.horizon_log: list[dict[str, object]] = []
        """Per solved horizon: its number, seconds (grounding + solving), plans found, clingo figures."""
        self.start = time.perf_counter()
        self.result = SolveResult(Status.UNSOLVABLE)
        self.log = CandidateLog(self.start)
        self.plans = self.log.plans
        """The feasible plans so far (the log's list)."""
        self.driver = PostDriver(task, kb, options, self.log, progress, "asp",
                                 BACKENDS["asp"].capabilities.repl_batch)
        self.learned = self.driver.learned
        self.post = options.post_level
        self.restarts = 0
        not_pre = sorted(set(task.checks) - set(options.levels(Level.PRE)))
        encodable = (pairs.restrict(task) if strategy.pairs else pairs.Pairing.identity(task)).task
        """The task with the ground actions no reachable state allows left out (pairs.py)."""
        pre_start = time.perf_counter()
        pre_true = precompute(encodable, kb, options) if options.levels(Level.PRE) else {}
        if options.levels(Level.PRE):
            self.result.time_precompute_s = time.perf_counter() - pre_start
            progress(f"asp: precomputed {sum(len(v) for v in pre_true.values())} true pre instances")
        probed = probe_checks(task, options, strategy.probe_pure)
        self.forall = (options.satisficing and not options.parallel and strategy.satisficing.forall
                       and satisficing.serialisable(task, not_pre)
                       is None)
        """--satisficing: sequential plans from ∀-step horizons, serialised (satisficing.py)."""
        self.exists = self.forall and strategy.satisficing.exists
        self.satisficing_linear = options.satisficing and strategy.satisficing.linear
        """--satisficing: the ∀-step interference constraints in their linear form (``_Horizons`` may drop it)."""
        encoded = dataclasses.replace(options, parallel=True) if self.forall else options
        config = config_for(encodable, encoded, pre_true, probed, idle_steps=options.satisficing)
        use_projection = strategy.project_params and not any(c.reads_preconditions for c in strategy.providers)
        self.projection = project(encodable) if use_projection else Projection.identity(encodable)
        """The task the encoding is compiled from, with state-determined parameters dropped (projection.py)."""
        self.program: Program = compile_program(self.projection.task, config)
        groups = find_groups(task)
        self.shortener = Shortener(groups) if groups else None
        int_checks = frozenset(options.levels(Level.INT)) - probed
        self.propagator: CheckPropagator | None = None
        if int_checks:
            self.propagator = CheckPropagator(
                kb, self.program.names, int_checks, self.shortener.for_reads if self.shortener else None, groups
            )
        variant = (satisficing.planning_variant(strategy.satisficing.heuristic) if options.satisficing
                   else strategy.planning_heuristic or None)
        self.heuristic = PlanningHeuristic(self.projection.task, self.program.names, variant) if variant else None
        """Rintanen's planning heuristic (planning_heuristic.py), registered on every control; None: off."""
        self.encodable = encodable
        self.not_pre = tuple(not_pre)
        self.probed = probed
        self.names = self.program.names
        self.providers: list[hz.Provider] = []
        """The horizon loop's bound providers (horizon.py; with --satisficing, which has its own schedule, those
        that serve it, :attr:`horizon.Config.serves_satisficing`)."""
        self.offered: set[m.Plan] = set()
        """The providers' plans simulated by :meth:`_shortest` (each once)."""
        self.provider_report: dict[str, str] = {}
        """Per configured provider: ``on``, or why it is off (``extra.horizon_providers``)."""
        self.providers, self.provider_report = hz.build(strategy.providers, self)
        self.watchers = [p.watcher for p in self.providers if p.watcher is not None and not options.satisficing]
        """The bounds that may interrupt a solve call (watch.py).  None with --satisficing: a bound on the
        number of actions does not refute a horizon of ∀/∃-steps."""

    # ---------------------------------------------------------------- the horizon loop
    def execute(self) -> SolveResult:
        if self.options.satisficing:
            return self._satisficing()
        opts = self.options
        first = opts.horizon if opts.horizon is not None else 0
        last = opts.horizon if opts.horizon is not None else opts.max_horizon
        session = _Session(self)
        status, message, horizon = Status.UNSOLVABLE, "", None
        proof: hz.Proof | None = None
        try:
            for p in self.providers:
                p.start()
            for h in range(first, last + 1):
                if self.deadline.expired():
                    raise _Interrupted
                for p in self.providers:
                    p.work()
                proof = next((f for f in (p.proof(last) for p in self.providers) if f is not None), None)
                if proof is not None:
                    if proof.everywhere or opts.horizon is not None:
                        message = proof.message  # the problem has no plan (of this length): exit 10
                    else:  # the horizon limit, not the problem, ends the run
                        status, message = Status.LIMIT, self._beyond(proof, last)
                        horizon = len(self.plans[0]) if self.plans else (session.horizon if session.horizon >= 0
                                                                         else None)
                    self.progress(f"asp: {message}")
                    break
                known = self._shortest()
                if known is not None:
                    horizon, status = known, Status.SOLVED
                    break
                started = time.perf_counter()
                session.extend(h)
                why = next((r for r in (p.refutes(h, session) for p in self.providers) if r is not None), None)
                if why is not None:
                    self.progress(f"asp: horizon {h} proven empty: {why}")
                    continue
                source = _Source(self, session)
                self._hint(session, h)
                try:
                    decision = next((d for d in (p.decide(h, session) for p in self.providers) if d is not None),
                                    None)
                    if decision is hz.Decision.SOLVED:  # (by the provider, not by solving the horizon)
                        horizon, status = h, Status.SOLVED
                        break
                    if decision is None and not self.plans:
                        self.driver.round(source)
                except _Refuted:
                    self.progress(f"asp: horizon {h} proven empty: {self._refuter(h, session, last)} (its solve call "
                                  f"stopped after {time.perf_counter() - started:.1f} s)")
                    self.unsat_s += time.perf_counter() - started
                    continue
                finally:
                    session.unhint()  # a no-op without a hint
                    session = source.session
                self._log_horizon(session, h, started)
                self._report(h)
                if self.plans:
                    horizon = h
                    status = Status.SOLVED
                    break
            else:
                message = (
                    f"no feasible plan of length {last}"
                    if opts.horizon is not None
                    else f"no feasible plan up to horizon {last}"
                )
        except (_Interrupted, RunStopped, CandidateLimit) as stop:
            status = Status.LIMIT
            horizon = session.horizon if session.horizon >= 0 else None
            reason = stop.reason if isinstance(stop, RunStopped) else str(stop) or self.deadline.reason()
            message = reason + (
                f" with {len(self.plans)} plans found" if self.plans else " before the first plan"
            )
        finally:
            self._close_providers()
        if proof is not None:
            self.result.extra["proof"] = proof.as_json()
        return self._finish(status, horizon, message)

    def _close_providers(self) -> None:
        """The run ended: stop the providers, and write their statistics and which were on."""
        for p in self.providers:
            p.stop()
            p.stats(self.result.extra)
        if self.provider_report:
            self.result.extra["horizon_providers"] = self.provider_report

    def _shortest(self) -> int | None:
        """One plan wanted: a provider's plan that no feasible plan undercuts (:meth:`horizon.Provider.shortest`),
        simulated with the real checks; if it is feasible, it is the run's plan, and its length the horizon."""
        if self.options.plan_cap != 1:
            return None
        for p in self.providers:
            plan = p.shortest()
            if plan is None or plan in self.offered:
                continue
            self.offered.add(plan)
            self.consider(plan)
            if self.plans:
                self.result.extra["shortest_plan_from"] = p.name
                self.progress(f"asp: the {p.name} provider's plan of {len(plan)} steps is feasible with the real "
                              "checks, and no feasible plan is shorter: a shortest plan")
                return len(plan)
        return None

    def _beyond(self, proof: hz.Proof, last: int) -> str:
        """A proof that the shortest plan is longer than ``--max-horizon`` (``last``): the limit's message.

        The horizon limit ended the run, not the problem (exit 11, as for any other limit; exit 10 is for a
        proof that no horizon at all has a plan).  A plan the proof knows of (SymK's plan of the task with
        its checks optimistic) is simulated with the real checks and, if feasible, returned: its length is
        a lower bound on H*, so it is a shortest plan, beyond the limit.
        """
        detail = proof.message.partition(": ")[2] or proof.message
        message = (f"{detail} > --max-horizon {last}" if proof.bound is not None
                   else f"{detail}: the shortest feasible plan, if any, is longer than --max-horizon {last}")
        for plan in proof.plans:
            if proof.bound is not None and len(plan) != proof.bound:
                continue
            self.driver.consider(plan)
            if not self.plans:
                message += f"; its plan of {len(plan)} steps is not feasible with the real checks"
                continue
            message += f"; its plan of {len(plan)} steps is feasible with the real checks: returned"
            if self.options.plan_cap == 1:
                message += " (a shortest plan)"
            else:
                message += (f", the enumeration of the plans of {len(plan)} steps stopped at the limit "
                            f"({len(self.plans)} plan returned)")
            break
        return message

    def _refuter(self, h: int, session: _Session, last: int) -> str:
        """Why the solve call of horizon ``h`` was stopped (``_Refuted``): a watcher's bound, or a provider that
        refuted the horizon or proved that none has a plan while its models were read (:meth:`between`)."""
        for p in self.providers:
            if p.watcher is not None and p.watcher.refutes(h):
                p.refuted(h)
                return f"below {p.watcher.name} {p.watcher.bound}"
        for p in self.providers:
            why = p.refutes(h, session)
            if why is not None:
                return why
        proof = next(f for f in (p.proof(last) for p in self.providers) if f is not None)
        return proof.message.partition(": ")[2]

    def between(self, session: _Session) -> bool:
        """Between two models of the shortest loop's horizon: the providers' slices of this thread's time
        (:meth:`horizon.Provider.work`); whether one of them now refutes the horizon, or proves that no
        horizon up to the last has a plan (the enumeration then stops: ``_Refuted``)."""
        if not self.providers or self.options.satisficing:
            return False
        for p in self.providers:
            p.work()
        h = session.horizon
        last = self.options.horizon if self.options.horizon is not None else self.options.max_horizon
        return any(p.refutes(h, session) is not None or p.proof(last) is not None for p in self.providers)

    # ---------------------------------------------------------------- what the providers use (horizon.Loop)
    def provider(self, name: str) -> hz.Provider | None:
        return next((p for p in self.providers if p.name == name), None)

    def consider(self, plan: m.Plan) -> None:
        self.driver.consider(plan)

    def first_plan(self, session: hz.Session) -> m.Plan | None:
        assert isinstance(session, _Session)
        with contextlib.closing(session.models(self.deadline)) as models:
            for model in models:
                return self.decode(model)  # (the solve call ends with the generator)
        return None

    def satisficing_plan(self, deadline: Deadline, cap: int | None) -> m.Plan | None:
        options = dataclasses.replace(self.options, satisficing=True, plans=1)
        sub = _Run(self.task, self.kb, options, quiet, deadline, self.strategy, action_cap=cap)
        with self.deadline.interrupting(lambda: deadline.stop(self.deadline.reason(), self.deadline.signal)):
            found = sub.execute()
        return found.plans[0] if found.plans else None

    def _hint(self, session: _Session, h: int) -> None:
        """One plan wanted: the first provider's plan of ``h`` steps as clasp's first decisions.

        Only the order of clasp's decisions changes (a domain heuristic), not the program: the horizon's
        models, and so its plans, are the same with and without the hint.  With more plans wanted there is
        no hint: the enumeration visits every model anyway, and it is slower when the hinted atoms are
        decided first throughout (transport p01, all plans: 9 536 within 150 s with the hint, all 10 000 in
        87 s without; docs/asp-scaling.md).
        """
        if self.options.plan_cap != 1:
            return
        for p in self.providers:
            plan = p.hint(h)
            if plan and session.hint(plan):
                p.hinted(h)
                return

    def _satisficing(self) -> SolveResult:
        """--satisficing: the first feasible plan on one control over a schedule of horizons (satisficing.py)."""
        opts = self.options
        if opts.plans != 1 or opts.horizon is not None:
            raise UsageError("--satisficing returns one plan of any length; --plans N/all and --horizon ask for "
                             "plans of one length (drop --satisficing)")
        schedule = self.strategy.satisficing
        steps = "exists" if self.exists else "forall" if self.forall else "parallel" if opts.parallel else "sequential"
        report = satisficing.Report(schedule.kind, steps)
        horizons = _Horizons(self)
        status, message = Status.UNSOLVABLE, ""
        last = opts.max_horizon
        if self.action_cap is not None:
            # a plan of at most `cap` actions has at most `cap` steps: no need to ground more (capped horizons
            # are proven empty fast where no such plan exists, and gringo cannot be interrupted)
            last = min(last, self.action_cap)
        try:
            for p in self.providers:
                p.start()
            if satisficing.run(horizons, schedule, 0, last, self.deadline, self.progress, report):
                status = Status.SOLVED
            else:
                message = f"no feasible plan up to horizon {last}"
        except _Proven as ended:
            message = ended.proof.message
            self.progress(f"asp: {message}")
            self.result.extra["proof"] = ended.proof.as_json()
        except (_Interrupted, RunStopped, CandidateLimit) as stop:
            status = Status.LIMIT
            reason = stop.reason if isinstance(stop, RunStopped) else str(stop) or self.deadline.reason()
            message = reason + " before the first plan"
        finally:
            self._close_providers()
        provided = "shortest_plan_from" in self.result.extra
        if provided:  # its length is a lower bound: no feasible plan is shorter, nothing to drop
            report.horizon = None
            report.lower_bound = max(report.lower_bound, len(self.plans[0]))
        if self.forall or opts.parallel:
            report.interference = "linear" if self.satisficing_linear else "pairs"
        plan = self.plans[0] if self.plans else None
        if plan is not None:
            report.found_length = len(plan)
            if schedule.drop_redundant and not provided:
                shorter = satisficing.drop_redundant(plan, self._feasible, self.deadline)
                report.dropped = len(plan.actions) - len(shorter.actions)
                if shorter != plan:
                    self.plans[0] = shorter
                    self.log.costs[0] = self._cost(shorter)
                    plan = shorter
        self.result.extra["satisficing"] = report.as_json(None if plan is None else len(plan))
        self.result.extra["shortest"] = bool(self.result.extra["satisficing"]["shortest"])
        proven = "proof" in self.result.extra  # no horizon at all: none is named
        horizon = len(plan) if plan is not None else (last if status is Status.UNSOLVABLE and not proven else None)
        return self._finish(status, horizon, message)

    def _feasible(self, plan: m.Plan) -> bool:
        return self.driver.sem.simulate(plan, self.driver.oracle).ok

    def _cost(self, plan: m.Plan) -> float:
        sim = self.driver.sem.simulate(plan, self.driver.oracle)
        return sim.cost if self.task.uses_costs else float(len(plan.actions))

    def _log_horizon(self, session: _Session, h: int, started: float) -> None:
        seconds = time.perf_counter() - started
        self.last_solve_s = seconds
        if not self.plans:
            self.unsat_s += seconds
        entry: dict[str, object] = {
            "h": h,
            "time_s": round(seconds, 4),
            "ground_total_s": round(session.ground_s, 4),
            "plans": len(self.plans),
        }
        if self.strategy.clingo_stats:
            entry["clingo"] = clingo_figures(session.ctl)
            if self.propagator is not None:
                entry["propagator"] = self.propagator.timing()
        if session.probe is not None:
            entry["probe"] = session.probe.figures()
        for p in self.providers:
            entry.update(p.figures(session, h))
        self.horizon_log.append(entry)

    def _report(self, h: int) -> None:
        distinct = sum(st.distinct for st in self.kb.stats.values())
        seconds = self.horizon_log[-1]["time_s"] if self.horizon_log else 0.0
        verdict = "proven empty" if not self.plans else f"{len(self.plans)} plans"
        self.progress(
            f"asp: horizon {h} {verdict} ({seconds:.2f} s): {self.log.candidates} candidates, "
            f"{self.log.infeasible} infeasible, {distinct} distinct checks"
        )

    def _finish(self, status: Status, horizon: int | None, message: str) -> SolveResult:
        r = self.result
        r.status, r.horizon, r.message = status, horizon, message
        self.log.fill(r, self.options)
        if self.post is Level.REPL:
            r.learned_constraints = self.learned.count
            r.solver_restarts = self.restarts
        if self.propagator is not None:
            r.extra["propagator_clauses"] = self.propagator.clauses
        if self.heuristic is not None:
            r.extra["planning_heuristic"] = self.heuristic.timing()
        if self.horizon_log:
            r.extra["horizons"] = self.horizon_log
            r.extra["time_unsat_s"] = round(self.unsat_s, 4)
        return r

    # ---------------------------------------------------------------- candidates
    def decode(self, model: clingo.Model) -> m.Plan:
        names = self.program.names
        steps: dict[int, list[tuple[clingo.Symbol, m.PlanStep]]] = {}
        for sym in model.symbols(shown=True):
            if sym.name == "occurs" and len(sym.arguments) == 2:
                a, t = sym.arguments
                name, args = names.decode(a)
                if name in self.projection.dropped:
                    args = self.projection.restore(name, args, functools.partial(
                        _holds_in, model, names, clingo.Number(t.number - 1)))
                steps.setdefault(t.number, []).append((a, m.PlanStep(name, args)))
        # an ∃-step step runs in the order of its action terms (encoding.lp), a ∀-step or parallel one in any
        for occurring in steps.values():
            if self.exists:
                occurring.sort(key=lambda x: x[0])
            else:
                occurring.sort(key=lambda x: str(x[1]))
        groups = tuple(tuple(step for _, step in steps[t]) for t in sorted(steps))
        if self.forall:  # ∀- or ∃-step horizons, serialised
            return m.Plan.sequential([a for group in groups for a in group])
        return m.Plan(groups, parallel=self.options.parallel)

    def restart(self, h: int) -> _Session:
        """The paper's variant: a new control, grounded to ``h``, with everything learned so far."""
        self.restarts += 1
        session = _Session(self)
        if self.options.satisficing:
            session.select(h)
        else:
            session.extend(h)
        for plan in self.learned.blocked:
            self.block(session, plan)
        return session

    def apply(self, session: _Session, lesson: Lesson, t: int | None = None) -> None:
        """Add a learned check value to the control: at every grounded step, or at step ``t`` only."""
        term = self.program.names.term(lesson.name, lesson.args)
        if lesson.atoms is None:
            if t is None or t == 0:
                sym = clingo.Function("chk", [term])
                session.add_nogood([], [sym]) if lesson.value else session.add_nogood([sym], [])
            return
        for step in range(session.horizon + 1) if t is None else (t,):
            self._apply_state(session, lesson, step, term)

    def _apply_state(self, session: _Session, lesson: Lesson, t: int, term: clingo.Symbol) -> None:
        assert lesson.atoms is not None
        atoms = session.read_atoms.get(t, {})
        reads = frozenset(self.task.checks[lesson.name].reads or ())
        mine = {a: lit for a, lit in atoms.items() if a[0] in reads}
        nogood = self.kb.nogood(self.kb.key(lesson.name, lesson.args, lesson.atoms), lesson.value)  # its refutation
        same = nogood.literals(mine, self.shortener.for_reads(reads) if self.shortener is not None else None)
        if same is None:
            return
        pos = [lit for lit in same if lit > 0]
        neg = [-lit for lit in same if lit < 0]
        chk = clingo.Function("chks", [term, clingo.Number(t)])
        if lesson.value:
            session.add_nogood(pos, [*neg, chk])
        else:
            session.add_nogood([*pos, chk], neg)

    def block(self, session: _Session, plan: m.Plan) -> None:
        names = self.program.names
        # conditioned on query(H): a blocked plan of length H says nothing about longer horizons
        pos: list[clingo.Symbol | int] = [clingo.Function("query", [clingo.Number(len(plan.steps))])]
        for t, group in enumerate(plan.steps, start=1):
            for a in group:
                args = self.projection.reduce(a.name, a.args)
                pos.append(clingo.Function("occurs", [names.term(a.name, args), clingo.Number(t)]))
        neg: list[clingo.Symbol | int] = []
        if plan.parallel:
            chosen = set(pos[1:])
            for atom in session.ctl.symbolic_atoms.by_signature("occurs", 2):
                if atom.symbol not in chosen and 1 <= atom.symbol.arguments[1].number <= len(plan.steps):
                    neg.append(atom.symbol)
        session.add_nogood(pos, neg)

    def apply_learned_step(self, session: _Session, t: int) -> None:
        """Re-apply what repl learned to a newly grounded step (and everything on a new control)."""
        if self.post is not Level.REPL:
            return
        for lesson in self.learned.lessons:
            self.apply(session, lesson, t)


def _holds_in(model: clingo.Model, names: NameMap, t: clingo.Symbol, atom: m.GroundAtom) -> bool:
    """Whether the fluent ``atom`` holds in state ``t`` of ``model`` (every atom, shown or not)."""
    return model.contains(clingo.Function("holds", [names.term(atom[0], atom[1:]), t]))


class _Source:
    """The candidates of one horizon for the post-level driver: the models of the session's solve calls."""

    live = False
    complete_calls = True

    def __init__(self, run: _Run, session: _Session, until: float | None = None):
        self.run, self.session = run, session
        self.until = until
        """--satisficing: the end of the slice (``time.monotonic()``); None: no slice."""
        self.stale = False
        """--restart: something was learned or blocked since the control was built."""

    def candidates(self) -> Iterator[Candidate]:
        run = self.run
        if self.stale and run.options.restart:
            self.session = run.restart(self.session.horizon)
        self.stale = False
        for model in self.session.models(run.deadline, self.until):
            yield Candidate(run.decode(model), functools.partial(self._assumed, model))
            if run.deadline.expired():
                raise _Interrupted
            if not run.plans and run.between(self.session):
                raise _Refuted

    def _assumed(self, model: clingo.Model, name: str, args: tuple[str, ...], t: int | None) -> bool:
        term = self.run.program.names.term(name, args)
        atom = clingo.Function("chk", [term]) if t is None else clingo.Function("chks", [term, clingo.Number(t)])
        return bool(model.contains(atom))

    def take(self, lessons: Sequence[Lesson]) -> None:
        self.stale = True
        if not self.run.options.restart:
            for lesson in lessons:
                self.run.apply(self.session, lesson)

    def block(self, plan: m.Plan) -> None:
        self.stale = True
        if not self.run.options.restart:
            self.run.block(self.session, plan)


class _Horizons:
    """--satisficing: the horizons of one control (:class:`satisficing.Horizons`), solved through the driver."""

    def __init__(self, run: _Run):
        self.run = run
        self.session = _Session(run)
        self.chosen = False
        """Whether the form of the ∀-step interference constraints is chosen (:meth:`_choose`)."""

    def reachable(self, h: int) -> bool:
        self.session.ground_to(h)
        self._proven()
        possible = self.session.goal_possible(h)
        if possible and not self.chosen:
            self.chosen = True
            self._choose(h)
        return possible

    def _choose(self, h: int) -> None:
        """At the relaxed bound ``h``, before any solve call: the pairwise interference constraints
        instead of the linear ones where they are few (:data:`satisficing.PAIRS_PER_STEP`), on a new
        control grounded to ``h``."""
        run = self.run
        if not run.satisficing_linear or not (run.forall or run.options.parallel):
            return
        counts: dict[tuple[clingo.Symbol, int], list[int]] = {}
        read = 0
        for k, (name, fluent) in enumerate((("addby", 0), ("delby", 0), ("reads", 1))):
            for atom in self.session.ctl.symbolic_atoms.by_signature(name, 3):
                read += 1
                if read > satisficing.SCAN_ATOMS:
                    return
                args = atom.symbol.arguments
                counts.setdefault((args[fluent], args[2].number), [0, 0, 0])[k] += 1
        per_step = satisficing.pairs_per_step(counts.values(), h)
        if per_step <= satisficing.PAIRS_PER_STEP:
            run.progress(f"asp: satisficing: {per_step:.0f} interference pairs a step: the pairwise constraints")
            run.satisficing_linear = False
            self.session = _Session(run)
            self.session.ground_to(h)

    def attempt(self, h: int, seconds: float | None) -> satisficing.Outcome:
        """Solve horizon ``h`` for ``seconds``; while a provider may still answer, in calls of at most
        :data:`horizon.SATISFICING_CALL_S`, its plan or proof asked for before each."""
        run = self.run
        self.session.select(h)
        end = None if seconds is None else time.monotonic() + seconds
        while not self._provided():
            until = end
            if any(p.pending for p in run.providers):
                poll = time.monotonic() + hz.SATISFICING_CALL_S
                until = poll if end is None else min(end, poll)
            source = _Source(run, self.session, until)
            try:
                run.driver.round(source)
            except _SliceOver:
                if run.plans or (end is not None and time.monotonic() >= end):
                    return satisficing.Outcome.PLAN if run.plans else satisficing.Outcome.OPEN
                continue
            finally:
                self.session = source.session
            return satisficing.Outcome.PLAN if run.plans else satisficing.Outcome.EMPTY
        return satisficing.Outcome.PLAN

    def _provided(self) -> bool:
        """Whether a provider's plan is the run's (:meth:`_Run._shortest`), after each provider's slice of
        this thread's time (:meth:`horizon.Provider.work`)."""
        for p in self.run.providers:
            p.work()
        self._proven()
        return self.run._shortest() is not None

    def _proven(self) -> None:
        """Raise :class:`_Proven` when a provider proved that no horizon at all has a feasible plan (its other
        proofs count sequential steps, not the schedule's)."""
        for p in self.run.providers:
            proof = p.proof(self.run.options.max_horizon)
            if proof is not None and proof.everywhere:
                raise _Proven(proof)


def _set_heuristic(ctl: clingo.Control, values: list[str] | None) -> list[str]:
    """Set every solver's ``--heuristic`` to ``values`` (None: Domain, keeping each one's decay); the old ones.

    clasp reads the option again at the next solve call (a multi-shot control keeps its program and
    what it learned); with ``--parallel-mode`` each thread's solver has its own entry.
    """
    solvers = ctl.configuration.solver  # an array, one entry per thread
    configs = [solvers[i] for i in range(len(solvers))]  # type: ignore[arg-type,index]
    old = [str(c.heuristic) for c in configs]  # type: ignore[union-attr]
    for i, c in enumerate(configs):
        if values is None:
            decay = old[i].partition(",")[2]
            c.heuristic = "domain" + (f",{decay}" if decay else "")  # type: ignore[union-attr]
        else:
            c.heuristic = values[i]  # type: ignore[union-attr]
    return old


def clingo_figures(ctl: clingo.Control) -> dict[str, float]:
    """The search figures of the last solve call (needs ``--stats``): choices, conflicts, ..."""
    st = ctl.statistics
    solvers = st["solving"]["solvers"]
    out = {k: float(solvers[k]) for k in ("choices", "conflicts", "restarts") if k in solvers}
    extra = solvers.get("extra", {}) if hasattr(solvers, "get") else {}
    for k in ("lemmas", "lemmas_conflict", "lemmas_other", "lits_learnt"):
        if k in extra:
            out[k] = float(extra[k])
    times = st["summary"]["times"]
    out["solve_s"] = round(float(times["solve"]), 4)
    prob = st.get("problem", {}).get("generator", {}) if hasattr(st, "get") else {}
    for k in ("vars", "constraints"):
        if k in prob:
            out[k] = float(prob[k])
    return out


def relaxed_bound(task: Task, kb: KnowledgeBase, options: SolveOptions, limit: int) -> int | None:
    """The relaxed lower bound on the plan length (see :meth:`_Session.goal_possible`), None if above ``limit``.

    Grounds horizon by horizon without solving; pre checks are precomputed
    first, as in a run (``options`` decides the levels).
    """
    run = _Run(task, kb, options, quiet, Deadline(None), NAIVE)
    session = _Session(run)
    for h in range(limit + 1):
        session.extend(h)
        if session.goal_possible(h):
            return h
    return None


def solve(task: Task, kb: KnowledgeBase, options: SolveOptions, progress: Progress, deadline: Deadline) -> SolveResult:
    """The asp backend (docs/levels.md#per-backend): plans of length H* with every check at its level.

    Raises AttachmentFailure when a check fails at run time (the propagator
    stops the solver and re-raises it after the solve call).
    """
    return solve_with(task, kb, options, progress, deadline, DEFAULT)


def solve_with(
    task: Task, kb: KnowledgeBase, options: SolveOptions, progress: Progress, deadline: Deadline, strategy: Strategy
) -> SolveResult:
    """:func:`solve` with an explicit :class:`Strategy` (the benchmark's entry point)."""
    return _Run(task, kb, options, progress, deadline, strategy).execute()
