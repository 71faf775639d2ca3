"""The ``attachplan`` command line (SPEC §5).

Subcommands: ``solve``, ``validate``, ``compile``, ``check`` and ``render``.
stdout carries only plans (or the compiled program / report); progress,
warnings (``FILE:LINE:COL: warning: ...``) and errors
(``FILE:LINE:COL: error: ...``) go to stderr.  Every
:class:`~attachplan.errors.AttachplanError` ends the run with its message and
exit code, never with a traceback; Ctrl-C ends it with exit code 11.  Files
(plans, statistics, compiled output) are written atomically — a temporary file
renamed into place — so an interrupted or failed run leaves nothing
half-written.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
import tempfile
import threading
import traceback
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from attachplan import errors
from attachplan import model as m
from attachplan.errors import AttachplanError, UsageError

EXIT_INTERNAL = 70
"""An unexpected exception: a bug in attachplan (EX_SOFTWARE); the traceback is printed."""

EXIT_CODES = """exit codes:
  0   a plan was found (validate: the plan is feasible)
  1   validate: the plan is infeasible
  2   bad input (syntax, types, binding, usage), as FILE:LINE:COL: error: ...
  3   an attachment (check function) failed at run time
  10  proven: no feasible plan within the horizon bound
  11  a limit (timeout, memory, plan cap before the first plan, Ctrl-C) stopped the run"""


# ---------------------------------------------------------------- small helpers


def _err(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


class _StderrProgress:
    """Progress messages as ``attachplan: ...`` lines on stderr (none when quiet)."""

    def __init__(self, quiet: bool):
        self.quiet = quiet

    def __call__(self, message: str) -> None:
        if not self.quiet:
            _err(f"attachplan: {message}")


STREAM_PREFIXES = ("/dev/", "/proc/")
_OWN_STREAMS = {
    f"{prefix}{n}": name
    for n, name in ((1, "stdout"), (2, "stderr"))
    for prefix in ("/dev/fd/", "/proc/self/fd/")
} | {"/dev/stdout": "stdout", "/dev/stderr": "stderr"}


def write_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file and a rename.

    ``/dev/stdout`` and ``/dev/stderr`` (also as ``/dev/fd/1``, ``/dev/fd/2``)
    are written to this process's own streams; other streams — devices,
    pipes, anything under /dev or /proc — are appended to, never replaced.  A symbolic link to a
    regular file has its target replaced, so the link survives.
    """
    target = Path(path)
    absolute = str(target.absolute())
    own = _OWN_STREAMS.get(absolute)
    if own is not None:  # our own stdout/stderr: share the stream (and its file offset)
        stream = getattr(sys, own)
        stream.write(text)
        stream.flush()
        return
    is_stream = absolute.startswith(STREAM_PREFIXES) or (target.exists() and not target.is_file())
    if is_stream:
        try:
            with open(target, "a", encoding="utf-8") as fh:
                fh.write(text)
        except OSError as exc:
            raise _cannot_write(target, exc) from None
        return
    if target.is_symlink():
        target = target.resolve()
    directory = target.parent
    try:
        directory.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{target.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(text)
            os.replace(tmp, target)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError as exc:
        raise _cannot_write(target, exc) from None


def _cannot_write(target: Path, exc: OSError) -> AttachplanError:
    return AttachplanError(f"cannot write {target}: {exc.strerror or exc}", errors.Span(str(target), 0, 0))


def _print_warnings(warnings: Sequence[Any]) -> None:
    for w in warnings:
        _err(w.render())


def _load_task(domain: str, problem: str) -> Any:
    from attachplan.checker import load_task

    task = load_task(domain, problem)
    _print_warnings(task.warnings)
    return task


def _bind(task_or_info: Any, dirs: list[str]) -> dict[str, Any]:
    from attachplan.attachments import bind_checks

    return bind_checks(task_or_info, dirs)


def _import_target(target: str, what: str) -> Callable[..., Any]:
    from attachplan.solving import import_target

    return import_target(target, what)


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1: {value}")
    return value


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must not be negative: {value}")
    return value


def _plans_arg(text: str) -> int | None:
    if text.lower() == "all":
        return None
    try:
        return _positive_int(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"expected a positive number or 'all', got {text!r}") from None


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of seconds: {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be positive: {text}")
    return value


# ---------------------------------------------------------------- solve


def _solve_options(args: argparse.Namespace, task: Any) -> Any:
    from attachplan.solving import SolveOptions, parse_modes

    modes = parse_modes(args.mode, task)
    if args.parallel and args.backend != "asp":
        raise UsageError("--parallel is only available with --backend asp")
    if args.optimal and args.backend == "asp" and task.uses_costs:
        raise UsageError("--optimal is only available with --backend search on a task with action costs: the asp "
                         "backend's plans are shortest in length, but it does not minimise their cost")
    if args.horizon is not None and args.horizon > args.max_horizon:
        raise UsageError(f"--horizon {args.horizon} exceeds --max-horizon {args.max_horizon}")
    return SolveOptions(
        modes=modes,
        plans=args.plans,
        max_plans=args.max_plans,
        horizon=args.horizon,
        max_horizon=args.max_horizon,
        parallel=args.parallel,
        timeout=args.timeout,
        engine=args.engine,
        pre_scope=args.pre_scope,
        restart=args.restart,
        optimal=args.optimal,
        max_candidates=args.max_candidates,
        threads=args.threads,
    )


def _known_first(kb: Any) -> Callable[[str, tuple[str, ...], frozenset[m.GroundAtom]], bool]:
    """An oracle that reads K without counting a lookup; evaluates only unknown instances."""

    def oracle(name: str, args: tuple[str, ...], state: frozenset[m.GroundAtom]) -> bool:
        known = kb.known(kb.key(name, args, state))
        return bool(known) if known is not None else bool(kb.holds(name, args, state))

    return oracle


def _plan_outputs(task: Any, kb: Any, plans: list[m.Plan]) -> list[str]:
    """Each plan in IPC text with its cost (simulated); warns if a plan is not feasible."""
    from attachplan.plans import format_plan
    from attachplan.semantics import Semantics

    sem = Semantics(task)
    oracle = _known_first(kb)
    texts = []
    for i, plan in enumerate(plans, 1):
        sim = sem.simulate(plan, oracle)
        if sim.failure is not None:
            _err(f"attachplan: warning: plan {i} is not feasible ({sim.failure.message}); this is a bug")
        cost = sim.cost if task.uses_costs else float(len(plan.actions))
        texts.append(format_plan(plan, cost, task.uses_costs))
    return texts


def _write_stats(path: str | None, result: Any, task: Any, kb: Any, options: Any, backend: str, total: float) -> None:
    if path is None:
        return
    stats = result.stats_json(task, kb, options, backend, total)
    write_atomic(path, json.dumps(stats, indent=2) + "\n")


def cmd_solve(args: argparse.Namespace) -> int:
    from attachplan.attachments import KnowledgeBase
    from attachplan.errors import AttachmentFailure
    from attachplan.solving import BackendMissing, Deadline, SolveResult, Status, load_backend

    deadline = Deadline(args.timeout)
    progress = _StderrProgress(args.quiet)
    task = _load_task(args.domain, args.problem)
    options = _solve_options(args, task)
    kb = KnowledgeBase(task, _bind(task, args.attachments))
    try:
        backend = load_backend(args.backend)
    except BackendMissing as exc:
        raise UsageError(f"{exc.message}; try --backend {'search' if args.backend == 'asp' else 'asp'}") from None
    if options.modes:
        progress("modes " + " ".join(f"{c}={lv}" for c, lv in sorted(options.modes.items())))
    try:
        with _watchdog(args.timeout):
            result = backend(task, kb, options, progress, deadline)
    except HardTimeout:
        overrun = f"timeout: the backend was stopped {HARD_TIMEOUT_GRACE:g} s after the {args.timeout:g} s limit"
        late = SolveResult(Status.LIMIT, message=overrun)
        _write_stats(args.stats, late, task, kb, options, args.backend, deadline.elapsed())
        _err(f"attachplan: {late.message}")
        return errors.EXIT_LIMIT
    except AttachmentFailure as exc:
        failed = SolveResult(Status.ERROR, message=exc.message)
        _write_stats(args.stats, failed, task, kb, options, args.backend, deadline.elapsed())
        raise
    except KeyboardInterrupt:
        stopped = SolveResult(Status.LIMIT, message="interrupted")
        _write_stats(args.stats, stopped, task, kb, options, args.backend, deadline.elapsed())
        raise
    except MemoryError:
        exhausted = SolveResult(Status.LIMIT, message="out of memory")
        _write_stats(args.stats, exhausted, task, kb, options, args.backend, deadline.elapsed())
        raise
    # The statistics are those of planning: fixed before the plans are re-simulated for their costs.
    stats = result.stats_json(task, kb, options, args.backend, deadline.elapsed())
    try:
        texts = _plan_outputs(task, kb, result.plans)
    finally:
        if args.stats is not None:
            write_atomic(args.stats, json.dumps(stats, indent=2) + "\n")
    if args.out is not None:
        for i, text in enumerate(texts, 1):
            write_atomic(Path(args.out) / f"plan.{i}", text)
    else:
        sys.stdout.write("".join(texts))
        sys.stdout.flush()
    return _solve_exit(result, args, texts)


HARD_TIMEOUT_GRACE = 2.0
"""Seconds past ``--timeout`` after which the CLI stops a backend that has not stopped itself."""


class HardTimeout(BaseException):
    """Raised by the watchdog when a backend overruns ``--timeout`` (a BaseException, so
    that no ``except Exception`` in planning code swallows it)."""


@contextlib.contextmanager
def _watchdog(timeout: float | None) -> Iterator[None]:
    """Interrupt the enclosed code with HardTimeout at ``timeout`` + grace (main thread, POSIX only).

    Backends watch the Deadline themselves and return status ``limit``; this
    is the safety net for one that does not.
    """
    if timeout is None or not hasattr(signal, "SIGALRM") or threading.current_thread() is not threading.main_thread():
        yield
        return

    def fire(signum: int, frame: Any) -> None:
        raise HardTimeout

    previous = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, timeout + HARD_TIMEOUT_GRACE)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def _solve_exit(result: Any, args: argparse.Namespace, texts: list[str]) -> int:
    from attachplan.solving import Status

    note = f": {result.message}" if result.message else ""
    if texts:
        where = f" in {args.out}" if args.out is not None else ""
        if result.status is Status.LIMIT:
            _err(f"attachplan: a limit stopped the run after {len(texts)} plan(s){note}")
        _err(f"attachplan: {len(texts)} plan(s) found{where} (status {result.status})")
        return errors.EXIT_OK
    if result.status is Status.LIMIT:
        _err(f"attachplan: a limit stopped the run before the first plan{note}")
        return errors.EXIT_LIMIT
    if result.status is Status.ERROR:
        _err(f"attachplan: error: the run failed{note}")
        return errors.EXIT_ATTACHMENT
    bound = f" of length <= {result.horizon}" if result.horizon is not None else ""
    _err(f"attachplan: no feasible plan{bound}{note}")
    return errors.EXIT_UNSOLVABLE


# ---------------------------------------------------------------- validate


def cmd_validate(args: argparse.Namespace) -> int:
    from attachplan.attachments import KnowledgeBase
    from attachplan.plans import read_plan
    from attachplan.validate import validate_plan

    task = _load_task(args.domain, args.problem)
    plan = read_plan(args.plan)
    kb = None if args.classical else KnowledgeBase(task, _bind(task, args.attachments))
    report = validate_plan(task, plan, kb, classical=args.classical)
    sys.stdout.write(report.text(args.plan))
    if kb is not None and task.checks and args.verbose:
        for name, st in sorted(kb.stats_dict().items()):
            print(f"check {name}: {st['distinct']} distinct, {st['calls']} lookups, {st['false']} false")
    return errors.EXIT_OK if report.feasible else errors.EXIT_INFEASIBLE


# ---------------------------------------------------------------- compile


_COMPILERS = {
    "asp": ("attachplan.asp.compile:compile_text", "the asp backend's compiler", "program.lp"),
    "up": ("attachplan.search.up_compile:compile_text", "the unified-planning compiler", "problem.up"),
}


def cmd_compile(args: argparse.Namespace) -> int:
    from attachplan.attachments import KnowledgeBase
    from attachplan.solving import Level, SolveOptions, parse_modes

    task = _load_task(args.domain, args.problem)
    if args.to == "pddl":
        from attachplan.compile_pddl import compile_pddl, refuse_unsupported

        refuse_unsupported(task)
        modes = parse_modes(["pre", *args.mode], task)
        others = sorted(c for c, lv in modes.items() if lv is not Level.PRE)
        if others:
            raise UsageError(f"--to pddl precomputes every check (pre); {', '.join(others)} asked for another level")
        kb = KnowledgeBase(task, _bind(task, args.attachments))
        compiled = compile_pddl(task, kb, args.pre_scope)
        for c in sorted(compiled.evaluated):
            _err(f"attachplan: check {c}: {compiled.evaluated[c]} instances evaluated, {compiled.true_facts[c]} true")
        if args.out is not None:
            write_atomic(Path(args.out) / "domain.pddl", compiled.domain_text)
            write_atomic(Path(args.out) / "problem.pddl", compiled.problem_text)
        else:
            sys.stdout.write(compiled.domain_text + "\n" + compiled.problem_text)
        return errors.EXIT_OK
    target, what, filename = _COMPILERS[args.to]
    compile_text = _import_target(target, what)
    options = SolveOptions(
        modes=parse_modes(args.mode, task),
        horizon=args.horizon,
        parallel=args.parallel,
        pre_scope=args.pre_scope,
    )
    kb = KnowledgeBase(task, _bind(task, args.attachments))
    text = str(compile_text(task, kb, options))
    if not text.endswith("\n"):
        text += "\n"
    if args.out is not None:
        write_atomic(Path(args.out) / filename, text)
    else:
        sys.stdout.write(text)
    return errors.EXIT_OK


# ---------------------------------------------------------------- check


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def cmd_check(args: argparse.Namespace) -> int:
    from attachplan.checker import load_domain
    from attachplan.printer import _params  # the printer's parameter layout

    if args.problem is not None:
        task = _load_task(args.domain, args.problem)
        info = task.info
        occurrences = task.check_occurrences
    else:
        info = load_domain(args.domain)
        _print_warnings(info.warnings)
        task = None
        occurrences = info.check_occurrences
    functions = _bind(info, args.attachments)
    d = info.domain
    static, fluent = len(info.static_predicates), len(info.fluent_predicates)
    print(
        f"domain {d.name}: {_plural(len(d.types), 'type')}, {_plural(len(d.constants), 'constant')}, "
        f"{_plural(len(info.predicates), 'predicate')} ({static} static, {fluent} fluent), "
        f"{_plural(len(info.functions), 'function')}, {_plural(len(info.actions), 'action')}, "
        f"{_plural(len(d.constraints), 'state constraint')}"
    )
    pure = sum(1 for c in info.checks.values() if not c.state_dependent)
    print(f"checks: {len(info.checks)} ({pure} pure, {len(info.checks) - pure} state-dependent)")
    for name, decl in info.checks.items():
        fn = functions[name]
        source = getattr(sys.modules.get(fn.__module__), "__file__", None) or fn.__module__
        kind = "pure" if decl.reads is None else "state-dependent, reads " + " ".join(decl.reads)
        used = ", ".join(occurrences.get(name, ())) or "nowhere"
        batch = " (+batch)" if fn.batch_func is not None else ""
        params = _params(decl.params)
        head = f"({name} {params})" if params else f"({name})"
        print(f"  {head}: {kind}; used in {used}; bound to {decl.python}{batch} [{source}]")
    if task is not None:
        p = task.problem
        print(
            f"problem {p.name}: {_plural(len(task.object_types), 'object')} (constants included), "
            f"{_plural(len(task.init), 'initial fact')} ({len(task.static_facts)} static), "
            f"{_plural(len(task.values), 'numeric value')}, "
            f"{'costs (general cost)' if task.uses_costs else 'unit cost'}"
        )
    return errors.EXIT_OK


# ---------------------------------------------------------------- render


def cmd_render(args: argparse.Namespace) -> int:
    from attachplan.plans import read_plan

    out = Path(args.output)
    if out.suffix.lower() not in (".png", ".gif"):
        raise UsageError(f"-o {out}: the output must end in .png (final state) or .gif (animation)")
    task = _load_task(args.domain, args.problem)
    functions = _bind(task, args.attachments)
    plan = read_plan(args.plan)
    render_plan = _import_target("attachplan.render:render_plan", "rendering")
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        render_plan(task, plan, functions, out)
    except ImportError as exc:  # the drawing code's optional dependencies (matplotlib, pillow)
        missing = getattr(exc, "name", None) or str(exc)
        raise UsageError(f"rendering needs the optional package '{missing}': pip install -e \".[render]\"") from None
    _err(f"attachplan: wrote {out}")
    return errors.EXIT_OK


# ---------------------------------------------------------------- the parser


class _Formatter(argparse.RawDescriptionHelpFormatter):
    def __init__(self, prog: str) -> None:
        super().__init__(prog, max_help_position=32, width=100)


def _attachments_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--attachments",
        metavar="DIR",
        action="append",
        default=[],
        help="directory searched first for check modules (repeatable); then $ATTACHPLAN_PATH, the domain's "
        "directory, the bundled domains/ directory and sys.path (default: none)",
    )


