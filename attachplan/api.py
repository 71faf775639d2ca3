"""Planning from Python: :func:`solve`, what ``attachplan solve`` does, returning what it writes (docs/api.md).

:func:`solve` checks its options with the ranges the command line's argument types
check, and builds them as the command does (:func:`attachplan.running.check_options`,
:func:`attachplan.running.solve_options`), binds the checks, builds K, lets ``auto``
measure, runs the backend, and returns an :class:`Outcome`: the plans, the status, the statistics dict that ``--stats``
writes and the exit code the command would end with.  The statistics, the
plans with their costs, ``auto``'s choices, the statistics of a stopped run and
the exit code come from :mod:`attachplan.running`, which the command line uses too.
"""

from __future__ import annotations

import argparse
import gc
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from attachplan import errors
from attachplan.running import (
    FoundPlan,
    check_options,
    choose_auto,
    exit_code,
    found_plans,
    solve_options,
    statistics,
    stopped_statistics,
)

if TYPE_CHECKING:  # pragma: no cover
    from attachplan.attachments import KnowledgeBase
    from attachplan.levels import Level
    from attachplan.solving import SolveOptions, Status
    from attachplan.task import Task


@dataclass
class Outcome:
    """What :func:`solve` returns: what ``attachplan solve`` would write and its exit code."""

    status: Status
    """``solved``, ``unsolvable``, ``limit`` or ``error`` (a planning engine's own failure); a str enum."""
    plans: list[FoundPlan]
    statistics: dict[str, Any]
    """The statistics object of docs/statistics.md, as ``--stats`` writes it."""
    exit_code: int
    """The command line's exit code for this run (docs/cli.md#exit-codes): 0, 4, 10 or 11."""
    message: str = ""
    """Why the run ended as it did (a limit, no plan within the bound), or ''."""
    warnings: list[str] = field(default_factory=list)
    """The warnings the command line prints on stderr (``FILE:LINE:COL: warning: ...``)."""
    signal: int | None = None
    """The signal (SIGINT, SIGTERM) that stopped the run, or None: a caller that solves in a loop stops too."""

    @property
    def text(self) -> str:
        """The plans as ``attachplan solve`` prints them on stdout."""
        return "".join(str(p) for p in self.plans)


# ---------------------------------------------------------------- solve


def _mode_specs(modes: str | Level | Mapping[str, str | Level] | Iterable[str] | None) -> list[str]:
    """``modes`` as ``--mode`` arguments: a level for every check, {check: level}, or ``[CHECK=]LEVEL`` strings."""
    if modes is None:
        return []
    if isinstance(modes, str):  # a Level is a str too
        return [str(modes)]
    if isinstance(modes, Mapping):
        return [f"{c}={lv}" for c, lv in modes.items()]
    return [str(spec) for spec in modes]


def _namespace(**options: Any) -> argparse.Namespace:
    """The options as ``attachplan solve`` parses them (docs/cli.md#solve), refused where it refuses them
    (:func:`attachplan.running.check_options`, with the ranges its argument types check)."""
    plans = options["plans"]
    options["plans"] = None if plans is None or (isinstance(plans, str) and plans.lower() == "all") else plans
    args = argparse.Namespace(**options)
    check_options(args)  # before any file is read
    return args


