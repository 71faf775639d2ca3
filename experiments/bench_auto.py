"""Benchmark: ``--mode auto`` against every fixed assignment of levels, side by side.

On the quick profile's instances (the two easiest of each robotics domain,
by the generators' H*), each of the paper's methods (FILT, REPL, PRE, INT,
PRE/FILT, PRE/REPL, PRE/INT: the level of the pure checks / of the
state-dependent ones) and ``--mode auto`` plan the first plan on a backend,
one process per run, median wall time of ``--repeats`` runs; the table gives
auto's ratio to the best fixed method of each instance (the target: 1.5x).

    python -m experiments.bench_auto [--backend asp] [--repeats 3] [--timeout 15] [--domains legged manipulation]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from attachplan import load_task
from experiments.campaign.grid import METHODS
from experiments.instances import header_counts

ROOT = Path(__file__).resolve().parent.parent


def easiest(domain: str, n: int) -> list[Path]:
    probs = sorted((ROOT / "pddl" / domain).glob("p*.pddl"), key=lambda p: (header_counts(p) or (99, 0))[0])
    return probs[:n]


def modes_for(domain_file: Path, problem: Path, pure: str | None, state: str | None) -> list[str] | None:
    task = load_task(domain_file, problem)
    out: list[str] = []
    for name, decl in sorted(task.checks.items()):
        level = state if decl.state_dependent else pure
        if level is None:
            return None
        out += ["--mode", f"{name}={level}"]
    return out


def run(domain_file: Path, problem: Path, modes: list[str], backend: str, timeout: float) -> tuple[float, str]:
    with tempfile.TemporaryDirectory() as tmp:
        stats = Path(tmp) / "s.json"
        argv = [sys.executable, "-m", "attachplan", "solve", str(domain_file), str(problem), "--backend", backend,
                "--timeout", str(timeout), "--stats", str(stats), "-q", *modes]
        start = time.perf_counter()
        subprocess.run(argv, cwd=ROOT, capture_output=True, timeout=timeout + 60)
        wall = time.perf_counter() - start
        status = json.loads(stats.read_text())["status"] if stats.exists() else "error"
    return (wall if status == "solved" else float("inf")), status


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--backend", default="asp")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--timeout", type=float, default=15.0)
    parser.add_argument("--domains", nargs="+", default=["legged", "manipulation"])
    args = parser.parse_args()
    print(f"backend {args.backend}, first plan, median wall s of {args.repeats}, --timeout {args.timeout:g} "
          "(inf: not solved)")
    worst = 0.0
    for domain in args.domains:
        dfile = ROOT / "pddl" / domain / "domain.pddl"
        for problem in easiest(domain, 2):
            times: dict[str, float] = {}
            for method in METHODS:
                modes = modes_for(dfile, problem, method.pure, method.dependent)
                if modes is not None:
                    times[method.name] = statistics.median(
                        run(dfile, problem, modes, args.backend, args.timeout)[0] for _ in range(args.repeats))
            auto = statistics.median(
                run(dfile, problem, ["--mode", "auto"], args.backend, args.timeout)[0] for _ in range(args.repeats))
            best_label = min(times, key=lambda k: times[k])
            ratio = auto / times[best_label]
            worst = max(worst, ratio)
            cells = "  ".join(f"{k} {v:.1f}" for k, v in times.items())
            print(f"{domain} {problem.stem}: auto {auto:.1f}  best {best_label} {times[best_label]:.1f}  "
                  f"ratio {ratio:.2f}   [{cells}]", flush=True)
    print(f"worst ratio auto / best fixed: {worst:.2f}")


if __name__ == "__main__":
    main()
