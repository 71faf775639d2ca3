"""``attachplan lsp``: the language server (pygls), wired to :mod:`.analysis`, :mod:`.features` and :mod:`.commands`.

Documents are checked when they are opened and at every change; a domain's
change checks again the open problems and plans that use it.  Check modules
are watched: every second the files the checks were bound from are looked
at (and at once on ``didSave`` or ``workspace/didChangeWatchedFiles`` of a
``.py`` file), and a change binds the checks again.  stdout is the protocol's
channel only: file descriptor 1 is moved to stderr before any check module
is imported, so that a module that prints cannot corrupt it.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import os
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, BinaryIO

from lsprotocol import types as t
from pygls.lsp.server import LanguageServer
from pygls.uris import from_fs_path

from attachplan.lsp import commands, features
from attachplan.lsp.analysis import Analysis, Analyzer, Diagnostic, Position, Settings, disk_text
from attachplan.lsp.sexp import Lines

WATCH_S = 1.0
"""How often the check modules' files are looked at."""

IDLE_S = 1.0
"""How long after the last check the server collects cyclic garbage (:meth:`AttachplanServer.collect`)."""

COMPLETION_KINDS = {
    "predicate": t.CompletionItemKind.Function, "check": t.CompletionItemKind.Method,
    "function": t.CompletionItemKind.Field, "type": t.CompletionItemKind.Class,
    "object": t.CompletionItemKind.Constant, "variable": t.CompletionItemKind.Variable,
    "action": t.CompletionItemKind.Event, "keyword": t.CompletionItemKind.Keyword,
}

LOCATION_REQUESTS: dict[str, Callable[[Analysis, Position], list[features.Location]]] = {
    t.TEXT_DOCUMENT_DEFINITION: features.definition,
    t.TEXT_DOCUMENT_DECLARATION: features.declaration,
}
"""The requests answered with places in the documents, and what finds them at the cursor."""


def uri_path(uri: str) -> str:
    """The file of a ``file:`` URI; another URI (``untitled:``) stands for itself."""
    return commands.uri_path(uri)


