"""``attachplan lsp`` driven as an editor drives it: a real LSP client (pygls's) over the server's stdio (issue 32).

Each test starts ``python -m attachplan lsp`` and talks to it over JSON-RPC:
diagnostics with their ranges as a domain is opened, broken and fixed;
binding errors on the ``:python`` string and their refresh when the check
module is saved; hover, definition and completion on the bundled legged
domain; a problem checked against its domain; ``attachplan.solve`` on legged
p01 (the plan validated again with attachplan's validator) and
``attachplan.validate`` with the failing step on its line.  Waits have a
generous cap so that a broken server fails the test instead of hanging it;
no figure is timed.
"""

from __future__ import annotations

import asyncio
import os
import shutil
import subprocess
import sys
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

import pytest
from conftest import ROOT

pytest.importorskip("pygls")
from lsprotocol import types as t  # noqa: E402
from pygls.lsp.client import LanguageClient  # noqa: E402
from pygls.uris import from_fs_path  # noqa: E402

LEGGED = ROOT / "pddl" / "legged"
CAP = 60.0
"""Seconds a wait may take before the test fails as hung (never a measured figure)."""


class Editor:
    """A client session: open, change, save documents; the last diagnostics of each; requests."""

    def __init__(self, client: LanguageClient):
        self.client = client
        self.diagnostics: dict[str, list[t.Diagnostic]] = {}
        self.versions: dict[str, int] = {}
        self.logs: list[str] = []
        self.progress: list[Any] = []
        self._changed = asyncio.Condition()

    async def note(self, params: t.PublishDiagnosticsParams) -> None:
        async with self._changed:
            self.diagnostics[params.uri] = list(params.diagnostics)
            self._changed.notify_all()

    async def until(self, uri: str, ok: Callable[[list[t.Diagnostic]], bool]) -> list[t.Diagnostic]:
        async def wait() -> list[t.Diagnostic]:
            async with self._changed:
                await self._changed.wait_for(lambda: uri in self.diagnostics and ok(self.diagnostics[uri]))
                return self.diagnostics[uri]

        return await asyncio.wait_for(wait(), CAP)

    def open(self, path: Path, text: str | None = None) -> str:
        uri = from_fs_path(str(path)) or str(path)
        self.versions[uri] = 1
        self.diagnostics.pop(uri, None)
        self.client.text_document_did_open(t.DidOpenTextDocumentParams(t.TextDocumentItem(
            uri=uri, language_id="pddl", version=1, text=path.read_text() if text is None else text)))
        return uri

    def change(self, uri: str, text: str) -> None:
        self.versions[uri] += 1
        self.diagnostics.pop(uri, None)
        self.client.text_document_did_change(t.DidChangeTextDocumentParams(
            text_document=t.VersionedTextDocumentIdentifier(version=self.versions[uri], uri=uri),
            content_changes=[t.TextDocumentContentChangeWholeDocument(text=text)]))

    def saved(self, path: Path) -> None:
        self.client.text_document_did_save(t.DidSaveTextDocumentParams(
            t.TextDocumentIdentifier(from_fs_path(str(path)) or str(path))))

    async def hover(self, uri: str, line: int, col: int) -> t.Hover | None:
        return await self.client.text_document_hover_async(
            t.HoverParams(t.TextDocumentIdentifier(uri), t.Position(line, col)))

    async def definition(self, uri: str, line: int, col: int) -> list[t.Location]:
        return _locations(await self.client.text_document_definition_async(
            t.DefinitionParams(t.TextDocumentIdentifier(uri), t.Position(line, col))))

    async def declaration(self, uri: str, line: int, col: int) -> list[t.Location]:
        return _locations(await self.client.text_document_declaration_async(
            t.DeclarationParams(t.TextDocumentIdentifier(uri), t.Position(line, col))))

    async def completion(self, uri: str, line: int, col: int) -> list[t.CompletionItem]:
        found = await self.client.text_document_completion_async(
            t.CompletionParams(t.TextDocumentIdentifier(uri), t.Position(line, col)))
        if found is None:
            return []
        return list(found.items) if isinstance(found, t.CompletionList) else list(found)

    async def command(self, name: str, argument: Any) -> Any:
        return await asyncio.wait_for(self.client.workspace_execute_command_async(
            t.ExecuteCommandParams(name, [argument])), 4 * CAP)


