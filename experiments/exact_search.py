"""Exact shortest-plan search for the instance generators: H* and the number of shortest plans.

Two searches over an explicit state space given by a successor function
(``state -> [(step, state')]``, every step of cost 1):

- :func:`breadth_first` -- layer by layer to the first layer holding a goal
  state (the generators' original search, kept as the tests' oracle);
- :func:`astar` -- A* with an admissible and *consistent* heuristic
  (``h(goal) = 0`` and ``h(s) <= 1 + h(t)`` for every step ``s -> t``).

Both return the length H* of a shortest plan, one shortest plan and the number
of plans of length H* (distinct step sequences: what ``--plans all`` returns).

Why the A* count is exact: a plan of length H* passes through states
``s_0 .. s_H*`` with ``g*(s_k) = k`` (a shorter way to ``s_k`` would give a
plan shorter than H*), hence ``k + h(s_k) <= H*`` for an admissible ``h``.
With a consistent ``h``, A* closes every state with its exact ``g*`` and
closes all states with ``g* + h <= H*`` before it pops one with ``f > H*``.
So every state of every shortest plan is closed with its exact ``g*``, and the
shortest plans are exactly the paths from the start to the goal states at
``g* = H*`` along the steps ``s -> t`` with ``g*(t) = g*(s) + 1`` between
closed states: they are counted by dynamic programming over the closed states
in order of ``g*``.  A heuristic that is not consistent would break the
argument, so :func:`astar` checks consistency on every step it generates and
raises :class:`InconsistentHeuristic` rather than return a wrong count.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable, Hashable, Iterable
from dataclasses import dataclass
from typing import Generic, TypeVar

S = TypeVar("S", bound=Hashable)
Step = Hashable
"""One step of a plan: an action ``(name, arg, ...)``, or a tuple of actions (a parallel step)."""

Successors = Callable[[S], Iterable[tuple[Step, S]]]


@dataclass(frozen=True)
class Solution(Generic[S]):
    """H*, one plan of that length, how many plans have that length, states the search closed."""

    length: int
    plan: tuple[Step, ...]
    count: int
    explored: int


class InconsistentHeuristic(ValueError):
    """The heuristic dropped by more than the step's cost, or was not 0 at a goal: the count would be wrong."""


def breadth_first(
    start: S, successors: Successors[S], is_goal: Callable[[S], bool], max_depth: int, max_states: int | None = None
) -> Solution[S] | None:
    """Layered breadth-first search to the first layer with a goal state (or None within ``max_depth``)."""
    parent: dict[S, tuple[S, Step] | None] = {start: None}
    if is_goal(start):
        return Solution(0, (), 1, 1)
    layer: dict[S, int] = {start: 1}
    for depth in range(1, max_depth + 1):
        nxt: dict[S, int] = {}
        for s, n in layer.items():
            for step, t in successors(s):
                if t in parent and t not in nxt:
                    continue
                if t not in parent:
                    parent[t] = (s, step)
                nxt[t] = nxt.get(t, 0) + n
        goals = [t for t in nxt if is_goal(t)]
        if goals:
            return Solution(depth, _path(parent, goals[0]), sum(nxt[g] for g in goals), len(parent))
        if not nxt or (max_states is not None and len(parent) > max_states):
            return None
        layer = nxt
    return None


def astar(
    start: S,
    successors: Successors[S],
    is_goal: Callable[[S], bool],
    heuristic: Callable[[S], int],
    max_length: int,
    max_states: int | None = None,
) -> Solution[S] | None:
    """A* to H*, then every state with ``g* + h <= H*`` closed and the shortest plans counted.

    Returns None when no plan of length at most ``max_length`` exists (proven:
    every state with ``f <= max_length`` was closed), or when more than
    ``max_states`` states were closed (not proven; the caller treats it as a
    rejected scenario).  Ties pop the deeper state first (reaches a goal
    sooner); the order is deterministic (insertion order breaks the rest).
    """
    h0 = heuristic(start)
    if h0 > max_length:
        return None
    tick = itertools.count()
    g: dict[S, int] = {start: 0}
    h: dict[S, int] = {start: h0}
    parent: dict[S, tuple[S, Step] | None] = {start: None}
    closed: dict[S, list[S]] = {}
    """closed state -> the successors reached by a step from it (with multiplicity)."""
    heap: list[tuple[int, int, int, S]] = [(h0, 0, next(tick), start)]
    bound = max_length
    hstar: int | None = None
    goals: list[S] = []
    while heap:
        f, neg_g, _, s = heapq.heappop(heap)
        if f > bound:
            break
        gs = -neg_g
        if s in closed or gs != g[s]:
            continue
        if is_goal(s):
            if h[s] != 0:
                raise InconsistentHeuristic(f"h = {h[s]} at a goal state")
            closed[s] = []
            if hstar is None:
                hstar, bound = gs, gs
            goals.append(s)
            continue
        out: list[S] = []
        closed[s] = out
        if max_states is not None and len(closed) > max_states:
            return None
        for step, t in successors(s):
            out.append(t)
            ht = h.get(t)
            if ht is None:
                ht = h[t] = heuristic(t)
            if h[s] > 1 + ht:
                raise InconsistentHeuristic(f"h drops from {h[s]} to {ht} over the step {step}")
            gt = gs + 1
            if gt + ht > bound or t in closed or g.get(t, gt + 1) <= gt:
                continue
            g[t] = gt
            parent[t] = (s, step)
            heapq.heappush(heap, (gt + ht, -gt, next(tick), t))
    if hstar is None:
        return None
    count: dict[S, int] = {start: 1}
    for s in sorted(closed, key=g.__getitem__):
        n = count.get(s, 0)
        if not n:
            continue
        gt = g[s] + 1
        for t in closed[s]:
            if t in closed and g[t] == gt:
                count[t] = count.get(t, 0) + n
    total = sum(count.get(s, 0) for s in goals if g[s] == hstar)
    return Solution(hstar, _path(parent, goals[0]), total, len(closed))


def _path(parent: dict[S, tuple[S, Step] | None], s: S) -> tuple[Step, ...]:
    steps: list[Step] = []
    link = parent[s]
    while link is not None:
        s, step = link
        steps.append(step)
        link = parent[s]
    return tuple(reversed(steps))
