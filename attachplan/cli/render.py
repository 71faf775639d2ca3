"""``attachplan render``: draw a plan with the check module's render hook."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from attachplan import errors
from attachplan.cli.common import _attachments_option, _bind, _err, _Formatter, _import_target, _load_task
from attachplan.errors import UsageError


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


def add_parser(sub: Any) -> None:
    """The ``render`` command's arguments."""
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
