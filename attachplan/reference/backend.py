"""The reference backend: every plan of each length, by exhaustive depth-first enumeration.

It exists to be obviously right, not fast: the tests use it as their oracle
for the other backends, and it shows what a backend must provide
(:mod:`attachplan.registry`).  For each horizon h = 0, 1, ... (or only
``--horizon``) it enumerates every sequence of h ground actions
(:func:`attachplan.grounding.ground`) whose preconditions, ``always``
constraints and goal hold, reading each check atom as its level says:

- ``pre``: every instance the grounded problem can need is evaluated first
  (through ``.batch``), then read from K;
- ``int``: evaluated through K when the enumeration reaches it;
- ``filt``: optimistic (the literal holds, in either polarity);
- ``repl``: K's value if known, else optimistic — so an instance found
  false on one candidate prunes every later one (the learned constraint).

(:func:`attachplan.levels.literal_value` reads them all.)

Every complete sequence is a candidate: it is simulated with the real checks
by :class:`~attachplan.semantics.Semantics` and kept if feasible. The first
horizon with a feasible plan is H*; ``--plans all`` returns every feasible
plan of length H*. Sequential plans only; no engine, no threads.
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence

from attachplan import model as m
from attachplan.attachments import KnowledgeBase
from attachplan.driver import Candidate, CandidateLimit, Lesson, PostDriver
from attachplan.grounding import GCheck, Grounding, GroundOperator, GroundState, applicable, apply, ground, holds
from attachplan.levels import literal_value
from attachplan.solving import CandidateLog, Deadline, Level, Progress, SolveOptions, SolveResult, Status
from attachplan.stopping import RunStopped
from attachplan.task import Task


class _Stop(Exception):
    def __init__(self, status: Status, message: str):
        super().__init__(message)
        self.status, self.message = status, message


class _Reference:
    def __init__(self, task: Task, kb: KnowledgeBase, options: SolveOptions, progress: Progress,
                 deadline: Deadline):
        self.task, self.kb, self.options, self.progress, self.deadline = task, kb, options, progress, deadline
        self.levels = {c: options.modes.get(c, Level.INT) for c in task.checks}
        self.log = CandidateLog(time.perf_counter())
        self.driver = PostDriver(task, kb, options, self.log, progress, "reference", strict=True)
        self.nodes = 0
        self.precompute_s: float | None = None

    # -- check atoms, as each level reads them
    def value(self, c: GCheck, state: GroundState) -> bool:
        decl = self.task.checks[c.name]
        key = self.kb.key(c.name, c.args, state if decl.reads is not None else None)
        return literal_value(self.levels[c.name], self.kb, key, c.positive)

    def oracle(self, name: str, args: tuple[str, ...], state: frozenset[m.GroundAtom]) -> bool:
        return self.kb.holds(name, args, state)

    # -- the enumeration
    def run(self) -> SolveResult:
        opts = self.options
        status, message, horizon = Status.UNSOLVABLE, "", None
        try:
            g = ground(self.task)
            self.pre(g)
            first = opts.horizon if opts.horizon is not None else 0
            last = opts.horizon if opts.horizon is not None else opts.max_horizon
            if not g.goal_reachable:
                message = "the goal is not reachable even with every check true"
            else:
                for h in range(first, last + 1):
                    self.driver.round(_Enumeration(self, g, h))
                    self.progress(f"reference: horizon {h}: {self.log.candidates} candidates, "
                                  f"{len(self.log.plans)} plans, {self.nodes} nodes")
                    if self.log.plans:
                        status, horizon = Status.SOLVED, h
                        break
                else:
                    message = f"no feasible plan of length {last}" if opts.horizon is not None else \
                        f"no feasible plan up to horizon {last}"
        except _Stop as stop:
            status, message = stop.status, stop.message
        except CandidateLimit as stop:
            status, message = Status.LIMIT, str(stop)
        except RunStopped as stopped:
            status, message = Status.LIMIT, stopped.reason
        result = SolveResult(
            status=status,
            horizon=horizon,
            time_precompute_s=self.precompute_s,
            learned_constraints=self.driver.learned.count if opts.post_level is Level.REPL else None,
            message=message,
            extra={"nodes": self.nodes},
        )
        self.log.fill(result, opts)
        return result

    def pre(self, g: Grounding) -> None:
        pre = self.options.levels(Level.PRE)
        if not pre:
            return
        start = time.perf_counter()
        keys = [self.kb.key(c, args) for c in pre for args in sorted(g.check_instances.get(c, ()))]
        self.kb.evaluate_many(keys)
        self.precompute_s = time.perf_counter() - start

    def enumerate(self, g: Grounding, h: int) -> Iterator[m.Plan]:
        """Every candidate of exactly ``h`` steps, in a fixed order (reading K as it goes)."""
        ops, goal, constraints, init = g.operators, g.goal, g.constraints, self.task.fluent_init
        if not all(holds(c, init, self.value) for c in constraints):
            return
        path: list[GroundOperator] = []

        def dfs(state: GroundState) -> Iterator[m.Plan]:
            self.nodes += 1
            if self.nodes % 4096 == 0 and self.deadline.expired():
                raise _Stop(Status.LIMIT, self.deadline.reason())
            if len(path) == h:
                if holds(goal, state, self.value):
                    yield m.Plan.sequential([m.PlanStep(op.action.name, op.action.args) for op in path])
                return
            for op in ops:
                if not applicable(op, state, self.value):
                    continue
                succ, _ = apply(op, state, self.value)
                if not all(holds(c, succ, self.value) for c in constraints):
                    continue
                path.append(op)
                yield from dfs(succ)
                path.pop()

        yield from dfs(init)


class _Enumeration:
    """One horizon's candidates for the post-level driver; repl lessons are in K, which the enumeration
    reads as it goes (``live``), so a value found false on one candidate prunes every later one."""

    live = True
    complete_calls = True

    def __init__(self, ref: _Reference, g: Grounding, h: int):
        self.ref, self.g, self.h = ref, g, h

    def candidates(self) -> Iterator[Candidate]:
        for plan in self.ref.enumerate(self.g, self.h):
            yield Candidate(plan)

    def take(self, lessons: Sequence[Lesson]) -> None:
        return None

    def block(self, plan: m.Plan) -> None:
        return None


def solve(task: Task, kb: KnowledgeBase, options: SolveOptions, progress: Progress, deadline: Deadline) -> SolveResult:
    """The reference backend (signature of :data:`attachplan.solving.Backend`)."""
    return _Reference(task, kb, options, progress, deadline).run()
