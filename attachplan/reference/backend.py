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

from attachplan import model as m
from attachplan.attachments import KnowledgeBase
from attachplan.grounding import GCheck, Grounding, GroundOperator, GroundState, applicable, apply, ground, holds
from attachplan.levels import literal_value
from attachplan.semantics import Semantics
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
        self.sem = Semantics(task)
        self.nodes = 0
        self.learned = 0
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
                    self.enumerate(g, h)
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
        except RunStopped as stopped:
            status, message = Status.LIMIT, stopped.reason
        result = SolveResult(
            status=status,
            horizon=horizon,
            time_precompute_s=self.precompute_s,
            learned_constraints=self.learned if opts.post_level is Level.REPL else None,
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

    def enumerate(self, g: Grounding, h: int) -> None:
        """Every candidate of exactly ``h`` steps, in a fixed order, until enough plans are found."""
        ops, goal, constraints, init = g.operators, g.goal, g.constraints, self.task.fluent_init
        if not all(holds(c, init, self.value) for c in constraints):
            return
        path: list[GroundOperator] = []

        def dfs(state: GroundState) -> bool:
            """False once enough plans are found (stop the whole enumeration)."""
            self.nodes += 1
            if self.nodes % 4096 == 0 and self.deadline.expired():
                raise _Stop(Status.LIMIT, self.deadline.reason())
            if len(path) == h:
                if holds(goal, state, self.value):
                    return self.candidate(path)
                return True
            for op in ops:
                if not applicable(op, state, self.value):
                    continue
                succ, _ = apply(op, state, self.value)
                if not all(holds(c, succ, self.value) for c in constraints):
                    continue
                path.append(op)
                go_on = dfs(succ)
                path.pop()
                if not go_on:
                    return False
            return True

        dfs(init)

    def candidate(self, path: list[GroundOperator]) -> bool:
        plan = m.Plan.sequential([m.PlanStep(op.action.name, op.action.args) for op in path])
        false_before = sum(st.false for st in self.kb.stats.values())
        sim = self.sem.simulate(plan, self.oracle)
        if not sim.ok and self.options.post_level is None:
            raise RuntimeError(f"the ground enumeration and the semantics disagree on {plan}: {sim.failure}")
        cost = sim.cost if self.task.uses_costs else float(len(plan.actions))
        self.log.record(plan, sim, cost)
        if not sim.ok and self.options.post_level is Level.REPL:
            self.learned += sum(st.false for st in self.kb.stats.values()) - false_before
        if self.log.at_cap(self.options.max_candidates):
            raise _Stop(Status.LIMIT, f"candidate limit of {self.options.max_candidates} reached")
        return len(self.log.plans) < self.options.plan_cap


def solve(task: Task, kb: KnowledgeBase, options: SolveOptions, progress: Progress, deadline: Deadline) -> SolveResult:
    """The reference backend (signature of :data:`attachplan.solving.Backend`)."""
    return _Reference(task, kb, options, progress, deadline).run()