class AttachplanServer(LanguageServer):
    """The server's state: the analyzer, the last analysis of each open document, validation results."""

    def __init__(self) -> None:
        from attachplan import __version__

        super().__init__("attachplan", __version__)
        self.analyzer = Analyzer(self._text, Settings())
        self.analyses: dict[str, Analysis] = {}
        self.validation: dict[str, list[Diagnostic]] = {}
        self.watching: asyncio.Task[None] | None = None
        self.progress_count = 0
        self.last_check = 0.0
        self.collected = True
        self.recent: list[str] = []
        """The documents last opened, changed or asked about, most recent last (a command without 'uri')."""

    def touch(self, path: str) -> None:
        if path in self.recent:
            self.recent.remove(path)
        self.recent.append(path)

    def latest(self, kind: str) -> str | None:
        """The document of ``kind`` (``problem``, ``plan``) the author worked on last."""
        for path in reversed(self.recent):
            a = self.analyses.get(path)
            if a is not None and a.kind == kind and self._open(path) is not None:
                return path
        return None

    def default_uri(self, arg: dict[str, Any], kind: str) -> dict[str, Any]:
        if "uri" not in arg:
            path = self.latest(kind)
            if path is None:
                raise commands.CommandError(f"no 'uri' given and no {kind} open")
            arg = {**arg, "uri": path}
        return arg

    # ------------------------------------------------------------ texts and positions

    def _open(self, path: str) -> Any | None:
        for doc in list(self.workspace.text_documents.values()):
            if uri_path(doc.uri) == path:
                return doc
        return None

    def _text(self, path: str) -> str | None:
        doc = self._open(path)
        if doc is not None:
            return str(doc.source)
        return disk_text(path)

    @property
    def encoding(self) -> str:
        """The position encoding agreed with the client (``utf-16`` unless it offered another)."""
        kind = self.workspace.position_encoding
        return str(getattr(kind, "value", kind) or "utf-16")

    def _encode(self, lines: Lines, pos: Position) -> t.Position:
        line, col = pos
        text = lines.line_text(line)[:col]
        encoding = self.encoding
        if encoding.startswith("utf-8"):
            return t.Position(line, len(text.encode("utf-8")))
        if encoding.startswith("utf-32"):
            return t.Position(line, len(text))
        return t.Position(line, len(text.encode("utf-16-le")) // 2)

    def _decode(self, lines: Lines, pos: t.Position) -> Position:
        text = lines.line_text(pos.line)
        encoding = self.encoding
        if encoding.startswith("utf-32"):
            return pos.line, min(pos.character, len(text))
        unit = "utf-8" if encoding.startswith("utf-8") else "utf-16-le"
        width = 1 if unit == "utf-8" else 2
        col, used = 0, 0
        while col < len(text) and used < pos.character:
            used += len(text[col].encode(unit)) // width
            col += 1
        return pos.line, col

    def _range(self, lines: Lines, start: Position, end: Position) -> t.Range:
        return t.Range(self._encode(lines, start), self._encode(lines, end))

    def _lines_of(self, path: str) -> Lines:
        analysis = self.analyses.get(path)
        if analysis is not None:
            return analysis.outline.lines
        return Lines(self._text(path) or "")

    def location(self, loc: features.Location) -> t.Location:
        lines = self._lines_of(loc.file)
        return t.Location(from_fs_path(loc.file) or loc.file, self._range(lines, loc.start, loc.end))

    # ------------------------------------------------------------ diagnostics

    def check(self, paths: Iterable[str]) -> None:
        """Check these open documents again and publish their diagnostics."""
        for path in paths:
            if self._open(path) is None:
                continue
            enabled = gc.isenabled()
            gc.disable()  # a large problem makes tens of thousands of objects: no collection while it is checked
            try:
                analysis = self.analyzer.analyze(path)
            except Exception as exc:  # noqa: BLE001 - a bug must cost one document's diagnostics, not the server
                self.window_log_message(t.LogMessageParams(t.MessageType.Error, f"attachplan: checking {path} "
                                                           f"failed: {type(exc).__name__}: {exc}"))
                continue
            finally:
                if enabled:
                    gc.enable()
                self.last_check, self.collected = time.monotonic(), False
            self.analyses[path] = analysis
            self.publish(path)

    def collect(self) -> None:
        """Collect cyclic garbage once the author pauses, then freeze what is left (the open documents' models):
        the collections that allocations trigger later do not walk it again while the author types (on the
        largest bundled problem a full collection takes a fifth of a second on a busy 2-core machine, the check
        itself a tenth of that; experiments/bench_lsp.py)."""
        if self.collected or time.monotonic() - self.last_check < IDLE_S:
            return
        gc.unfreeze()
        gc.collect()
        gc.freeze()
        self.collected = True

    def publish(self, path: str) -> None:
        analysis = self.analyses.get(path)
        if analysis is None:
            return
        lines = analysis.outline.lines
        items = []
        for d in [*analysis.diagnostics, *self.validation.get(path, [])]:
            related = [t.DiagnosticRelatedInformation(
                t.Location(from_fs_path(r.file) or r.file, self._range(self._lines_of(r.file), r.start, r.end)),
                r.message) for r in d.related] or None
            items.append(t.Diagnostic(
                range=self._range(lines, d.start, d.end), message=d.message, source="attachplan",
                severity=t.DiagnosticSeverity.Error if d.severity == "error" else t.DiagnosticSeverity.Warning,
                related_information=related))
        doc = self._open(path)
        self.text_document_publish_diagnostics(t.PublishDiagnosticsParams(
            uri=doc.uri if doc is not None else from_fs_path(path) or path, diagnostics=items,
            version=getattr(doc, "version", None)))

    def dependents(self, domain: str) -> list[str]:
        """The open problems and plans whose domain is ``domain``."""
        return [p for p, a in self.analyses.items() if a.domain is not None and a.domain.path == domain and p != domain]

    def changed(self, path: str) -> None:
        self.touch(path)
        self.check([path])
        analysis = self.analyses.get(path)
        if analysis is not None and analysis.kind == "domain":
            self.check(self.dependents(path))

    def modules_changed(self) -> None:
        """Bind again the domains whose check module files changed; check them and what uses them."""
        stale = self.analyzer.stale_domains()
        for domain in stale:
            self.analyzer.forget(domain)
        for domain in stale:
            self.check([domain])
            self.check(self.dependents(domain))

    async def watch(self) -> None:
        while True:
            await asyncio.sleep(WATCH_S)
            try:
                self.modules_changed()
                self.collect()
            except Exception as exc:  # noqa: BLE001 - the watch goes on
                self.window_log_message(t.LogMessageParams(t.MessageType.Error, f"attachplan: watching check "
                                                           f"modules failed: {type(exc).__name__}: {exc}"))

    # ------------------------------------------------------------ settings

    def configure(self, options: Any) -> None:
        if not isinstance(options, dict):
            return
        options = options.get("attachplan", options)
        if not isinstance(options, dict):
            return
        settings = self.analyzer.settings
        if "domain" in options:
            settings.domain = options["domain"] or None
        if "attachments" in options:
            value = options["attachments"] or []
            settings.attachments = [str(v) for v in (value if isinstance(value, list) else [value])]
        self.analyzer.reset()

    # ------------------------------------------------------------ progress

    async def reporter(self, title: str) -> Callable[[str | None], None]:
        """A reporter of progress lines under ``title`` (``None`` ends it): window/workDoneProgress if the client
        has it, and every line as window/logMessage."""
        caps = self.client_capabilities.window
        token: str | None = None
        if caps is not None and caps.work_done_progress:
            self.progress_count += 1
            token = f"attachplan-{os.getpid()}-{self.progress_count}"
            try:
                await self.work_done_progress.create_async(token)
                self.work_done_progress.begin(token, t.WorkDoneProgressBegin(title=title, cancellable=False))
            except Exception:  # noqa: BLE001 - a client that refuses the token gets log messages only
                token = None

        def report(line: str | None) -> None:
            if line is None:
                if token is not None:
                    self.work_done_progress.end(token, t.WorkDoneProgressEnd(message="done"))
                return
            self.window_log_message(t.LogMessageParams(t.MessageType.Info, line))
            if token is not None:
                self.work_done_progress.report(token, t.WorkDoneProgressReport(message=line))

        return report


def build() -> AttachplanServer:
    """The server with its features and commands."""
    server = AttachplanServer()

    @server.feature(t.INITIALIZE)
    def initialize(ls: AttachplanServer, params: t.InitializeParams) -> None:
        root = params.root_uri or (params.workspace_folders[0].uri if params.workspace_folders else None)
        if root:
            ls.analyzer.settings.root = uri_path(root)
        ls.configure(params.initialization_options)

    @server.feature(t.INITIALIZED)
    async def initialized(ls: AttachplanServer, params: t.InitializedParams) -> None:
        ls.watching = asyncio.ensure_future(ls.watch())
        workspace = ls.client_capabilities.workspace
        watch = workspace.did_change_watched_files if workspace is not None else None
        if watch is not None and watch.dynamic_registration:
            # the client reports saved check modules (and domains changed outside the editor) at once
            with contextlib.suppress(Exception):
                await ls.client_register_capability_async(t.RegistrationParams([t.Registration(
                    "attachplan-watch", t.WORKSPACE_DID_CHANGE_WATCHED_FILES,
                    t.DidChangeWatchedFilesRegistrationOptions([t.FileSystemWatcher("**/*.py"),
                                                                t.FileSystemWatcher("**/*.pddl")]))]))

    @server.feature(t.TEXT_DOCUMENT_DID_OPEN)
    def did_open(ls: AttachplanServer, params: t.DidOpenTextDocumentParams) -> None:
        path = uri_path(params.text_document.uri)
        if path.endswith(".py"):
            ls.modules_changed()
            return
        ls.changed(path)

    @server.feature(t.TEXT_DOCUMENT_DID_CHANGE)
    def did_change(ls: AttachplanServer, params: t.DidChangeTextDocumentParams) -> None:
        path = uri_path(params.text_document.uri)
        if path.endswith(".py"):
            return
        ls.validation.pop(path, None)
        ls.changed(path)

    @server.feature(t.TEXT_DOCUMENT_DID_SAVE)
    def did_save(ls: AttachplanServer, params: t.DidSaveTextDocumentParams) -> None:
        path = uri_path(params.text_document.uri)
        if path.endswith(".py"):
            ls.modules_changed()
        else:
            ls.changed(path)

    @server.feature(t.TEXT_DOCUMENT_DID_CLOSE)
    def did_close(ls: AttachplanServer, params: t.DidCloseTextDocumentParams) -> None:
        path = uri_path(params.text_document.uri)
        closed = ls.analyses.pop(path, None)
        ls.validation.pop(path, None)
        if closed is not None and closed.kind == "domain":  # its problems are checked against the file again
            ls.analyzer.forget(path)
            ls.check(ls.dependents(path))
        if path in ls.recent:
            ls.recent.remove(path)
        ls.text_document_publish_diagnostics(t.PublishDiagnosticsParams(uri=params.text_document.uri, diagnostics=[]))

    @server.feature(t.WORKSPACE_DID_CHANGE_WATCHED_FILES)
    def watched(ls: AttachplanServer, params: t.DidChangeWatchedFilesParams) -> None:
        ls.modules_changed()
        for change in params.changes:
            path = uri_path(change.uri)
            if path.endswith(".pddl") and ls._open(path) is None:
                ls.analyzer.forget(path)
                ls.check(ls.dependents(path))

    @server.feature(t.WORKSPACE_DID_CHANGE_CONFIGURATION)
    def configuration(ls: AttachplanServer, params: t.DidChangeConfigurationParams) -> None:
        ls.configure(params.settings)
        ls.check(list(ls.analyses))

    def analysis(ls: AttachplanServer, uri: str) -> Analysis | None:
        path = uri_path(uri)
        ls.touch(path)
        known = ls.analyses.get(path)
        if known is None or ls._text(path) != known.text:
            with contextlib.suppress(Exception):
                ls.check([path])
            known = ls.analyses.get(path)
        return known

    @server.feature(t.TEXT_DOCUMENT_HOVER)
    def hover(ls: AttachplanServer, params: t.HoverParams) -> t.Hover | None:
        a = analysis(ls, params.text_document.uri)
        if a is None:
            return None
        lines = a.outline.lines
        plans = [x for x in ls.analyses.values() if x.kind == "plan"]
        found = features.hover(a, ls._decode(lines, params.position), plans)
        if found is None:
            return None
        return t.Hover(t.MarkupContent(t.MarkupKind.Markdown, found.markdown),
                       ls._range(lines, found.start, found.end))

    def locations(find: Callable[[Analysis, Position], list[features.Location]]) -> Callable[..., list[t.Location]]:
        """A handler of a request answered with places in the documents (``find`` at the cursor)."""

        def handler(ls: AttachplanServer, params: t.TextDocumentPositionParams) -> list[t.Location]:
            a = analysis(ls, params.text_document.uri)
            if a is None:
                return []
            return [ls.location(loc) for loc in find(a, ls._decode(a.outline.lines, params.position))]

        return handler

    for request, find in LOCATION_REQUESTS.items():
        server.feature(request)(locations(find))

    @server.feature(t.TEXT_DOCUMENT_COMPLETION, t.CompletionOptions(trigger_characters=["(", ":", "?", "-"]))
    def completion(ls: AttachplanServer, params: t.CompletionParams) -> t.CompletionList:
        a = analysis(ls, params.text_document.uri)
        if a is None:
            return t.CompletionList(is_incomplete=False, items=[])
        found = features.completion(a, ls._decode(a.outline.lines, params.position))
        return t.CompletionList(is_incomplete=False, items=[
            t.CompletionItem(c.label, kind=COMPLETION_KINDS.get(c.kind), detail=c.detail or c.kind)
            for c in found])

    @server.command("attachplan.solve")
    async def solve(ls: AttachplanServer, *args: Any) -> dict[str, Any]:
        try:
            arg = ls.default_uri(commands._argument(args), "problem")
            argv, problem, domain, out = commands.solve_command(arg, ls.analyzer)
        except commands.CommandError as exc:
            return {"error": str(exc)}
        for path in (problem, domain):
            doc = ls._open(path)
            if doc is not None and str(doc.source) != disk_text(path):
                ls.window_show_message(t.ShowMessageParams(
                    t.MessageType.Warning, f"attachplan.solve plans on the saved {path}, not on the unsaved "
                    "changes of its editor"))
        report = await ls.reporter(f"attachplan solve {Path(problem).name}")
        try:
            result = await commands.run_solve(argv, report)
        finally:
            report(None)
        if out is not None and result.plans:
            from attachplan.errors import AttachplanError
            from attachplan.outputs import check_file, write_file

            try:
                check_file(out, [problem, domain])
                write_file(out, result.plans[0])
                result.out = out
                if ls.client_capabilities.window is not None and ls.client_capabilities.window.show_document:
                    await ls.window_show_document_async(t.ShowDocumentParams(from_fs_path(out) or out))
            except AttachplanError as exc:
                result.messages.append(str(exc))
        return result.as_json()

    @server.command("attachplan.validate")
    def validate(ls: AttachplanServer, *args: Any) -> dict[str, Any]:
        try:
            arg = ls.default_uri(commands._argument(args), "plan")
            result = commands.validate(arg, ls.analyzer)
        except commands.CommandError as exc:
            return {"error": str(exc)}
        path = commands._path(arg.get("uri"), "uri")
        ls.validation[path] = result.diagnostics
        if path not in ls.analyses:
            ls.check([path])
        ls.publish(path)
        return result.as_json()

    return server


def serve(stdin: BinaryIO | None = None, stdout: BinaryIO | None = None, defaults: dict[str, Any] | None = None) \
        -> None:
    """Serve over stdio until the client exits; ``defaults`` are settings the client's may override.  fd 1
    becomes stderr; the protocol keeps a copy of it."""
    if stdout is None:
        sys.stdout.flush()
        channel = os.fdopen(os.dup(1), "wb", buffering=0)
        os.dup2(2, 1)
        sys.stdout = sys.stderr
        stdout = channel
    server = build()
    server.configure(defaults or {})
    server.start_io(stdin or sys.stdin.buffer, stdout)