def session(scenario: Callable[[Editor], Awaitable[None]], cwd: Path = ROOT) -> None:
    """Start the server, initialise it as an editor would, run ``scenario``, shut it down."""

    async def main() -> None:
        client = LanguageClient("attachplan-tests", "1")
        editor = Editor(client)

        async def note(params: t.PublishDiagnosticsParams) -> None:
            await editor.note(params)

        client.feature(t.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)(note)
        client.feature(t.WINDOW_LOG_MESSAGE)(lambda params: editor.logs.append(params.message))
        client.feature(t.WINDOW_SHOW_MESSAGE)(lambda params: editor.logs.append(params.message))
        client.feature(t.WINDOW_WORK_DONE_PROGRESS_CREATE)(lambda params: None)
        client.feature(t.PROGRESS)(lambda params: editor.progress.append(params.value))
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        await client.start_io(sys.executable, "-m", "attachplan", "lsp", cwd=str(cwd), env=env)
        try:
            await asyncio.wait_for(client.initialize_async(t.InitializeParams(
                capabilities=t.ClientCapabilities(window=t.WindowClientCapabilities(work_done_progress=True)),
                root_uri=from_fs_path(str(cwd)))), CAP)
            client.initialized(t.InitializedParams())
            await scenario(editor)
        finally:
            await asyncio.wait_for(client.shutdown_async(None), CAP)
            client.exit(None)
            await asyncio.wait_for(client.stop(), CAP)

    asyncio.run(main())


def _locations(found: Any) -> list[t.Location]:
    """A definition or declaration answer (none, one location, or a list) as a list."""
    if found is None:
        return []
    return [found] if isinstance(found, t.Location) else list(found)


def _where(text: str, needle: str, after: str = "") -> tuple[int, int]:
    """0-based (line, column) of ``needle`` (its first occurrence after ``after``)."""
    offset = text.index(needle, text.index(after) if after else 0)
    line = text.count("\n", 0, offset)
    return line, offset - (text.rfind("\n", 0, offset) + 1)


def _copy_legged(tmp_path: Path) -> Path:
    folder = tmp_path / "legged"
    folder.mkdir()
    for name in ("domain.pddl", "p01.pddl"):
        shutil.copy(LEGGED / name, folder / name)
    shutil.copy(ROOT / "domains" / "legged.py", folder / "legged.py")  # found beside the domain first
    return folder


# ---------------------------------------------------------------- diagnostics


def test_a_known_error_has_its_range_and_clears_when_fixed(tmp_path: Path) -> None:
    folder = _copy_legged(tmp_path)
    good = (folder / "domain.pddl").read_text()
    bad = good.replace("(not (occupied ?c))", "(not (ocupied ?c))", 1)

    async def scenario(editor: Editor) -> None:
        uri = editor.open(folder / "domain.pddl", bad)
        found = await editor.until(uri, lambda ds: any(d.severity == t.DiagnosticSeverity.Error for d in ds))
        [error] = [d for d in found if d.severity == t.DiagnosticSeverity.Error]
        assert error.message == "undeclared predicate or check 'ocupied'"
        line, col = _where(bad, "ocupied")
        assert (error.range.start.line, error.range.start.character) == (line, col)
        assert (error.range.end.line, error.range.end.character) == (line, col + len("ocupied"))
        editor.change(uri, good)
        assert await editor.until(uri, lambda ds: True) == []

    session(scenario)


