"""``--mode auto``: choose each check's level by measuring it (docs/levels.md#the-auto-rule).

A pure check can need at most the product of its argument types' sizes of
instances (on the bundled domains the relaxed problem needs 97-100 % of
them; counting those costs about as much as precomputing a light check, so
auto does not count).  Precomputing costs :data:`PRE_OVERHEAD_S` per
instance besides the check; if that alone exceeds the budget the check goes
to ``int`` unmeasured.  Otherwise a few instances are evaluated one by one,
and — when the check has a ``.batch`` form — batches of doubling size through
it for about :data:`PROBE_S`, whose last batch gives the cost per instance
once the form's shared work is warm.  If the estimated precomputation
(the samples' time + the rest × cost + instances × overhead) fits the budget (``--auto-budget``, default
:data:`DEFAULT_BUDGET_S` seconds, at most a quarter of ``--timeout``) the
check goes to ``pre``, otherwise to ``int``, which evaluates only the
instances the search reaches.  A state-dependent check goes to ``int``: it
cannot be precomputed, and ``repl`` only pays when the check is rarely false
on the candidates, which nothing measures before planning (the paper's
legged runs and this project's report show ``int`` ahead there).

The sampled values are in K, where the run finds them.  Should the check
fail on a sampled tuple (one the problem may never need), the samples are
drawn from the instances the relaxed problem can need instead.
"""

from __future__ import annotations

import math
import random
import time
from dataclasses import asdict, dataclass
from typing import Any, Protocol

from attachplan.attachments import KnowledgeBase
from attachplan.errors import AttachmentFailure
from attachplan.levels import Level
from attachplan.precompute import instances
from attachplan.task import Task

DEFAULT_BUDGET_S = 0.5
"""Measured (experiments/bench_auto.py): on the robotics domains ``int`` beats ``pre`` unless precomputing
is nearly free — the search touches a small share of the instances — so the default budget is small."""
PRE_OVERHEAD_S = 30e-6
"""Seconds per instance that precomputing costs besides the check itself: gringo finds the instance, clingo's
API hands it to Python, K stores it, and a true one becomes a fact of the program (measured on the bundled
domains' first problems: 20-40 µs; experiments/bench_auto.py).  This is what makes ``pre`` lose to the asp
backend's ``int``, which evaluates only the instances the grounded steps reach, even for checks of a few µs."""
SAMPLES = 3
"""Instances evaluated one by one to estimate a pure check's cost."""
BATCH_SAMPLES = 50
"""The first batch through a ``.batch`` form when estimating its cost per instance, at most (then doubling)."""
PROBE_S = 0.1
"""Seconds spent at most on batches when estimating a ``.batch`` form's cost (about; the first batch is sized
from the one-by-one cost to take half of it).  Measuring has to cost little next to what it can save, which is
at most the budget; and it stops as soon as the samples and the overhead alone exceed the budget."""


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
        domains = [self.task.objects_of(p.types) for p in decl.params]
        size = math.prod(len(d) for d in domains)
        try:
            return self._estimate(check, _Product(domains, size), "at most ")
        except AttachmentFailure:
            # The check fails on an argument tuple of its types; the problem may never need that one, so the
            # samples come from the instances the relaxed problem can need instead (counted by gringo).
            needed = instances(self.task, [check], "needed")[check]
            return self._estimate(check, _Listed(needed), "")

    def _estimate(self, check: str, pool: _Pool, qualifier: str) -> AutoChoice:
        n = len(pool)
        if n == 0:
            return AutoChoice("pre", "pure, and no instance can be needed", instances=0, estimate_s=0.0,
                              budget_s=self.budget_s)
        overhead = n * PRE_OVERHEAD_S
        if overhead > self.budget_s:
            return AutoChoice("int", f"pure: {qualifier}{n} instance(s) can be needed, and precomputing costs "
                              f"{PRE_OVERHEAD_S * 1e6:g} µs per instance besides the check, so at least "
                              f"{overhead:.2f} s, over the {self.budget_s:g} s budget", n, estimate_s=overhead,
                              budget_s=self.budget_s)
        one = [self.kb.key(check, a) for a in pool.draw(SAMPLES, self._rng)]
        spent = self._timed(lambda: [self.kb.evaluate(k) for k in one], check)
        per_call = spent / len(one)
        per_batch: float | None = None
        done = len(one)

        def estimate(cost: float) -> float:
            # the samples are part of the precomputation (their values are in K), so they count
            return spent + overhead + (n - done) * cost

        if (self.kb.functions[check].batch_func is not None and done < n and estimate(per_call) > self.budget_s
                and spent + overhead < self.budget_s):
            # A .batch form shares work between instances (inverse kinematics per cell, say), so its cost per
            # instance falls as more are done: batches of doubling size, until PROBE_S is spent, and the last
            # batch's cost per instance is the estimate for the rest.  Once the samples alone and the overhead
            # exceed the budget, so does the precomputation: no need to measure further.
            size = max(SAMPLES, min(BATCH_SAMPLES, int(PROBE_S / (2 * per_call))))
            probed = 0.0
            while done < n and spent + overhead < self.budget_s and probed < PROBE_S:
                keys = [self.kb.key(check, a) for a in pool.draw(size, self._rng)]
                took = self._timed(lambda keys=keys: self.kb.evaluate_many(keys), check)
                per_batch, done, spent, probed, size = took / len(keys), done + len(keys), spent + took, \
                    probed + took, size * 2
                if estimate(per_batch) <= self.budget_s:
                    break
        cost = per_batch if per_batch is not None else per_call
        total = estimate(cost)
        level = "pre" if total <= self.budget_s else "int"
        how = "through .batch" if per_batch is not None else "one by one"
        reason = (f"pure: {qualifier}{n} instance(s) can be needed, {cost * 1e3:.3f} ms each {how} and "
                  f"{PRE_OVERHEAD_S * 1e6:g} µs besides, so about {total:.2f} s to precompute "
                  f"({spent:.2f} s of samples included) {'within' if level == 'pre' else 'over'} "
                  f"the {self.budget_s:g} s budget")
        return AutoChoice(level, reason, n, per_call, per_batch, total, self.budget_s)

    def _timed(self, run: Any, check: str) -> float:
        before = self.kb.stats[check].time_s
        start = time.perf_counter()
        run()
        measured = self.kb.stats[check].time_s - before
        return measured if measured > 0 else time.perf_counter() - start


