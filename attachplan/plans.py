"""Plan files: reading and writing the IPC plan format (docs/cli.md).

Sequential plans are one ``(action arg ...)`` per line, as Fast Downward and
VAL write and read them; ``;`` starts a comment (Fast Downward's trailing
``; cost = N (unit cost)`` is one), blank lines are ignored.  Parallel plans
prefix each action with its time step, ``STEP: (action arg ...)``; actions
with the same step number form one parallel step, steps are ordered by their
numbers (which need not be contiguous).  A file uses one form or the other.
Names are lower-cased, as in the PDDL model.
"""

from __future__ import annotations

import re
from pathlib import Path

from attachplan.errors import AttachplanError, PDDLSyntaxError, Span
from attachplan.model import Plan, PlanStep
from attachplan.printer import number_text

_TOKEN = re.compile(
    r"""
    (?P<ws>[ \t\r\f\v]+)
  | (?P<newline>\n)
  | (?P<comment>;[^\n]*)
  | (?P<lpar>\()
  | (?P<rpar>\))
  | (?P<step>\d+(?:\.\d+)?[ \t]*:)
  | (?P<name>[A-Za-z][A-Za-z0-9_\-]*)
  | (?P<bad>.)
    """,
    re.VERBOSE,
)


class _Reader:
    """A cursor over the tokens of a plan text, with line and column."""

    def __init__(self, text: str, file: str):
        self.text, self.file = text, file
        self.tokens: list[tuple[str, str, int, int]] = []
        line, line_start = 1, 0
        for mo in _TOKEN.finditer(text):
            kind = mo.lastgroup or "bad"
            if kind == "newline":
                line, line_start = line + 1, mo.end()
            elif kind not in ("ws", "comment"):
                self.tokens.append((kind, mo.group(), line, mo.start() - line_start + 1))
        self.pos = 0
        lines = text.splitlines() or [""]
        self.end = (len(lines), len(lines[-1]) + 1)

    def peek(self) -> tuple[str, str, int, int] | None:
        return self.tokens[self.pos] if self.pos < len(self.tokens) else None

    def next(self, expected: str) -> tuple[str, str, int, int]:
        tok = self.peek()
        if tok is None:
            raise self.error(f"unexpected end of file, expected {expected}", *self.end)
        self.pos += 1
        return tok

    def error(self, message: str, line: int, column: int) -> PDDLSyntaxError:
        return PDDLSyntaxError(message, Span(self.file, line, column), self.text)


def parse_plan(text: str, file: str = "<plan>") -> Plan:
    """Parse a sequential or parallel plan; PDDLSyntaxError with FILE:LINE:COL on bad input."""
    reader = _Reader(text, file)
    items: list[tuple[float | None, PlanStep]] = []
    while reader.peek() is not None:
        _, _, line, col = reader.tokens[reader.pos]
        step, action = _item(reader)
        if items and (items[0][0] is None) != (step is None):
            raise reader.error(
                "a plan mixes 'STEP: (action ...)' lines with unnumbered '(action ...)' lines", line, col
            )
        items.append((step, action))
    if not items or items[0][0] is None:
        return Plan.sequential([a for _, a in items])
    groups: dict[float, list[PlanStep]] = {}
    for s, a in items:
        assert s is not None
        groups.setdefault(s, []).append(a)
    return Plan(tuple(tuple(groups[s]) for s in sorted(groups)), parallel=True)


def _item(reader: _Reader) -> tuple[float | None, PlanStep]:
    """``[STEP:] (name arg ...)``."""
    kind, value, line, col = reader.next("'('")
    step: float | None = None
    if kind == "step":
        step = float(value.rstrip(" \t:"))
        kind, value, line, col = reader.next("'(' after the step number")
    if kind != "lpar":
        raise reader.error(f"unexpected '{value}', expected '(' starting an action", line, col)
    kind, value, line, col = reader.next("an action name")
    if kind != "name":
        raise reader.error(f"unexpected '{value}', expected an action name", line, col)
    name = value.lower()
    args: list[str] = []
    while True:
        kind, value, line, col = reader.next("')' closing the action")
        if kind == "rpar":
            return step, PlanStep(name, tuple(args))
        if kind != "name":
            raise reader.error(f"unexpected '{value}', expected an object name or ')'", line, col)
        args.append(value.lower())


def read_plan(path: str | Path) -> Plan:
    """Read and parse a plan file."""
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise AttachplanError(f"cannot read plan file: {exc.strerror}", Span(str(path), 0, 0)) from None
    return parse_plan(text, str(path))


def format_plan(plan: Plan, cost: float, general: bool) -> str:
    """A plan in IPC form, then ``; cost = N (unit cost)`` or ``(general cost)``.

    Parallel plans print ``STEP: (action ...)`` lines, steps numbered from 0.
    """
    if plan.parallel:
        lines = [f"{t}: {a}" for t, group in enumerate(plan.steps) for a in group]
    else:
        lines = [str(a) for a in plan.actions]
    lines.append(f"; cost = {number_text(float(cost))} ({'general' if general else 'unit'} cost)")
    return "\n".join(lines) + "\n"
