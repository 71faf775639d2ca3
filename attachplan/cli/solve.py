"""``attachplan solve``: find feasible plans; write them, the statistics, the exit code."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

from attachplan import errors
from attachplan import model as m
from attachplan.cli.common import (
    AUTO_MEASURED,
    DEFAULT_ENGINE,
    ENGINES_PLACEHOLDER,
    EXIT_CODES,
    _attachments_option,
    _bind,
    _command_parser,
    _err,
    _int_option,
    _load_task,
    _mode_option,
    _module_files,
    _plans_arg,
    _pre_scope_option,
    _seconds,
    _StderrProgress,
    _task_files,
)
from attachplan.errors import UsageError
from attachplan.outputs import (
    PLAN_FILE,
    PlanStream,
    _own_stream,
    check_dir,
    check_file,
    plan_stream,
    write_file,
    write_plan_set,
)
from attachplan.registry import BACKENDS, DEFAULT_BACKEND, backend_info
from attachplan.running import MAX_THREADS, exit_code, solve_options


def _plan_outputs(task: Any, kb: Any, plans: list[m.Plan]) -> list[str]:
    """Each plan in IPC text with its cost (simulated); warns if a plan is not feasible."""
    from attachplan.running import found_plans

    return [str(p) for p in found_plans(task, kb, plans, _err)]


def _check_outputs(args: argparse.Namespace, inputs: list[str]) -> None:
    """Refuse the outputs before any planning (docs/cli.md, "Outputs"): bad usage, exit 2, nothing written."""
    stats_own = args.stats is not None and _own_stream(args.stats) == "stdout"
    if stats_own and args.out is None:
        raise UsageError(f"--stats {args.stats}: stdout carries the plans; give --out DIR as well (then stdout "
                         "carries only the statistics), or write them to --stats /dev/stderr or a file")
    if args.stats is not None:
        check_file(args.stats, inputs)
    if args.out is not None:
        check_dir(args.out, inputs)
        if args.stats is not None and _own_stream(args.stats) is None:
            stats, out = Path(os.path.realpath(args.stats)), Path(os.path.realpath(args.out))
            if stats == out or (stats.parent == out and PLAN_FILE.fullmatch(stats.name)):
                raise UsageError(f"--stats {args.stats}: it is a path of the plan set of --out {args.out}")


class _Outputs:
    """What a solve run writes, and writing it once, whichever way the run ends (docs/cli.md, "Outputs").

    Every stop after the outputs were checked — solved, unsolvable, a limit, a signal, a failing check —
    replaces ``--out``'s plan set with this run's plans (none for a stop before the backend returned) and
    writes statistics that count them.  A run refused as bad input writes nothing.
    """

    def __init__(self, args: argparse.Namespace, stream: PlanStream):
        self.args, self.stream = args, stream
        self.task: Any = None
        self.kb: Any = None
        self.options: Any = None
        self.stats: dict[str, Any] | None = None
        """The statistics of the backend's result (set once it returned)."""
        self.texts: list[str] | None = None
        """The formatted plans (set once they are formatted)."""
        self.written = False

    def stopped_stats(self, status: Any, message: str) -> dict[str, Any]:
        """Statistics of a run stopped before its result was in."""
        from attachplan.running import stopped_statistics

        return stopped_statistics(status, message, self.args.deadline.elapsed(), self.task, self.kb, self.options,
                                  self.args.backend)

    def commit(self, stats: dict[str, Any], texts: list[str]) -> None:
        """Write the plans (stdout or the plan set), then the statistics; never twice."""
        if self.written:
            return
        self.written = True
        if self.args.out is not None:
            write_plan_set(Path(self.args.out), texts)
        else:
            self.stream.write("".join(texts))
        from attachplan.stopping import test_pause

        test_pause("commit")
        if self.args.stats is not None:
            write_file(self.args.stats, json.dumps(stats, indent=2) + "\n")

    def stop(self, status: Any, message: str) -> None:
        """A stop before the result was in: no plans, the statistics say why."""
        from attachplan.stopping import RunStopped, committing

        while not self.written:
            try:
                with committing():
                    self.commit(self.stopped_stats(status, message), [])
            except RunStopped:  # a second request, raised before the writing began: write all the same
                continue

    def last_resort(self, reason: str) -> int:
        """The watchdog's writer (:func:`attachplan.stopping.set_last_resort`): the main thread is stuck."""
        from attachplan.solving import Status

        texts = self.texts if self.texts is not None and self.stats is not None else []
        if texts and self.stats is not None:
            stats = dict(self.stats, status=str(Status.LIMIT), message=reason)
        else:
            stats = self.stopped_stats(Status.LIMIT, reason)
        self.commit(stats, texts)
        _err(f"attachplan: {reason}; the run did not stop within the grace (a check stuck in native code?), so it "
             f"is ended: {len(texts)} plan(s) written")
        return errors.EXIT_OK if texts and self.args.deadline.signal is None else errors.EXIT_LIMIT


