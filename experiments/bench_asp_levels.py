"""Benchmark: the asp backend's integration levels side by side (issue 3).

For each instance, every level runs in its own process (``attachplan solve
--backend asp --plans all --stats``), several times; the table shows medians
of time to the first and to all plans, distinct check evaluations,
candidates and infeasible candidates, and the ratio of ``repl`` with
``--restart`` (the paper's variant) to multi-shot ``repl``.

Levels: ``pre`` puts pure checks at pre and state-dependent ones at int (the
paper's PRE/INT where pre alone is impossible); ``int``, ``filt``, ``repl``
put every check at that level; ``repl-restart`` is ``repl --restart``.

    python -m experiments.bench_asp_levels [--repeats 3] [--timeout 120] [--quick]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from experiments.instances import ipc_dir

ROOT = Path(__file__).resolve().parent.parent
IPC = ipc_dir()

LEVELS = ("pre", "int", "filt", "repl", "repl-restart")


@dataclass(frozen=True)
class Instance:
    name: str
    domain: Path
    problem: Path


def instances(quick: bool) -> list[Instance]:
    out = [
        Instance("hop-bypass", ROOT / "tests/data/hop/domain.pddl", ROOT / "tests/data/asp_hop/p-bypass.pddl"),
        Instance("feat-1", ROOT / "tests/data/asp_feat/domain.pddl", ROOT / "tests/data/asp_feat/p01.pddl"),
    ]
    for d in ("miconic", "tpp") if quick else ("miconic", "tpp", "driverlog", "satellite"):
        if (IPC / d / "p01.pddl").is_file():
            out.append(Instance(f"{d}-p01", IPC / d / "domain.pddl", IPC / d / "p01.pddl"))
    for dom, count in (("legged", 2 if quick else 4), ("manipulation", 1 if quick else 2)):
        for i in range(1, count + 1):
            p = ROOT / "pddl" / dom / f"p{i:02d}.pddl"
            if p.is_file():
                out.append(Instance(f"{dom}-p{i:02d}", ROOT / "pddl" / dom / "domain.pddl", p))
    return out


def mode_args(level: str, inst: Instance) -> list[str]:
    if level == "pre":
        sys.path.insert(0, str(ROOT))
        from attachplan.checker import load_task

        task = load_task(inst.domain, inst.problem)
        args = []
        for name, decl in sorted(task.checks.items()):
            args += ["--mode", f"{name}={'int' if decl.state_dependent else 'pre'}"]
        return args
    if level == "repl-restart":
        return ["--mode", "repl", "--restart"]
    return ["--mode", level]


def run_once(inst: Instance, level: str, timeout: float) -> dict[str, Any]:
    with tempfile.TemporaryDirectory() as tmp:
        stats = Path(tmp) / "stats.json"
        cmd = [
            sys.executable, "-m", "attachplan", "solve", str(inst.domain), str(inst.problem),
            "--backend", "asp", "--plans", "all", "--timeout", str(timeout), "--stats", str(stats), "-q",
            *mode_args(level, inst),
        ]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout + 120, cwd=ROOT)
        if not stats.is_file():
            return {"status": f"error (exit {proc.returncode}): {proc.stderr.strip().splitlines()[-1:]}"}
        data: dict[str, Any] = json.loads(stats.read_text())
        return data


def median(values: list[float | None]) -> float | None:
    xs = [v for v in values if v is not None]
    return statistics.median(xs) if xs else None


def summarize(runs: list[dict[str, Any]]) -> dict[str, Any]:
    ok = [r for r in runs if "checks" in r]
    if not ok:
        return {"status": runs[0].get("status", "error")}
    first = ok[0]
    return {
        "status": first["status"],
        "first": median([r.get("time_first_s") for r in ok]),
        "all": median([r.get("time_all_s") for r in ok]),
        "plans": first.get("plans_found"),
        "distinct": sum(c["distinct"] for c in first["checks"].values()),
        "candidates": first.get("candidates_all"),
        "infeasible": first.get("infeasible_all"),
        "learned": first.get("learned_constraints"),
    }


def fmt(x: Any) -> str:
    if x is None:
        return "–"
    if isinstance(x, float):
        return f"{x:.3f}"
    return str(x)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--timeout", type=float, default=120.0)
    ap.add_argument("--quick", action="store_true", help="fewer instances")
    ap.add_argument("--only", default="", help="comma-separated instance names")
    ap.add_argument("--json", type=Path, help="write the summaries here")
    args = ap.parse_args(argv)
    chosen = instances(args.quick)
    if args.only:
        keep = set(args.only.split(","))
        chosen = [i for i in chosen if i.name in keep]
    results: dict[str, dict[str, dict[str, Any]]] = {}
    for inst in chosen:
        results[inst.name] = {}
        for level in LEVELS:
            runs = [run_once(inst, level, args.timeout) for _ in range(args.repeats)]
            results[inst.name][level] = s = summarize(runs)
            print(f"# {inst.name} {level}: {s}", file=sys.stderr, flush=True)
    print(
        f"asp backend, --plans all, medians of {args.repeats} runs (each its own process), "
        f"timeout {args.timeout} s\n"
    )
    print(
        "| instance | level | status | plans | t first (s) | t all (s) | distinct checks | candidates "
        "| infeasible | learned |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, per in results.items():
        for level, s in per.items():
            print(
                f"| {name} | {level} | {s['status']} | {fmt(s.get('plans'))} | {fmt(s.get('first'))} | "
                f"{fmt(s.get('all'))} | {fmt(s.get('distinct'))} | {fmt(s.get('candidates'))} | "
                f"{fmt(s.get('infeasible'))} | {fmt(s.get('learned'))} |"
            )
    print("\n| instance | repl multi-shot t all (s) | repl --restart t all (s) | restart / multi-shot |")
    print("|---|---|---|---|")
    for name, per in results.items():
        a, b = per["repl"].get("all"), per["repl-restart"].get("all")
        ratio = f"{b / a:.2f}" if a and b else "–"
        print(f"| {name} | {fmt(a)} | {fmt(b)} | {ratio} |")
    plan_sets = {
        name: {lv: s.get("plans") for lv, s in per.items() if s.get("status") == "solved"}
        for name, per in results.items()
    }
    disagree = [n for n, d in plan_sets.items() if len(set(d.values())) > 1]
    print("\nplan counts agree across levels:", "yes" if not disagree else f"NO on {', '.join(disagree)}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
