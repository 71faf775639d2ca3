"""The ``attachplan`` command line (docs/cli.md).

Subcommands: ``solve``, ``validate``, ``compile``, ``check`` and ``render``.
stdout carries only plans (or the compiled program / report); progress,
warnings (``FILE:LINE:COL: warning: ...``) and errors
(``FILE:LINE:COL: error: ...``) go to stderr.  Every
:class:`~attachplan.errors.AttachplanError` ends the run with its message and
exit code, never with a traceback.  ``--timeout``, SIGINT and SIGTERM stop
a run from its first second (:mod:`attachplan.stopping`): the plans found so
far and the statistics are written, exit code 11.  Files (plans, statistics,
compiled output) are written by :mod:`attachplan.outputs`: atomically, never
through a planted symbolic link, with the user's umask.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import threading
import traceback
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from attachplan import errors
from attachplan import model as m
from attachplan.errors import AttachplanError, UsageError
from attachplan.outputs import check_dir, check_file, write_file, write_plan_set
from attachplan.registry import BACKENDS, DEFAULT_BACKEND, backend_info, compilers, with_capability

EXIT_INTERNAL = 70
"""An unexpected exception: a bug in attachplan (EX_SOFTWARE); the traceback is printed."""

EXIT_CODES = """exit codes:
  0   a plan was found (validate: the plan is feasible)
  1   validate: the plan is infeasible
  2   bad input (syntax, types, binding, usage), as FILE:LINE:COL: error: ...
  3   an attachment (check function) failed at run time
  4   a planning engine failed (its own error, e.g. an error status from Fast Downward)
  10  proven: no feasible plan within the horizon bound
  11  a limit (timeout, memory, candidate cap) stopped the run before the first plan, or a signal
      (SIGINT, SIGTERM) stopped it (the plans found so far are written)
  70  an internal error: a bug in attachplan (the traceback is printed)"""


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
    if not math.isfinite(value) or value <= 0 or value > threading.TIMEOUT_MAX:
        raise argparse.ArgumentTypeError(
            f"must be a finite positive number of seconds, at most {threading.TIMEOUT_MAX:.0f}: {text}")
    return value


# ---------------------------------------------------------------- solve


def _solve_options(args: argparse.Namespace, task: Any) -> Any:
    from attachplan.solving import SolveOptions, parse_modes

    modes = parse_modes(args.mode, task)
    info = backend_info(args.backend)
    caps = info.capabilities
    if args.parallel and not caps.parallel:
        raise UsageError(f"--parallel: the {info.name} backend plans sequentially; parallel plans come from "
                         f"--backend {' or '.join(with_capability('parallel'))}")
    if args.optimal and not caps.optimal_option and (task.uses_costs or not caps.shortest):
        raise UsageError(f"--optimal: the {info.name} backend's plans are shortest in length, but it does not "
                         "minimise their cost; on a task with action costs use --backend "
                         f"{' or '.join(with_capability('optimal_option'))}")
    if args.horizon is not None and args.horizon > args.max_horizon:
        raise UsageError(f"--horizon {args.horizon} exceeds --max-horizon {args.max_horizon}")
    engine = args.engine
    if caps.engines and engine is not None:
        installed = _installed_engines()
        if engine not in installed:
            raise UsageError(f"--engine {engine}: no such unified-planning engine is installed "
                             f"(installed one-shot planners: {', '.join(_plain(installed))})")
    elif args.engine is not None:
        _err(f"attachplan: warning: --engine {args.engine} is ignored: the {args.backend} backend plans itself; "
             f"--engine is for --backend {' or '.join(with_capability('engines'))}")
    return SolveOptions(
        modes=modes,
        plans=args.plans,
        max_plans=args.max_plans,
        horizon=args.horizon,
        max_horizon=args.max_horizon,
        parallel=args.parallel,
        timeout=args.timeout,
        engine=engine,
        pre_scope=args.pre_scope,
        restart=args.restart,
        optimal=args.optimal,
        max_candidates=args.max_candidates,
    )


DEFAULT_ENGINE = next(b.default_engine for b in BACKENDS.values() if b.default_engine)


def _installed_engines() -> list[str]:
    """The one-shot planners unified-planning has here (imports it: about a second)."""
    from attachplan.search.engine import oneshot_engines

    return oneshot_engines()


def _plain(engines: list[str]) -> list[str]:
    """Engine names without UP's meta-engine variants (``oversubscription[fast-downward]``)."""
    return [e for e in engines if "[" not in e]


