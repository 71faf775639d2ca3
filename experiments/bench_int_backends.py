"""Benchmark (issue 33): the asp and the search backend side by side at INT, every plan, on the same instances.

Per instance, ``--repeats`` alternating runs of ``attachplan solve DOMAIN PROBLEM --mode int --plans all`` on
each backend, each a fresh process under the shared benchmark lock (experiments/benchlock.py), its
``--stats`` read back; prints the medians of the total time, asp / search, the time to the first plan, and
whether both found the same H* and number of plans (the plan sets themselves are compared by the tests), and the
asp loop's seconds on the empty horizons below H* (``extra.time_unsat_s``).

    python -m experiments.bench_int_backends pddl/legged/p2[1-5].pddl [--repeats 3] [--timeout 600]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from experiments.benchlock import ROOT, bench_lock

BACKENDS = ("asp", "search")


def one(domain: Path, problem: Path, backend: str, timeout: float) -> dict[str, object]:
    """One run's statistics (``--stats``), or ``{"status": ...}`` when it wrote none."""
    with tempfile.TemporaryDirectory() as tmp:
        stats = Path(tmp) / "stats.json"
        cmd = [sys.executable, "-m", "attachplan", "solve", str(domain), str(problem), "--backend", backend,
               "--mode", "int", "--plans", "all", "--timeout", str(timeout), "--out", str(Path(tmp) / "plans"),
               "--stats", str(stats)]
        with bench_lock():
            proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout + 120)
        if not stats.exists():
            return {"status": f"exit {proc.returncode}"}
        out: dict[str, object] = json.loads(stats.read_text())
        return out


def median(runs: list[dict[str, object]], key: str) -> float:
    values = [float(r[key]) for r in runs if isinstance(r.get(key), (int, float))]  # type: ignore[arg-type]
    return statistics.median(values) if values else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("problems", nargs="+", type=Path, help="problem files (the domain: domain.pddl beside each)")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=600.0)
    args = ap.parse_args()
    print(f"{'instance':22} {'H*':>3} {'plans':>5} {'asp s':>8} {'search s':>8} {'asp/search':>10} "
          f"{'asp 1st':>8} {'search 1st':>10} {'asp empty':>9}  same")
    for problem in args.problems:
        domain = problem.parent / "domain.pddl"
        runs: dict[str, list[dict[str, object]]] = {b: [] for b in BACKENDS}
        for _ in range(args.repeats):
            for b in BACKENDS:
                runs[b].append(one(domain, problem, b, args.timeout))
        total = {b: median(runs[b], "time_total_s") for b in BACKENDS}
        empty = [e.get("time_unsat_s") for r in runs["asp"] if isinstance(e := r.get("extra"), dict)]
        unsat = statistics.median([float(x) for x in empty if isinstance(x, (int, float))] or [float("nan")])
        first = {b: median(runs[b], "time_first_s") for b in BACKENDS}
        found = {b: {(r.get("status"), r.get("horizon"), r.get("plans_found")) for r in runs[b]} for b in BACKENDS}
        same = len(found["asp"] | found["search"]) == 1
        h, n = next(iter(found["search"]))[1:] if found["search"] else (None, None)
        name = f"{problem.parent.name} {problem.stem}"
        print(f"{name:22} {h!s:>3} {n!s:>5} {total['asp']:8.1f} {total['search']:8.1f} "
              f"{total['asp'] / total['search']:10.2f} {first['asp']:8.1f} {first['search']:10.1f} {unsat:9.1f}  "
              f"{'yes' if same else 'NO ' + repr(found)}", flush=True)


if __name__ == "__main__":
    main()