def test_a_syntax_error_is_a_diagnostic_and_the_server_goes_on(tmp_path: Path) -> None:
    folder = _copy_legged(tmp_path)
    good = (folder / "domain.pddl").read_text()

    async def scenario(editor: Editor) -> None:
        uri = editor.open(folder / "domain.pddl", good)
        assert await editor.until(uri, lambda ds: True) == []
        for broken in ("", "(define", good.replace("(:action lift", "(:action lift )) (", 1), "\x00((((", good[:-40]):
            editor.change(uri, broken)
            found = await editor.until(uri, lambda ds: True)
            assert [d.severity for d in found] == [t.DiagnosticSeverity.Error], broken[:40]
        editor.change(uri, good)
        assert await editor.until(uri, lambda ds: True) == []
        line, col = _where(good, "reachable ?l ?c ?m")
        hover = await editor.hover(uri, line, col + 1)
        assert hover is not None and "legged:reachable" in str(hover.contents)

    session(scenario)


def test_binding_errors_sit_on_the_python_string_and_follow_the_module_when_saved(tmp_path: Path) -> None:
    folder = _copy_legged(tmp_path)
    module = folder / "legged.py"
    source = module.read_text()
    module.write_text(source.replace("@check\ndef balanced(", "def balanced(", 1))  # no longer a check
    text = (folder / "domain.pddl").read_text()

    async def scenario(editor: Editor) -> None:
        uri = editor.open(folder / "domain.pddl")
        found = await editor.until(uri, lambda ds: len(ds) > 0)
        [error] = found
        assert "'legged:balanced' is not registered with @attachplan.check" in error.message
        line, col = _where(text, '"legged:balanced"')
        assert (error.range.start.line, error.range.start.character) == (line, col)
        assert error.range.end.character == col + len('"legged:balanced"')
        # the author fixes the module and saves it; it prints when imported, which must not reach the protocol
        module.write_text(source + '\nprint("legged.py imported")\n')
        editor.saved(module)
        assert await editor.until(uri, lambda ds: ds == []) == []

    session(scenario)


def test_a_problem_is_checked_against_the_domain_beside_it(tmp_path: Path) -> None:
    folder = _copy_legged(tmp_path)
    problem = (folder / "p01.pddl").read_text()
    bad = problem.replace("(cm-at c3_3)", "(cm-at lf)", 1)  # lf is a leg, cm-at takes a cell
    domain = (folder / "domain.pddl").read_text()

    async def scenario(editor: Editor) -> None:
        uri = editor.open(folder / "p01.pddl", bad)
        [error] = await editor.until(uri, lambda ds: len(ds) > 0)
        assert "object 'lf' of type leg does not fit parameter ?c - cell of predicate 'cm-at'" == error.message
        line, col = _where(bad, "lf)", "(cm-at")
        assert (error.range.start.line, error.range.start.character, error.range.end.character) == \
            (line, col, col + 2)
        editor.change(uri, problem)
        assert await editor.until(uri, lambda ds: True) == []
        # the domain opened and broken in the editor (unsaved): the problem says so on its (:domain legged)
        duri = editor.open(folder / "domain.pddl", domain.replace("(:types leg cell)", "(:types leg)", 1))
        await editor.until(duri, lambda ds: len(ds) > 0)
        [error] = await editor.until(uri, lambda ds: len(ds) > 0)
        assert "has an error: undeclared type 'cell'" in error.message
        line, col = _where(problem, "legged", "(:domain")
        assert (error.range.start.line, error.range.start.character) == (line, col)
        assert error.related_information and error.related_information[0].location.uri == duri

    session(scenario)


# ---------------------------------------------------------------- hover, definition, completion


