"""The forward-search backend (``--backend search``) on unified-planning engines.

Every level of docs/levels.md, with its one semantics; every check value is
read from or written to the knowledge base K, and every plan returned has been
simulated by :class:`attachplan.semantics.Semantics` with the real check values.

- **no checks / pre**: the pre checks' needed instances (grounding, or the full
  product with ``--pre-scope all``) are precomputed through
  ``KnowledgeBase.evaluate_many``; the UP problem (:mod:`up_compile`) carries
  K's values as static facts; ``--engine`` (default ``fast-downward``) plans.
  With ``--optimal`` the default engine is chosen from the compiled problem's
  features (:func:`choose_optimal`, the registry's ``OPTIMAL_ENGINES``: Fast
  Downward's ``astar(lmcut())`` where LM-cut applies, SymK's ``sym_bd()``
  for conditional effects and the axioms of universal conditions).
- **repl**, ``--plans 1``: plan → simulate with the real checks (this
  evaluates, through K, exactly the check atoms along the plan's history up to
  the first failure) → the failing instance is now in K → recompile with K's
  values of the repl checks (pure: ``known_false``/``known_true`` facts;
  state-dependent: the refuted read-restricted state, shortened by
  at-most-one groups, as a dead-state conditional effect or, nested inside a
  formula, as a negated conjunction; see up_compile) → plan again.  No UP
  compiler chain is involved (UP's trajectory-constraint and state-invariant
  removers were not needed): the nogoods are ordinary ADL conditions that
  every classical engine accepts, and int-mixed runs use the lazy search,
  which reads the same nogoods from K.
- **filt**, and **every level with ``--plans N|all``** or ``--horizon``:
  SymK (``AnytimePlanner(name="symk")``, top-k, cost bound = horizon + 1
  since SymK's bound is exclusive) enumerates optimistic candidates of the
  unit-cost problem in order of length; each is simulated; the first feasible
  one fixes H*, and enumeration stops after the last candidate of length H*.
  With repl, a failing candidate is learned and SymK restarts on the new
  problem (``solver_restarts``); with filt nothing is learned.
- **int**: attachplan's lazy forward search (:mod:`attachplan.search.lazy`),
  which evaluates int checks lazily through K; post-level checks (filt/repl)
  mixed with int are checked on its results with the same simulation.

Engines get the remaining time of the run as their ``timeout``; UP kills its
engine subprocess on timeout and when an enumeration generator is closed, and
:func:`reaping` kills it when the call ends another way (our own stop).
"""

from __future__ import annotations

import contextlib
import os
import signal
import time
import warnings
from collections.abc import Collection, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

from attachplan import model as m
from attachplan.attachments import KnowledgeBase
from attachplan.driver import Candidate, CandidateLimit, ForeignPlan, Outcome, PostDriver
from attachplan.grounding import ground
from attachplan.precompute import precompute
from attachplan.registry import BACKENDS, OptimalEngine
from attachplan.search.engine import register
from attachplan.search.lazy import LazySearch
from attachplan.search.up_compile import compile_task, up_environment
from attachplan.solving import (
    HEARTBEAT_S,
    CandidateLog,
    Deadline,
    Level,
    Progress,
    SolveOptions,
    SolveResult,
    Status,
)
from attachplan.stopping import RunStopped
from attachplan.task import Task
from attachplan.up_plugin import ENGINE_NAME

ENUMERATOR = "symk"
DEFAULT_ENGINE = BACKENDS["search"].default_engine or "fast-downward"
"""The engine classical problems go to when ``--engine`` names none (the registry says which)."""
LAZY = ENGINE_NAME
"""attachplan's own lazy search, in this process."""
SYMK_PLANS = 10**7
"""SymK's plan count limit: effectively unbounded (enumeration stops by length)."""
SYMK_KEEP = {
    "symk_translate_options": ["--keep-unimportant-variables"],
    "symk_preprocess_options": ["--keep-unimportant-variables"],
}
"""Without these, the translator and preprocessor drop actions that only touch
goal-irrelevant variables (hop's ``toggle``), and SymK silently misses every
plan that contains them: the all-plans set would differ from the asp backend's."""