def cmd_solve(args: argparse.Namespace) -> int:
    from attachplan.stopping import set_last_resort

    with plan_stream() as stream:
        out = _Outputs(args, stream)
        set_last_resort(out.last_resort)
        try:
            code = _solve(args, out)
        finally:
            set_last_resort(None)
        if stream.broken:  # the reader closed stdout early (solve ... | head): not an error of ours
            return errors.EXIT_OK
        return code


def _solve(args: argparse.Namespace, out: _Outputs) -> int:
    from attachplan.attachments import KnowledgeBase
    from attachplan.errors import AttachmentFailure
    from attachplan.running import choose_auto, statistics
    from attachplan.solving import BackendMissing, Status, load_backend
    from attachplan.stopping import RunStopped, committing, test_pause

    deadline = args.deadline  # armed by main() before anything is read: --timeout covers parsing too
    progress = _StderrProgress(args.quiet)

    # Output paths are fixed now: a check that changes the working directory cannot move them.
    if args.stats is not None and _own_stream(args.stats) is None:
        args.stats = os.path.abspath(args.stats)
    if args.out is not None:
        args.out = os.path.abspath(args.out)
    inputs = [str(args.domain), str(args.problem)]
    _check_outputs(args, inputs)  # before any work: a bad output path is bad usage, found at once
    isolated = None
    try:
        test_pause("load")
        out.task = task = _load_task(args.domain, args.problem)
        options = solve_options(args, task)
        functions = _bind(task, args.attachments)
        _check_outputs(args, inputs + _module_files(functions))  # a check module is an input too
        out.options = options
        test_pause("bound")
        if args.isolate:
            from attachplan.isolation import IsolatedEvaluator

            isolated = IsolatedEvaluator(str(args.domain), str(args.problem), args.attachments,
                                         remaining=deadline.remaining)
        out.kb = kb = KnowledgeBase(task, functions, isolated=isolated, use_refutations=not args.no_refutations)
        if args.cross_check_batch:  # docs/api.md#batch-evaluation
            from attachplan.crosscheck import cross_check_batch

            for compared in cross_check_batch(kb):
                progress(f"cross-check: {compared}")
        options, chooser = choose_auto(task, kb, args.mode, options, args.auto_budget, args.timeout, progress)
        out.options = options
        loading = backend_info(args.backend).loading
        if loading is not None:  # the import takes seconds: say so first, not after (issue 29)
            progress(loading)
        try:
            backend = load_backend(args.backend)
        except BackendMissing as exc:
            others = [b for b in BACKENDS if b != args.backend]
            raise UsageError(f"{exc.message}; try --backend {' or '.join(others)}") from None
        if options.modes:
            progress("modes " + " ".join(f"{c}={lv}" for c, lv in sorted(options.modes.items())))
        result = backend(task, kb, options, progress, deadline)
        deadline.backend_returned()  # from now on a stop request is recorded, never raised: all is written
        test_pause("format")
        # The statistics are those of planning, fixed before the plans are re-simulated for their costs.
        stats = statistics(result, task, kb, options, args.backend, deadline.elapsed(), chooser)
        out.stats = stats
        texts = _plan_outputs(task, kb, result.plans)
        out.texts = texts
        if args.explain and not texts and result.status in (Status.UNSOLVABLE, Status.LIMIT):
            stats["explanation"] = _explain(task, kb, options, result, deadline)
    except RunStopped as exc:
        out.stop(Status.LIMIT, exc.reason)
        _err(f"attachplan: {exc.reason} before the first plan")
        return errors.EXIT_LIMIT
    except AttachmentFailure as exc:
        out.stop(Status.ERROR, exc.message)
        if args.traceback:
            _err(exc.traceback or "attachplan: no traceback of the check to show" +
                 (" (it ran in a worker process: --isolate)" if args.isolate else ""))
        raise
    except KeyboardInterrupt:
        out.stop(Status.LIMIT, "interrupted")
        raise
    except MemoryError:
        out.stop(Status.LIMIT, "out of memory")
        raise
    finally:
        if isolated is not None:
            isolated.close()
    with committing():
        # what the outputs say is fixed here: a signal from now on changes nothing
        signum, reason = deadline.signal, deadline.stopped
        if signum is not None:
            stats["status"], stats["message"] = str(Status.LIMIT), reason
        out.commit(stats, texts)
    return _solve_exit(result, args, texts, signum, reason)


