"""Time grounding (:func:`attachplan.grounding.ground`) on the largest IPC problem of each domain.

Usage: ``python -m experiments.bench_grounding [IPC_DIR] [--all] [--search [--timeout S]]``.
Prints, per domain, the problem (the largest file, or every problem with
``--all``), the time to parse and check the task, the time to ground it
(relaxed program through gringo, then instantiation into NNF operators), and
the counts.  With ``--search`` it then runs attachplan's lazy search
(:class:`attachplan.search.lazy.LazySearch`, first plan, greedy h_FF) on each
domain's p01 and prints its time, plan length and expansions.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from attachplan.attachments import KnowledgeBase
from attachplan.checker import load_task
from attachplan.grounding import ground
from attachplan.solving import Deadline
from experiments.instances import ipc_dir


def problems(ipc: Path, every: bool) -> list[tuple[Path, Path]]:
    out: list[tuple[Path, Path]] = []
    for d in sorted(p for p in ipc.iterdir() if (p / "domain.pddl").is_file()):
        files = sorted(f for f in d.glob("p*.pddl"))
        if not files:
            continue
        chosen = files if every else [max(files, key=lambda f: f.stat().st_size)]
        out += [(d / "domain.pddl", f) for f in chosen]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("ipc", nargs="?", default=ipc_dir(), type=Path,
                        help="IPC set (default: $ATTACHPLAN_IPC, else tests/data/ipc)")
    parser.add_argument("--all", action="store_true", help="every problem, not only the largest per domain")
    parser.add_argument("--search", action="store_true", help="also time the lazy search on every p01")
    parser.add_argument("--timeout", type=float, default=60.0, help="search time limit per problem (s)")
    args = parser.parse_args()
    header = f"{'domain':28} {'problem':8} {'bytes':>7} {'load_s':>7} {'ground_s':>8}"
    print(header + f" {'actions':>8} {'atoms':>7} {'checks':>6}")
    total = 0.0
    worst = ("", 0.0)
    for domain, problem in problems(args.ipc, args.all):
        t0 = time.perf_counter()
        task = load_task(domain, problem)
        t1 = time.perf_counter()
        g = ground(task)
        t2 = time.perf_counter()
        total += t2 - t1
        if t2 - t1 > worst[1]:
            worst = (f"{domain.parent.name}/{problem.name}", t2 - t1)
        n_checks = sum(len(v) for v in g.check_instances.values())
        print(
            f"{domain.parent.name:28} {problem.stem:8} {problem.stat().st_size:7d} {t1 - t0:7.3f} {t2 - t1:8.3f} "
            f"{len(g.actions):8d} {len(g.reachable_atoms):7d} {n_checks:6d}"
        )
    print(f"total grounding time {total:.3f} s; slowest {worst[0]} {worst[1]:.3f} s")
    if args.search:
        search_p01(args.ipc, args.timeout)


def search_p01(ipc: Path, timeout: float) -> None:
    """First plan of the lazy search (greedy, h_FF) on each domain's p01."""
    from attachplan.search.lazy import LazySearch

    print(f"\n{'domain':28} {'search_s':>8} {'status':>10} {'length':>6} {'expansions':>10}")
    for d in sorted(p for p in ipc.iterdir() if (p / "p01.pddl").is_file()):
        task = load_task(d / "domain.pddl", d / "p01.pddl")
        g = ground(task)
        t0 = time.perf_counter()
        out = LazySearch(task, KnowledgeBase(task, {}), g, {}, Deadline(timeout)).first_plan()
        t1 = time.perf_counter()
        print(f"{d.name:28} {t1 - t0:8.3f} {out.status!s:>10} {out.horizon or '-':>6} {out.expansions:10d}")


if __name__ == "__main__":
    main()
