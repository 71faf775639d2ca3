"""Printing the model back to PDDL text.

:func:`domain_text` and :func:`problem_text` are the inverse of
:func:`attachplan.syntax.parse_domain` / :func:`~attachplan.syntax.parse_problem`
up to spans: parsing the printed text gives a model equal to the printed one
(the round-trip tests check this on every IPC file and on our own domains).
The output is indented for reading: a form that fits on one line stays on one
line, longer ones put their arguments on indented lines below the head.
The ``:attachments`` section and ``(:constraints (always ...))`` are printed
as docs/language.md#the-attachments-extension writes them.
"""

from __future__ import annotations

from collections.abc import Iterable

from attachplan import model as m

WIDTH = 100
"""Preferred maximum line width of the output."""

INDENT = "  "

Sexp = str | list["Sexp"]
"""An s-expression: an atom (already printed) or a list of s-expressions."""


# ---------------------------------------------------------------- public API


def domain_text(domain: m.Domain) -> str:
    """The PDDL text of a domain (with ``:attachments`` and ``:constraints``)."""
    lines = [f"(define (domain {domain.name})"]
    if domain.requirements:
        lines.append(_line(["(:requirements", *domain.requirements], closing=True))
    if domain.types:
        lines += _section(":types", _typed_list([(t.name, t.parents) for t in domain.types]))
    if domain.constants:
        lines += _section(":constants", _typed_list([(c.name, c.types) for c in domain.constants]))
    if domain.predicates:
        lines += _section(":predicates", [_decl(p.name, p.params) for p in domain.predicates])
    if domain.functions:
        lines += _section(":functions", [_decl(f.name, f.params) for f in domain.functions])
    if domain.checks:
        lines += _section(":attachments", [_check(c) for c in domain.checks])
    if domain.constraints:
        lines.append(_constraints(domain.constraints))
    for action in domain.actions:
        lines.append(_action(action))
    lines.append(")")
    return "\n".join(lines) + "\n"


def problem_text(problem: m.Problem) -> str:
    """The PDDL text of a problem."""
    lines = [f"(define (problem {problem.name})", f"{INDENT}(:domain {problem.domain_name})"]
    if problem.requirements:
        lines.append(_line(["(:requirements", *problem.requirements], closing=True))
    if problem.objects:
        lines += _section(":objects", _typed_list([(o.name, o.types) for o in problem.objects]))
    init = [atom_text(a) for a in problem.init]
    init += [f"(= {_num(fv.term)} {number_text(fv.value)})" for fv in problem.init_values]
    lines += _section(":init", init, always=True)
    lines.append(_pretty([":goal", _formula(problem.goal)], 1))
    if problem.metric is not None:
        lines.append(f"{INDENT}(:metric {problem.metric.direction} ({m.TOTAL_COST}))")
    lines.append(")")
    return "\n".join(lines) + "\n"


def formula_text(f: m.Formula) -> str:
    """One formula as a single line of PDDL."""
    return _flat(_formula(f))


def atom_text(a: m.Atom) -> str:
    """``(pred t1 ... tn)``."""
    return "(" + " ".join((a.pred, *(t.name for t in a.args))) + ")"


def number_text(value: float) -> str:
    """A number as PDDL reads it back exactly: integral values without a fraction."""
    if value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return repr(value)


# ---------------------------------------------------------------- sections


def _line(items: list[str], closing: bool = False) -> str:
    return INDENT + " ".join(items) + (")" if closing else "")


def _section(keyword: str, items: list[str], always: bool = False) -> list[str]:
    """``(:keyword item ...)``: on one line if short, else one item a line."""
    if not items and not always:
        return []
    one = f"{INDENT}({keyword}" + "".join(" " + i for i in items) + ")"
    if len(one) <= WIDTH and "\n" not in one:
        return [one]
    body = [INDENT * 2 + i.replace("\n", "\n" + INDENT * 2) for i in items]
    return [f"{INDENT}({keyword}", *body[:-1], body[-1] + ")"] if body else [f"{INDENT}({keyword})"]


def _typed_list(entries: list[tuple[str, tuple[str, ...]]]) -> list[str]:
    """Typed names grouped by type, order kept: ``a b - t``, one group a line.

    Untyped lists (every name of type ``object``) print as bare names.
    """
    if all(types == (m.OBJECT,) for _, types in entries):
        return _wrap([name for name, _ in entries], "")
    groups: list[tuple[list[str], tuple[str, ...]]] = []
    for name, types in entries:
        if groups and groups[-1][1] == types:
            groups[-1][0].append(name)
        else:
            groups.append(([name], types))
    return [line for names, types in groups for line in _wrap(names, " - " + _type_spec(types))]


def _wrap(names: list[str], suffix: str) -> list[str]:
    """Names in lines of at most about WIDTH characters, ``suffix`` (a type marker) after the last.

    A type marker types every name before it back to the previous marker, so
    breaking a group across lines does not change its meaning.
    """
    lines: list[str] = []
    current: list[str] = []
    length = 0
    for name in names:
        if current and length + 1 + len(name) > WIDTH - 8:
            lines.append(" ".join(current))
            current, length = [], 0
        current.append(name)
        length += len(name) + (1 if length else 0)
    if current:
        lines.append(" ".join(current))
    if lines:
        lines[-1] += suffix
    return lines