def _explain(task: Any, kb: Any, options: Any, result: Any, deadline: Any) -> dict[str, Any]:
    """``--explain``: why no plan was found, on stderr; the same as JSON for the statistics."""
    from attachplan.explain import explain

    post = {k: v for k, v in (("learned_constraints", result.learned_constraints),
                              ("infeasible_by_cause", result.extra.get("infeasible_by_cause"))) if v is not None}
    remaining = deadline.remaining()
    found = explain(task, kb, options.max_horizon if options.horizon is None else options.horizon,
                    seconds=60.0 if remaining is None else max(remaining, 5.0), post=post)
    for line in found.text().splitlines():
        _err(f"attachplan: explain: {line}")
    return found.as_json()


def _solve_exit(result: Any, args: argparse.Namespace, texts: list[str], signum: int | None = None,
                reason: str | None = None) -> int:
    """The exit code (:func:`attachplan.running.exit_code`, as :func:`attachplan.solve`'s), said on stderr."""
    from attachplan.solving import Status

    code = exit_code(result.status, len(texts), signum is not None)
    note = f": {result.message}" if result.message else ""
    if signum is not None:  # stopped by a signal: what was found is written, and it is a limit
        where = f" in {args.out}" if args.out is not None and texts else ""
        _err(f"attachplan: {reason}; {len(texts)} plan(s) found so far{where}")
    elif code == errors.EXIT_OK:
        if args.quiet:  # -q: nothing on stderr for a successful run
            return code
        where = f" in {args.out}" if args.out is not None else ""
        if result.status is Status.LIMIT:
            _err(f"attachplan: a limit stopped the run after {len(texts)} plan(s){note}")
        _err(f"attachplan: {len(texts)} plan(s) found{where} (status {result.status})")
    elif code == errors.EXIT_LIMIT:
        _err(f"attachplan: a limit stopped the run before the first plan{note}")
    elif code == errors.EXIT_ENGINE:  # a check's failure is an exception (exit 3); this is the engine's own
        _err(f"attachplan: error: the planning engine failed{note}")
    else:
        bound = f" of length <= {result.horizon}" if result.horizon is not None else ""
        _err(f"attachplan: no feasible plan{bound}{note}")
    return code


