"""``--mode auto``: choose each check's level by measuring it (docs/levels.md#the-auto-rule).

For a pure check the number of instances the grounded problem can need is
known before planning (:func:`attachplan.precompute.instances`); a few of them
are evaluated one by one, and — when the check has a ``.batch`` form —
batches of doubling size through it for up to 0.2 s, whose last batch
gives the cost per instance once the form's shared work is warm.  If the estimated
precomputation (instances × cost) fits the budget (``--auto-budget``,
default :data:`DEFAULT_BUDGET_S` seconds, at most a quarter of ``--timeout``)
the check goes to ``pre``, otherwise to ``int``, which evaluates only the
instances the search reaches — on the robotics domains a small share, which
is why the default budget is small.  A state-dependent check goes to ``int``: it
cannot be precomputed, and ``repl`` only pays when the check is rarely false
on the candidates, which nothing measures before planning (the paper's
legged runs and this project's report show ``int`` ahead there).

The sampled values are not wasted: they are in K, where the run finds them.
"""

from __future__ import annotations

import random
import time
from dataclasses import asdict, dataclass
from typing import Any

from attachplan.attachments import KnowledgeBase
from attachplan.levels import Level
from attachplan.precompute import instances
from attachplan.task import Task

DEFAULT_BUDGET_S = 0.5
"""Measured (experiments/bench_auto.py): on the robotics domains ``int`` beats ``pre`` unless precomputing
is nearly free — the search touches a small share of the instances — so the default budget is small."""
SAMPLES = 3
"""Instances evaluated one by one to estimate a pure check's cost."""
BATCH_SAMPLES = 50
"""The first batch through a ``.batch`` form when estimating its cost per instance (then doubling)."""
PROBE_S = 0.2
"""Seconds spent at most on batches when estimating a ``.batch`` form's cost."""


@dataclass(frozen=True)
class AutoChoice:
    level: str
    reason: str
    instances: int | None = None
    per_call_s: float | None = None
    per_instance_batch_s: float | None = None
    estimate_s: float | None = None
    budget_s: float | None = None

    def as_json(self) -> dict[str, Any]:
        return {k: (round(v, 9) if isinstance(v, float) else v) for k, v in asdict(self).items()}


def budget_for(auto_budget: float | None, timeout: float | None) -> float:
    """The precomputation budget: ``--auto-budget``, else the default capped at a quarter of ``--timeout``."""
    if auto_budget is not None:
        return auto_budget
    return DEFAULT_BUDGET_S if timeout is None else min(DEFAULT_BUDGET_S, 0.25 * timeout)


class AutoChooser:
    """Decides ``auto`` checks by measurement; :attr:`choices` says what it chose and why."""

    def __init__(self, task: Task, kb: KnowledgeBase, budget_s: float, seed: int = 0):
        self.task, self.kb, self.budget_s = task, kb, budget_s
        self.choices: dict[str, AutoChoice] = {}
        self._rng = random.Random(seed)

    def decide(self, check: str) -> Level:
        if check not in self.choices:
            self.choices[check] = self._measure(check)
        return Level(self.choices[check].level)

    def _measure(self, check: str) -> AutoChoice:
        decl = self.task.checks[check]
        if decl.state_dependent:
            return AutoChoice("int", "state-dependent: it cannot be precomputed, and int prunes earliest")
        todo = instances(self.task, [check], "needed")[check]  # gringo's relaxed grounding: no Python grounding
        n = len(todo)
        if n == 0:
            return AutoChoice("pre", "pure, and no instance can be needed", instances=0, estimate_s=0.0,
                              budget_s=self.budget_s)
        order = list(todo)
        self._rng.shuffle(order)
        one = [self.kb.key(check, a) for a in order[:SAMPLES]]
        per_call = self._timed(lambda: [self.kb.evaluate(k) for k in one], check) / len(one)
        per_batch: float | None = None
        done = len(one)
        cheap_anyway = (n - done) * per_call <= self.budget_s
        if self.kb.functions[check].batch_func is not None and done < n and not cheap_anyway:
            # A .batch form shares work between instances (inverse kinematics per cell, say), so its cost per
            # instance falls as more are done: batches of doubling size, until PROBE_S is spent, and the last
            # batch's cost per instance is the estimate for the rest.
            size, spent = BATCH_SAMPLES, 0.0
            while done < n:
                keys = [self.kb.key(check, a) for a in order[done:done + size]]
                took = self._timed(lambda keys=keys: self.kb.evaluate_many(keys), check)
                per_batch, done, spent, size = took / len(keys), done + len(keys), spent + took, size * 2
                if spent >= PROBE_S or (n - done) * per_batch <= self.budget_s:
                    break
        cost = per_batch if per_batch is not None else per_call
        estimate = (n - done) * cost
        level = "pre" if estimate <= self.budget_s else "int"
        how = "through .batch" if per_batch is not None else "one by one"
        reason = (f"pure: {n} instance(s) can be needed, {cost * 1e3:.3f} ms each {how}, so about {estimate:.2f} s "
                  f"to precompute {'within' if level == 'pre' else 'over'} the {self.budget_s:g} s budget")
        return AutoChoice(level, reason, n, per_call, per_batch, estimate, self.budget_s)

    def _timed(self, run: Any, check: str) -> float:
        before = self.kb.stats[check].time_s
        start = time.perf_counter()
        run()
        measured = self.kb.stats[check].time_s - before
        return measured if measured > 0 else time.perf_counter() - start
