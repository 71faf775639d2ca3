"""attachplan's lazy search as a unified-planning engine: ``attachplan-lazy``.

After :func:`register`, plain UP code can call

    from unified_planning.shortcuts import OneshotPlanner
    with OneshotPlanner(name="attachplan-lazy") as planner:
        result = planner.solve(problem)

on a problem that :func:`attachplan.search.up_compile.compile_task` produced.
The UP problem is only the optimistic classical part; the engine finds the
task and knowledge base it was compiled from in a side table (keyed by the
problem object, dropped when the problem is garbage-collected) and runs the
lazy forward search of :mod:`attachplan.search.lazy` on the task, every check
at ``int`` (evaluated lazily through K).  The plan comes back as a UP
``SequentialPlan`` over the problem's own actions and objects.

A problem that did not come from ``compile_task`` (say, one read by UP's
PDDLReader) has no checks and no task behind it: the engine answers with
status ``UNSUPPORTED_PROBLEM`` and a log message saying so, rather than
guessing.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import IO, Any

from unified_planning.engines import Credits, Engine, LogLevel, LogMessage, PlanGenerationResult
from unified_planning.engines import PlanGenerationResultStatus as ResultStatus
from unified_planning.engines.mixins.oneshot_planner import OneshotPlannerMixin, OptimalityGuarantee
from unified_planning.model import ProblemKind

from attachplan.attachments import KnowledgeBase, bind_checks
from attachplan.errors import AttachplanError
from attachplan.grounding import ground
from attachplan.search import lazy
from attachplan.search.up_compile import lookup, up_environment
from attachplan.solving import Deadline, Level, Status, quiet
from attachplan.up_plugin import ENGINE_CLASS, ENGINE_MODULE, ENGINE_NAME

NAME = ENGINE_NAME

def _kind() -> ProblemKind:
    kind = ProblemKind(version=2)
    kind.set_problem_class("ACTION_BASED")
    kind.set_typing("FLAT_TYPING")
    kind.set_typing("HIERARCHICAL_TYPING")
    for c in ("NEGATIVE_CONDITIONS", "DISJUNCTIVE_CONDITIONS", "EXISTENTIAL_CONDITIONS",
              "UNIVERSAL_CONDITIONS", "EQUALITIES"):
        kind.set_conditions_kind(c)
    for e in ("CONDITIONAL_EFFECTS", "FORALL_EFFECTS", "STATIC_FLUENTS_IN_BOOLEAN_ASSIGNMENTS"):
        kind.set_effects_kind(e)
    kind.set_fluents_type("NUMERIC_FLUENTS")
    kind.set_numbers("CONTINUOUS_NUMBERS")
    kind.set_numbers("DISCRETE_NUMBERS")
    kind.set_quality_metrics("ACTIONS_COST")
    kind.set_quality_metrics("PLAN_LENGTH")
    kind.set_actions_cost_kind("STATIC_FLUENTS_IN_ACTIONS_COST")
    kind.set_actions_cost_kind("INT_NUMBERS_IN_ACTIONS_COST")
    kind.set_actions_cost_kind("REAL_NUMBERS_IN_ACTIONS_COST")
    return kind


class AttachplanLazy(Engine, OneshotPlannerMixin):
    """The lazy forward search with checks at ``int``, as a UP oneshot planner.

    Parameters (``OneshotPlanner(name=..., params={...})``): ``optimal``
    (bool, default False): a shortest plan instead of the heuristic search's
    first one.
    """

    def __init__(self, optimal: bool = False, **kwargs: Any):
        Engine.__init__(self)
        OneshotPlannerMixin.__init__(self)
        self.optimal = bool(optimal)

    @property
    def name(self) -> str:
        return NAME

    @staticmethod
    def supported_kind() -> ProblemKind:
        return _kind()

    @staticmethod
    def supports(problem_kind: ProblemKind) -> bool:
        return problem_kind <= _kind()

    @staticmethod
    def satisfies(optimality_guarantee: OptimalityGuarantee) -> bool:
        return False

    @staticmethod
    def get_credits(**kwargs: Any) -> Credits | None:
        return Credits(NAME, "attachplan", "", "", "", "Lazy forward search with semantic attachments.",
                       "Forward search that evaluates external checks lazily and remembers them.")

    def _solve(
        self,
        problem: Any,
        heuristic: Callable[[Any], float | None] | None = None,
        timeout: float | None = None,
        output_stream: IO[str] | None = None,
    ) -> PlanGenerationResult:
        compiled = lookup(problem)
        if compiled is None:
            return PlanGenerationResult(
                ResultStatus.UNSUPPORTED_PROBLEM, None, self.name,
                log_messages=[LogMessage(LogLevel.ERROR,
                                         f"{NAME} only solves problems built by attachplan.search.up_compile."
                                         "compile_task (it needs the task and its checks behind the problem)")],
            )
        return _run(compiled, self.optimal, timeout, self.name)


def _run(compiled: Any, optimal: bool, timeout: float | None, engine_name: str) -> PlanGenerationResult:
    task = compiled.task
    try:
        kb = compiled.kb if compiled.kb is not None else KnowledgeBase(task, bind_checks(task))
        levels = {c: Level.INT for c in task.checks}
        deadline = Deadline(timeout)
        search = lazy.LazySearch(task, kb, ground(task), levels, deadline, quiet)
        out = search.first_plan(optimal)
    except AttachplanError as exc:
        return PlanGenerationResult(ResultStatus.INTERNAL_ERROR, None, engine_name,
                                    log_messages=[LogMessage(LogLevel.ERROR, exc.render())])
    metrics = {k: str(getattr(out, k)) for k in ("expansions", "generated", "pruned", "evaluations")}
    metrics["distinct_checks"] = str(sum(st.distinct for st in kb.stats.values()))
    if out.status is Status.SOLVED and out.plans:
        status = ResultStatus.SOLVED_OPTIMALLY if optimal else ResultStatus.SOLVED_SATISFICING
        return PlanGenerationResult(status, compiled.plan_to_up(out.plans[0]), engine_name, metrics)
    logs = [LogMessage(LogLevel.INFO, out.message)] if out.message else None
    if out.status is Status.LIMIT:
        return PlanGenerationResult(ResultStatus.TIMEOUT, None, engine_name, metrics, logs)
    return PlanGenerationResult(ResultStatus.UNSOLVABLE_PROVEN, None, engine_name, metrics, logs)


def register(env: Any = None) -> None:
    """Add ``attachplan-lazy`` to a UP environment's factory (idempotent; default: the global one)."""
    if env is None:
        env = up_environment()
    factory = env.factory
    if NAME in factory.engines:
        return
    factory.add_engine(NAME, ENGINE_MODULE, ENGINE_CLASS)


def oneshot_engines(env: Any = None) -> list[str]:
    """Names of the one-shot planners installed in a UP environment (default: the global one), ours included."""
    if env is None:
        env = up_environment()
    register(env)
    factory = env.factory
    return sorted(n for n in factory.engines if factory.engine(n).is_oneshot_planner())
