"""Benchmark: how fast a run stops on SIGINT / SIGTERM, on each backend, at random moments.

A long run (every plan of length 7 of legged p01) gets a signal once it is
under way (after its first progress line, plus a random delay); the time
from the signal to the process's exit is measured, with the statistics it
wrote checked to agree with the plans. Prints medians and maxima per backend
and signal.

    python -m experiments.bench_stop [--trials 5]
"""

from __future__ import annotations

import argparse
import json
import random
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from attachplan.registry import BACKENDS

ROOT = Path(__file__).resolve().parent.parent


def trial(backend: str, signum: int, rng: random.Random) -> tuple[float, bool]:
    with tempfile.TemporaryDirectory() as tmp:
        out, stats = Path(tmp) / "plans", Path(tmp) / "s.json"
        argv = [sys.executable, "-m", "attachplan", "solve", str(ROOT / "pddl/legged/domain.pddl"),
                str(ROOT / "pddl/legged/p01.pddl"), "--backend", backend, "--plans", "all", "--horizon", "7",
                "--out", str(out), "--stats", str(stats)]
        proc = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        assert proc.stderr is not None
        proc.stderr.readline()
        time.sleep(rng.uniform(0.0, 3.0))
        start = time.perf_counter()
        proc.send_signal(signum)
        proc.communicate(timeout=60)
        latency = time.perf_counter() - start
        data = json.loads(stats.read_text()) if stats.exists() else {}
        written = len(list(out.glob("plan.*"))) if out.exists() else 0
        agrees = proc.returncode == 11 and data.get("plans_found") == written
        return latency, agrees


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=5)
    args = parser.parse_args()
    rng = random.Random(7)
    print(f"{'backend':8} {'signal':8} {'median s':>9} {'max s':>7}  stats agree")
    for backend in BACKENDS:
        for signum in (signal.SIGINT, signal.SIGTERM):
            runs = [trial(backend, signum, rng) for _ in range(args.trials)]
            lat = [r[0] for r in runs]
            print(f"{backend:8} {signal.Signals(signum).name:8} {statistics.median(lat):9.3f} {max(lat):7.3f}  "
                  f"{sum(r[1] for r in runs)}/{len(runs)}", flush=True)


if __name__ == "__main__":
    main()
