"""Do the checks matter?  Infeasible candidates among the first 100, per check.

For every instance and every check C, plan on the asp backend with C at
``filt`` (optimistic while planning: every atom of C assumed true) and every
other check at ``int`` (real values while planning), enumerate candidate
plans from the shortest optimistic horizon on, and check each with the real
semantics, as filt does.  After ``--limit`` candidates (default 100), or when
the enumeration ends at the first horizon with a feasible plan, report how
many were infeasible and which check made each fail.  Because the other
checks are integrated for real, every failure is C's: the figure measures
how much planning *without* C goes wrong.

The candidate budget is imposed by wrapping the asp backend's candidate
hook (``_Run._consider``), which sees every candidate the backend checks;
the backend itself is unchanged.

Usage::

    python experiments/check_relevance.py [--domains legged manipulation] [--limit 100]
        [--timeout 120] [--instances p01 p02 ...] [--csv FILE]
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from attachplan import KnowledgeBase, load_task
from attachplan.attachments import bind_checks
from attachplan.solving import Deadline, SolveOptions, parse_modes, quiet

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Row:
    """One (instance, check) measurement."""

    domain: str
    instance: str
    check: str
    candidates: int
    infeasible: int
    failing_checks: str
    feasible_found: bool
    stopped: str
    seconds: float


class _Budget(Exception):
    """Raised inside the backend when the candidate budget is spent."""


def measure(domain: Path, problem: Path, check: str, limit: int, timeout: float) -> Row:
    """Run filt on ``check`` (int on the others) for at most ``limit`` candidates."""
    from attachplan.asp import backend as asp

    task = load_task(domain, problem)
    kb = KnowledgeBase(task, bind_checks(task))
    specs = ["int", f"{check}=filt"]
    options = SolveOptions(modes=parse_modes(specs, task), plans=None, timeout=timeout)
    seen: list[Any] = []
    original = asp._Run._consider

    def consider(run: Any, plan: Any) -> Any:
        sim = original(run, plan)
        seen.append(sim)
        if len(seen) >= limit:
            raise asp._Interrupted
        return sim

    asp._Run._consider = consider  # type: ignore[method-assign,assignment]
    start = time.perf_counter()
    try:
        result = asp.solve(task, kb, options, quiet, Deadline(timeout))
    finally:
        asp._Run._consider = original  # type: ignore[method-assign]
    elapsed = time.perf_counter() - start
    failures = Counter(_failing_check(s) for s in seen if not s.ok)
    stopped = "budget" if len(seen) >= limit else ("timeout" if result.status.value == "limit" else "exhausted")
    return Row(
        domain.parent.name,
        problem.stem,
        check,
        len(seen),
        sum(1 for s in seen if not s.ok),
        " ".join(f"{k}:{v}" for k, v in sorted(failures.items())),
        any(s.ok for s in seen),
        stopped,
        round(elapsed, 2),
    )


def _failing_check(sim: Any) -> str:
    """The check that made a candidate fail, or the failure kind."""
    if sim.failure is None:
        return ""
    return str(sim.failure.check[0]) if sim.failure.check else str(sim.failure.kind)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--domains", nargs="+", default=["legged", "manipulation"])
    ap.add_argument("--instances", nargs="*", default=None, help="problem stems, e.g. p01 p02 (default: all)")
    ap.add_argument("--limit", type=int, default=100)
    ap.add_argument("--timeout", type=float, default=120.0)
    ap.add_argument("--csv", type=Path, default=None)
    args = ap.parse_args(argv)
    rows: list[Row] = []
    print("domain instance check candidates infeasible failing feasible-found stopped seconds")
    for name in args.domains:
        domain = ROOT / "pddl" / name / "domain.pddl"
        problems = sorted((ROOT / "pddl" / name).glob("p[0-9][0-9].pddl"))
        if args.instances:
            problems = [p for p in problems if p.stem in args.instances]
        checks = list(load_task(domain, problems[0]).checks) if problems else []
        for problem in problems:
            for check in checks:
                row = measure(domain, problem, check, args.limit, args.timeout)
                rows.append(row)
                print(
                    f"{row.domain} {row.instance} {row.check} {row.candidates} {row.infeasible} "
                    f"{row.failing_checks or '-'} {row.feasible_found} {row.stopped} {row.seconds}",
                    flush=True,
                )
    if args.csv:
        with args.csv.open("w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(Row.__dataclass_fields__)
            for r in rows:
                writer.writerow([getattr(r, f) for f in Row.__dataclass_fields__])
    return 0


if __name__ == "__main__":
    sys.exit(main())
