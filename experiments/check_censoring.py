"""Test the censoring inference of a campaign: run censored runs for real.

A censored run (``--censor-after N``) was never started: its ladder had hit
the limit N times in a row on easier instances, and the tables count it as
stopped by the limit.  This script checks that inference on a sample.  Of
every censored ladder it takes the *easiest* censored run (the one right
after the streak, the most likely to finish), picks ``--sample`` of them at
random (seeded), runs each exactly as the campaign would have (same command,
same limits, own process) and prints whether it finished within the limit.
Every one that finishes is a run the tables counted wrongly as a timeout.

    python experiments/check_censoring.py --profile full --sample 12

The records are written to ``<results>/censor_check.jsonl`` (not into the
campaign's store: the tables keep the campaign as it ran).
"""

from __future__ import annotations

import argparse
import json
import random
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from experiments.campaign.grid import RunSpec  # noqa: E402
from experiments.campaign.runner import Limits, execute, instance_rank, ladder_key  # noqa: E402
from experiments.campaign.store import Record, Store, atomic_write_text  # noqa: E402
from experiments.tables import finished as finished_run  # noqa: E402


def spec_of(rec: Record) -> RunSpec:
    """The run a record describes (as the grid built it)."""
    return RunSpec(
        domain=rec["domain"], instance=rec["instance"], method=rec["method"], backend=rec["backend"],
        plan_mode=rec["plan_mode"], domain_file=rec["domain_file"], problem_file=rec["problem_file"],
        modes=tuple(sorted(rec.get("modes", {}).items())), peer=rec.get("peer"), compare_to=rec.get("compare_to"),
        options=tuple(rec.get("options", ())),
    )


def first_censored_per_ladder(records: list[Record]) -> list[Record]:
    """Of each ladder (domain, method, backend, plan mode), its easiest censored record."""
    best: dict[tuple[str, str, str, str], Record] = {}
    for rec in records:
        if rec.get("outcome") != "censored":
            continue
        key = ladder_key(rec)
        if key not in best or instance_rank(rec["problem_file"]) < instance_rank(best[key]["problem_file"]):
            best[key] = rec
    return [best[k] for k in sorted(best)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--profile", default="full")
    ap.add_argument("--results", type=Path, default=None, help="default: experiments/results/<profile>")
    ap.add_argument("--sample", type=int, default=12, help="how many ladders to test (default 12)")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args(argv)
    results = (args.results or ROOT / "experiments" / "results" / args.profile).resolve()
    candidates = first_censored_per_ladder(Store(results).load())
    if not candidates:
        print(f"no censored runs in {results}", file=sys.stderr)
        return 1
    chosen = sorted(random.Random(args.seed).sample(candidates, min(args.sample, len(candidates))),
                    key=lambda r: r["key"])
    print(f"{len(candidates)} censored ladders; running the easiest censored run of {len(chosen)} of them",
          file=sys.stderr)
    scratch = results / "tmp"
    scratch.mkdir(parents=True, exist_ok=True)

    def run(rec: Record) -> Record | None:
        return execute(spec_of(rec), Limits(**rec["limits"]), scratch)

    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        done = list(pool.map(run, chosen))
    out = [r for r in done if r is not None]
    atomic_write_text(results / "censor_check.jsonl", "".join(json.dumps(r, sort_keys=True) + "\n" for r in out))
    finished = [r for r in out if finished_run(r)]
    print("| censored run | censored by | outcome now | wall (s) |")
    print("|:--|:--|:--|--:|")
    for rec, now in zip(chosen, done):
        if now is None:
            continue
        by = ", ".join(k.split("/")[1] for k in rec.get("censored_by", []))
        cut = now["outcome"] == "solved" and not finished_run(now)
        outcome = now["outcome"] + (" (cut by the limit)" if cut else "")
        print(f"| {rec['key']} | {by} | {outcome} | {now['wall_s']:.1f} |")
    print(f"\n{len(finished)} of {len(out)} censored runs finished within the limit when run", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
