"""``attachplan validate``: simulate a plan with the real checks; a VAL-style report."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from attachplan import errors
from attachplan.cli.common import _attachments_option, _bind, _command_parser, _load_task, _task_files


def cmd_validate(args: argparse.Namespace) -> int:
    from attachplan.attachments import KnowledgeBase
    from attachplan.plans import read_plan
    from attachplan.validate import validate_plan

    task = _load_task(args.domain, args.problem)
    plans = [(path, read_plan(path)) for path in args.plan]  # every plan read before any check runs
    kb = None if args.classical else KnowledgeBase(task, _bind(task, args.attachments))
    failed: list[str] = []
    for i, (path, plan) in enumerate(plans):
        report = validate_plan(task, plan, kb, classical=args.classical)
        sys.stdout.write(("\n" if i else "") + report.text(path))
        sys.stdout.flush()
        if not report.feasible:
            failed.append(path)
    if len(plans) > 1:
        print(f"\n{len(plans) - len(failed)} of {len(plans)} plans valid"
              + (f"; failed plans: {' '.join(failed)}" if failed else ""))
    if kb is not None and task.checks and args.verbose:
        for name, st in sorted(kb.stats_dict().items()):
            print(f"check {name}: {st['distinct']} distinct, {st['calls']} lookups, {st['false']} false")
    return errors.EXIT_INFEASIBLE if failed else errors.EXIT_OK


def add_parser(sub: Any) -> None:
    """The ``validate`` command's arguments."""
    v = _command_parser(
        sub, "validate", cmd_validate,
        help="check a plan: classical validity and every check",
        description="Simulate PLAN (IPC format, or STEP: (action ...) parallel format) and report the first "
        "inapplicable action, violated constraint, unmet goal or false check (VAL-like report on stdout). "
        "Several plans are validated one after the other, as VAL does, each check instance evaluated once "
        "for all of them.",
        epilog="exit codes: 0 feasible (every plan), 1 infeasible (at least one plan), 2 bad input, "
        "3 a check function failed",
    )
    _task_files(v)
    v.add_argument("plan", metavar="PLAN", nargs="+", help="the plan file (several: each in turn)")
    _attachments_option(v)
    v.add_argument(
        "--classical", action="store_true",
        help="treat every check atom as true: validate the classical part only (default: evaluate checks)",
    )
    v.add_argument(
        "-v", "--verbose", action="store_true", help="also print per-check evaluation counts (default: off)"
    )
