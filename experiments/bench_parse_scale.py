"""Parse + check at scale: ``attachplan check`` on generated multi-megabyte problems,
side by side with Fast Downward's translator and unified-planning's PDDLReader.

The generator is part of the benchmark (it runs in a child process); the files
go to a temporary folder.  Two shapes, each scaled to about ``--mb`` megabytes
of problem text (default: 5 and 0.1):

* ``legged``: a legged-locomotion-like grid (the shape of issue 11's 4.8 MB,
  370k-fact problem): per cell ``(free c)``, ``(foothold c)`` and ``(near c d)``
  for its 8 neighbours, few objects, many short facts;
* ``visitall``: IPC visitall on an N x N grid: 4 N^2 ``(connected c d)`` facts
  and a goal of N^2 atoms.

Each tool runs in a fresh process (so that its peak RSS is its own, read with
``os.wait4``); the figure is the median of ``--runs`` runs:

* ``attachplan check DOMAIN PROBLEM`` (parse, type-check, bind, report; the
  whole command, interpreter start included);
* Fast Downward's translator, parsing and normalising only
  (``pddl_parser.open`` + ``normalize.normalize``: the translator's own
  equivalent of parse + check, without its grounding), from the translator
  shipped in the ``up-fast-downward`` package; ``--fd-full`` also times the
  whole ``translate`` (with grounding and invariant synthesis);
* unified-planning's ``PDDLReader().parse_problem`` (parse + build a UP problem),
  only up to ``--up-max-mb`` (default 0.2): it takes about 15 s for 0.1 MB and
  grows faster than the file.

``--attachplan DIR`` times the attachplan of another checkout (e.g. an older
commit unpacked with ``git archive``) beside this one, for before/after figures.
Run it under the shared lock, so that no two timed runs overlap:

    flock /tmp/attachplan-bench.lock python experiments/bench_parse_scale.py [--mb 5 0.1] [--runs 3]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

LEGGED_DOMAIN = """\
(define (domain legged-like)
  (:requirements :strips :typing)
  (:types cell)
  (:predicates (free ?c - cell) (foothold ?c - cell) (near ?a ?b - cell) (at ?c - cell) (visited ?c - cell))
  (:action step
    :parameters (?from ?to - cell)
    :precondition (and (at ?from) (near ?from ?to) (free ?to) (foothold ?to))
    :effect (and (not (at ?from)) (at ?to) (visited ?to))))
"""

VISITALL_DOMAIN = """\
(define (domain grid-visit-all)
  (:requirements :typing)
  (:types place - object)
  (:predicates (connected ?x ?y - place) (at-robot ?x - place) (visited ?x - place))
  (:action move
    :parameters (?curpos ?nextpos - place)
    :precondition (and (at-robot ?curpos) (connected ?curpos ?nextpos))
    :effect (and (at-robot ?nextpos) (not (at-robot ?curpos)) (visited ?nextpos))))