def _type_spec(types: tuple[str, ...]) -> str:
    return types[0] if len(types) == 1 else "(either " + " ".join(types) + ")"


def _params(params: tuple[m.Typed, ...]) -> str:
    """Parameters with their types, consecutive equal types grouped: ``?a ?b - cell``.

    Names of type ``object`` stay bare only at the end of the list.
    """
    parts: list[str] = []
    i = 0
    while i < len(params):
        j = i
        while j + 1 < len(params) and params[j + 1].types == params[i].types:
            j += 1
        names = " ".join(p.name for p in params[i : j + 1])
        last = j + 1 == len(params)
        bare = params[i].types == (m.OBJECT,) and last  # untyped names must come last
        parts.append(names if bare else f"{names} - {_type_spec(params[i].types)}")
        i = j + 1
    return " ".join(parts)


def _decl(name: str, params: tuple[m.Typed, ...]) -> str:
    ps = _params(params)
    return f"({name} {ps})" if ps else f"({name})"


def _check(c: m.CheckDecl) -> str:
    text = f"(:check {_decl(c.name, c.params)} :python \"{c.python}\""
    if c.reads is not None:
        text += " :reads (" + " ".join(c.reads) + ")"
    return text + ")"


def _constraints(constraints: tuple[m.Formula, ...]) -> str:
    always: list[Sexp] = [["always", _formula(f)] for f in constraints]
    body: Sexp = always[0] if len(always) == 1 else ["and", *always]
    return _pretty([":constraints", body], 1)


def _action(a: m.Action) -> str:
    lines = [f"{INDENT}(:action {a.name}", f"{INDENT * 2}:parameters ({_params(a.params)})"]
    pre = _pretty(_formula(a.precondition), 2).lstrip()
    lines.append(f"{INDENT * 2}:precondition {pre}")
    eff = _pretty(_effects(a.effects), 2).lstrip()
    lines.append(f"{INDENT * 2}:effect {eff})")
    return "\n".join(lines)


# ---------------------------------------------------------------- formulas and effects


def _term(t: m.Term) -> str:
    return t.name


def _formula(f: m.Formula) -> Sexp:
    if isinstance(f, m.Atom):
        return atom_text(f)
    if isinstance(f, m.Equals):
        return f"(= {_term(f.left)} {_term(f.right)})"
    if isinstance(f, m.Not):
        return ["not", _formula(f.arg)]
    if isinstance(f, m.And):
        return ["and", *(_formula(g) for g in f.args)]
    if isinstance(f, m.Or):
        return ["or", *(_formula(g) for g in f.args)]
    if isinstance(f, m.Imply):
        return ["imply", _formula(f.left), _formula(f.right)]
    if isinstance(f, m.Exists):
        return ["exists", f"({_params(f.params)})", _formula(f.body)]
    if isinstance(f, m.Forall):
        return ["forall", f"({_params(f.params)})", _formula(f.body)]
    raise TypeError(f"not a formula: {f!r}")


def _num(e: m.NumExpr) -> str:
    if isinstance(e, m.Number):
        return number_text(e.value)
    return "(" + " ".join((e.name, *(_term(t) for t in e.args))) + ")"


def _effects(effects: Iterable[m.Effect]) -> Sexp:
    """A tuple of effects as one ``(and ...)`` (the parser flattens it back)."""
    return ["and", *(_effect(e) for e in effects)]


def _inner(effects: tuple[m.Effect, ...]) -> Sexp:
    """The body of ``when``/``forall``: a single effect bare, several under ``and``."""
    return _effect(effects[0]) if len(effects) == 1 else _effects(effects)


def _effect(e: m.Effect) -> Sexp:
    if isinstance(e, m.Literal):
        return atom_text(e.atom) if e.positive else ["not", atom_text(e.atom)]
    if isinstance(e, m.When):
        return ["when", _formula(e.condition), _inner(e.effects)]
    if isinstance(e, m.ForallEffect):
        return ["forall", f"({_params(e.params)})", _inner(e.effects)]
    if isinstance(e, m.Increase):
        return f"(increase ({m.TOTAL_COST}) {_num(e.amount)})"
    raise TypeError(f"not an effect: {e!r}")


# ---------------------------------------------------------------- layout


def _flat(s: Sexp) -> str:
    if isinstance(s, str):
        return s
    return "(" + " ".join(_flat(x) for x in s) + ")"


def _pretty(s: Sexp, depth: int) -> str:
    """``s`` indented at ``depth``: flat if it fits, else head then one child a line.

    Quantifier heads keep their variable list on the head line.
    """
    pad = INDENT * depth
    flat = _flat(s)
    if isinstance(s, str) or len(pad) + len(flat) <= WIDTH:
        return pad + flat
    keep = 2 if s and s[0] in ("exists", "forall") and len(s) > 2 else 1
    head = "(" + " ".join(_flat(x) for x in s[:keep])
    rest = [_pretty(x, depth + 1) for x in s[keep:]]
    if not rest:
        return pad + head + ")"
    return pad + head + "\n" + "\n".join(rest) + ")"