OPTIMAL_ENGINES = BACKENDS["search"].optimal_engines
"""``--optimal``'s engines for a classical problem, strongest first, with what each refuses (the registry)."""
CHOOSING = ("fast-downward",)
"""``--engine`` values (the default among them) with which ``--optimal`` chooses its engine from the problem's
features (:func:`choose_optimal`); another name, ``fast-downward-opt`` too, is used as given."""


# ---------------------------------------------------------------- the optimal engine


@dataclass(frozen=True)
class EngineChoice:
    """The engine ``--optimal`` runs on a classical problem, and why (``extra.engine_choice``)."""

    engine: str
    search: str
    reason: str
    features: tuple[str, ...]
    """The problem's features that some engine of the table refuses (the ones the choice turned on)."""

    def as_json(self) -> dict[str, object]:
        return {"engine": self.engine, "search": self.search, "reason": self.reason, "features": list(self.features)}

    def line(self) -> str:
        return f"search: --optimal runs {self.engine} ({self.search}): {self.reason}"


def _and(names: Sequence[str]) -> str:
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} and {names[-1]}"


def choose_optimal(features: Collection[str], installed: Collection[str],
                   engines: Sequence[OptimalEngine] = OPTIMAL_ENGINES, refused: Collection[str] = ()) -> EngineChoice:
    """The first engine of ``engines`` (strongest first) that is installed, refuses none of ``features`` and is
    not in ``refused`` (engines that refused this problem when they ran); the reason says what passed over the
    engines before it.  With none left, the first installed one (its own error is then the run's)."""
    present = set(features)
    relevant = tuple(sorted(f for e in engines for f in e.refuses if f in present))
    passed: list[str] = []
    for e in engines:
        if e.name not in installed:
            passed.append(f"{e.name} is not installed")
        elif e.name in refused:
            passed.append(f"{e.search} refused the task (unsupported)")
        elif any(f in present for f in e.refuses):
            names = sorted({e.refuses[f] for f in e.refuses if f in present})
            passed.append(f"the task has {_and(names)}, which {e.search} does not take ({e.why})")
        else:
            if passed:
                reason = "; ".join(passed)
            else:
                absent = sorted({n for o in engines for n in o.refuses.values()})
                reason = e.strength + (f" (the task has no {_and(absent).replace(' and ', ' or ')})"
                                       if absent else "")
            return EngineChoice(e.name, e.search, reason, relevant)
    fallback = next((e for e in engines if e.name in installed), engines[0])
    return EngineChoice(fallback.name, fallback.search, "; ".join(passed) + "; no engine left", relevant)


# ---------------------------------------------------------------- engine plumbing


def plan_from_str(problem: Any, plan_str: str, get_item_named: Any) -> Any:
    """A plan file of Fast Downward's format (``(action obj ...)`` lines in the writer's names, ``;``
    comments) as a UP ``SequentialPlan`` of ``problem``; ``get_item_named``: the PDDL writer's."""
    from unified_planning.plans import ActionInstance, SequentialPlan

    em = problem.environment.expression_manager
    actions = []
    for line in plan_str.splitlines():
        line = line.split(";", 1)[0].strip()
        if not line.startswith("("):
            continue
        parts = line.strip("()").split()
        action = get_item_named(parts[0].lower())
        args = tuple(em.ObjectExp(get_item_named(a.lower())) for a in parts[1:])
        actions.append(ActionInstance(action, args))
    return SequentialPlan(actions, problem.environment)


