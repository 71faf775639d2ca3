"""What the commands share: messages on stderr, loading and binding, argument types, the help formatter.

Imports of the planner's heavier modules stay inside the functions, so that
``attachplan --help`` and argument errors cost no parsing machinery and no
unified-planning.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from typing import Any

from attachplan.registry import BACKENDS
from attachplan.running import RANGES, IntRange, installed_engines, int_refusal, plain_engines, seconds_refusal

EXIT_INTERNAL = 70
"""An unexpected exception: a bug in attachplan (EX_SOFTWARE); the traceback is printed."""


EXIT_CODES = """exit codes:
  0   a plan was found (validate: the plan is feasible)
  1   validate: the plan is infeasible
  2   bad input (syntax, types, binding, usage), as FILE:LINE:COL: error: ...
  3   an attachment (check function) failed at run time
  4   a planning engine failed (its own error, e.g. an error status from Fast Downward)
  10  proven: no feasible plan within the horizon bound
  11  a limit (timeout, memory, candidate cap, a bound above --max-horizon) stopped the run before the
      first plan, or a signal
      (SIGINT, SIGTERM) stopped it (the plans found so far are written)
  70  an internal error: a bug in attachplan (the traceback is printed)"""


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
    from attachplan.crosscheck import batch_warnings

    functions = bind_checks(task_or_info, dirs)
    _print_warnings(batch_warnings(task_or_info, functions))  # a .batch form that is never used
    return functions


def _module_files(functions: dict[str, Any]) -> list[str]:
    """The files of the check modules bound (inputs an output must never overwrite)."""
    files = set()
    for fn in functions.values():
        module = sys.modules.get(getattr(getattr(fn, "func", fn), "__module__", "") or "")
        path = getattr(module, "__file__", None)
        if path:
            files.add(path)
    return sorted(files)


def _import_target(target: str, what: str) -> Callable[..., Any]:
    from attachplan.solving import import_target

    return import_target(target, what)


def _int(text: str, bound: IntRange) -> int:
    """An integer argument in ``bound`` (the range :func:`attachplan.running.int_refusal` checks)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    why = int_refusal(value, bound)
    if why is not None:
        raise argparse.ArgumentTypeError(f"{why}: {value}")
    return value


def _positive_int(text: str) -> int:
    return _int(text, IntRange(1))


def _non_negative_int(text: str) -> int:
    return _int(text, IntRange(0))


def _int_option(name: str) -> Callable[[str], int]:
    """The argument type of the solve option ``name`` (``max_plans``): its range of
    :data:`attachplan.running.RANGES`, which :func:`attachplan.solve` checks too."""

    def parse(text: str) -> int:
        return _int(text, RANGES[name])

    return parse


def _plans_arg(text: str) -> int | None:
    if text.lower() == "all":
        return None
    try:
        return _int(text, RANGES["plans"])
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"expected a positive number or 'all', got {text!r}") from None


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of seconds: {text!r}") from None
    why = seconds_refusal(value)
    if why is not None:
        raise argparse.ArgumentTypeError(f"{why}: {text}")
    return value


DEFAULT_ENGINE = next(b.default_engine for b in BACKENDS.values() if b.default_engine)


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
                names = ", ".join(plain_engines(installed_engines()))
            except Exception as exc:  # noqa: BLE001 - help must print even if UP is broken
                names = f"(cannot list: {type(exc).__name__}: {exc})"
            text = text.replace(ENGINES_PLACEHOLDER, names)
        return text


def _command_parser(sub: Any, name: str, func: Callable[[argparse.Namespace], int], *, help: str,
                   description: str, epilog: str) -> argparse.ArgumentParser:
    """A command's parser as every command has it: its one-line help, description, exit codes (``epilog``) in
    the common layout, and ``func`` to run it."""
    parser: argparse.ArgumentParser = sub.add_parser(name, help=help, description=description, epilog=epilog,
                                                     formatter_class=_Formatter)
    parser.set_defaults(func=func)
    return parser


def _task_files(parser: argparse.ArgumentParser, domain: str = "the domain file",
               problem: str | None = "the problem file") -> None:
    """The DOMAIN and PROBLEM positionals (``problem=None``: an optional PROBLEM)."""
    parser.add_argument("domain", metavar="DOMAIN", help=domain)
    if problem is None:
        parser.add_argument("problem", metavar="PROBLEM", nargs="?", default=None, help="a problem file (optional)")
    else:
        parser.add_argument("problem", metavar="PROBLEM", help=problem)



def _attachments_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--attachments",
        metavar="DIR",
        action="append",
        default=[],
        help="directory searched first for check modules (repeatable); then $ATTACHPLAN_PATH, the domain's "
        "directory, the bundled domains/ directory and sys.path (default: none)",
    )


AUTO_GUESSED = "auto = pre for a pure check, int for a state-dependent one (docs/levels.md)"
"""What ``auto`` means where no knowledge base is at hand to measure (``compile``: solving.resolve_auto)."""
AUTO_MEASURED = ("auto = measured per check: pre for a pure check whose instances fit --auto-budget, int otherwise "
                 "and for a state-dependent one (docs/levels.md#the-auto-rule)")
"""What ``auto`` means in ``solve`` (attachplan.auto)."""


def _mode_option(p: argparse.ArgumentParser, auto: str = AUTO_GUESSED) -> None:
    p.add_argument(
        "--mode",
        metavar="[CHECK=]LEVEL",
        action="append",
        default=[],
        help="integration level pre|int|filt|repl|auto for every check, or CHECK=LEVEL for one (repeatable, "
        f"later wins; default: int for every check). {auto}",
    )


def _pre_scope_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--pre-scope",
        choices=("needed", "all"),
        default="needed",
        help="instances precomputed for pre: 'needed' = those the grounded problem can need, 'all' = the full "
        "cartesian product over the parameter types (default: needed)",
    )