def _known_first(kb: Any) -> Callable[[str, tuple[str, ...], frozenset[m.GroundAtom]], bool]:
    """An oracle that reads K without counting a lookup; evaluates only unknown instances."""

    def oracle(name: str, args: tuple[str, ...], state: frozenset[m.GroundAtom]) -> bool:
        known = kb.known(kb.key(name, args, state))
        return bool(known) if known is not None else bool(kb.holds(name, args, state))

    return oracle


@contextlib.contextmanager
def _checks_print_to_stderr() -> Iterator[None]:
    """While planning, stdout is stderr — for Python prints and for native code writing to fd 1 alike —
    so a check that prints cannot put text among the plans (which are written afterwards)."""
    sys.stdout.flush()
    saved_fd = os.dup(1)
    saved = sys.stdout
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    try:
        yield
    finally:
        sys.stdout.flush()
        sys.stdout = saved
        os.dup2(saved_fd, 1)
        os.close(saved_fd)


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
    write_file(path, json.dumps(stats, indent=2) + "\n")


def cmd_solve(args: argparse.Namespace) -> int:
    from attachplan.attachments import KnowledgeBase
    from attachplan.errors import AttachmentFailure
    from attachplan.solving import BackendMissing, SolveResult, Status, empty_stats, load_backend
    from attachplan.stopping import RunStopped

    deadline = args.deadline  # armed by main() before anything is read: --timeout covers parsing too
    progress = _StderrProgress(args.quiet)
    task = kb = options = None

    def stats_of(result: SolveResult) -> None:
        if args.stats is None:
            return
        if task is None or kb is None or options is None:
            data = empty_stats(result.status, result.message, deadline.elapsed())
            write_file(args.stats, json.dumps(data, indent=2) + "\n")
        else:
            _write_stats(args.stats, result, task, kb, options, args.backend, deadline.elapsed())

    # Output paths are fixed now: a check that changes the working directory cannot move them.
    if args.stats is not None and args.stats != "-":
        args.stats = os.path.abspath(args.stats)
    if args.out is not None:
        args.out = os.path.abspath(args.out)
    if args.stats is not None:
        check_file(args.stats)  # before any work: a bad output path is bad usage, found at once
    if args.out is not None:
        check_dir(args.out)
    isolated = None
    try:
        task = _load_task(args.domain, args.problem)
        options = _solve_options(args, task)
        functions = _bind(task, args.attachments)
        if args.isolate:
            from attachplan.isolation import IsolatedEvaluator

            isolated = IsolatedEvaluator(str(args.domain), str(args.problem), args.attachments,
                                         remaining=deadline.remaining)
        kb = KnowledgeBase(task, functions, isolated=isolated)
        try:
            backend = load_backend(args.backend)
        except BackendMissing as exc:
            others = [b for b in BACKENDS if b != args.backend]
            raise UsageError(f"{exc.message}; try --backend {' or '.join(others)}") from None
        if options.modes:
            progress("modes " + " ".join(f"{c}={lv}" for c, lv in sorted(options.modes.items())))
        with _checks_print_to_stderr():
            result = backend(task, kb, options, progress, deadline)
            # The statistics are those of planning, fixed before the plans are re-simulated for their costs.
            stats = result.stats_json(task, kb, options, args.backend, deadline.elapsed())
            texts = _plan_outputs(task, kb, result.plans)
    except RunStopped as exc:
        stats_of(SolveResult(Status.LIMIT, message=exc.reason))
        _err(f"attachplan: {exc.reason} before the first plan")
        return errors.EXIT_LIMIT
    except AttachmentFailure as exc:
        stats_of(SolveResult(Status.ERROR, message=exc.message))
        raise
    except KeyboardInterrupt:
        stats_of(SolveResult(Status.LIMIT, message="interrupted"))
        raise
    except MemoryError:
        stats_of(SolveResult(Status.LIMIT, message="out of memory"))
        raise
    finally:
        if isolated is not None:
            isolated.close()
    if args.stats is not None:
        write_file(args.stats, json.dumps(stats, indent=2) + "\n")
    if args.out is not None:
        write_plan_set(Path(args.out), texts)
    else:
        sys.stdout.write("".join(texts))
        sys.stdout.flush()
    return _solve_exit(result, args, texts)


