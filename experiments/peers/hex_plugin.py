"""hexlite plugin: the external atoms of the legged HEX encoding call attachplan's check functions.

Loaded by hexlite as ``--pluginpath experiments/peers --plugin hex_plugin
DOMAIN PROBLEM NAMES.json STATS.json``: ``register`` loads the task, binds its
checks (``domains/legged.py``) into a :class:`KnowledgeBase` -- the same K,
cache and counters as attachplan's own levels -- and registers

- ``&reachable[L,F,M]()`` (three constants): true iff ``reachable(L, F, M)``;
- ``&balanced[S]()`` (one predicate input ``S``, the state of one time step
  as ``S(legat,L,C)``, ``S(onground,L,none)``, ``S(cmat,C,none)``): true iff
  ``balanced`` holds in that state.

``teardown`` writes K's statistics (docs/statistics.md ``checks``) to STATS.json.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import dlvhex

from attachplan.attachments import KnowledgeBase, bind_checks
from attachplan.checker import load_task

_KB: KnowledgeBase | None = None
_NAMES: dict[str, str] = {}
_STATS: Path | None = None
_FLUENT = {"legat": "leg-at", "onground": "on-ground", "cmat": "cm-at"}


def _kb() -> KnowledgeBase:
    assert _KB is not None, "hex_plugin.register() was not called"
    return _KB


def _name(term: Any) -> str:
    text = str(term.value())
    return _NAMES.get(text, text)


def reachable(leg: Any, foot: Any, cm: Any) -> None:
    if _kb().holds("reachable", (_name(leg), _name(foot), _name(cm))):
        dlvhex.output(())


def balanced(state_pred: Any) -> None:
    atoms: set[tuple[str, ...]] = set()
    for atom in dlvhex.getTrueInputAtoms():
        _pred, kind, a, b = (t.value() for t in atom.tuple())
        fluent = _FLUENT[str(kind)]
        args = (_NAMES.get(str(a), str(a)),) if str(b) == "none" else (_NAMES.get(str(a), str(a)),
                                                                        _NAMES.get(str(b), str(b)))
        atoms.add((fluent, *args))
    if _kb().holds("balanced", (), atoms):
        dlvhex.output(())


def register(arguments: list[str]) -> None:
    global _KB, _NAMES, _STATS
    domain, problem, names, stats = arguments
    task = load_task(domain, problem)
    _KB = KnowledgeBase(task, bind_checks(task))
    _NAMES = json.loads(Path(names).read_text(encoding="utf-8"))
    _STATS = Path(stats)
    dlvhex.addAtom("reachable", (dlvhex.CONSTANT, dlvhex.CONSTANT, dlvhex.CONSTANT), 0)
    dlvhex.addAtom("balanced", (dlvhex.PREDICATE,), 0)


def teardown() -> None:
    if _STATS is not None and _KB is not None:
        _STATS.write_text(json.dumps(_KB.stats_dict()), encoding="utf-8")
