"""Batch precomputation against one-by-one calls for the manipulation checks.

Evaluates every possible instance of both checks, 11^4 * 2 = 29282 (all
ordered cell pairs for arms-clear and for payload-free), twice in one run,
each time through a fresh KnowledgeBase (as the planner does):

- one by one: ``KnowledgeBase.evaluate`` per instance (the plain check
  functions: IK, geometry and collision per call);
- batch: ``KnowledgeBase.evaluate_many`` over all instances (the ``.batch``
  functions: IK once per arm and cell, geometry once, AABB filter, then fcl).

It asserts that both give the same values, and prints the times and the ratio.

Usage::

    python experiments/bench_manipulation_batch.py [PROBLEM] [--limit N]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from attachplan import KnowledgeBase, load_task
from attachplan.attachments import bind_checks

ROOT = Path(__file__).resolve().parent.parent
DOMAIN = ROOT / "pddl" / "manipulation" / "domain.pddl"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("problem", nargs="?", type=Path, default=ROOT / "pddl" / "manipulation" / "p10.pddl")
    ap.add_argument("--limit", type=int, default=0, help="only the first N pairs (0: all)")
    args = ap.parse_args(argv)
    task = load_task(DOMAIN, args.problem)
    functions = bind_checks(task)
    cells = task.objects("cell")
    pairs = [(a, b) for a in cells for b in cells]
    if args.limit:
        pairs = pairs[: args.limit]
    keys = [(name, p) for name in ("arms-clear", "payload-free") for p in pairs]

    kb1 = KnowledgeBase(task, functions)
    start = time.perf_counter()
    single = [kb1.evaluate(k) for k in keys]
    t_single = time.perf_counter() - start

    kb2 = KnowledgeBase(task, functions)
    start = time.perf_counter()
    batch = kb2.evaluate_many(keys)
    t_batch = time.perf_counter() - start

    mismatches = [k for k, a, b in zip(keys, single, batch) if a != b]
    if mismatches:
        print(f"MISMATCH on {len(mismatches)} instances, first: {mismatches[:5]}")
        return 1
    print(f"problem: {args.problem.name}, obstacles: {len(task.objects('obstacle'))}, instances: {len(keys)}")
    for name in ("arms-clear", "payload-free"):
        st1, st2 = kb1.stats[name], kb2.stats[name]
        print(
            f"  {name:13s} one-by-one {st1.time_s:8.3f} s   batch {st2.time_s:7.3f} s   "
            f"ratio {st1.time_s / max(st2.time_s, 1e-9):6.1f}   false {st1.false}/{st1.distinct}"
        )
    print(f"  total         one-by-one {t_single:8.3f} s   batch {t_batch:7.3f} s   ratio {t_single / t_batch:6.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