def add_parser(sub: Any) -> None:
    """The ``solve`` command's arguments."""
    s = _command_parser(
        sub, "solve", cmd_solve,
        help="plan: print feasible plans",
        description="Find feasible plans: valid for the classical part, with every check atom evaluating as "
        "required. Plans go to stdout (or --out DIR), progress and diagnostics to stderr. The asp backend's "
        "plans are shortest (fewest steps; with --parallel, fewest parallel steps); the search backend's first "
        "plan is satisficing (any length) unless --optimal. --plans all gives every feasible plan of the "
        "shortest feasible length on both backends.",
        epilog=EXIT_CODES,
    )
    _task_files(s, domain="the domain file (PDDL with :attachments)")
    s.add_argument(
        "--backend", choices=tuple(BACKENDS), default=DEFAULT_BACKEND,
        help="; ".join(f"{b.name} = {b.summary}" for b in BACKENDS.values()) + f" (default: {DEFAULT_BACKEND})",
    )
    s.add_argument(
        "--engine", metavar="NAME", default=None,
        help="the unified-planning engine the search backend hands classical problems to; installed here: "
        f"{ENGINES_PLACEHOLDER} (default: {DEFAULT_ENGINE} for a classical problem — no checks, or all at pre; "
        "attachplan's lazy search in this process when a check is at int, filt or repl, where naming an engine "
        "runs filt/repl on that engine instead)",
    )
    _mode_option(s, AUTO_MEASURED)
    s.add_argument(
        "--plans", metavar="N|all", type=_plans_arg, default=1,
        help="how many feasible plans: N, or 'all' = every feasible plan of the shortest feasible length "
        "(or of --horizon) (default: 1)",
    )
    s.add_argument(
        "--max-plans", metavar="N", type=_int_option("max_plans"), default=10000,
        help="cap on the number of plans returned (default: 10000)",
    )
    s.add_argument(
        "--horizon", metavar="H", type=_int_option("horizon"), default=None,
        help="plan length: look only for plans of exactly H steps (default: the shortest feasible length)",
    )
    s.add_argument(
        "--max-horizon", metavar="H", type=_int_option("max_horizon"), default=1000,  # (SolveOptions.max_horizon)
        help="the horizon limit, the longest plan looked for: every horizon up to H without a feasible plan is "
        "exit 10; a bound showing that the shortest plan is longer than H is a limit (exit 11, the bound named), "
        "and a feasible plan of the bound's length that came with it (SymK's) is returned (default: 1000)",
    )
    s.add_argument(
        "--parallel", action="store_true",
        help="forall-step parallel plans, printed as STEP: (action ...) lines (asp only; default: sequential)",
    )
    s.add_argument(
        "--timeout", metavar="S", type=_seconds, default=None,
        help="wall-clock limit in seconds for the whole run; at the limit it stops and writes the plans found so "
        "far and its statistics (status limit): exit 0 if it found a plan, else exit 11 (default: none)",
    )
    s.add_argument(
        "--out", metavar="DIR", default=None,
        help="write plans to DIR/plan.1, DIR/plan.2, ... instead of stdout (default: stdout)",
    )
    s.add_argument(
        "--stats", metavar="FILE.json", default=None,
        help="write the run's statistics (docs/statistics.md) as JSON, also when a limit or a failing check stops the "
        "run (default: none)",
    )
    _attachments_option(s)
    _pre_scope_option(s)
    s.add_argument(
        "--restart", action="store_true",
        help="asp, repl: restart the solver from scratch after each learned constraint instead of adding it to "
        "the running solver (the paper's variant; default: incremental); the other backends refuse it",
    )
    s.add_argument(
        "--repl-batch", metavar="N", type=_int_option("repl_batch"), default=None,
        help="repl: check up to N candidates of one solver call before learning from all of them and solving "
        "again (1: the paper's REPL; N > 1: hybrid REPL; 0: every candidate of the call) (default: 1 on asp, "
        "every candidate of a lazy-search call on the search backend, 1 with --engine)",
    )
    s.add_argument(
        "--max-candidates", metavar="N", type=_int_option("max_candidates"), default=None,
        help="filt/repl: stop (status limit) after checking N candidate plans; the statistics' "
        "extra.infeasible_by_cause counts the infeasible ones by failing check (default: no limit)",
    )
    s.add_argument(
        "--optimal", action="store_true",
        help="search backend: the first plan is a shortest one, in steps: A* on plan length, or an optimal engine "
        "on the plan-length metric; action costs are not minimised (default: satisficing). The asp and "
        "reference backends' plans are always shortest; they refuse --optimal on a task with action costs",
    )
    s.add_argument(
        "--satisficing", action="store_true",
        help="asp: return the first feasible plan of any length, from several horizons of one solver "
        "(docs/satisficing.md); the statistics say whether it is proven shortest (extra.shortest). The search "
        "backend's first plan is satisficing already (default: shortest on asp)",
    )

    s.add_argument(
        "--threads", metavar="N", type=_int_option("threads"), default=1,
        help=f"solver threads, 1 to {MAX_THREADS}: clingo's parallel search on the asp backend, with the same "
        "plans (default: 1)",
    )
    s.add_argument(
        "--auto-budget", metavar="S", type=_seconds, default=None,
        help="--mode auto: precompute a pure check (pre) when its measured cost times its instances fits S "
        "seconds, else evaluate it lazily (int) (default: 0.5, at most a quarter of --timeout)",
    )
    s.add_argument(
        "--explain", action="store_true",
        help="when no plan is found: say why on stderr (and under 'explanation' in --stats) — whether the "
        "classical part is solvable, which false check instances cut every relaxed plan, what repl/filt "
        "learned (default: off; 'attachplan explain' asks without planning)",
    )
    s.add_argument(
        "--isolate", action="store_true",
        help="run the check functions in worker processes: a check that crashes, exits, hangs past --timeout "
        "or changes the working directory is reported (exit 3) instead of breaking the run; pre "
        "evaluates in parallel on every core (default: in-process)",
    )
    s.add_argument(
        "--cross-check-batch", action="store_true",
        help="before planning, evaluate a sample of each pure check's instances through both its function and its "
        ".batch form, and stop (exit 3) at the first instance on which they disagree (docs/api.md#batch-evaluation; "
        "default: off; on in 'attachplan check')",
    )
    s.add_argument(
        "--traceback", action="store_true",
        help="when a check raises (exit 3): also print its traceback on stderr, attachplan's own frames left out "
        "(default: only the message, which names the file and line of the raise)",
    )
    s.add_argument(
        "--no-refutations", action="store_true",
        help="treat a check's refutation (docs/api.md#refutations) as a plain False: learn only the exact "
        "failing instance (default: refutations are kept and learned from)",
    )
    s.add_argument(
        "-q", "--quiet", action="store_true",
        help="nothing on stderr for a successful run: no progress, no summary; warnings and errors are still "
        "printed (default: progress shown)",
    )
