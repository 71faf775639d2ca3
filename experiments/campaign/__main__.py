"""``python -m experiments.campaign``: run a profile, then build its tables and plots.

Runs go to Dask distributed: an embedded LocalCluster (one worker process per
slot, ``--workers N``, default: the cores), or the scheduler at ``--scheduler
tcp://HOST:PORT`` (or ``$DASK_SCHEDULER_ADDRESS``); ``--local`` runs on
threads of this process without Dask.  Exit codes: 0 done, 1 the scheduler went
away (what finished is saved; run again to resume), 2 refused before any run
(a missing optional dependency, the results directory held by another
campaign), 130 interrupted.

Examples::

    python -m experiments.campaign run --profile quick             # minutes
    python -m experiments.campaign run --profile full --workers 2  # hours; resumable
    python -m experiments.campaign run --profile full --scheduler tcp://head:8786
    python -m experiments.campaign list --profile quick         # the grid, no runs
    python -m experiments.campaign report --profile quick       # tables + plots again
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
from pathlib import Path

from experiments.campaign.grid import BACKENDS, METHOD_BY_SLUG, PROFILES, ROOT, RunSpec, build_grid
from experiments.campaign.runner import Limits, pending, run_all
from experiments.campaign.store import Store, StoreLocked

EXIT_LOST, EXIT_REFUSED, EXIT_INTERRUPTED = 1, 2, 130

OPTIONAL = {"matplotlib": "the plots", "distributed": "running on Dask"}
"""Optional dependencies of the campaign (the ``experiments`` extra) and what needs them (bokeh, for Dask's
dashboard, is optional: without it the campaign says so and runs)."""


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
        p.add_argument("--backends", nargs="+", choices=list(BACKENDS), default=None)
        p.add_argument("--plan-modes", nargs="+", choices=["first", "all"], default=None)
        p.add_argument("--domains", nargs="+", default=None)
        p.add_argument("--peers", nargs="*", default=None,
                       help="peers to include (default: the profile's; give none to run without peers)")
        if name == "run":
            p.add_argument("--workers", "--jobs", dest="workers", type=int, default=os.cpu_count() or 1,
                           help="worker processes of the embedded cluster, or threads with --local "
                                "(default: the cores); with --scheduler the cluster's workers count")
            p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                           help="run on this Dask scheduler (default: $DASK_SCHEDULER_ADDRESS, else an embedded "
                                "LocalCluster)")
            p.add_argument("--local", action="store_true",
                           help="run on threads of this process, without Dask (the pre-Dask pool)")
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


def missing_dependencies(*, dask: bool, plots: bool) -> list[str]:
    """The optional dependencies the command needs that are not installed, with what needs them."""
    wanted = (["distributed"] if dask else []) + (["matplotlib"] if plots else [])
    return [f"{name} ({OPTIONAL[name]})" for name in wanted if importlib.util.find_spec(name) is None]


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.command in ("run", "report"):
        running = args.command == "run"
        missing = missing_dependencies(dask=running and not args.local,
                                       plots=not (running and args.no_report))
        if missing:
            print("error: missing optional dependencies: " + ", ".join(missing)
                  + '; install them with: pip install -e ".[experiments]"', file=sys.stderr)
            return EXIT_REFUSED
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
        try:
            with store.locked():
                code = _run(args, grid.runs, store, limits, censor_after, results)
        except StoreLocked as exc:
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_REFUSED
        if code or args.no_report:
            return code
    from experiments import plots, tables

    records = store.load()
    written = tables.write_all(records, results, profile=profile.name, notes=grid.notes)
    written += plots.write_all(records, results / "plots")
    for p in written:
        print(f"wrote {p}", file=sys.stderr)
    return 0


def _run(args: argparse.Namespace, runs: tuple[RunSpec, ...], store: Store, limits: Limits, censor_after: int,
         results: Path) -> int:
    """Run what is pending, holding the store's lock."""
    todo = pending(runs, store, retry=args.retry)
    scheduler = None if args.local else cluster_address(args.scheduler)
    where = (f"{args.workers} threads of this process" if args.local else f"the workers of {scheduler}" if scheduler
             else f"{args.workers} worker processes of an embedded Dask cluster")
    print(f"profile {args.profile}: {len(runs)} runs, {len(runs) - len(todo)} already done, "
          f"{len(todo)} to run on {where}; limits {limits.timeout_s:g} s, {limits.memory_mb} MB"
          + (f"; ladders censored after {censor_after} consecutive limits" if censor_after else "")
          + f"; results in {results}", file=sys.stderr)
    history = store.load()
    try:
        if args.local:
            run_all(todo, limits, store, args.workers, censor_after=censor_after, history=history)
        else:
            from experiments.campaign import cluster  # optional dependency, checked in main

            try:
                cluster.run_on_dask(todo, limits, store, scheduler=scheduler, workers=args.workers,
                                    censor_after=censor_after, history=history)
            except cluster.ClusterFailed as exc:
                print(f"\nerror: {exc}; the {len(store.load())} records received are saved; run the same command "
                      "again to resume", file=sys.stderr)
                return EXIT_LOST
    except KeyboardInterrupt:
        print("\ninterrupted: finished runs are saved; run the same command again to resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0


def cluster_address(given: str | None) -> str | None:
    """``--scheduler``, else ``$DASK_SCHEDULER_ADDRESS``, else None (the embedded cluster)."""
    return given or os.environ.get("DASK_SCHEDULER_ADDRESS") or None


if __name__ == "__main__":
    sys.exit(main())