def _solve_exit(result: Any, args: argparse.Namespace, texts: list[str]) -> int:
    from attachplan.solving import Status

    note = f": {result.message}" if result.message else ""
    if args.deadline.signal is not None:  # stopped by a signal: what was found is written, and it is a limit
        where = f" in {args.out}" if args.out is not None and texts else ""
        _err(f"attachplan: {args.deadline.stopped}; {len(texts)} plan(s) found so far{where}")
        return errors.EXIT_LIMIT
    if texts:
        if args.quiet:  # -q: nothing on stderr for a successful run
            return errors.EXIT_OK
        where = f" in {args.out}" if args.out is not None else ""
        if result.status is Status.LIMIT:
            _err(f"attachplan: a limit stopped the run after {len(texts)} plan(s){note}")
        _err(f"attachplan: {len(texts)} plan(s) found{where} (status {result.status})")
        return errors.EXIT_OK
    if result.status is Status.LIMIT:
        _err(f"attachplan: a limit stopped the run before the first plan{note}")
        return errors.EXIT_LIMIT
    if result.status is Status.ERROR:  # a check's failure is an exception (exit 3); this is the engine's own
        _err(f"attachplan: error: the planning engine failed{note}")
        return errors.EXIT_ENGINE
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


def cmd_compile(args: argparse.Namespace) -> int:
    from attachplan.attachments import KnowledgeBase
    from attachplan.solving import Level, SolveOptions, parse_modes

    if args.out is not None:
        check_dir(args.out)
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
            write_file(Path(args.out) / "domain.pddl", compiled.domain_text)
            write_file(Path(args.out) / "problem.pddl", compiled.problem_text)
        else:
            sys.stdout.write(compiled.domain_text + "\n" + compiled.problem_text)
        return errors.EXIT_OK
    compiler = compilers()[args.to]
    compile_text = _import_target(compiler.target, compiler.what)
    filename = compiler.filename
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
        write_file(Path(args.out) / filename, text)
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
    from attachplan.bundled import install_hint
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
        raise UsageError(f"rendering needs the optional package '{missing}': {install_hint('render')}") from None
    _err(f"attachplan: wrote {out}")
    return errors.EXIT_OK


# ---------------------------------------------------------------- examples


def cmd_examples(args: argparse.Namespace) -> int:
    import shutil

    from attachplan.bundled import PDDL_DIR, example_domains

    names = example_domains()
    if args.name is None:
        if args.copy is not None:
            raise UsageError("examples --copy needs the NAME of an example (attachplan examples lists them)")
        for name in names:
            instances = sorted((PDDL_DIR / name).glob("p*.pddl"))
            print(f"{name:16} {len(instances):3} instances  {PDDL_DIR / name}")
        return errors.EXIT_OK
    if args.name not in names:
        raise UsageError(f"no bundled example '{args.name}' (examples: {', '.join(names) or 'none'})")
    source = PDDL_DIR / args.name
    if args.copy is None:
        print(source)
        return errors.EXIT_OK
    target = Path(args.copy) / args.name
    if target.exists():
        raise UsageError(f"{target} already exists; choose another directory or remove it")
    try:
        shutil.copytree(source, target)
    except OSError as exc:
        raise UsageError(f"cannot copy to {target}: {exc.strerror or exc}") from None
    _err(f"attachplan: copied {args.name} to {target}; try: attachplan solve {target / 'domain.pddl'} "
         f"{target / 'p01.pddl'}")
    return errors.EXIT_OK


