"""Benchmark: ``--mode auto`` against every fixed assignment of levels, side by side.

On the quick profile's instances (the two easiest of each robotics domain,
by the generators' H*; the light checks and the real-robot ones), each of
the paper's methods (FILT, REPL, PRE, INT, PRE/FILT, PRE/REPL, PRE/INT: the
level of the pure checks / of the state-dependent ones) and ``--mode auto``
plan the first plan on each backend, one process per run.  The runs of one
instance are interleaved (every method once per round, in a shuffled order,
``--repeats`` rounds), so the machine's drift hits them alike, and the table
gives median wall times and auto's ratio to the best fixed method of each
instance (the target: 1.5x).

    python -m experiments.bench_auto [--backends asp search] [--repeats 5] [--timeout 30]
        [--domains legged manipulation legged-go1 manipulation-panda]
"""

from __future__ import annotations

import argparse
import json
import random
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


def run(domain_file: Path, problem: Path, modes: list[str], backend: str,
        timeout: float) -> tuple[float, str, dict[str, str]]:
    with tempfile.TemporaryDirectory() as tmp:
        stats = Path(tmp) / "s.json"
        argv = [sys.executable, "-m", "attachplan", "solve", str(domain_file), str(problem), "--backend", backend,
                "--timeout", str(timeout), "--stats", str(stats), "-q", *modes]
        start = time.perf_counter()
        subprocess.run(argv, cwd=ROOT, capture_output=True, timeout=timeout + 60)
        wall = time.perf_counter() - start
        data = json.loads(stats.read_text()) if stats.exists() else {"status": "error", "modes": {}}
    return (wall if data["status"] == "solved" else float("inf")), data["status"], data.get("modes") or {}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--backends", nargs="+", default=["asp", "search"])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--timeout", type=float, default=30.0)
    parser.add_argument("--domains", nargs="+", default=["legged", "manipulation", "legged-go1", "manipulation-panda"])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = random.Random(args.seed)
    print(f"first plan, median wall s of {args.repeats} interleaved rounds (process start included), "
          f"--timeout {args.timeout:g} (inf: not solved)\n")
    print("| backend | instance | auto chose | auto (s) | best fixed | best (s) | auto / best | every method (s) |")
    print("|---|---|---|---|---|---|---|---|")
    worst = 0.0
    for backend in args.backends:
        for domain in args.domains:
            dfile = ROOT / "pddl" / domain / "domain.pddl"
            for problem in easiest(domain, 2):
                runs: dict[str, list[str]] = {"auto": ["--mode", "auto"]}
                for method in METHODS:
                    modes = modes_for(dfile, problem, method.pure, method.dependent)
                    if modes is not None:
                        runs[method.name] = modes
                times: dict[str, list[float]] = {k: [] for k in runs}
                chose = ""
                for _ in range(args.repeats):
                    order = list(runs)
                    rng.shuffle(order)
                    for label in order:
                        wall, _status, modes = run(dfile, problem, runs[label], backend, args.timeout)
                        times[label].append(wall)
                        if label == "auto" and modes:
                            chose = "/".join(f"{c}={lv}" for c, lv in sorted(modes.items()))
                med = {k: statistics.median(v) for k, v in times.items()}
                auto = med.pop("auto")
                best_label = min(med, key=lambda k: med[k])
                ratio = auto / med[best_label]
                worst = max(worst, ratio)
                cells = ", ".join(f"{k} {v:.2f}" for k, v in med.items())
                print(f"| {backend} | {domain} {problem.stem} | {chose} | {auto:.2f} | {best_label} | "
                      f"{med[best_label]:.2f} | {ratio:.2f} | {cells} |", flush=True)
    print(f"\nworst ratio auto / best fixed: {worst:.2f} (target 1.5)")


if __name__ == "__main__":
    main()
