"""``attachplan explain``: why a problem has no plan, without planning for one first."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from attachplan import errors
from attachplan.cli.common import _attachments_option, _bind, _command_parser, _load_task, _positive_int, _task_files


def cmd_explain(args: argparse.Namespace) -> int:
    from attachplan.attachments import KnowledgeBase
    from attachplan.explain import explain

    task = _load_task(args.domain, args.problem)
    kb = KnowledgeBase(task, _bind(task, args.attachments))
    found = explain(task, kb, args.max_horizon, seconds=args.deadline.remaining())
    sys.stdout.write((json.dumps(found.as_json(), indent=2) if args.json else found.text()) + "\n")
    return errors.EXIT_OK


def add_parser(sub: Any) -> None:
    """The ``explain`` command's arguments."""
    x = _command_parser(
        sub, "explain", cmd_explain,
        help="why is there no plan: the classical part, the check instances that cut it",
        description="Explain why PROBLEM may have no feasible plan: whether the classical part is solvable "
        "(delete relaxation, then attachplan's lazy search with every check true, up to --max-horizon), and "
        "if it is, a small set of false pure check instances that cut every relaxed plan (docs/cli.md).",
        epilog="exit codes: 0 explained, 2 bad input, 3 a check function failed, 11 a limit",
    )
    _task_files(x)
    x.add_argument("--max-horizon", metavar="H", type=_positive_int, default=100,
                   help="the longest classical plan looked for (default: 100)")
    x.add_argument("--json", action="store_true", help="print the explanation as JSON (default: text)")
    _attachments_option(x)
