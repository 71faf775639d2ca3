"""``attachplan lsp``: the language server over stdio (docs/editor.md); needs the ``lsp`` extra."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from attachplan import errors
from attachplan.cli.common import _attachments_option, _command_parser
from attachplan.errors import UsageError

INSTALL = 'pip install "attachplan[lsp]"'
"""The command that installs the server's dependencies (pygls, lsprotocol)."""


def cmd_lsp(args: argparse.Namespace) -> int:
    try:
        import lsprotocol  # noqa: F401 - only whether it is there
        import pygls  # noqa: F401
    except ImportError as exc:
        raise UsageError(f"attachplan lsp needs pygls and lsprotocol, which are not installed ({exc}); install "
                         f"them with: {INSTALL}  (in a checkout: pip install -e \".[lsp]\")") from None
    from attachplan.lsp.server import serve

    options: dict[str, Any] = {}  # paths of the command line are the working directory's, not the workspace's
    if args.domain is not None:
        options["domain"] = str(Path(args.domain).resolve())
    if args.attachments:
        options["attachments"] = [str(Path(d).resolve()) for d in args.attachments]
    serve(defaults=options)
    return errors.EXIT_OK


def add_parser(sub: Any) -> None:
    """The ``lsp`` command's arguments."""
    p = _command_parser(
        sub, "lsp", cmd_lsp,
        help="the language server for editors (stdio; needs the lsp extra)",
        description="Run the language server of docs/editor.md on stdin/stdout: diagnostics as you type, hover, "
        "go to definition, completion, and the commands attachplan.solve and attachplan.validate. An editor "
        "starts it; settings sent by the editor override the options below.",
        epilog=f"exit codes: 0 the client ended the session, 2 bad usage or pygls missing ({INSTALL})",
    )
    p.add_argument("--stdio", action="store_true",
                   help="talk over stdin/stdout (the only transport, and the default; accepted because many "
                   "clients pass it)")
    p.add_argument("--domain", metavar="FILE", default=None,
                   help="the domain of problems that have no domain.pddl beside them (default: none; the "
                   "attachplan.domain setting)")
    _attachments_option(p)
