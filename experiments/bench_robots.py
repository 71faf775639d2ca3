"""The real-robot checks' costs: one by one against ``.batch``, in one run.

Needs the ``robots`` extra (``pip install "attachplan[robots]"``).

- Two Pandas (pddl/manipulation-panda): every possible instance of both
  checks, 11^4 * 2 = 29282 (all ordered cell pairs), through a fresh
  KnowledgeBase each time, as the planner's precomputation does: one by one
  (``KnowledgeBase.evaluate`` per instance: both IKs, placement and the
  narrow phase on every pair per call) and batch (``evaluate_many``: IK and
  placement once per arm and cell, obstacles once, AABB broad phase before
  the narrow phase).  Both must give the same values.
- Go1 (pddl/legged-go1): every ``reachable`` instance the domain's ``near``
  facts allow, one by one and batch; ``balanced`` on random stances (a
  state-dependent check has no batch form).

Prints totals (wall clock, and this process's CPU time: the machine may be
shared), the ratio, and the median CPU cost of one call of each check (the
one-by-one calls, each timed on its own).  The models are loaded before any
timing.  Time it under ``flock /tmp/attachplan-bench.lock``.

Usage::

    python -m experiments.bench_robots [--limit N] [--stances N] [--seed S]
"""

from __future__ import annotations

import argparse
import random
import statistics
import time
from pathlib import Path

from attachplan import KnowledgeBase, State, load_task
from attachplan.attachments import CheckKey, StateKey, bind_checks

ROOT = Path(__file__).resolve().parent.parent
PANDA = ROOT / "pddl" / "manipulation-panda"
GO1 = ROOT / "pddl" / "legged-go1"


def one_by_one(kb: KnowledgeBase, keys: list[CheckKey]) -> tuple[list[bool], dict[str, list[float]]]:
    """Evaluate each key on its own; the values and each call's time per check."""
    values: list[bool] = []
    per_call: dict[str, list[float]] = {}
    for k in keys:
        start = time.process_time()
        values.append(kb.evaluate(k))
        per_call.setdefault(k[0], []).append(time.process_time() - start)
    return values, per_call


def ms(seconds: float) -> str:
    return f"{seconds * 1e3:8.3f} ms"


def bench_panda(problem: Path, limit: int) -> dict[str, list[float]]:
    task = load_task(PANDA / "domain.pddl", problem)
    functions = bind_checks(task)
    cells = task.objects("cell")
    pairs = [(a, b) for a in cells for b in cells][: limit or None]
    keys: list[CheckKey] = [(name, p) for name in ("arms-clear", "payload-free") for p in pairs]
    kb = KnowledgeBase(task, functions)
    kb.evaluate(kb.key("arms-clear", (cells[0], cells[1])))  # load the model

    kb1 = KnowledgeBase(task, functions)
    start, cpu = time.perf_counter(), time.process_time()
    single, per_call = one_by_one(kb1, keys)
    t_single, c_single = time.perf_counter() - start, time.process_time() - cpu

    kb2 = KnowledgeBase(task, functions)
    start, cpu = time.perf_counter(), time.process_time()
    batch = kb2.evaluate_many(keys)
    t_batch, c_batch = time.perf_counter() - start, time.process_time() - cpu
    mismatches = [k for k, a, b in zip(keys, single, batch) if a != b]
    if mismatches:
        raise SystemExit(f"MISMATCH on {len(mismatches)} instances, first: {mismatches[:5]}")
    print(
        f"two Pandas, {problem.name}: {len(task.objects('obstacle'))} obstacles, {len(keys)} instances "
        "(one by one vs batch, same values)"
    )
    for name in ("arms-clear", "payload-free"):
        st1, st2 = kb1.stats[name], kb2.stats[name]
        print(
            f"  {name:13s} one-by-one {st1.time_s:8.2f} s   batch {st2.time_s:7.2f} s   "
            f"ratio {st1.time_s / max(st2.time_s, 1e-9):6.1f}   true {st1.distinct - st1.false}/{st1.distinct}"
        )
    print(f"  total (wall)  one-by-one {t_single:8.2f} s   batch {t_batch:7.2f} s   ratio {t_single / t_batch:6.1f}")
    print(f"  total (CPU)   one-by-one {c_single:8.2f} s   batch {c_batch:7.2f} s   ratio {c_single / c_batch:6.1f}")
    return per_call


def bench_go1(problem: Path, n_stances: int, rng: random.Random) -> dict[str, list[float]]:
    task = load_task(GO1 / "domain.pddl", problem)
    functions = bind_checks(task)
    legs = task.objects("leg")
    world_kb = KnowledgeBase(task, functions)
    world = world_kb.world
    near = sorted(world.facts("near"))
    keys: list[CheckKey] = [("reachable", (leg, c, m)) for leg in legs for c, m in near]
    world_kb.evaluate(keys[0])  # load the model

    kb1 = KnowledgeBase(task, functions)
    cpu = time.process_time()
    single, per_call = one_by_one(kb1, keys)
    c_single = time.process_time() - cpu
    kb2 = KnowledgeBase(task, functions)
    functions["reachable"].func.__globals__["reaches_offset"].cache_clear()  # (the batch's IKs per offset, cold)
    cpu = time.process_time()
    batch = kb2.evaluate_many(keys)
    c_batch = time.process_time() - cpu
    if single != batch:
        raise SystemExit("MISMATCH in reachable")
    print(f"Go1, {problem.name}: {len(keys)} reachable instances (the near facts' (leg, foot, cm) tuples)")
    print(
        f"  reachable     one-by-one {c_single:8.2f} s CPU   batch {c_batch:7.2f} s CPU   "
        f"ratio {c_single / c_batch:6.1f}"
        f"   true {sum(single)}/{len(single)}"
    )

    cells = world.objects("cell")
    reach: dict[tuple[str, str], list[str]] = {}
    for (_, (leg, c, m)), ok in zip(keys, single):
        if ok:
            reach.setdefault((leg, m), []).append(c)
    reads = task.checks["balanced"].reads
    times: list[float] = []
    true = 0
    for _ in range(n_stances):
        cm = rng.choice(cells)
        if any((leg, cm) not in reach for leg in legs):
            continue
        feet = [rng.choice(reach[(leg, cm)]) for leg in legs]
        down = legs if rng.random() < 0.5 else rng.sample(list(legs), 3)
        atoms = {("cm-at", cm)} | {("leg-at", leg, c) for leg, c in zip(legs, feet) if leg in down}
        atoms |= {("on-ground", leg) for leg in down}
        key: CheckKey = StateKey("balanced", (), State.restrict(atoms, reads or ()))
        start = time.process_time()
        true += kb1.evaluate(key)
        times.append(time.process_time() - start)
    print(f"  balanced      {len(times)} random stances (3 or 4 feet, each on a cell its leg reaches): {true} balanced")
    per_call["balanced"] = times
    return per_call


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--panda-problem", type=Path, default=PANDA / "p03.pddl")
    ap.add_argument("--go1-problem", type=Path, default=GO1 / "p04.pddl")
    ap.add_argument("--limit", type=int, default=0, help="only the first N cell pairs (0: all 14641)")
    ap.add_argument("--stances", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=2026)
    args = ap.parse_args(argv)
    per_call = bench_panda(args.panda_problem, args.limit)
    per_call.update(bench_go1(args.go1_problem, args.stances, random.Random(args.seed)))
    print("median cost of one call (one by one):")
    for name, times in per_call.items():
        print(f"  {name:13s} {ms(statistics.median(times))}   (n = {len(times)}, mean {ms(statistics.fmean(times))})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
