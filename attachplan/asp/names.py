"""The one two-way map between PDDL names and ASP constants.

PDDL names (already lower-cased) may contain ``-`` and other characters that
clingo identifiers cannot; every name is mapped to an identifier of the form
``[a-z][a-z0-9_]*``.  The map is injective: two PDDL names that would map to
the same identifier (``a-b`` and ``a_b``) are refused with a clear error
rather than silently merged.  All kinds of names (objects, types,
predicates, actions, checks) share the map; since every kind sits in its own
position of the encoding (``holds(p(o),T)``, ``type(t,o)``, ``occurs(a(o),T)``),
the same PDDL name used for two kinds of thing (tyreworld) is harmless.
"""

from __future__ import annotations

import re

import clingo

from attachplan.errors import UsageError

_BAD = re.compile(r"[^a-z0-9_]")
_RESERVED = frozenset({"not", "t"})
"""Identifiers a PDDL name must not become: clingo's keyword ``not``, and ``t``, the parameter of the program
parts (``#program step(t)``, ``state(t)``, ``check(t)`` and the probe's): gringo replaces the constant ``t``
by the step number throughout such a part, so an object named ``t`` in a precondition (flashfill-sat18's
character t) read another atom, and a solvable problem was "proven" unsolvable.  They get a ``_``."""


def sanitize(name: str) -> str:
    """The ASP identifier for a PDDL name (before clash checking)."""
    s = _BAD.sub("_", name.lower())
    if not s or not ("a" <= s[0] <= "z"):
        s = "n_" + s
    if s in _RESERVED:
        s = s + "_"
    return s


class NameMap:
    """PDDL name <-> ASP identifier, injective; refuses clashes."""

    def __init__(self) -> None:
        self._to_asp: dict[str, str] = {}
        self._to_pddl: dict[str, str] = {}
        self._const: dict[str, clingo.Symbol] = {}
        """PDDL name -> its constant symbol, built once: building a symbol is a call through clingo's C API,
        and a program's facts use each object thousands of times."""

    def add(self, name: str) -> str:
        """Register ``name`` and return its identifier (UsageError on a clash)."""
        known = self._to_asp.get(name)
        if known is not None:
            return known
        ident = sanitize(name)
        other = self._to_pddl.get(ident)
        if other is not None and other != name:
            raise UsageError(
                f"the names '{other}' and '{name}' both map to the ASP constant '{ident}'; "
                "rename one of them for the asp backend (or use --backend search)"
            )
        self._to_asp[name] = ident
        self._to_pddl[ident] = name
        return ident

    def asp(self, name: str) -> str:
        """The identifier of a registered name (KeyError if unknown)."""
        return self._to_asp[name]

    def pddl(self, ident: str) -> str:
        """The PDDL name of an identifier (KeyError if unknown)."""
        return self._to_pddl[ident]

    def const(self, name: str) -> clingo.Symbol:
        """The constant symbol of a registered name (KeyError if unknown)."""
        sym = self._const.get(name)
        if sym is None:
            sym = self._const[name] = clingo.Function(self._to_asp[name])
        return sym

    def term(self, name: str, args: tuple[str, ...] | list[str]) -> clingo.Symbol:
        """The clingo symbol ``name(args)`` (a constant when there are no args)."""
        if not args:
            return self.const(name)
        return clingo.Function(self._to_asp[name], [self.const(a) for a in args])

    def decode(self, sym: clingo.Symbol) -> tuple[str, tuple[str, ...]]:
        """``name(args)`` symbol -> (PDDL name, PDDL argument names)."""
        return self.pddl(sym.name), tuple(self.pddl(a.name) for a in sym.arguments)

    def __len__(self) -> int:
        return len(self._to_asp)
