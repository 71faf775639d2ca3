"""``attachplan validate``: simulate a plan with the real checks; a VAL-style report."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from attachplan import errors
from attachplan.cli.common import _attachments_option, _bind, _Formatter, _load_task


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


def add_parser(sub: Any) -> None:
    """The ``validate`` command's arguments."""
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