def test_hover_and_definition_on_the_bundled_legged_domain() -> None:
    path = LEGGED / "domain.pddl"
    text = path.read_text()
    module = (ROOT / "domains" / "legged.py").read_text().split("\n")
    reachable_line = module.index("def reachable(world: World, leg: str, foot: str, cm: str) -> bool:")
    balanced_line = next(i for i, x in enumerate(module) if x.startswith("def balanced("))

    async def scenario(editor: Editor) -> None:
        uri = editor.open(path)
        assert await editor.until(uri, lambda ds: True) == []
        line, col = _where(text, "reachable ?l ?c ?m")  # the check atom in place's precondition
        hover = await editor.hover(uri, line, col + 2)
        assert hover is not None
        shown = hover.contents.value  # type: ignore[union-attr]
        for part in ("**check**", "pure", '"legged:reachable"',
                     "reachable(world: World, leg: str, foot: str, cm: str) -> bool",
                     "domains/legged.py:" + str(reachable_line + 1), ".batch form: `reachable_many`",
                     "used in action place, action move-cm"):
            assert part in shown, part
        [loc] = await editor.definition(uri, line, col + 2)
        assert Path(loc.uri.removeprefix("file://")) == ROOT / "domains" / "legged.py"
        assert (loc.range.start.line, loc.range.start.character) == (reachable_line, len("def "))
        line, col = _where(text, 'legged:balanced"')  # the :python string
        [loc] = await editor.definition(uri, line, col + 3)
        assert loc.range.start.line == balanced_line
        [loc] = await editor.declaration(uri, line, col + 3)  # the check's declaration, not its Python
        assert loc.uri == uri and loc.range.start == t.Position(*_where(text, "balanced", "(:check"))
        hover = await editor.hover(uri, line, col + 3)
        assert hover is not None and "state-dependent" in hover.contents.value  # type: ignore[union-attr]
        assert "`leg-at`, `on-ground`, `cm-at`" in hover.contents.value  # type: ignore[union-attr]
        line, col = _where(text, "occupied ?c)", ":action place")
        hover = await editor.hover(uri, line, col)
        assert hover is not None and "static" in hover.contents.value  # type: ignore[union-attr]
        [loc] = await editor.definition(uri, line, col)  # a predicate's use -> its declaration
        assert (loc.range.start.line, loc.range.start.character) == _where(text, "occupied ?c - cell")
        line, col = _where(text, "leg-at ?l ?c", ":action lift")
        hover = await editor.hover(uri, line, col)
        assert hover is not None and "fluent: changed by `lift`, `place`" in hover.contents.value  # type: ignore
        line, col = _where(text, "place", "(:action place")
        hover = await editor.hover(uri, line, col)
        assert hover is not None
        for part in ("**action** `(place ?l - leg ?c ?m - cell)`", "uses the check(s) `reachable`"):
            assert part in hover.contents.value, part  # type: ignore[union-attr]
        line, col = _where(text, "cell", ":action lift")  # a type's use -> (:types leg cell)
        [loc] = await editor.definition(uri, line, col)
        assert (loc.range.start.line, loc.range.start.character) == _where(text, "cell", "(:types")
        problem = LEGGED / "p01.pddl"
        ptext = problem.read_text()
        puri = editor.open(problem)
        assert await editor.until(puri, lambda ds: True) == []
        line, col = _where(ptext, "c3_3", "(:init")  # an object's use -> its declaration in :objects
        [loc] = await editor.definition(puri, line, col)
        assert loc.uri == puri and loc.range.start == t.Position(*_where(ptext, "c3_3"))
        line, col = _where(ptext, "cm-at", "(:goal")  # a predicate in the problem -> the domain
        [loc] = await editor.definition(puri, line, col)
        assert loc.uri == uri and loc.range.start == t.Position(*_where(text, "cm-at ?c - cell"))

    session(scenario)