def _mode_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--mode",
        metavar="[CHECK=]LEVEL",
        action="append",
        default=[],
        help="integration level pre|int|filt|repl|auto for every check, or CHECK=LEVEL for one (repeatable, "
        "later wins; default: int for every check)",
    )


def _pre_scope_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--pre-scope",
        choices=("needed", "all"),
        default="needed",
        help="instances precomputed for pre: 'needed' = those the grounded problem can need, 'all' = the full "
        "cartesian product over the parameter types (default: needed)",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = argparse.ArgumentParser(
        prog="attachplan",
        description="Task planning with semantic attachments: PDDL domains whose check atoms are computed by "
        "Python functions, integrated at the levels pre, int, filt or repl.",
        epilog=EXIT_CODES,
        formatter_class=_Formatter,
    )
    from attachplan import __version__

    parser.add_argument("--version", action="version", version=f"attachplan {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    s = sub.add_parser(
        "solve",
        help="plan: print feasible plans",
        description="Find feasible plans: valid for the classical part, with every check atom evaluating as "
        "required. Plans go to stdout (or --out DIR), progress and diagnostics to stderr.",
        epilog=EXIT_CODES,
        formatter_class=_Formatter,
    )
    s.add_argument("domain", metavar="DOMAIN", help="the domain file (PDDL with :attachments)")
    s.add_argument("problem", metavar="PROBLEM", help="the problem file")
    s.add_argument(
        "--backend", choices=("asp", "search"), default="asp",
        help="asp = clingo; search = unified-planning engines and attachplan's lazy search (default: asp)",
    )
    s.add_argument(
        "--engine", metavar="NAME", default="fast-downward",
        help="the unified-planning engine the search backend hands classical problems to (default: fast-downward)",
    )
    _mode_option(s)
    s.add_argument(
        "--plans", metavar="N|all", type=_plans_arg, default=1,
        help="how many feasible plans: N, or 'all' = every feasible plan of the shortest feasible length "
        "(or of --horizon) (default: 1)",
    )
    s.add_argument(
        "--max-plans", metavar="N", type=_positive_int, default=10000,
        help="cap on the number of plans returned (default: 10000)",
    )
    s.add_argument(
        "--horizon", metavar="H", type=_non_negative_int, default=None,
        help="plan length: look only for plans of exactly H steps (default: the shortest feasible length)",
    )
    s.add_argument(
        "--max-horizon", metavar="H", type=_positive_int, default=100,
        help="give up (exit 10) when no feasible plan has at most H steps (default: 100)",
    )
    s.add_argument(
        "--parallel", action="store_true",
        help="forall-step parallel plans, printed as STEP: (action ...) lines (asp only; default: sequential)",
    )
    s.add_argument(
        "--timeout", metavar="S", type=_seconds, default=None,
        help="wall-clock limit in seconds; at the limit the run stops with exit 11 and its statistics "
        "(default: none)",
    )
    s.add_argument(
        "--out", metavar="DIR", default=None,
        help="write plans to DIR/plan.1, DIR/plan.2, ... instead of stdout (default: stdout)",
    )
    s.add_argument(
        "--stats", metavar="FILE.json", default=None,
        help="write the run's statistics (SPEC §6) as JSON, also when a limit or a failing check stops the "
        "run (default: none)",
    )
    _attachments_option(s)
    _pre_scope_option(s)
    s.add_argument(
        "--restart", action="store_true",
        help="repl: restart the solver from scratch after each learned constraint instead of adding it to "
        "the running solver (the paper's variant; default: incremental)",
    )
    s.add_argument(
        "--max-candidates", metavar="N", type=_positive_int, default=None,
        help="filt/repl: stop (status limit) after checking N candidate plans; the statistics' "
        "extra.infeasible_by_cause counts the infeasible ones by failing check (default: no limit)",
    )
    s.add_argument(
        "--optimal", action="store_true",
        help="search backend: use an optimal engine, so the first plan is a shortest/cheapest one "
        "(default: satisficing). The asp backend's plans are always shortest; it refuses --optimal on a "
        "task with action costs, whose cost it does not minimise",
    )
    s.add_argument(
        "--threads", metavar="N", type=_positive_int, default=1,
        help="asp: clingo solver threads (parallel search; default: 1)",
    )
    s.add_argument("-q", "--quiet", action="store_true", help="no progress messages on stderr (default: shown)")
    s.set_defaults(func=cmd_solve)

    v = sub.add_parser(
        "validate",
        help="check a plan: classical validity and every check",
        description="Simulate PLAN (IPC format, or STEP: (action ...) parallel format) and report the first "
        "inapplicable action, violated constraint, unmet goal or false check (VAL-like report on stdout).",
        epilog="exit codes: 0 feasible, 1 infeasible, 2 bad input, 3 a check function failed",
        formatter_class=_Formatter,
    )
    v.add_argument("domain", metavar="DOMAIN", help="the domain file")
    v.add_argument("problem", metavar="PROBLEM", help="the problem file")
    v.add_argument("plan", metavar="PLAN", help="the plan file")
    _attachments_option(v)
    v.add_argument(
        "--classical", action="store_true",
        help="treat every check atom as true: validate the classical part only (default: evaluate checks)",
    )
    v.add_argument(
        "-v", "--verbose", action="store_true", help="also print per-check evaluation counts (default: off)"
    )
    v.set_defaults(func=cmd_validate)

    c = sub.add_parser(
        "compile",
        help="print the compiled planning problem (asp, up or classical pddl)",
        description="Print the problem as the backends see it: --to asp (the clingo program), --to up (the "
        "unified-planning problem), or --to pddl (pure checks precomputed into static predicates: a classical "
        "domain and problem any PDDL planner can solve; stdout carries the domain, then the problem).",
        epilog="exit codes: 0 compiled, 2 bad input or unsupported (state-dependent checks, constraints for "
        "pddl), 3 a check function failed",
        formatter_class=_Formatter,
    )
    c.add_argument("domain", metavar="DOMAIN", help="the domain file")
    c.add_argument("problem", metavar="PROBLEM", help="the problem file")
    c.add_argument("--to", choices=("asp", "up", "pddl"), required=True, help="the target language (required)")
    _mode_option(c)
    _pre_scope_option(c)
    c.add_argument(
        "--horizon", metavar="H", type=_non_negative_int, default=None,
        help="asp: the horizon to compile for (default: the backend's choice)",
    )
    c.add_argument("--parallel", action="store_true", help="asp: parallel (forall-step) encoding (default: off)")
    c.add_argument(
        "--out", metavar="DIR", default=None,
        help="write DIR/domain.pddl and DIR/problem.pddl (pddl), DIR/program.lp (asp) or DIR/problem.up (up) "
        "instead of stdout (default: stdout)",
    )
    _attachments_option(c)
    c.set_defaults(func=cmd_compile)

    k = sub.add_parser(
        "check",
        help="parse, type-check and bind attachments; report",
        description="Parse and type-check DOMAIN (and PROBLEM), bind every check to its Python function, and "
        "report what the domain declares. Warnings go to stderr.",
        epilog="exit codes: 0 fine, 2 bad input (syntax, types, binding)",
        formatter_class=_Formatter,
    )
    k.add_argument("domain", metavar="DOMAIN", help="the domain file")
    k.add_argument("problem", metavar="PROBLEM", nargs="?", default=None, help="a problem file (optional)")
    _attachments_option(k)
    k.set_defaults(func=cmd_check)

    r = sub.add_parser(
        "render",
        help="draw a plan (.png final state, .gif animation)",
        description="Draw PLAN with the domain's render function (a module-level render() in the check module).",
        epilog="exit codes: 0 written, 2 bad input or no renderer, 3 a check function failed",
        formatter_class=_Formatter,
    )
    r.add_argument("domain", metavar="DOMAIN", help="the domain file")
    r.add_argument("problem", metavar="PROBLEM", help="the problem file")
    r.add_argument("plan", metavar="PLAN", help="the plan file")
    r.add_argument("-o", "--output", metavar="FILE", required=True, help="FILE.png or FILE.gif (required)")
    _attachments_option(r)
    r.set_defaults(func=cmd_render)
    return parser


# ---------------------------------------------------------------- main


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; return its exit code (SPEC §5)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code: int = args.func(args)
        return code
    except AttachplanError as exc:
        _err(exc.render())
        return exc.exit_code
    except KeyboardInterrupt:
        _err("attachplan: interrupted")
        return errors.EXIT_LIMIT
    except MemoryError:
        _err("attachplan: out of memory")
        return errors.EXIT_LIMIT
    except BrokenPipeError:
        # stdout closed early (attachplan solve ... | head): not an error of ours.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return errors.EXIT_OK
    except Exception:  # noqa: BLE001 - report bugs as bugs, with their traceback
        _err("attachplan: internal error (a bug in attachplan; please report it):")
        traceback.print_exc()
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