@contextlib.contextmanager
def reaping(planner: Any) -> Iterator[None]:
    """End the engine's process when the call ends, however it ends.

    unified-planning's PDDL engines run the planner (Fast Downward's driver and its search, SymK) in a session
    of their own (``start_new_session``) and kill it only at their own timeout.  A stop that ends the call first
    (the time limit's RunStopped, SIGINT, SIGTERM) left it running after attachplan had exited: Fast Downward's
    search went on for minutes on cavediving.  The process group is the planner's session, so the driver and
    the search it started end together.
    """
    try:
        yield
    finally:
        process = getattr(planner, "_process", None)
        pid = getattr(process, "pid", None)
        running = process is not None and (process.poll() if hasattr(process, "poll") else process.returncode) is None
        if pid is not None and running:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(pid, signal.SIGKILL)


def fast_plan_parsing(engine: Any) -> Any:
    """Make a UP PDDL engine parse its plans without building a PDDLReader per plan.

    UP's ``PDDLPlanner._plan_from_str`` constructs a fresh pyparsing grammar
    for every plan (50-100 ms each, measured here): SymK streaming hundreds
    of candidates spends most of its time there, and ``close()`` waits while
    the engine thread parses every plan still buffered in the pipe.  Plans
    are lines ``(action obj ...)`` in the writer's names, so a split suffices.
    """
    if hasattr(engine, "_plan_from_str"):
        engine._plan_from_str = plan_from_str
    private_sas_file(engine)
    return engine


def private_sas_file(engine: Any) -> None:
    """Make the Fast Downward driver (FD and SymK) keep ``output.sas`` in the engine's temp dir.

    By default the driver writes its intermediate ``output.sas`` to the current
    directory, so two planner runs started in one directory (parallel
    experiments, two engineers, a test run beside a benchmark) overwrite each
    other's task: seen here as "Expected magic line 'begin_operator', got
    'beg'" and as silently wrong answers.  ``--sas-file`` next to the plan file
    keeps each run to itself.
    """
    base = getattr(engine, "_base_cmd", None)
    if base is None:
        return

    def base_cmd(plan_filename: str) -> list[str]:
        cmd = list(base(plan_filename))
        sas = os.path.join(os.path.dirname(os.path.abspath(plan_filename)), "output.sas")
        return [*cmd[:2], "--sas-file", sas, *cmd[2:]]

    engine._base_cmd = base_cmd


# ---------------------------------------------------------------- precomputation


# ---------------------------------------------------------------- the run


class _Stop(Exception):
    """A limit (timeout) or engine error ends the run with what was found."""

    def __init__(self, status: Status, message: str):
        super().__init__(message)
        self.status, self.message = status, message


