"""Parsing speed: attachplan against unified-planning's PDDLReader, side by side in one run.

For the largest problem files of the IPC set (only domains UP's reader can
read), each reader turns the domain and problem files into its model:
attachplan's ``load_task`` (parse + semantic check) and its parser alone
(``read_domain`` + ``read_problem``), and ``unified_planning.io.PDDLReader``'s
``parse_problem`` (parse + build a UP Problem).  Each measurement is the median
of ``--runs`` repetitions after one warm-up (which also builds attachplan's
LALR tables once).  ``--scale N`` adds a generated visitall problem on an
N x N grid, to see how both behave on a large file.

Prints a markdown table and the ratio UP time / attachplan time (above 1:
attachplan is faster).

    python experiments/bench_parse.py [--files 8] [--runs 5] [--scale 60]
"""

from __future__ import annotations

import argparse
import functools
import statistics
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
IPC = ROOT.parent / "shared" / "ipc"
UP_UNREADABLE = {"floortile-opt11-strips", "logistics00", "tidybot-opt11-strips", "tyreworld", "storage"}


def median_time(fn: Callable[[], object], runs: int) -> float:
    """Median wall time of ``fn`` over ``runs`` calls, after one warm-up call."""
    fn()
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _parse_both(read_domain: Callable[..., object], read_problem: Callable[..., object], d: Path, p: Path) -> object:
    return read_domain(d), read_problem(p)


def largest_problems(count: int) -> list[tuple[Path, Path]]:
    """(domain, problem) pairs of the ``count`` largest IPC problem files UP can read."""
    problems = [
        p for p in IPC.glob("*/p*.pddl") if p.parent.name not in UP_UNREADABLE and (p.parent / "domain.pddl").is_file()
    ]
    problems.sort(key=lambda p: p.stat().st_size, reverse=True)
    return [(p.parent / "domain.pddl", p) for p in problems[:count]]


def visitall(n: int, directory: Path) -> tuple[Path, Path]:
    """A visitall problem on an n x n grid (about 4 n^2 connected facts)."""
    domain = directory / "visitall-domain.pddl"
    domain.write_text(
        "(define (domain grid-visit-all)\n(:requirements :typing)\n(:types place - object)\n"
        "(:predicates (connected ?x ?y - place) (at-robot ?x - place) (visited ?x - place))\n"
        "(:action move :parameters (?curpos ?nextpos - place)\n"
        " :precondition (and (at-robot ?curpos) (connected ?curpos ?nextpos))\n"
        " :effect (and (at-robot ?nextpos) (not (at-robot ?curpos)) (visited ?nextpos))))\n"
    )
    cells = [f"loc-x{x}-y{y}" for x in range(n) for y in range(n)]
    facts = []
    for x in range(n):
        for y in range(n):
            for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                if 0 <= x + dx < n and 0 <= y + dy < n:
                    facts.append(f"(connected loc-x{x}-y{y} loc-x{x + dx}-y{y + dy})")
    problem = directory / f"visitall-{n}.pddl"
    problem.write_text(
        f"(define (problem visitall-{n}) (:domain grid-visit-all)\n(:objects\n"
        + "\n".join(f"  {c} - place" for c in cells)
        + "\n)\n(:init (at-robot loc-x0-y0) (visited loc-x0-y0)\n"
        + "\n".join(f"  {f}" for f in facts)
        + "\n)\n(:goal (and\n"
        + "\n".join(f"  (visited {c})" for c in cells)
        + "\n)))\n"
    )
    return domain, problem


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--files", type=int, default=8, help="how many of the largest IPC problems (default: 8)")
    parser.add_argument("--runs", type=int, default=5, help="repetitions per measurement (default: 5)")
    parser.add_argument("--scale", type=int, default=0, help="also a generated N x N visitall problem (default: off)")
    args = parser.parse_args(argv)

    from unified_planning.io import PDDLReader
    from unified_planning.shortcuts import get_environment

    from attachplan.checker import load_task
    from attachplan.syntax import read_domain, read_problem

    get_environment().credits_stream = None
    warnings.simplefilter("ignore")
    pairs = largest_problems(args.files)
    reader = PDDLReader()
    with tempfile.TemporaryDirectory() as tmp:
        if args.scale:
            pairs.append(visitall(args.scale, Path(tmp)))
        rows = []
        for domain, problem in pairs:
            size_kb = (domain.stat().st_size + problem.stat().st_size) / 1024
            ours = median_time(functools.partial(load_task, domain, problem), args.runs)
            both = functools.partial(_parse_both, read_domain, read_problem, domain, problem)
            parse_only = median_time(both, args.runs)
            # one reader for all runs (its grammar is built once, as attachplan's tables are)
            theirs = median_time(functools.partial(reader.parse_problem, str(domain), str(problem)), args.runs)
            name = problem.name if domain.parent == Path(tmp) else f"{domain.parent.name}/{problem.name}"
            rows.append((name, size_kb, ours, parse_only, theirs))
    print(f"median of {args.runs} runs; times in ms\n")
    print("| file | KB | attachplan load_task | attachplan parse | UP PDDLReader | UP / attachplan |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, kb, ours, parse_only, theirs in rows:
        times = f"{ours * 1e3:.1f} | {parse_only * 1e3:.1f} | {theirs * 1e3:.1f}"
        print(f"| {name} | {kb:.1f} | {times} | {theirs / ours:.2f} |")
    total_ours = sum(r[2] for r in rows)
    total_theirs = sum(r[4] for r in rows)
    ratio = total_theirs / total_ours
    print(f"\nratio over all files (sum of medians): UP PDDLReader / attachplan load_task = {ratio:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
