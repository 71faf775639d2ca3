"""Benchmark: hybrid REPL (``--repl-batch N``) against the paper's REPL (N = 1) and FILT (issue 13, item 4).

Hybrid REPL checks up to N candidates of one solver call before it learns
from all of them, so one round learns from many.  Side by side in one run,
one child process per run, every check at the level (``--mode repl`` /
``--mode filt``), all plans of length H*:

    python -m experiments.bench_repl_batch [--backend asp] [--batches 1 8 0] [--repeats 3] [--timeout 60]
        [--instances legged/p01 legged/p05 manipulation/p01 ...]

Prints per instance and way the median wall time to all plans (``>T`` at
the limit), the time to the first plan, the candidates checked, the learned
constraints and the plans, then each way's ratio to plain REPL (median
over the instances both solved).  Holds the benchmark lock
(``/tmp/attachplan-bench.lock``) for each instance's runs, so that its ways
are timed side by side with no other benchmark in between.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from experiments.benchlock import bench_lock

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_INSTANCES = ["legged/p01", "legged/p03", "legged/p05", "manipulation/p01", "manipulation/p02"]


def run(instance: str, backend: str, extra: list[str], timeout: float) -> tuple[float, dict[str, object]]:
    domain, problem = instance.split("/")
    with tempfile.TemporaryDirectory() as tmp:
        stats = Path(tmp) / "s.json"
        argv = [sys.executable, "-m", "attachplan", "solve", str(ROOT / "pddl" / domain / "domain.pddl"),
                str(ROOT / "pddl" / domain / f"{problem}.pddl"), "--backend", backend, "--plans", "all",
                "--timeout", str(timeout), "--stats", str(stats), "-q", *extra]
        start = time.perf_counter()
        with contextlib.suppress(subprocess.TimeoutExpired):
            subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=timeout + 60)
        elapsed = time.perf_counter() - start
        data = json.loads(stats.read_text()) if stats.exists() else {"status": "error"}
    return elapsed, data


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--backend", default="asp")
    parser.add_argument("--batches", nargs="+", type=int, default=[1, 8, 0])
    parser.add_argument("--timeout", type=float, default=60.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--instances", nargs="+", default=DEFAULT_INSTANCES)
    parser.add_argument("--restart", action="store_true",
                        help="repl rebuilds the solver after each call (the paper's variant), where a call is dear")
    args = parser.parse_args()
    extra = ["--restart"] if args.restart else []
    ways: dict[str, list[str]] = {f"repl N={n}": ["--mode", "repl", "--repl-batch", str(n), *extra]
                                  for n in args.batches}
    ways["filt"] = ["--mode", "filt"]
    print(f"{args.backend}, all plans, --timeout {args.timeout:g}, median of {args.repeats}"
          f"{', repl with --restart' if args.restart else ''} (shared 2-core machine)")
    print("| instance | way | status | all (s) | first (s) | candidates | learned | plans |")
    print("|---|---|---|---|---|---|---|---|")
    times: dict[str, dict[str, float]] = {}
    for inst in args.instances:
        with bench_lock():
            results = {way: [run(inst, args.backend, extra, args.timeout) for _ in range(args.repeats)]
                       for way, extra in ways.items()}
        for way, runs in results.items():
            data = runs[-1][1]
            status = str(data.get("status"))
            t = statistics.median(r[0] for r in runs)
            firsts = [float(str(r[1]["time_first_s"])) for r in runs if isinstance(r[1].get("time_first_s"), float)]
            first = f"{statistics.median(firsts):.2f}" if firsts else "-"
            if status == "solved":
                times.setdefault(way, {})[inst] = t
            shown = f"{t:.2f}" if status == "solved" else f">{args.timeout:g}" if status == "limit" else status
            print(f"| {inst} | {way} | {status} | {shown} | {first} | {data.get('candidates_all')} | "
                  f"{data.get('learned_constraints')} | {data.get('plans_found')} |", flush=True)
    base = times.get(f"repl N={args.batches[0]}", {})
    for way, per in times.items():
        common = [i for i in per if i in base]
        if common:
            ratio = statistics.median(per[i] / base[i] for i in common)
            print(f"{way}: solved {len(per)}; median time / repl N={args.batches[0]}: {ratio:.2f} "
                  f"over {len(common)} instances")


if __name__ == "__main__":
    main()