def solve(
    domain: str | Path | Task,
    problem: str | Path | None = None,
    *,
    backend: str = "asp",
    modes: str | Level | Mapping[str, str | Level] | Iterable[str] | None = None,
    plans: int | str | None = 1,
    timeout: float | None = None,
    horizon: int | None = None,
    max_horizon: int = 1000,
    max_plans: int = 10000,
    parallel: bool = False,
    optimal: bool = False,
    satisficing: bool = False,
    engine: str | None = None,
    attachments: Iterable[str | Path] = (),
    pre_scope: str = "needed",
    restart: bool = False,
    repl_batch: int | None = None,
    max_candidates: int | None = None,
    threads: int = 1,
    auto_budget: float | None = None,
    isolate: bool = False,
    cross_check_batch: bool = False,
    refutations: bool = True,
    progress: Callable[[str], None] | None = None,
) -> Outcome:
    """Plan as ``attachplan solve DOMAIN PROBLEM`` with these options does (docs/api.md#planning-from-python).

    ``domain`` and ``problem`` are file paths, or ``domain`` is a task :func:`attachplan.load_task` returned
    (``problem`` then None).  ``modes``: None (every check at ``int``), a level for every check (``"pre"``), a
    dict ``{check: level}``, or ``--mode`` strings (``["int", "balanced=repl"]``).  ``plans``: a number, or
    ``"all"`` (every feasible plan of the shortest feasible length).  The other options are the command line's
    (docs/cli.md#solve), with its defaults; ``refutations=False`` is ``--no-refutations``.  ``progress`` gets
    the progress messages the command line prints on stderr (without ``attachplan: ``).

    Raises what makes the command line end with exit 2 — :class:`~attachplan.errors.PDDLSyntaxError`,
    :class:`~attachplan.errors.PDDLSemanticError`, :class:`~attachplan.errors.BindingError`,
    :class:`~attachplan.errors.UsageError` (a bad option) — and :class:`~attachplan.errors.AttachmentFailure`
    (exit 3) when a check fails; ``str()`` of each is ``FILE:LINE:COL: error: MESSAGE``.  A time limit,
    SIGINT or SIGTERM (in the main thread) ends the run as the command line's: an outcome with status
    ``limit`` and the plans found so far.
    """
    from attachplan.checker import load_task
    from attachplan.solving import Deadline, Status
    from attachplan.stopping import RunStopped, guard
    from attachplan.task import Task

    if isinstance(domain, Task):
        if problem is not None:
            raise errors.UsageError("solve(task): a loaded task has its problem already; give no problem")
    elif problem is None:
        raise errors.UsageError("solve(domain, problem): the problem file is missing")
    args = _namespace(
        backend=backend, mode=_mode_specs(modes), plans=plans, timeout=timeout, horizon=horizon,
        max_horizon=max_horizon, max_plans=max_plans, parallel=bool(parallel), optimal=bool(optimal),
        satisficing=bool(satisficing), engine=engine, attachments=[str(a) for a in attachments],
        pre_scope=pre_scope, restart=bool(restart), repl_batch=repl_batch, max_candidates=max_candidates,
        threads=threads, auto_budget=auto_budget, isolate=bool(isolate), cross_check_batch=bool(cross_check_batch),
        no_refutations=not refutations)
    say = progress if progress is not None else _quiet
    run = _Run(args, Deadline(args.timeout), say)
    gc.collect()  # a solver left from an earlier run is freed now, not while a stop request raises in this one
    try:  # (outside the guard too: a limit of microseconds may come while the guard starts its timer)
        with guard(run.deadline):  # the command line's limits: --timeout covers reading the files too
            if isinstance(domain, Task):
                run.task = domain
            else:
                run.task = load_task(domain, problem)  # type: ignore[arg-type]
            return run.solve()
    except RunStopped as exc:
        stats = stopped_statistics(Status.LIMIT, exc.reason, run.deadline.elapsed(), run.task, run.kb,
                                   run.options, args.backend)
        return Outcome(Status.LIMIT, [], stats, errors.EXIT_LIMIT, exc.reason, run.warnings, run.deadline.signal)


def _quiet(message: str) -> None:
    """Progress nobody reads."""


class _Run:
    """One :func:`solve` run; what it has built so far (for the statistics of a stop)."""

    def __init__(self, args: argparse.Namespace, deadline: Any, progress: Callable[[str], None]):
        self.args, self.deadline = args, deadline
        self.progress: Any = progress
        self.task: Task | None = None
        self.kb: KnowledgeBase | None = None
        self.options: SolveOptions | None = None
        self.warnings: list[str] = []

    def solve(self) -> Outcome:
        from attachplan.attachments import KnowledgeBase, bind_checks
        from attachplan.crosscheck import batch_warnings
        from attachplan.solving import Status, load_backend

        args, task, deadline = self.args, self.task, self.deadline
        assert task is not None
        self.warnings += [w.render() for w in task.warnings]
        args.domain, args.problem = task.domain.file, task.problem_path
        options = solve_options(args, task)
        functions = bind_checks(task, args.attachments)
        self.warnings += [w.render() for w in batch_warnings(task, functions)]
        self.options = options
        isolated = None
        try:
            if args.isolate:
                from attachplan.isolation import IsolatedEvaluator

                isolated = IsolatedEvaluator(str(args.domain), str(args.problem), args.attachments,
                                             remaining=deadline.remaining)
            self.kb = kb = KnowledgeBase(task, functions, isolated=isolated,
                                         use_refutations=not args.no_refutations)
            if args.cross_check_batch:
                from attachplan.crosscheck import cross_check_batch

                for compared in cross_check_batch(kb):
                    self.progress(f"cross-check: {compared}")
            options, chooser = choose_auto(task, kb, args.mode, options, args.auto_budget, args.timeout,
                                           self.progress)
            self.options = options
            solve_with = load_backend(args.backend)
            if options.modes:
                self.progress("modes " + " ".join(f"{c}={lv}" for c, lv in sorted(options.modes.items())))
            result = solve_with(task, kb, options, self.progress, deadline)
            deadline.backend_returned()  # from now on a stop request is recorded, never raised
            stats = statistics(result, task, kb, options, args.backend, deadline.elapsed(), chooser)
            found = found_plans(task, kb, result.plans, self.warnings.append)
        finally:
            if isolated is not None:
                isolated.close()
        signalled = deadline.signal is not None
        message = result.message
        if signalled:
            message = deadline.stopped or ""
            stats["status"], stats["message"] = str(Status.LIMIT), message
        status = Status.LIMIT if signalled else result.status
        return Outcome(status, found, stats, exit_code(result.status, len(found), signalled), message,
                       self.warnings, deadline.signal)


__all__ = ["FoundPlan", "Outcome", "solve"]
