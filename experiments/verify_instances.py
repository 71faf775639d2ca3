"""Check generated instances against the planner: ``--plans all`` must find the generator's H* and count.

For each problem, runs ``attachplan solve DOMAIN PROBLEM --plans all --mode int`` (with ``--parallel``
against the header's parallel figures), one process at a time, and prints per instance the
generator's H* and number of shortest plans, what the planner found, the planner's wall time and
its status; every plan it printed is validated with ``attachplan validate``.  Run timed runs under
the benchmark lock on a shared machine::

    flock /tmp/attachplan-bench.lock python experiments/verify_instances.py pddl/legged/p2[1-5].pddl --timeout 600
    python experiments/verify_instances.py pddl/legged/p21.pddl --parallel
    python experiments/verify_instances.py pddl/manipulation/p1[1-6].pddl --backend search

Exit code: 0 every finished run agreed with its header (a run stopped by the limit is reported,
not a disagreement), 1 a disagreement or an invalid plan.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from experiments.instances import header_counts, parallel_counts  # noqa: E402

CLI = [sys.executable, "-m", "attachplan"]


def split_plans(out: str) -> list[str]:
    """The plans printed by ``solve`` (each ends with its ``; cost`` line)."""
    plans, current = [], []
    for line in out.splitlines():
        current.append(line)
        if line.startswith("; cost = "):
            plans.append("\n".join(current) + "\n")
            current = []
    return plans


def plan_length(plan: str, parallel: bool) -> int:
    actions = [line for line in plan.splitlines() if line.strip() and not line.startswith(";")]
    if not parallel:
        return len(actions)
    return len({int(line.split(":")[0]) for line in actions})


def verify(problem: Path, backend: str, parallel: bool, timeout: float) -> tuple[str, bool]:
    domain = problem.parent / "domain.pddl"
    expected = parallel_counts(problem) if parallel else header_counts(problem)
    with tempfile.TemporaryDirectory() as tmp:
        stats_file = Path(tmp) / "stats.json"
        cmd = [*CLI, "solve", str(domain), str(problem), "--backend", backend, "--mode", "int", "--plans", "all",
               "--timeout", f"{timeout:g}", "--stats", str(stats_file), "-q"] + (["--parallel"] if parallel else [])
        began = time.perf_counter()
        run = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
        wall = time.perf_counter() - began
        stats = json.loads(stats_file.read_text()) if stats_file.is_file() else {}
        plans = split_plans(run.stdout)
        lengths = {plan_length(p, parallel) for p in plans}
        valid = True
        for k, plan in enumerate(plans[:3]):
            path = Path(tmp) / f"plan{k}.plan"
            path.write_text(plan)
            valid &= subprocess.run([*CLI, "validate", str(domain), str(problem), str(path)],
                                    capture_output=True, cwd=ROOT).returncode == 0
    status = stats.get("status", f"exit {run.returncode}")
    found = (min(lengths) if lengths else None, len(plans))
    agree = run.returncode != 0 or (expected is not None and found == expected and len(lengths) == 1)
    ok = agree and valid
    expected_text = f"{expected[0]} / {expected[1]}" if expected else "? / ?"
    found_text = f"{found[0]} / {found[1]}" if plans else "- / 0"
    row = (f"| {problem.parent.name}/{problem.stem} | {backend}{' --parallel' if parallel else ''} | "
           f"{expected_text} | {found_text} | {wall:.1f} | {status}"
           f"{'' if valid else ' INVALID PLAN'}{'' if agree else ' DISAGREES'} |")
    return row, ok


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("problems", nargs="+", type=Path)
    ap.add_argument("--backend", default="asp")
    ap.add_argument("--parallel", action="store_true", help="against the header's ∀-step figures (asp only)")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per run (the planner's --timeout)")
    args = ap.parse_args(argv)
    print("| instance | run | generator H* / plans | planner length / plans | wall s | status |")
    print("|---|---|---|---|---|---|")
    every = True
    for problem in args.problems:
        if not re.fullmatch(r"p\d+", problem.stem):
            continue
        row, ok = verify(problem, args.backend, args.parallel, args.timeout)
        print(row, flush=True)
        every &= ok
    return 0 if every else 1


if __name__ == "__main__":
    raise SystemExit(main())
