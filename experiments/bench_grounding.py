"""Time grounding (:func:`attachplan.grounding.ground`) on the largest IPC problem of each domain.

Usage: ``python experiments/bench_grounding.py [IPC_DIR] [--all]``.  Prints, per
domain, the problem (the largest file, or every problem with ``--all``), the
time to parse and check the task, the time to ground it (relaxed program
through gringo, then instantiation into NNF operators), and the counts.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from attachplan.checker import load_task
from attachplan.grounding import ground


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
    parser.add_argument("ipc", nargs="?", default="/work/shared/ipc", type=Path)
    parser.add_argument("--all", action="store_true", help="every problem, not only the largest per domain")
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


if __name__ == "__main__":
    main()
