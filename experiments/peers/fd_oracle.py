"""Peer ``fd-oracle``: Fast Downward / SymK on ``attachplan compile --to pddl`` output.

The checks are precomputed by ``attachplan compile --to pddl --out DIR`` (every
check at ``pre``: the needed instances become facts), and a classical planner
solves the result:

- ``--plans 1``: Fast Downward ``--alias lama-first`` (the search backend's
  default engine family);
- ``--plans all``: SymK ``symq_bd(simple=true, plan_selection=top_k(N),
  quality=1.0)``: every cost-optimal (here: shortest, unit costs) simple plan,
  at most N -- the same set as attachplan's ``--plans all`` (a shortest plan
  never revisits a state, so "simple" loses none).

``time_total_s`` is the planner's time only; the compile step (precomputation)
is reported as ``time_precompute_s`` and is *excluded* -- from the time and
from the limit: compiling and planning get one time limit each (the campaign
allows this peer twice the wall clock) -- so the ratio against
attachplan's INT measures what interleaving costs over a planner that is given
every check result for free.  Domains with state-dependent checks or
``always`` constraints cannot be compiled (``compile`` refuses): skipped.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
import time
from importlib import resources
from pathlib import Path
from typing import Any

from experiments.peers.common import EXIT_LIMIT, EXIT_OK, EXIT_UNSOLVABLE, PeerArgs, Skip, run_peer

CLI_BOOT = "from attachplan.cli import run; run()"


def driver(package: str) -> Path:
    """The ``fast-downward.py`` driver shipped inside ``up_fast_downward`` or ``up_symk``."""
    try:
        sub = "downward" if package == "up_fast_downward" else "symk"
        path = Path(str(resources.files(package).joinpath(sub, "fast-downward.py")))
    except ModuleNotFoundError:
        raise Skip(f"{package} is not installed") from None
    if not path.is_file():
        raise Skip(f"{package} has no planner driver at {path}")
    return path


def compile_classical(args: PeerArgs, out: Path) -> tuple[float, dict[str, dict[str, Any]]]:
    """Run ``attachplan compile --to pddl``; returns its time and per-check instance counts."""
    cmd = [sys.executable, "-c", CLI_BOOT, "compile", str(args.domain), str(args.problem), "--to", "pddl",
           "--out", str(out)]
    start = time.monotonic()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=max(1.0, args.timeout))
    except subprocess.TimeoutExpired:
        raise TimeoutError("compile --to pddl did not finish within the time limit") from None
    elapsed = time.monotonic() - start
    if proc.returncode != 0:
        msg = (proc.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise Skip(f"attachplan compile --to pddl refused this task: {msg}")
    checks: dict[str, dict[str, Any]] = {}
    for m in re.finditer(r"check (\S+): (\d+) instances evaluated, (\d+) true", proc.stderr):
        n, true = int(m.group(2)), int(m.group(3))
        checks[m.group(1)] = {"distinct": n, "calls": n, "false": n - true, "time_s": None}
    return elapsed, checks


def plan(args: PeerArgs, workdir: Path) -> tuple[int, int | None, float]:
    """Run the classical planner; returns (plans found, plan length, seconds)."""
    dom, prob = workdir / "domain.pddl", workdir / "problem.pddl"
    if args.all_plans:
        search = (f"symq_bd(simple=true,plan_selection=top_k(num_plans={args.max_plans},dump_plans=false),"
                  "quality=1.0)")
        cmd = [sys.executable, str(driver("up_symk")), "--plan-file", str(workdir / "plan"), str(dom), str(prob),
               "--search", search]
    else:
        cmd = [sys.executable, str(driver("up_fast_downward")), "--plan-file", str(workdir / "plan"), "--alias",
               "lama-first", str(dom), str(prob)]
    start = time.monotonic()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=workdir, timeout=max(1.0, args.timeout))
    except subprocess.TimeoutExpired:
        raise TimeoutError("the classical planner did not finish within the time limit") from None
    elapsed = time.monotonic() - start
    files = sorted(workdir.glob("plan*"))
    if not files:
        if "Search stopped without finding a solution" in proc.stdout or proc.returncode in (11, 12):
            return 0, None, elapsed
        raise RuntimeError(f"planner failed (exit {proc.returncode}): {proc.stdout[-400:]} {proc.stderr[-400:]}")
    steps = [ln for ln in files[0].read_text().splitlines() if ln.strip().startswith("(")]
    return len(files), len(steps), elapsed


def body(args: PeerArgs, stats: dict[str, Any]) -> int:
    with tempfile.TemporaryDirectory(prefix="fd-oracle-") as tmp:
        work = Path(tmp)
        try:
            pre_s, checks = compile_classical(args, work)
            stats["time_precompute_s"] = round(pre_s, 6)
            stats["checks"] = checks
            stats["modes"] = {c: "pre" for c in checks}
            n, length, plan_s = plan(args, work)
        except TimeoutError as exc:
            print(f"fd-oracle: {exc}", file=sys.stderr)
            return EXIT_LIMIT
    stats["time_total_s"] = round(plan_s, 6)
    stats["plans_found"] = n
    stats["horizon"] = length
    if n == 0:
        return EXIT_UNSOLVABLE
    stats["time_first_s" if not args.all_plans else "time_all_s"] = round(plan_s, 6)
    stats["infeasible_first"] = stats["infeasible_all"] = 0
    stats["feasible_pct"] = 100.0
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    return run_peer(argv, "fd-oracle", body)


if __name__ == "__main__":
    sys.exit(main())