def test_completion_offers_what_the_grammar_allows_there() -> None:
    path = LEGGED / "domain.pddl"
    text = path.read_text()
    typing = text.replace("(cm-at ?m) (near ?c ?m)", "(cm-at ?m) (re (near ?c ?m)", 1)  # half-written: no parse

    async def scenario(editor: Editor) -> None:
        uri = editor.open(path)
        assert await editor.until(uri, lambda ds: True) == []
        editor.change(uri, typing)
        await editor.until(uri, lambda ds: len(ds) > 0)
        line, col = _where(typing, "(re (near")
        items = {i.label: i for i in await editor.completion(uri, line, col + 3)}  # after "(re"
        for name in ("leg-at", "on-ground", "cm-at", "occupied", "adjacent", "near", "goal-cell"):
            assert items[name].kind == t.CompletionItemKind.Function, name
        assert items["reachable"].kind == items["balanced"].kind == t.CompletionItemKind.Method
        assert "check, pure: legged:reachable" in (items["reachable"].detail or "")
        assert {"and", "or", "not", "forall", "exists", "imply"} <= set(items)
        line, col = _where(typing, "?c ?m)", "(re (near")  # an argument: the action's parameters
        labels = {i.label for i in await editor.completion(uri, line, col)}
        assert {"?l", "?c", "?m"} <= labels and "reachable" not in labels
        effect = _where(typing, "(on-ground ?l) (leg-at ?l ?c)))", ":effect (and (on-ground")
        labels = {i.label for i in await editor.completion(uri, effect[0], effect[1] + 1)}
        assert "on-ground" in labels and "reachable" not in labels and "balanced" not in labels  # never in effects
        line, col = _where(typing, "leg ?c - cell)", "(:action lift")
        labels = {i.label for i in await editor.completion(uri, line, col)}  # after '-': a type
        assert labels == {"leg", "cell", "object"}

    session(scenario)


# ---------------------------------------------------------------- commands


def test_solve_on_legged_p01_returns_a_valid_plan(tmp_path: Path) -> None:
    problem = LEGGED / "p01.pddl"
    out = tmp_path / "p01.plan"

    async def scenario(editor: Editor) -> None:
        uri = editor.open(problem)
        await editor.until(uri, lambda ds: True)
        result = await editor.command("attachplan.solve", {"uri": uri, "backend": "asp", "mode": ["int"],
                                                            "out": str(out)})
        assert result["exitCode"] == 0 and result["status"] == "solved", result
        assert result["plan"].endswith("; cost = 3 (unit cost)\n")
        assert out.read_text() == result["plans"][0]
        assert any("horizon" in line for line in editor.logs)  # progress lines came as they were written
        kinds = [v["kind"] for v in editor.progress]  # window/workDoneProgress: begin, a report a line, end
        assert kinds[0] == "begin" and kinds[-1] == "end" and "report" in kinds
        bad = await editor.command("attachplan.solve", {"mode": ["balanced=pre"]})  # the problem worked on last
        assert bad["exitCode"] == 2 and any("pre" in m for m in bad["messages"])

    session(scenario)
    checked = subprocess.run([sys.executable, "-m", "attachplan", "validate", str(LEGGED / "domain.pddl"),
                              str(problem), str(out)], capture_output=True, text=True, cwd=ROOT)
    assert checked.returncode == 0 and "Plan valid" in checked.stdout, checked.stdout + checked.stderr


def test_validate_puts_the_failing_step_on_its_line(tmp_path: Path) -> None:
    folder = _copy_legged(tmp_path)
    plan = folder / "p01.plan"
    good = (LEGGED / "p01.plan").read_text()
    plan.write_text(good)
    steps = [x for x in good.split("\n") if x.startswith("(")]
    # the CM moves before the lifted leg is placed again: the last step's state is not balanced
    bad = "\n".join([steps[0], steps[2], steps[1]]) + "\n"

    async def scenario(editor: Editor) -> None:
        uri = editor.open(plan)
        await editor.until(uri, lambda ds: True)
        result = await editor.command("attachplan.validate", {"uri": uri})
        assert result["valid"] is True and "Plan valid" in result["report"]
        line, col = _where(good, "place")  # a plan's action: hover and definition reach the domain
        hover = await editor.hover(uri, line, col + 1)
        assert hover is not None and "**action** `(place ?l - leg ?c ?m - cell)`" in hover.contents.value  # type: ignore
        assert f"used in the open plan(s) p01.plan (line {line + 1})" in hover.contents.value  # type: ignore
        [loc] = await editor.definition(uri, line, col + 1)
        domain = (folder / "domain.pddl").read_text()
        assert loc.uri.endswith("/legged/domain.pddl") and loc.range.start == t.Position(
            *_where(domain, "place", "(:action place"))
        editor.change(uri, bad)
        assert await editor.until(uri, lambda ds: True) == []
        result = await editor.command("attachplan.validate", uri)
        assert result["valid"] is False, result
        [error] = await editor.until(uri, lambda ds: len(ds) > 0)
        failing = int(result["report"].split("state S")[1].split(":")[0].split(" ")[0])  # "... in state S2 ..."
        assert error.range.start.line == failing - 1  # S_k comes after the k-th step
        assert error.message.startswith(result["report"].split("\n")[3])

    session(scenario)


