"""Refutations: false check values that name the part of their input responsible (docs/api.md#refutations).

A check may return a :class:`Refuted` instead of ``False``.  It is falsy, so
code that tests the value as a bool reads it as ``False``; attachplan keeps
what it names and learns from it:

- a **state-dependent** check names read atoms true in the state
  (``atoms``) and, optionally, read atoms false in it (``absent``): every
  reachable state that contains all of ``atoms`` and none of ``absent`` is
  false for the same arguments;
- a **pure** check names argument positions (``args``): every instance that
  agrees with this one on those positions is false (``args=()``: every
  instance).

:class:`Nogood` is the one place where a false state-dependent instance
becomes what the planners learn: the clause literals of the asp propagator
(``int``) and of ``repl`` on asp, and the state test by which the knowledge
base answers, without calling the check, for every state a refutation covers
(the lazy search's pruning and ``repl`` on the search backend read K).
Without a refutation, the nogood is the exact read state (shortened by
at-most-one groups where the caller has them).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from attachplan import model as m

Shorten = Callable[[frozenset[m.GroundAtom], Mapping[m.GroundAtom, int]], list[int]]
"""(true read atoms S, read atom -> literal) -> the literals of 'the read state is S' (groups.Shortener)."""


def _atoms(value: Iterable[Any] | None) -> frozenset[m.GroundAtom] | None:
    if value is None:
        return None
    out = set()
    for a in value:
        if not isinstance(a, (tuple, list)) or not a or not all(isinstance(x, str) for x in a):
            raise TypeError(f"Refuted: an atom must be a tuple of str such as ('leg-at', 'lf', 'c3'), not {a!r}")
        out.add(tuple(a))
    return frozenset(out)


class Refuted:
    """A false check value with its reason (see the module docstring); always falsy.

    ``Refuted(atoms=[("leg-at", "lf", "c2_4"), ("cm-at", "c3_3")], absent=[("on-ground", "lh")])``
    for a state-dependent check, ``Refuted(args=(0, 2))`` for a pure one.
    """

    __slots__ = ("atoms", "absent", "args")

    atoms: frozenset[m.GroundAtom] | None
    absent: frozenset[m.GroundAtom]
    args: tuple[int, ...] | None

    def __init__(
        self,
        *,
        atoms: Iterable[Any] | None = None,
        absent: Iterable[Any] = (),
        args: Iterable[int] | None = None,
    ):
        found = _atoms(atoms)
        missing = _atoms(absent) or frozenset()
        if args is not None and (found is not None or missing):
            raise TypeError("Refuted: give atoms= (a state-dependent check) or args= (a pure check), not both")
        if args is None and found is None:
            if missing:
                raise TypeError("Refuted: absent= needs atoms= (possibly empty)")
            raise TypeError("Refuted needs atoms= (a state-dependent check) or args= (a pure check)")
        positions = None
        if args is not None:
            positions = tuple(args)
            if not all(isinstance(i, int) and not isinstance(i, bool) for i in positions):
                raise TypeError(f"Refuted: args= takes argument positions (int), not {positions!r}")
        object.__setattr__(self, "atoms", found)
        object.__setattr__(self, "absent", missing)
        object.__setattr__(self, "args", positions)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("Refuted is immutable")

    def __bool__(self) -> bool:
        return False

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Refuted) and (self.atoms, self.absent, self.args) == (
            other.atoms, other.absent, other.args)

    def __hash__(self) -> int:
        return hash((self.atoms, self.absent, self.args))

    def __reduce__(self) -> tuple[Any, ...]:  # pickled through --isolate's pipes
        return (_rebuild, (self.atoms, self.absent, self.args))

    def __repr__(self) -> str:
        if self.args is not None:
            return f"Refuted(args={self.args!r})"
        text = f"Refuted(atoms={sorted(self.atoms or ())!r}"
        return text + (f", absent={sorted(self.absent)!r})" if self.absent else ")")

    def text(self, params: tuple[str, ...] = ()) -> str:
        """The reason for people: ``{(leg-at lf c2_4) (cm-at c3_3)} without {(on-ground lh)}`` or ``arguments 1 3``."""
        if self.args is not None:
            if not self.args:
                return "no argument matters (false for every instance)"
            named = [f"{i + 1} ({params[i]})" if i < len(params) else str(i + 1) for i in self.args]
            return "only argument" + "s" * (len(named) > 1) + " " + ", ".join(named) + " matter"
        text = "{" + " ".join(_atom_text(a) for a in sorted(self.atoms or ())) + "}"
        if self.absent:
            text += " without {" + " ".join(_atom_text(a) for a in sorted(self.absent)) + "}"
        return text


def _rebuild(atoms: Any, absent: Any, args: Any) -> Refuted:
    return Refuted(atoms=atoms, absent=absent) if args is None else Refuted(args=args)


def _atom_text(a: m.GroundAtom) -> str:
    return "(" + " ".join(a) + ")"


def project(args: tuple[str, ...], positions: tuple[int, ...]) -> tuple[str, ...]:
    """The arguments at ``positions`` (a pure refutation's part of an instance)."""
    return tuple(args[i] for i in positions)


@dataclass(frozen=True)
class Nogood:
    """The read states a learned state-dependent value covers.

    ``exact``: the one state whose true read atoms are ``true`` (every other
    read atom false).  Otherwise every state with all of ``true`` and none of
    ``false`` (a refutation).
    """

    true: frozenset[m.GroundAtom]
    false: frozenset[m.GroundAtom] = frozenset()
    exact: bool = True

    def covers(self, state: frozenset[m.GroundAtom]) -> bool:
        """Whether a read state (its true atoms) is one of this nogood's states."""
        if self.exact:
            return state == self.true
        return self.true <= state and self.false.isdisjoint(state)

    def literals(self, lits: Mapping[m.GroundAtom, int], shorten: Shorten | None = None) -> list[int] | None:
        """The literals of 'the read state at some step is covered', given that step's read atom literals.

        None when no state of that step is covered (a required atom has no
        literal there).  An exact nogood lists every read atom (the true ones
        positive, the others negated) unless ``shorten`` drops those an
        at-most-one group implies; a refutation lists only its own atoms.
        """
        if any(a not in lits for a in self.true):
            return None
        if not self.exact:
            return [lits[a] for a in sorted(self.true)] + [-lits[a] for a in sorted(self.false) if a in lits]
        if shorten is not None:
            return shorten(self.true, lits)
        return [lit if a in self.true else -lit for a, lit in lits.items()]


def state_nogood(state: frozenset[m.GroundAtom], refuted: Refuted | None) -> Nogood:
    """The nogood of a state-dependent value on read state ``state``: its refutation's atoms, else the state."""
    if refuted is None or refuted.atoms is None:
        return Nogood(state)
    return Nogood(refuted.atoms, refuted.absent, exact=False)