"""


def legged_problem(n: int) -> tuple[str, int]:
    """An n x n legged-like grid problem and its number of initial facts."""
    cells = [[f"c{x}_{y}" for y in range(n)] for x in range(n)]
    lines = [f"(define (problem legged-like-{n}) (:domain legged-like)", "(:objects"]
    lines += ["  " + " ".join(row) + " - cell" for row in cells]
    lines += [")", "(:init", "  (at c0_0) (visited c0_0)"]
    facts = 2
    for x in range(n):
        for y in range(n):
            c = cells[x][y]
            near = [
                f"(near {c} {cells[x + dx][y + dy]})"
                for dx in (-1, 0, 1)
                for dy in (-1, 0, 1)
                if (dx or dy) and 0 <= x + dx < n and 0 <= y + dy < n
            ]
            lines.append(f"  (free {c}) (foothold {c}) " + " ".join(near))
            facts += 2 + len(near)
    lines += [")", f"(:goal (at c{n - 1}_{n - 1})))", ""]
    return "\n".join(lines), facts


def visitall_problem(n: int) -> tuple[str, int]:
    """IPC visitall on an n x n grid and its number of initial facts."""
    cells = [[f"c{x}_{y}" for y in range(n)] for x in range(n)]
    lines = [f"(define (problem visitall-{n}) (:domain grid-visit-all)", "(:objects"]
    lines += ["  " + " ".join(row) + " - place" for row in cells]
    lines += [")", "(:init", "  (at-robot c0_0) (visited c0_0)"]
    facts = 2
    for x in range(n):
        for y in range(n):
            for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                if 0 <= x + dx < n and 0 <= y + dy < n:
                    lines.append(f"  (connected {cells[x][y]} {cells[x + dx][y + dy]})")
                    facts += 1
    lines += [")", "(:goal (and"]
    lines += ["  " + " ".join(f"(visited {c})" for c in row) for row in cells]
    lines += [")))", ""]
    return "\n".join(lines), facts


SHAPES: dict[str, tuple[str, Callable[[int], tuple[str, int]]]] = {
    "legged": (LEGGED_DOMAIN, legged_problem),
    "visitall": (VISITALL_DOMAIN, visitall_problem),
}


def generate(shape: str, megabytes: float, directory: Path) -> tuple[Path, Path, int]:
    """Domain and problem files of ``shape`` with about ``megabytes`` of problem text."""
    domain_text, make = SHAPES[shape]
    target = megabytes * 1e6
    sample, _ = make(40)
    n = max(2, int(40 * (target / len(sample)) ** 0.5))  # the size grows with n^2
    text, facts = make(n)
    while len(text) > target and n > 2:
        n -= 1
        text, facts = make(n)
    while len(text) < target:
        n += 1
        text, facts = make(n)
    domain, problem = directory / f"{shape}-domain.pddl", directory / f"{shape}-{n}.pddl"
    if problem.exists():
        problem = directory / f"{shape}-{n}-{megabytes:g}mb.pddl"
    domain.write_text(domain_text)
    problem.write_text(text)
    return domain, problem, facts


# ---------------------------------------------------------------- the tools, each one process


def fd_translate_dir() -> Path | None:
    """The folder holding Fast Downward's ``fast_downward/translate`` (from ``up-fast-downward``)."""
    # found, not imported: importing it pulls in unified-planning, and the timed
    # children would inherit this process's size as their peak RSS floor
    spec = importlib.util.find_spec("up_fast_downward")
    if spec is None or spec.origin is None:
        return None
    path = Path(spec.origin).parent / "downward" / "builds" / "release" / "bin"
    return path if (path / "fast_downward" / "translate").is_dir() else None


FD_PARSE = """\
import sys
from fast_downward.translate import options
options.set_options(sys.argv[1:3])
from fast_downward.translate import normalize, pddl_parser
task = pddl_parser.open(domain_filename=sys.argv[1], problem_filename=sys.argv[2])
normalize.normalize(task)
print(len(task.init), "facts")
"""

UP_READ = """\
import sys
from unified_planning.io import PDDLReader
from unified_planning.shortcuts import get_environment
get_environment().credits_stream = None
problem = PDDLReader().parse_problem(sys.argv[1], sys.argv[2])
print(len(problem.explicit_initial_values), "facts")
"""


@dataclass(frozen=True)
class Tool:
    name: str
    command: list[str]
    env: dict[str, str]
    cwd: Path


def tools(domain: Path, problem: Path, others: list[Path], fd_full: bool) -> list[Tool]:
    base = dict(os.environ)
    check = [sys.executable, "-m", "attachplan", "check", str(domain), str(problem)]
    out = [Tool("attachplan check", check, base, ROOT)]
    for other in others:
        out.append(Tool(f"attachplan check ({other})", check, dict(base, PYTHONPATH=str(other)), other))
    fd = fd_translate_dir()
    if fd is not None:
        env = dict(base, PYTHONPATH=str(fd))
        cmd = [sys.executable, "-c", FD_PARSE, str(domain), str(problem)]
        out.append(Tool("FD translator: parse+normalize", cmd, env, fd))
        if fd_full:
            cmd = [sys.executable, "-m", "fast_downward.translate", str(domain), str(problem), "--sas-file", os.devnull]
            out.append(Tool("FD translator: whole translate", cmd, env, fd))
    out.append(Tool("UP PDDLReader", [sys.executable, "-c", UP_READ, str(domain), str(problem)], base, ROOT))
    return out


