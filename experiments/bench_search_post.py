"""Benchmark: the search backend's filt and repl in process (lazy search) against a Fast Downward loop.

Before, ``--backend search --mode repl`` started a new Fast Downward run
(translate + search) for every learned constraint, and filt enumerated with
SymK; now both run on attachplan's lazy search in one process, the learned
check values reaching it through K (``--engine fast-downward`` keeps the old
way).  Side by side in one run, one process per run, first plan:

    python -m experiments.bench_search_post [--timeout 60] [--instances p01 p05 ...] [--repeats 1]

Prints per instance and method the median wall time (or ``>T`` at the limit),
the candidates checked and the learned constraints, then how many instances
each way solved.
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

ROOT = Path(__file__).resolve().parent.parent

WAYS = {
    "lazy (new default)": [],
    "fast-downward loop": ["--engine", "fast-downward"],
}


def run(domain: str, problem: str, level: str, extra: list[str], timeout: float) -> tuple[float, dict[str, object]]:
    with tempfile.TemporaryDirectory() as tmp:
        stats = Path(tmp) / "s.json"
        argv = [sys.executable, "-m", "attachplan", "solve", str(ROOT / "pddl" / domain / "domain.pddl"),
                str(ROOT / "pddl" / domain / f"{problem}.pddl"), "--backend", "search", "--mode", level,
                "--timeout", str(timeout), "--stats", str(stats), "-q", *extra]
        start = time.perf_counter()
        subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=timeout + 60)
        elapsed = time.perf_counter() - start
        data = json.loads(stats.read_text()) if stats.exists() else {"status": "error"}
    return elapsed, data


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--timeout", type=float, default=60.0)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--domain", default="legged")
    parser.add_argument("--levels", nargs="+", default=["repl", "filt"])
    parser.add_argument("--instances", nargs="+", default=[f"p{i:02d}" for i in range(1, 21)])
    parser.add_argument("--ways", nargs="+", choices=["lazy", "fd"], default=["lazy", "fd"],
                        help="which ways to run (default: both)")
    args = parser.parse_args()
    ways = {w: extra for w, extra in WAYS.items() if ("lazy" if w.startswith("lazy") else "fd") in args.ways}
    solved = {(lv, w): 0 for lv in args.levels for w in ways}
    print(f"{args.domain}, first plan, --timeout {args.timeout:g}, median of {args.repeats}")
    print(f"{'instance':9} {'level':5} " + "  ".join(f"{w:>34}" for w in ways))
    for inst in args.instances:
        if not (ROOT / "pddl" / args.domain / f"{inst}.pddl").exists():
            continue
        for level in args.levels:
            cells = []
            for way, extra in ways.items():
                runs = [run(args.domain, inst, level, extra, args.timeout) for _ in range(args.repeats)]
                t = statistics.median(r[0] for r in runs)
                data = runs[-1][1]
                ok = data.get("status") == "solved"
                solved[(level, way)] += ok
                shown = f"{t:7.1f}s" if ok else f"   >{args.timeout:g}s" if data.get("status") == "limit" else \
                    f"{data.get('status')!s:>8}"
                cells.append(f"{shown} cand {data.get('candidates_first')!s:>5} learned "
                             f"{data.get('learned_constraints')!s:>5}")
            print(f"{inst:9} {level:5} " + "  ".join(f"{c:>34}" for c in cells), flush=True)
    for level in args.levels:
        print(f"{level}: solved " + ", ".join(f"{w} {solved[(level, w)]}" for w in ways))


if __name__ == "__main__":
    main()