def test_without_pygls_the_command_says_what_to_install(tmp_path: Path) -> None:
    blocker = tmp_path / "sitecustomize.py"
    blocker.write_text("import sys\nsys.modules['pygls'] = None\n")  # an import of pygls now fails
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}"}
    run = subprocess.run([sys.executable, "-m", "attachplan", "lsp"], capture_output=True, text=True, env=env,
                         cwd=ROOT, stdin=subprocess.DEVNULL)
    assert run.returncode == 2
    assert 'pip install "attachplan[lsp]"' in run.stderr and "Traceback" not in run.stderr


# ---------------------------------------------------------------- any text


_TEXTS = {name: (LEGGED / name).read_text() for name in ("domain.pddl", "p01.pddl", "p01.plan")}
_PIECES = ["(", ")", "?", ":", "-", '"', ";", " x", "\n", "é", "(either", ":check", "(and", "(:action", ":effect"]


@pytest.mark.parametrize("name", sorted(_TEXTS))
def test_any_edit_gives_diagnostics_and_answers_never_an_exception(name: str) -> None:
    """Random edits of the legged domain, problem and plan (deletions, stray parentheses, quotes, keywords,
    moved text): checking gives diagnostics, and hover, definition, declaration and completion anywhere in the
    text answer, in process (the features the server calls, without the protocol)."""
    import random

    from attachplan.lsp import features
    from attachplan.lsp.analysis import Analyzer, disk_text

    edited: dict[str, str] = {}
    analyzer = Analyzer(lambda p: edited.get(p, disk_text(p)))
    rng = random.Random(name)
    path = str(LEGGED / name)
    for _ in range(150 if name == "domain.pddl" else 50):  # the problem is 44 KB: 20 ms a check
        text = _TEXTS[name]
        for _ in range(rng.randint(1, 4)):
            i = rng.randrange(len(text) + 1)
            j = min(len(text), i + rng.randint(0, 30))
            roll = rng.random()
            if roll < 0.4:
                text = text[:i] + text[j:]
            elif roll < 0.7:
                text = text[:i] + rng.choice(_PIECES) + text[i:]
            else:
                text = text[:i] + text[j:j + 20] + text[i:]
        edited[path] = text
        analysis = analyzer.analyze(path, text)
        assert all(d.severity in ("error", "warning") and d.message for d in analysis.diagnostics)
        for _ in range(4):
            pos = analysis.outline.lines.position(rng.randrange(len(text) + 1))
            features.hover(analysis, pos)
            features.definition(analysis, pos)
            features.declaration(analysis, pos)
            features.completion(analysis, pos)


# ---------------------------------------------------------------- the same diagnostics as attachplan check

DEPOT = """\
(define (domain depot)
  (:requirements :typing :attachments)
  (:types place)
  (:predicates (at ?p - place) (road ?a ?b - place))
  (:attachments
    (:check (clear ?a ?b - place) :python "drone:clear"))
  (:action fly
    :parameters (?a ?b - place)
    :precondition (and (at ?a) (road ?a ?b) (clear ?a ?b))
    :effect (and (not (at ?a)) (at ?b))))
"""
DEPOT_PROBLEM = """\
(define (problem depot-1) (:domain depot)
  (:objects depot hub cust - place)
  (:init (at depot) (road depot hub) (road hub cust))
  (:goal (at cust)))
"""
DRONE = "from attachplan import check\n\n\n@check\ndef clear(world, a, b):\n    return True\n"