@dataclass
class _Run:
    task: Task
    kb: KnowledgeBase
    options: SolveOptions
    progress: Progress
    deadline: Deadline
    start: float = field(default_factory=time.perf_counter)
    log: CandidateLog = field(init=False)
    driver: PostDriver = field(init=False)
    restarts: int = 0
    solver_calls: int = 0
    solver_time: float = 0.0
    precompute_s: float | None = None
    grounding: Any = None
    horizon: int | None = None
    method: str = ""
    extra_lazy: dict[str, Any] = field(default_factory=dict)
    _engine_log: str = ""
    choice: EngineChoice | None = None
    """``--optimal`` on a classical engine: the engine of the last call, and why (``extra.engine_choice``)."""

    def __post_init__(self) -> None:
        self.log = CandidateLog(self.start)
        batch = BACKENDS["search"].capabilities.repl_batch
        if self.options.engine not in (None, LAZY):
            batch = 1  # an engine call is a new process: learn from each candidate at once
        self.driver = PostDriver(self.task, self.kb, self.options, self.log, self.progress, "search", batch)

    @property
    def learned(self) -> int:
        return self.driver.learned.count

    @property
    def plans(self) -> list[m.Plan]:
        """The feasible plans so far."""
        return self.log.plans

    @property
    def engine(self) -> str:
        """The UP engine classical problems go to."""
        return self.options.engine or DEFAULT_ENGINE

    # -- helpers
    def oracle(self, name: str, args: tuple[str, ...], state: frozenset[m.GroundAtom]) -> bool:
        return self.kb.holds(name, args, state)

    def ground(self) -> Any:
        if self.grounding is None:
            self.grounding = ground(self.task)
        return self.grounding

    def timeout(self) -> float | None:
        rem = self.deadline.remaining()
        if rem is not None and rem <= 0:
            raise _Stop(Status.LIMIT, self.deadline.reason())
        return rem

    def level(self, check: str) -> Level:
        return self.options.modes.get(check, Level.INT)

    def knowledge(self) -> list[str]:
        """Checks whose K values the classical problem carries: pre and repl."""
        return [c for c in self.task.checks if self.level(c) in (Level.PRE, Level.REPL)]

    def compile(self, metric: str | None) -> Any:
        reachable = self.ground().reachable_atoms if self._has_state_knowledge() else None
        return compile_task(self.task, self.kb, self.knowledge(), metric=metric, reachable=reachable)

    def _has_state_knowledge(self) -> bool:
        return any(self.task.checks[c].state_dependent for c in self.knowledge())

    # -- engines
    def oneshot(self, compiled: Any, optimal: bool) -> m.Plan | None:
        """One classical engine call; None if the engine proves there is no plan."""
        from unified_planning.engines import PlanGenerationResultStatus as S

        name, params = self.engine, dict[str, Any]()
        refused: list[str] = []
        if optimal and name in CHOOSING:
            while True:  # the table's choice; an engine that still refuses the task hands it to the next one
                name = self.choose(compiled, refused).engine
                plan, status = self._oneshot(compiled, name, dict(self._params(name)))
                if status is not S.UNSUPPORTED_PROBLEM or name in refused:
                    break
                refused.append(name)
        else:
            plan, status = self._oneshot(compiled, name, params)
        if plan is not None:
            return plan
        if status is None:
            return None
        raise _Stop(Status.ERROR, f"engine '{name}' returned {status.name}" + self._refusal_note(compiled, name)
                    + self._engine_log)

    def choose(self, compiled: Any, refused: Collection[str] = ()) -> EngineChoice:
        """``--optimal``'s engine for this compiled problem (said once on stderr when it changes)."""
        from attachplan.search.engine import oneshot_engines

        features = set(compiled.problem.kind.features)
        choice = choose_optimal(features, oneshot_engines(), refused=refused)
        if choice != self.choice:
            self.progress(choice.line())
        self.choice = choice
        return choice

    @staticmethod
    def _params(engine: str) -> Any:
        return next((e.params for e in OPTIMAL_ENGINES if e.name == engine), {})

    def _refusal_note(self, compiled: Any, name: str) -> str:
        """For an engine named with ``--engine`` that refused the task: which installed engine takes it."""
        if self.options.engine is None or name in CHOOSING or not self.options.optimal:
            return ""
        from attachplan.search.engine import oneshot_engines

        choice = choose_optimal(set(compiled.problem.kind.features), oneshot_engines(), refused=[name])
        return (f" (--optimal without --engine would choose {choice.engine}: {choice.reason})"
                if choice.engine != name else "")

    def _oneshot(self, compiled: Any, name: str, params: dict[str, Any]) -> tuple[m.Plan | None, Any]:
        """One engine call: (the plan, None), (None, None) if the engine proves there is no plan, or (None, the
        engine's failure status: unsupported, error); a limit raises."""
        from unified_planning.engines import PlanGenerationResultStatus as S
        from unified_planning.shortcuts import OneshotPlanner

        t = time.perf_counter()
        self.solver_calls += 1
        self._engine_log = ""
        try:
            with OneshotPlanner(name=name, params=params or None) as planner, warnings.catch_warnings(), \
                    reaping(planner):
                # UP warns "cannot establish whether Fast Downward can solve this problem" on
                # static-fluent action costs, which FD handles; the result status is what counts.
                warnings.simplefilter("ignore", UserWarning)
                fast_plan_parsing(planner)
                result = planner.solve(compiled.problem, timeout=self.timeout())
        except _Stop:
            raise
        except Exception as exc:  # noqa: BLE001 - unknown engine names, unsupported problems
            raise _Stop(Status.ERROR, f"engine '{name}' failed: {type(exc).__name__}: {exc}") from None
        finally:
            self.solver_time += time.perf_counter() - t
        st = result.status
        if st in (S.SOLVED_SATISFICING, S.SOLVED_OPTIMALLY):
            return compiled.plan_back(result.plan), None
        if st in (S.UNSOLVABLE_PROVEN, S.UNSOLVABLE_INCOMPLETELY):
            return None, None
        if st in (S.TIMEOUT, S.MEMOUT):
            raise _Stop(Status.LIMIT, f"engine '{name}': {st.name.lower()}")
        self._engine_log = ": " + " ".join(str(r.message) for r in getattr(result, "log_messages", None) or [])
        return None, st

    def stream(self, compiled: Any, bound: int) -> Iterator[m.Plan]:
        """Candidates of length < ``bound`` from SymK, shortest first; the engine stops on close."""
        from unified_planning.engines import PlanGenerationResultStatus as S
        from unified_planning.shortcuts import AnytimePlanner

        self.solver_calls += 1
        t = time.perf_counter()
        params = {"number_of_plans": SYMK_PLANS, "plan_cost_bound": bound, **SYMK_KEEP}
        try:
            with AnytimePlanner(name=ENUMERATOR, params=params) as planner, reaping(planner):
                fast_plan_parsing(planner)
                gen = planner.get_solutions(compiled.problem, timeout=self.timeout())
                try:
                    for result in gen:
                        if result.status == S.INTERMEDIATE:
                            self.solver_time += time.perf_counter() - t
                            yield compiled.plan_back(result.plan)
                            t = time.perf_counter()
                            continue
                        if result.status in (S.TIMEOUT, S.MEMOUT):
                            raise _Stop(Status.LIMIT, f"engine '{ENUMERATOR}': {result.status.name.lower()}")
                        if result.status in (S.INTERNAL_ERROR, S.UNSUPPORTED_PROBLEM):
                            raise _Stop(Status.ERROR, f"engine '{ENUMERATOR}' returned {result.status.name}")
                        return
                finally:
                    gen.close()
        finally:
            self.solver_time += time.perf_counter() - t

    # -- methods: each supplies the post-level driver (attachplan.driver) with candidates
    def classical_first(self) -> None:
        """``--plans 1`` without filt: plan, check, learn, plan (repl), or plan once (pre)."""
        self.method = f"{self.engine}" + (" repl loop" if self.options.post_level else "")
        self.driver.round(_Calls(self, self._oneshot_call))
        if self.choice is not None:  # --optimal: the engine that ran
            self.method = self.choice.engine + (" repl loop" if self.options.post_level else "")
        if not self.plans:
            raise _Stop(Status.UNSOLVABLE, f"engine '{self.engine}': no plan exists"
                        + (f" ({self.learned} learned constraint(s))" if self.learned else ""))
        self.horizon = len(self.plans[0])

    def _oneshot_call(self, call: int) -> Iterator[m.Plan]:
        if call > 1:
            self.restarts += 1
            self.progress(f"repl: learned {self.learned} constraint(s); replanning with {self.engine}")
        self.timeout()
        compiled = self.compile("costs" if not self.options.optimal else "length")
        plan = self.oneshot(compiled, self.options.optimal)
        if plan is not None:
            yield plan

    def enumerate(self) -> None:
        """Candidates in order of length from SymK, checked; H* = the first feasible length."""
        opts = self.options
        self.method = f"{ENUMERATOR} enumeration" + (" + repl" if opts.post_level is Level.REPL else "")
        self._hstar = opts.horizon
        self.driver.round(_Calls(self, self._symk_call))
        if not self.plans:
            what = f"of length {opts.horizon}" if opts.horizon is not None else f"of length <= {opts.max_horizon}"
            raise _Stop(Status.UNSOLVABLE, f"no feasible plan {what} ({self.log.candidates} candidate(s) checked)")
        self.horizon = len(self.plans[0])

    def _symk_call(self, call: int) -> Iterator[m.Plan]:
        opts = self.options
        target = opts.horizon
        if call > 1:
            self.restarts += 1
            self.progress(f"repl: learned {self.learned} constraint(s); restarting {ENUMERATOR}")
        bound = (target if target is not None else opts.max_horizon) + 1
        for plan in self.stream(self.compile("length"), bound):
            n = len(plan)
            if target is not None and n < target:
                continue
            if self.plans:
                if n > len(self.plans[0]):
                    return  # past H*: every candidate of length H* has been proposed
            yield plan
            if self.deadline.expired():
                raise _Stop(Status.LIMIT, self.deadline.reason())

    def lazy(self) -> None:
        """int: attachplan's lazy forward search; post-level checks verified on its plans.

        The search evaluates int (and pre) checks through K, treats filt checks
        optimistically and uses what K knows of repl checks.  Its plans go to the
        post-level driver: with repl, a failure is learned (it is in K) and the
        same compiled search runs again (``forget``: nothing is recompiled); with
        filt, the horizon grows until some candidate of that length is feasible.
        """
        opts = self.options
        post = opts.post_level
        levels = {c: self.level(c) for c in self.task.checks}
        want_all = opts.plans != 1 or opts.horizon is not None
        self.method = "attachplan-lazy" + (f" + {post}" if post else "")
        search = LazySearch(self.task, self.kb, self.ground(), levels, self.deadline, self.progress)
        self._lazy_horizon = opts.horizon
        last: list[Any] = []
        noted, unnoted_from = -HEARTBEAT_S, None  # filt's lengths without a candidate: one line per heartbeat

        def call(n: int) -> Iterator[m.Plan]:
            if n > 1:
                self.restarts += 1
                self.progress(f"repl: learned {self.learned} constraint(s); searching again")
            search.forget()  # one compiled search for the whole loop; only K's new values are news to it
            self.solver_calls += 1
            if not want_all and post is not Level.FILT:
                out = search.first_plan(opts.optimal, max_length=opts.max_horizon)
            else:
                out = search.all_plans(self._lazy_horizon, opts.max_plans, max_length=opts.max_horizon)
            self._lazy_stats(out)
            last[:] = [out]
            yield from out.plans

        while True:
            outcome = self.driver.round(_Calls(self, call))
            out = last[0]
            if outcome is Outcome.FULL or self.plans:
                self.horizon = len(self.plans[0])
                if out.status is Status.LIMIT:
                    raise _Stop(Status.LIMIT, out.message or "limit reached in the lazy search")
                return
            if out.status is Status.LIMIT:
                raise _Stop(Status.LIMIT, out.message or "limit reached in the lazy search")
            # filt: no feasible candidate of this length.  The next length may
            # still have candidates even when this one had none at all (exact
            # lengths are not monotone), so only the horizon bound ends it.
            tried = self._lazy_horizon if self._lazy_horizon is not None else out.horizon
            if post is Level.FILT and opts.horizon is None and tried is not None:
                self._lazy_horizon = tried + 1
                if self._lazy_horizon > opts.max_horizon:
                    raise _Stop(Status.UNSOLVABLE, f"no feasible plan of length <= {opts.max_horizon}")
                now = time.monotonic()
                if now - noted >= HEARTBEAT_S:
                    first = tried if unnoted_from is None else unnoted_from
                    lengths = f"length {tried}" if first == tried else f"lengths {first} to {tried}"
                    self.progress(f"filt: no feasible candidate of {lengths}; trying {self._lazy_horizon}")
                    noted, unnoted_from = now, None
                elif unnoted_from is None:
                    unnoted_from = tried
                continue
            raise _Stop(Status.UNSOLVABLE, out.message or "no feasible plan")

    def _lazy_stats(self, out: Any) -> None:
        for k in ("expansions", "generated", "pruned", "evaluations"):
            self.extra_lazy[k] = self.extra_lazy.get(k, 0) + getattr(out, k)
        self.extra_lazy["time_search_s"] = round(self.extra_lazy.get("time_search_s", 0.0) + out.time_search_s, 6)
        if out.counting is not None:
            self.extra_lazy["counting_bound"] = dict(out.counting)

    # -- entry
    def run(self) -> SolveResult:
        opts = self.options
        status, message = Status.SOLVED, ""
        try:
            pre = [c for c in self.task.checks if self.level(c) is Level.PRE]
            if pre:
                done = precompute(self.task, self.kb, pre, opts.pre_scope,
                                  self.ground() if opts.pre_scope != "all" else None)
                self.precompute_s = done.seconds
                self.progress(f"pre: {done.count} instance(s) of {', '.join(pre)} in {done.seconds:.3f} s")
            # int, and filt/repl unless an engine is named, run on the lazy search in this process: learned
            # constraints and blocked plans reach it through K, with no engine restarted or problem re-translated
            post_in_process = opts.post_level is not None and opts.engine is None
            if any(self.level(c) is Level.INT for c in self.task.checks) or post_in_process or opts.engine == LAZY:
                self.lazy()
            elif opts.plans == 1 and opts.horizon is None and opts.post_level is not Level.FILT:
                self.classical_first()
            else:
                self.enumerate()
        except CandidateLimit as stop:
            status, message = Status.LIMIT, str(stop)
        except ForeignPlan as stop:
            status, message = Status.ERROR, str(stop)
        except _Stop as stop:
            # A limit stays a limit even with plans in hand (as on the asp
            # backend): the statistics must not claim a complete enumeration.
            # The CLI still exits 0 when plans were found (docs/cli.md).
            status, message = stop.status, stop.message
        except RunStopped as stopped:  # a signal or the time limit, raised wherever the run was
            status, message = Status.LIMIT, stopped.reason
        if status is Status.SOLVED and not self.plans:
            status = Status.UNSOLVABLE
        if self.horizon is None and self.plans:
            self.horizon = len(self.plans[0])
        result = SolveResult(
            status=status,
            horizon=self.horizon,
            time_precompute_s=self.precompute_s,
            learned_constraints=self.learned if opts.post_level is Level.REPL else None,
            solver_restarts=self.restarts if opts.post_level is Level.REPL else None,
            message=message,
            extra={
                "method": self.method,
                "engine": LAZY if self.method.startswith(LAZY) else self.engine,
                "solver_calls": self.solver_calls,
                "solver_time_s": round(self.solver_time, 6),
                **({"lazy": self.extra_lazy} if self.extra_lazy else {}),
                **({"engine_choice": self.choice.as_json()} if self.choice is not None else {}),
            },
        )
        self.log.fill(result, opts)
        return result


class _Calls:
    """A candidate source for the driver: each round's call is one engine or lazy-search call.

    Learned values reach the next call through K (the next compiled problem, or the lazy search's
    known-or-optimistic reading), so ``take`` has nothing to add, and a plan proposed again is one the
    driver has seen (``block``: nothing to add either).
    """

    live = False
    complete_calls = False

    def __init__(self, run: _Run, call: Any):
        self.run, self.call, self.calls = run, call, 0

    def candidates(self) -> Iterator[Candidate]:
        self.calls += 1
        for plan in self.call(self.calls):
            yield Candidate(plan)

    def take(self, lessons: Any) -> None:
        return None

    def block(self, plan: m.Plan) -> None:
        if not self.run.plans or plan not in self.run.plans:
            raise RuntimeError(f"an infeasible candidate taught nothing (a bug: repl would loop): {plan}")


def solve(task: Task, kb: KnowledgeBase, options: SolveOptions, progress: Progress, deadline: Deadline) -> SolveResult:
    """The search backend (signature of :data:`attachplan.solving.Backend`)."""
    register(up_environment())
    return _Run(task, kb, options, progress, deadline).run()