def run_once(tool: Tool, timeout: float) -> tuple[float, float, str]:
    """Wall seconds, peak RSS in MB, and status of one run of ``tool``."""
    start = time.perf_counter()
    proc = subprocess.Popen(tool.command, env=tool.env, cwd=tool.cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = start + timeout
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        if time.perf_counter() > deadline:
            proc.kill()
            _, status, usage = os.wait4(proc.pid, 0)
            return time.perf_counter() - start, usage.ru_maxrss / 1024, "timeout"
        time.sleep(0.02)
    wall = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
    if proc.stderr:
        proc.stderr.close()
    ok = "ok" if proc.returncode == 0 else f"exit {proc.returncode}: {err.strip().splitlines()[-1:] or ''}"
    return wall, usage.ru_maxrss / 1024, ok


def _generate_in_child(shape: str, megabytes: float, directory: Path) -> tuple[Path, Path, int]:
    """:func:`generate` in a child process: on Linux a child's peak RSS starts at its parent's
    size at fork, so the parent that spawns the timed tools must stay small."""
    out = subprocess.run(
        [sys.executable, __file__, "--generate", shape, str(megabytes), str(directory)],
        check=True, capture_output=True, text=True,
    ).stdout.split()
    return Path(out[0]), Path(out[1]), int(out[2])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--mb", type=float, nargs="+", default=[5.0, 0.1],
                        help="problem sizes in megabytes (default: 5 0.1)")
    parser.add_argument("--runs", type=int, default=3, help="runs per tool; the median is shown (default: 3)")
    parser.add_argument("--shapes", nargs="+", choices=sorted(SHAPES), default=sorted(SHAPES))
    parser.add_argument("--attachplan", type=Path, action="append", default=[], metavar="DIR",
                        help="also time the attachplan package of checkout DIR (repeatable)")
    parser.add_argument("--fd-full", action="store_true", help="also time Fast Downward's whole translate")
    parser.add_argument("--up-max-mb", type=float, default=0.2,
                        help="run UP's PDDLReader only on problems up to this size (default: 0.2; it takes "
                        "minutes per megabyte)")
    parser.add_argument("--timeout", type=float, default=300, help="seconds per run (default: 300)")
    parser.add_argument("--generate", nargs=3, metavar=("SHAPE", "MB", "DIR"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.generate:
        domain, problem, facts = generate(args.generate[0], float(args.generate[1]), Path(args.generate[2]))
        print(domain, problem, facts)
        return 0

    print(f"median of {args.runs} runs, each in a fresh process; wall time s, peak RSS MB\n")
    print("| shape | problem MB | facts | tool | time s | peak RSS MB | status |")
    print("|---|---:|---:|---|---:|---:|---|")
    with tempfile.TemporaryDirectory(prefix="bench-parse-scale-") as tmp:
        for megabytes in args.mb:
            for shape in args.shapes:
                domain, problem, facts = _generate_in_child(shape, megabytes, Path(tmp))
                mb = problem.stat().st_size / 1e6
                for tool in tools(domain, problem, args.attachplan, args.fd_full):
                    if tool.name.startswith("UP") and mb > args.up_max_mb:
                        continue
                    runs = [run_once(tool, args.timeout) for _ in range(args.runs)]
                    wall = statistics.median(r[0] for r in runs)
                    rss = statistics.median(r[1] for r in runs)
                    status = next((r[2] for r in runs if r[2] != "ok"), "ok")
                    row = f"| {shape} | {mb:.2f} | {facts} | {tool.name} | {wall:.2f} | {rss:.0f} | {status} |"
                    print(row, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
