"""``python -m experiments.campaign``: run a profile, then build its tables and plots.

Examples::

    python -m experiments.campaign run --profile quick          # minutes
    python -m experiments.campaign run --profile full --jobs 2  # hours; resumable
    python -m experiments.campaign list --profile quick         # the grid, no runs
    python -m experiments.campaign report --profile quick       # tables + plots again
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from experiments.campaign.grid import METHOD_BY_SLUG, PROFILES, ROOT, build_grid
from experiments.campaign.runner import Limits, pending, run_all
from experiments.campaign.store import Store


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m experiments.campaign", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)
    for name, help_ in (("run", "run the pending runs of a profile, then write tables and plots"),
                        ("list", "print the grid (and what was left out) without running"),
                        ("report", "write tables and plots from the stored records")):
        p = sub.add_parser(name, help=help_)
        p.add_argument("--profile", choices=sorted(PROFILES), default="quick")
        p.add_argument("--results", type=Path, default=None,
                       help="results directory (default: experiments/results/<profile>, git-ignored)")
        p.add_argument("--methods", nargs="+", choices=sorted(METHOD_BY_SLUG), default=None)
        p.add_argument("--backends", nargs="+", choices=["asp", "search"], default=None)
        p.add_argument("--plan-modes", nargs="+", choices=["first", "all"], default=None)
        p.add_argument("--domains", nargs="+", default=None)
        p.add_argument("--peers", nargs="*", default=None,
                       help="peers to include (default: the profile's; give none to run without peers)")
        if name == "run":
            p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="parallel runs (default: cores)")
            p.add_argument("--timeout", type=float, default=None, help="seconds per run (default: profile's)")
            p.add_argument("--memory", type=int, default=None, help="MB of address space per run (RLIMIT_AS)")
            p.add_argument("--max-plans", type=int, default=None)
            p.add_argument("--censor-after", type=int, default=None, metavar="N",
                           help="climb each (domain, method, backend, plan mode) ladder in order of H* and stop it "
                                "after N consecutive timeouts/memouts, recording its harder runs as 'censored' "
                                "(default: the profile's; 0: run every run)")
            p.add_argument("--retry", nargs="*", default=["error"],
                           help="outcomes to run again on resume (default: error)")
            p.add_argument("--no-report", action="store_true", help="skip tables and plots at the end")
    return ap


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    profile = PROFILES[args.profile]
    results = (args.results or ROOT / "experiments" / "results" / profile.name).resolve()
    store = Store(results)
    grid = build_grid(profile, methods=args.methods, backends=args.backends, plan_modes=args.plan_modes,
                      domains=args.domains, peers=args.peers)
    for note in grid.notes:
        print(f"note: {note}", file=sys.stderr)
    if args.command == "list":
        todo_keys = {r.key for r in pending(grid.runs, store)}
        for r in grid.runs:
            mark = "  " if r.key in todo_keys else "* "
            print(mark + r.key + "  " + " ".join(f"{c}={lv}" for c, lv in r.modes))
        print(f"{len(grid.runs)} runs, {len(todo_keys)} pending (* = done)", file=sys.stderr)
        return 0
    if args.command == "run":
        limits = Limits(
            timeout_s=args.timeout if args.timeout is not None else profile.timeout_s,
            memory_mb=args.memory if args.memory is not None else profile.memory_mb,
            max_plans=args.max_plans if args.max_plans is not None else profile.max_plans,
        )
        censor_after = args.censor_after if args.censor_after is not None else profile.censor_after
        todo = pending(grid.runs, store, retry=args.retry)
        print(f"profile {profile.name}: {len(grid.runs)} runs, {len(grid.runs) - len(todo)} already done, "
              f"{len(todo)} to run on {args.jobs} slots; limits {limits.timeout_s:g} s, {limits.memory_mb} MB"
              + (f"; ladders censored after {censor_after} consecutive limits" if censor_after else "")
              + f"; results in {results}", file=sys.stderr)
        try:
            run_all(todo, limits, store, args.jobs, censor_after=censor_after, history=store.load())
        except KeyboardInterrupt:
            print("\ninterrupted: finished runs are saved; run the same command again to resume", file=sys.stderr)
            return 130
        if args.no_report:
            return 0
    from experiments import plots, tables

    records = store.load()
    written = tables.write_all(records, results, profile=profile.name, notes=grid.notes)
    written += plots.write_all(records, results / "plots")
    for p in written:
        print(f"wrote {p}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