CASES = {
    "undeclared predicate": (DEPOT.replace("(road ?a ?b) (clear", "(rode ?a ?b) (clear"), DRONE, None),
    "module not found": (DEPOT.replace('"drone:clear"', '"dron:clear"'), DRONE, None),
    "function missing": (DEPOT, DRONE.replace("def clear", "def clean"), None),
    "not a check": (DEPOT, DRONE.replace("@check\n", ""), None),
    "signature": (DEPOT, DRONE.replace("(world, a, b)", "(world, a)"), None),
    "warnings": (DEPOT.replace(":attachments)", ":attachment)").replace(
        "(:check (clear", "(:check (spare ?a - place) :python \"drone:clear\")\n    (:check (clear"), DRONE, None),
    "problem type": (DEPOT, DRONE, DEPOT_PROBLEM.replace("(road hub cust)", "(road hub (cust))")),
    "problem object": (DEPOT, DRONE, DEPOT_PROBLEM.replace("(:goal (at cust))", "(:goal (at nowhere))")),
    "problem warning": (DEPOT, DRONE, DEPOT_PROBLEM.replace("(:domain depot)", "(:domain depo)")),
}


def _command_line(stderr: str, file: str) -> list[tuple[int, int, str, str]]:
    """``FILE:LINE:COL: error|warning: MESSAGE`` lines of ``file`` in the command's stderr."""
    import re

    found = []
    for mo in re.finditer(rf"^{re.escape(file)}:(\d+):(\d+): (error|warning): (.*)$", stderr, flags=re.M):
        found.append((int(mo.group(1)) - 1, int(mo.group(2)) - 1, mo.group(3), mo.group(4)))
    return sorted(found)


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_diagnostics_are_those_of_attachplan_check(case: str, tmp_path: Path) -> None:
    """Each error and warning ``attachplan check`` prints for the file is a diagnostic at its position, with its
    message (in process: the analysis the server publishes)."""
    from attachplan.lsp.analysis import Analyzer

    domain, module, problem = CASES[case]
    (tmp_path / "domain.pddl").write_text(domain)
    (tmp_path / "drone.py").write_text(module)
    args = [str(tmp_path / "domain.pddl")]
    target = tmp_path / "domain.pddl"
    if problem is not None:
        (tmp_path / "p01.pddl").write_text(problem)
        args.append(str(tmp_path / "p01.pddl"))
        target = tmp_path / "p01.pddl"
    run = subprocess.run([sys.executable, "-m", "attachplan", "check", *args, "--no-cross-check"],
                         capture_output=True, text=True, cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(ROOT)})
    expected = _command_line(run.stderr, str(target))
    assert expected, run.stderr
    analysis = Analyzer().analyze(str(target))
    got = sorted((d.start[0], d.start[1], d.severity, d.message) for d in analysis.diagnostics)
    assert got == expected


def test_a_problem_finds_its_domain_by_setting_or_by_name(tmp_path: Path) -> None:
    """No domain.pddl beside the problem: the ``domain`` setting names it, else a .pddl file beside it that
    defines the domain of ``(:domain NAME)``, else a warning on that name says where it looked."""
    from attachplan.lsp.analysis import Analyzer, Settings

    problem = tmp_path / "p01.pddl"
    shutil.copy(LEGGED / "p01.pddl", problem)
    alone = Analyzer().analyze(str(problem))
    [warning] = alone.diagnostics
    assert warning.severity == "warning" and "no domain to check this problem against" in warning.message
    assert alone.outline.lines.line_text(warning.start[0])[warning.start[1]:warning.end[1]] == "legged"
    by_setting = Analyzer(settings=Settings(domain="domain.pddl", root=str(LEGGED))).analyze(str(problem))
    assert by_setting.diagnostics == [] and by_setting.task is not None
    shutil.copy(LEGGED / "domain.pddl", tmp_path / "legs.pddl")
    by_name = Analyzer().analyze(str(problem))
    assert by_name.diagnostics == [] and by_name.domain is not None and by_name.domain.path.endswith("legs.pddl")