class _Pool(Protocol):
    """Instances to sample from, each drawn at most once."""

    def __len__(self) -> int: ...

    def draw(self, k: int, rng: random.Random) -> list[tuple[str, ...]]:
        """Up to ``k`` instances not drawn before."""
        ...


class _Product:
    """The product of a check's argument types (its every instance), sampled without building it."""

    def __init__(self, domains: list[tuple[str, ...]], size: int):
        self.domains, self.size = domains, size
        self.drawn: set[int] = set()

    def __len__(self) -> int:
        return self.size

    def draw(self, k: int, rng: random.Random) -> list[tuple[str, ...]]:
        picked: list[int] = []
        while len(picked) < k and len(self.drawn) < self.size:
            i = rng.randrange(self.size)
            if i not in self.drawn:
                self.drawn.add(i)
                picked.append(i)
        return [self._tuple(i) for i in picked]

    def _tuple(self, index: int) -> tuple[str, ...]:
        """The ``index``-th tuple of the product (mixed radix, the last argument fastest)."""
        out: list[str] = []
        for d in reversed(self.domains):
            index, r = divmod(index, len(d))
            out.append(d[r])
        return tuple(reversed(out))


class _Listed:
    """Given instances (the relaxed problem's), in a random order."""

    def __init__(self, items: list[tuple[str, ...]]):
        self.items, self.next = items, 0
        self.order: list[int] | None = None

    def __len__(self) -> int:
        return len(self.items)

    def draw(self, k: int, rng: random.Random) -> list[tuple[str, ...]]:
        if self.order is None:
            self.order = list(range(len(self.items)))
            rng.shuffle(self.order)
        picked = self.order[self.next:self.next + k]
        self.next += len(picked)
        return [self.items[i] for i in picked]