# ---------------------------------------------------------------- the parser


ENGINES_PLACEHOLDER = "{engines}"
"""Stands in the --engine help for the installed engines, listed only when help is printed
(listing them imports unified-planning, which every other use of the parser avoids)."""


class _Formatter(argparse.RawDescriptionHelpFormatter):
    def __init__(self, prog: str) -> None:
        super().__init__(prog, max_help_position=32, width=100)

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if ENGINES_PLACEHOLDER in text:
            try:
                names = ", ".join(_plain(_installed_engines()))
            except Exception as exc:  # noqa: BLE001 - help must print even if UP is broken
                names = f"(cannot list: {type(exc).__name__}: {exc})"
            text = text.replace(ENGINES_PLACEHOLDER, names)
        return text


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
        "later wins; default: int for every check). auto = pre for a pure check, int for a state-dependent "
        "one (docs/levels.md)",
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
        "required. Plans go to stdout (or --out DIR), progress and diagnostics to stderr. The asp backend's "
        "plans are shortest (fewest steps; with --parallel, fewest parallel steps); the search backend's first "
        "plan is satisficing (any length) unless --optimal. --plans all gives every feasible plan of the "
        "shortest feasible length on both backends.",
        epilog=EXIT_CODES,
        formatter_class=_Formatter,
    )
    s.add_argument("domain", metavar="DOMAIN", help="the domain file (PDDL with :attachments)")
    s.add_argument("problem", metavar="PROBLEM", help="the problem file")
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
        help="write the run's statistics (docs/statistics.md) as JSON, also when a limit or a failing check stops the "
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
        "--isolate", action="store_true",
        help="run the check functions in worker processes: a check that crashes, exits, hangs past --timeout "
        "or changes the working directory is reported (exit 3) instead of breaking the run; pre "
        "evaluates in parallel on every core (default: in-process)",
    )
    s.add_argument(
        "-q", "--quiet", action="store_true",
        help="nothing on stderr for a successful run: no progress, no summary; warnings and errors are still "
        "printed (default: progress shown)",
    )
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
    c.add_argument("--to", choices=(*compilers(), "pddl"), required=True, help="the target language (required)")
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

    e = sub.add_parser(
        "examples",
        help="list, locate or copy the bundled example domains",
        description="The robotics domains that ship with attachplan (PDDL files, instances with their "
        "generator-proven shortest plans; their check modules are found automatically). Without NAME: list "
        "them; with NAME: print its folder; with --copy DIR: copy the folder to DIR/NAME to run or edit.",
        epilog="example: attachplan examples legged --copy . && attachplan solve legged/domain.pddl "
        "legged/p01.pddl\nexit codes: 0 done, 2 unknown example or the target exists",
        formatter_class=_Formatter,
    )
    e.add_argument("name", metavar="NAME", nargs="?", default=None, help="an example's name (default: list all)")
    e.add_argument("--copy", metavar="DIR", default=None, help="copy the example's folder into DIR (default: no copy)")
    e.set_defaults(func=cmd_examples)
    return parser


# ---------------------------------------------------------------- main


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; return its exit code (docs/cli.md)."""
    from attachplan.solving import Deadline
    from attachplan.stopping import RunStopped, guard

    parser = build_parser()
    args = parser.parse_args(argv)
    args.deadline = Deadline(getattr(args, "timeout", None))
    try:
        with guard(args.deadline):
            code: int = args.func(args)
        return code
    except RunStopped as exc:
        _err(f"attachplan: {exc.reason}")
        return errors.EXIT_LIMIT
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
