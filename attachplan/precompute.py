"""The ``pre`` level's one service: which check instances a problem can need, and their values.

Every backend and ``compile --to pddl`` precompute through here
(docs/levels.md#pre).  ``scope="needed"``: the instances that occur in some
relaxed-reachable action, goal or constraint of the delete-relaxed problem
with every check optimistic (gringo derives them:
:func:`attachplan.grounding.relaxed_check_instances`, with no grounding in
Python unless a backend has one already);
``scope="all"``: the full cartesian product over the parameter types, as in
the paper.  Values go into K through :meth:`KnowledgeBase.evaluate_many`, so
a check's ``.batch`` form (and ``--isolate``'s workers) serve them.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass

from attachplan import grounding as gr
from attachplan.attachments import KnowledgeBase
from attachplan.errors import UsageError
from attachplan.task import Task

SCOPES = ("needed", "all")


@dataclass(frozen=True)
class Precomputed:
    """The outcome of :func:`precompute`."""

    instances: dict[str, list[tuple[str, ...]]]
    """check -> the argument tuples evaluated (sorted)."""
    true: dict[str, frozenset[tuple[str, ...]]]
    """check -> those that are true."""
    seconds: float
    """Wall time, grounding included (it is part of precomputing)."""

    @property
    def count(self) -> int:
        return sum(len(v) for v in self.instances.values())


def instances(task: Task, checks: Iterable[str], scope: str = "needed",
              grounding: gr.Grounding | None = None) -> dict[str, list[tuple[str, ...]]]:
    """check -> the argument tuples to precompute, sorted (for a stable output)."""
    checks = sorted(checks)
    if scope not in SCOPES:
        raise UsageError(f"unknown --pre-scope '{scope}' (choose {' or '.join(SCOPES)})")
    for c in checks:
        if task.checks[c].state_dependent:
            raise UsageError(f"check '{c}' is state-dependent and cannot be precomputed")
    if not checks:
        return {}
    if scope == "all":
        return {c: gr.all_check_instances(task, c) for c in checks}
    needed = grounding.check_instances if grounding is not None else gr.relaxed_check_instances(task)
    return {c: sorted(needed.get(c, frozenset())) for c in checks}


def precompute(task: Task, kb: KnowledgeBase, checks: Iterable[str], scope: str = "needed",
               grounding: gr.Grounding | None = None) -> Precomputed:
    """Evaluate every instance of ``checks`` in ``scope`` through K (batched)."""
    start = time.perf_counter()
    todo = instances(task, checks, scope, grounding)
    keys = [kb.key(c, args) for c, inst in todo.items() for args in inst]
    values = kb.evaluate_many(keys) if keys else []
    true: dict[str, set[tuple[str, ...]]] = {c: set() for c in todo}
    for k, v in zip(keys, values):
        if v:
            true[k[0]].add(k[1])
    return Precomputed(todo, {c: frozenset(v) for c, v in true.items()}, time.perf_counter() - start)
