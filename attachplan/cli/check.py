"""``attachplan check``: parse, type-check and bind a domain (and problem); report what it declares."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from attachplan import errors
from attachplan.cli.common import (
    _attachments_option,
    _bind,
    _command_parser,
    _load_task,
    _print_warnings,
    _seconds,
    _task_files,
)
from attachplan.errors import UsageError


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
    if not args.no_cross_check:  # docs/api.md#batch-evaluation: the two forms of a check must agree
        _cross_check(task, functions)
    if args.auto:
        if task is None:
            raise UsageError("check --auto needs a PROBLEM: the choice depends on the problem's instances")
        from attachplan.attachments import KnowledgeBase
        from attachplan.auto import AutoChooser, budget_for

        chooser = AutoChooser(task, KnowledgeBase(task, functions), budget_for(args.auto_budget, None))
        for name in info.checks:
            level = chooser.decide(name)
            print(f"auto: {name} -> {level} ({chooser.choices[name].reason})")
    return errors.EXIT_OK


def _cross_check(task: Any, functions: dict[str, Any]) -> None:
    """Compare each pure check's ``.batch`` form with its function on a sample of the problem's instances."""
    from attachplan.attachments import KnowledgeBase
    from attachplan.crosscheck import batch_checks, cross_check_batch

    if task is None:
        if any(fn.batch_func is not None for fn in functions.values()):
            print("cross-check: skipped (it compares each .batch form with its function on a PROBLEM's instances)")
        return
    if batch_checks(task, functions):
        for compared in cross_check_batch(KnowledgeBase(task, functions)):
            print(f"cross-check: {compared}")


def add_parser(sub: Any) -> None:
    """The ``check`` command's arguments."""
    k = _command_parser(
        sub, "check", cmd_check,
        help="parse, type-check and bind attachments; report",
        description="Parse and type-check DOMAIN (and PROBLEM), bind every check to its Python function, and "
        "report what the domain declares. Warnings go to stderr.",
        epilog="exit codes: 0 fine, 2 bad input (syntax, types, binding), 3 a check failed (its .batch form "
        "disagrees with its function, or it raised)",
    )
    _task_files(k, problem=None)
    k.add_argument("--auto", action="store_true",
                   help="also print the level --mode auto would choose for each check, and why (measures the "
                   "checks on PROBLEM; default: off)")
    k.add_argument("--auto-budget", metavar="S", type=_seconds, default=None,
                   help="the precomputation budget of --auto (default: 0.5)")
    k.add_argument("--no-cross-check", action="store_true",
                   help="do not compare each pure check's .batch form with its function on a sample of PROBLEM's "
                   "instances (default: compared, exit 3 at the first disagreement; docs/api.md#batch-evaluation)")
    _attachments_option(k)
