"""Benchmark: what ``--isolate`` costs per check call, and what it buys for ``pre``.

1. Per call: the same distinct instances evaluated one by one through K,
   in-process and with the checks in a worker process (a pipe round trip
   each), median of ``--repeats`` runs; legged ``reachable`` (a few µs of
   geometry) and manipulation ``arms-clear`` (inverse kinematics + fcl).
2. Precomputation: every instance of manipulation's pure checks at
   ``--pre-scope all`` (the paper's 29 282), in-process against ``--isolate``
   with one worker per core: through ``.batch`` (kept in one worker), and one
   call per instance (split over the workers).

    python -m experiments.bench_isolate [--repeats 3] [--calls 2000]

Prints a table; ratios are measured side by side in one run.
"""

from __future__ import annotations

import argparse
import itertools
import os
import statistics
import time
from pathlib import Path

from attachplan import KnowledgeBase, load_task
from attachplan.attachments import CheckFunction, bind_checks
from attachplan.isolation import IsolatedEvaluator
from attachplan.precompute import instances
from attachplan.solving import Level, SolveOptions

ROOT = Path(__file__).resolve().parent.parent


def _files(domain: str) -> tuple[Path, Path]:
    return ROOT / "pddl" / domain / "domain.pddl", ROOT / "pddl" / domain / "p01.pddl"


def _one_by_one(domain: str, check: str, n: int, workers: int | None) -> float:
    """Seconds per distinct evaluation of ``n`` instances of ``check``, one lookup each."""
    d, p = _files(domain)
    task = load_task(d, p)
    params = task.checks[check].params
    pools = [task.objects_of(tuple(param.types)) for param in params]
    keys = [(check, args) for args in itertools.islice(itertools.product(*pools), n)]
    evaluator = IsolatedEvaluator(str(d), str(p), [], workers=1) if workers else None
    try:
        kb = KnowledgeBase(task, bind_checks(task), isolated=evaluator)
        start = time.perf_counter()
        for k in keys:
            kb.evaluate(k)
        return (time.perf_counter() - start) / len(keys)
    finally:
        if evaluator is not None:
            evaluator.close()


def _precompute(workers: int | None, use_batch: bool) -> tuple[float, int]:
    """Seconds to precompute every instance of manipulation p01's pure checks (``--pre-scope all``)."""
    d, p = _files("manipulation")
    task = load_task(d, p)
    options = SolveOptions(modes={c: Level.PRE for c in task.checks}, pre_scope="all")
    todo = instances(task, options.levels(Level.PRE), options.pre_scope)
    functions = bind_checks(task)
    if not use_batch:  # the same functions without their .batch forms: one call per instance
        functions = {name: CheckFunction(fn.func) for name, fn in functions.items()}
    evaluator = IsolatedEvaluator(str(d), str(p), [], workers=workers) if workers else None
    try:
        kb = KnowledgeBase(task, functions, isolated=evaluator)
        keys = [kb.key(c, args) for c, inst in todo.items() for args in inst]
        start = time.perf_counter()
        kb.evaluate_many(keys)
        return time.perf_counter() - start, len(keys)
    finally:
        if evaluator is not None:
            evaluator.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--calls", type=int, default=2000)
    args = parser.parse_args()
    cores = os.cpu_count() or 1
    print(f"cores: {cores}; medians of {args.repeats} runs")
    print(f"{'per call':28} {'in-process':>12} {'--isolate':>12} {'overhead':>10}")
    for domain, check in (("legged", "reachable"), ("manipulation", "arms-clear")):
        here = statistics.median(_one_by_one(domain, check, args.calls, None) for _ in range(args.repeats))
        there = statistics.median(_one_by_one(domain, check, args.calls, 1) for _ in range(args.repeats))
        print(f"{domain + ' ' + check:28} {here * 1e6:10.1f}us {there * 1e6:10.1f}us {(there - here) * 1e6:8.1f}us")
    for use_batch in (True, False):
        runs = [_precompute(None, use_batch) for _ in range(args.repeats)]
        here = statistics.median(t for t, _ in runs)
        there = statistics.median(_precompute(cores, use_batch)[0] for _ in range(args.repeats))
        how = "through .batch (one worker: a .batch form is not split)" if use_batch else "one call each (split)"
        print(f"\npre, manipulation p01, --pre-scope all: {runs[0][1]} instances {how}")
        print(f"  in-process {here:.3f} s   --isolate, {cores} workers {there:.3f} s   ratio {here / there:.2f}x")


if __name__ == "__main__":
    main()
