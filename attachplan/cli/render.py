"""``attachplan render``: draw a plan with the check module's render hook."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from attachplan import errors
from attachplan.cli.common import (
    _attachments_option,
    _bind,
    _command_parser,
    _err,
    _import_target,
    _load_task,
    _module_files,
    _task_files,
)
from attachplan.errors import UsageError
from attachplan.outputs import atomic_path, check_file


def cmd_render(args: argparse.Namespace) -> int:
    from attachplan.bundled import install_hint
    from attachplan.plans import read_plan

    out = Path(os.path.abspath(args.output))  # fixed now: a check that changes directory cannot move it
    if out.suffix.lower() not in (".png", ".gif"):
        raise UsageError(f"-o {out}: the output must end in .png (one panel per state) or .gif (one frame per state)")
    inputs = [str(args.domain), str(args.problem), str(args.plan)]
    check_file(out, inputs)  # before any work: a link, a FIFO, an input or a read-only place is refused
    task = _load_task(args.domain, args.problem)
    functions = _bind(task, args.attachments)
    check_file(out, inputs + _module_files(functions))
    plan = read_plan(args.plan)
    render_plan = _import_target("attachplan.render:render_plan", "rendering")
    try:
        # the drawing hook writes a temporary file beside the target, renamed onto it when complete
        with atomic_path(out) as tmp:
            render_plan(task, plan, functions, tmp)
    except OSError as exc:
        raise UsageError(f"-o {out}: cannot write: {exc.strerror or exc}") from None
    except ImportError as exc:  # the drawing code's optional dependencies (matplotlib, pillow)
        missing = getattr(exc, "name", None) or str(exc)
        raise UsageError(f"rendering needs the optional package '{missing}': {install_hint('render')}") from None
    _err(f"attachplan: wrote {out}")
    return errors.EXIT_OK


def add_parser(sub: Any) -> None:
    """The ``render`` command's arguments."""
    r = _command_parser(
        sub, "render", cmd_render,
        help="draw a plan (.png: one panel per state, .gif: one frame per state)",
        description="Draw PLAN with the domain's render function (a module-level render() in the check module).",
        epilog="exit codes: 0 written, 2 bad input or no renderer, 3 a check or the render function failed",
    )
    _task_files(r)
    r.add_argument("plan", metavar="PLAN", help="the plan file")
    r.add_argument("-o", "--output", metavar="FILE", required=True, help="FILE.png or FILE.gif (required)")
    _attachments_option(r)
