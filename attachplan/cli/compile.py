"""``attachplan compile``: the problem as a backend plans on it (asp, up) or as classical PDDL."""

from __future__ import annotations

import argparse
import sys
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
    _mode_option,
    _module_files,
    _non_negative_int,
    _pre_scope_option,
    _task_files,
)
from attachplan.errors import UsageError
from attachplan.outputs import check_dir, check_file, write_file
from attachplan.registry import compilers


def cmd_compile(args: argparse.Namespace) -> int:
    from attachplan.attachments import KnowledgeBase
    from attachplan.solving import Level, SolveOptions, parse_modes

    names = ["domain.pddl", "problem.pddl"] if args.to == "pddl" else [compilers()[args.to].filename]
    inputs = [str(args.domain), str(args.problem)]

    def check_outputs(more: list[str] = []) -> None:  # noqa: B006 - read only
        """Before any work: the files written are never a link, a FIFO or one of the inputs (exit 2)."""
        if args.out is not None:
            check_dir(args.out)
            for name in names:
                check_file(Path(args.out) / name, inputs + more)

    check_outputs()
    task = _load_task(args.domain, args.problem)
    if args.to == "pddl":
        from attachplan.compile_pddl import compile_pddl, refuse_unsupported

        refuse_unsupported(task)
        modes = parse_modes(["pre", *args.mode], task)
        others = sorted(c for c, lv in modes.items() if lv is not Level.PRE)
        if others:
            raise UsageError(f"--to pddl precomputes every check (pre); {', '.join(others)} asked for another level")
        functions = _bind(task, args.attachments)
        check_outputs(_module_files(functions))
        kb = KnowledgeBase(task, functions)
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
    functions = _bind(task, args.attachments)
    check_outputs(_module_files(functions))
    kb = KnowledgeBase(task, functions)
    text = str(compile_text(task, kb, options))
    if not text.endswith("\n"):
        text += "\n"
    if args.out is not None:
        write_file(Path(args.out) / filename, text)
    else:
        sys.stdout.write(text)
    return errors.EXIT_OK


def add_parser(sub: Any) -> None:
    """The ``compile`` command's arguments."""
    c = _command_parser(
        sub, "compile", cmd_compile,
        help="print the compiled planning problem (asp, up or classical pddl)",
        description="Print the problem as the backends see it: --to asp (the clingo program), --to up (the "
        "unified-planning problem), or --to pddl (pure checks precomputed into static predicates: a classical "
        "domain and problem any PDDL planner can solve; stdout carries the domain, then the problem).",
        epilog="exit codes: 0 compiled, 2 bad input or unsupported (state-dependent checks, constraints for "
        "pddl), 3 a check function failed",
    )
    _task_files(c)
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
