"""What the peer runners share: command line, exit codes, statistics file.

A peer runner is invoked as ``python -m experiments.peers.NAME DOMAIN PROBLEM
--plans 1|all --max-plans N --timeout S --stats FILE`` and exits with 0
(solved), 10 (no plan), 11 (a limit stopped it), 12 (skipped: the peer is not
installed or cannot run this instance; reason on stderr) or 2 (bad input).
The statistics file has the docs/statistics.md keys the peer can measure; others are null.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from attachplan.solving import peak_rss_mb, versions

EXIT_OK, EXIT_BAD_INPUT, EXIT_UNSOLVABLE, EXIT_LIMIT, EXIT_SKIPPED = 0, 2, 10, 11, 12


class Skip(Exception):
    """The peer cannot run here (not installed, unsupported construct); exit 12."""


@dataclass
class PeerArgs:
    domain: Path
    problem: Path
    all_plans: bool
    max_plans: int
    timeout: float
    stats: Path | None
    start: float = field(default_factory=time.monotonic)

    def remaining(self) -> float:
        return max(0.0, self.timeout - (time.monotonic() - self.start))

    @property
    def plan_cap(self) -> int:
        return self.max_plans if self.all_plans else 1


def parse_args(argv: list[str] | None, prog: str) -> PeerArgs:
    ap = argparse.ArgumentParser(prog=prog)
    ap.add_argument("domain", type=Path)
    ap.add_argument("problem", type=Path)
    ap.add_argument("--plans", default="1", choices=["1", "all"])
    ap.add_argument("--max-plans", type=int, default=10000)
    ap.add_argument("--timeout", type=float, default=600.0)
    ap.add_argument("--stats", type=Path, default=None)
    a = ap.parse_args(argv)
    return PeerArgs(a.domain, a.problem, a.plans == "all", a.max_plans, a.timeout, a.stats)


def base_stats(args: PeerArgs, peer: str) -> dict[str, Any]:
    """A docs/statistics.md-shaped dict with every figure null."""
    return {
        "instance": args.problem.stem, "domain": None, "backend": peer, "modes": {}, "status": None,
        "time_first_s": None, "time_all_s": None, "time_precompute_s": None, "time_total_s": None,
        "horizon": None, "plans_found": 0, "candidates_first": None, "candidates_all": None,
        "infeasible_first": None, "infeasible_all": None, "feasible_pct": None, "checks": {},
        "learned_constraints": None, "solver_restarts": None, "peak_rss_mb": None, "versions": versions(),
    }


def write_stats(args: PeerArgs, stats: dict[str, Any]) -> None:
    stats["peak_rss_mb"] = peak_rss_mb()
    if args.stats is None:
        return
    tmp = args.stats.with_suffix(".tmp")
    tmp.write_text(json.dumps(stats, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    tmp.replace(args.stats)


def run_peer(argv: list[str] | None, peer: str, body: Callable[[PeerArgs, dict[str, Any]], int]) -> int:
    """Parse arguments, run ``body(args, stats)`` (which fills ``stats``), write the stats, map errors to exit codes."""
    args = parse_args(argv, f"python -m experiments.peers.{peer}")
    stats = base_stats(args, peer)
    code: int
    try:
        code = body(args, stats)
    except Skip as exc:
        print(f"{peer}: skipped: {exc}", file=sys.stderr)
        stats["status"] = "skipped"
        code = EXIT_SKIPPED
    except MemoryError:
        print(f"{peer}: out of memory", file=sys.stderr)
        stats["status"] = "limit"
        code = EXIT_LIMIT
    stats["time_total_s"] = stats.get("time_total_s") or round(time.monotonic() - args.start, 6)
    if stats["status"] is None:
        stats["status"] = {EXIT_OK: "solved", EXIT_UNSOLVABLE: "unsolvable", EXIT_LIMIT: "limit"}.get(code, "error")
    write_stats(args, stats)
    return code
