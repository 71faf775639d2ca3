"""IPC coverage of the asp and search backends: which first problems solve within a time limit, per strategy.

For every domain directory of the IPC set ($ATTACHPLAN_IPC or
tests/data/ipc) with a ``domain.pddl`` and a ``p01.pddl``, runs the asp
backend (one plan, shortest) in a child process per problem and strategy,
under the shared benchmark lock (taken per problem, so other benchmarks
interleave), with a wall-clock limit that counts parsing too. Prints one row
per problem and the number solved per strategy.

    python -m experiments.ipc_coverage [--timeout 60] [--strategies naive,default] [--domains ferry,blocks]

Strategies: naive, bound, symmetry, invariants (each: bound + that ingredient), default,
no-symmetry, no-invariants (default without it), before (the default before symmetry breaking
and invariants), jumpy (default with clasp's jumpy configuration), distance / no-distance (default
with / without the goal-distance constraints, attachplan/asp/distance.py), distance-bound (only its
bound at t = 0, no per-state constraints); and the satisficing mode
(``--satisficing``, docs/satisficing.md): satisficing (its default schedule), sat-interleaved
(Rintanen's algorithm B), sat-sign (the sign heuristic), sat-keep (no redundant-action removal),
sat-exists (∃-step horizons instead of ∀-step ones), sat-no-providers (without the horizon providers that
serve the schedule: the relaxed fixpoint, SymK's plan and proof, the exhaustive search's),
sat-rintanen, sat-rintanen-random, sat-rintanen-sign (Rintanen's planning heuristic,
attachplan/asp/planning_heuristic.py), and rintanen (the shortest default with it); no-projection and
sat-no-projection (the default and the satisficing mode with the state-determined action parameters
kept, attachplan/asp/projection.py); no-pairs (the default with the ground actions that need an
unreachable pair of state-variable values kept, attachplan/asp/pairs.py); no-oracle (the default
without SymK's length bound, attachplan/asp/oracle.py), jumpy-no-oracle, no-hint (the default with
SymK's bound but without its plan as clasp's first decisions at that horizon), no-at-once (the default
with SymK's feasible plan not returned at once, attachplan/asp/horizon.py's ``shortest``: the loop grounds
the horizons up to its length and solves the last with the hint); no-race and no-layers (the default with the
exhaustive search only in its slices, resp. without its layers at H*, attachplan/asp/providers/exhaustive.py);
no-counting (the
default without the operator-counting bound, attachplan/asp/counting.py), no-probe (with it, but
without the satisficing probe at that bound), no-h2 (with it, but without its landmarks of pairs of
facts, attachplan/asp/h2.py).
A satisficing cell gives the plan's length L, and "shortest" when the schedule proved it.
The strategy search-optimal runs the search backend's ``--optimal`` instead (the engine chosen from the
problem's features, extra.engine_choice), search its satisficing default (one plan, whatever Fast Downward
finds first: a length L), and their cells name the engine (:data:`SEARCH`); every plan of either backend is
validated with attachplan's validator in the child, and a cell says "INVALID" if one is not. A problem
attachplan does not load is one row, "unsupported" (a feature it refuses, derived predicates say) or
"unparsable", with the error's first line, and counted apart from the others.

``--problems 02,03`` runs those problems of each domain instead of p01 (the held-out problems of issue 30);
a problem ``pNN.pddl`` with its own domain file ``dNN.pddl`` beside it gets that one.

    ATTACHPLAN_IPC=DIR python -m experiments.ipc_coverage --problems 02,03 --strategies search-optimal,default

``--collection DIR`` runs a folder of the public collection's layout instead (github.com/AI-Planning/
classical-domains: ``DIR/classical/FOLDER/`` or ``DIR/FOLDER/``, each with an ``api.py`` listing its
(domain, problem) pairs, read as data). The sample, exactly: a folder's family is the ``name`` of its ``api.py``;
a family is held out if none of its folders is named as a domain folder of the IPC set above (so blocks-3op is
held out, elevators-00-strips is not: its family is elevators, as elevators-opt11-strips's); of each held-out
family one folder, an ``-opt`` one if there is one, then one not named ``adl``, then the first by name, among
those with problems; of it the NN-th problems of ``--problems`` (default 01) in the natural order of the problem
file names (p2 before p10). A problem whose files the collection lacks is a row "missing". ``--domains`` then
names folders.

    python -m experiments.ipc_coverage --collection DIR --timeout 25 --grace 10 --memory 6000 --brief \\
        --strategies default,satisficing,search-optimal,search

(experiments/results/ipc_broad.md: that run, and how DIR was exported from a mirror of the collection.)
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import re
import sys
from pathlib import Path
from typing import Any

from experiments.benchlock import run_json
from experiments.checkout import describe
from experiments.instances import ipc_dir

ROOT = Path(__file__).resolve().parent.parent


def shown(path: Path) -> Path:
    """``path`` as the header prints it: relative to the repository when inside it (results files are
    committed; an absolute path names one machine)."""
    try:
        return path.resolve().relative_to(ROOT)
    except ValueError:
        return path


def first_problems(numbers: tuple[str, ...] = ("01",)) -> list[tuple[str, Path, Path]]:
    """(name, domain, problem) of problems ``pNN.pddl`` (NN in ``numbers``) of every domain folder; a problem
    with its own domain file ``dNN.pddl`` gets it, the others ``domain.pddl``; several numbers: name/pNN."""
    out = []
    for d in sorted(ipc_dir().iterdir()):
        for n in numbers:
            domain = d / f"d{n}.pddl" if (d / f"d{n}.pddl").is_file() else d / "domain.pddl"
            if domain.is_file() and (d / f"p{n}.pddl").is_file():
                out.append((d.name if numbers == ("01",) else f"{d.name}/p{n}", domain, d / f"p{n}.pddl"))
    return out


def _natural(name: str) -> list[tuple[int, int | str]]:
    """Sort key of a file name with its numbers compared as numbers (p2 before p10)."""
    return [(0, int(t)) if t.isdigit() else (1, t) for t in re.split(r"(\d+)", name) if t]


def collection_folder(folder: Path) -> tuple[str, list[tuple[Path, Path]]]:
    """The family (the ``name`` of its ``api.py`` entries) and the (domain, problem) files of a folder of the
    classical-domains layout, in natural order of the problem's file name; ``api.py`` is read as data (its
    ``domains = [...]`` literal), never run, and its paths are relative to the folder's parent."""
    entries: list[dict[str, Any]] = []
    for node in ast.parse((folder / "api.py").read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "domains" for t in node.targets):
            entries = ast.literal_eval(node.value)
    pairs = {(folder.parent / d, folder.parent / p) for e in entries for d, p in e["problems"]}
    return str(entries[0]["name"]) if entries else folder.name, sorted(pairs, key=lambda dp: _natural(dp[1].name))


def _variant_key(folder: str) -> tuple[bool, bool, str]:
    """The variant of a family the collection sample takes: an -opt one first, then one not named adl, then by
    name (so the earliest competition of several -opt ones)."""
    return "-opt" not in folder, "adl" in folder, folder


def collection_problems(root: Path, numbers: tuple[str, ...], shared: set[str]
                        ) -> tuple[list[tuple[str, Path, Path]], list[str]]:
    """The sample of a classical-domains collection (``root/classical`` or ``root``): the NN-th problems (NN in
    ``numbers``, 1-based, natural order of the problem file names of ``api.py``) of one variant per held-out
    family (:func:`_variant_key`); a family is held out if none of its folders is named as one in ``shared``.
    Also the families left out, for the header."""
    base = root / "classical" if (root / "classical").is_dir() else root
    families: dict[str, list[tuple[str, list[tuple[Path, Path]]]]] = {}
    for folder in sorted(d for d in base.iterdir() if (d / "api.py").is_file()):
        family, pairs = collection_folder(folder)
        families.setdefault(family, []).append((folder.name, pairs))
    out, left_out = [], []
    for family, variants in sorted(families.items()):
        if any(name in shared for name, _ in variants):
            left_out.append(family)
            continue
        name, pairs = min(((n, ps) for n, ps in variants if ps), key=lambda v: _variant_key(v[0]))
        for n in numbers:
            if int(n) <= len(pairs):
                domain, problem = pairs[int(n) - 1]
                out.append((f"{name}/{problem.stem}", domain, problem))
    return out, left_out


SEARCH: dict[str, dict[str, Any]] = {
    "search-optimal": {"optimal": True},
    "search": {},
}
"""The strategies of the search backend: name -> the SolveOptions fields beside one plan (``--optimal``, or its
satisficing default: whatever Fast Downward finds first)."""

UNLOADABLE = ("unparsable", "unsupported")
"""The statuses of a problem attachplan refuses to load: a feature it does not support (derived predicates,
say), or any other error of its parser or checker."""


def unloadable(exc: Exception) -> dict[str, object]:
    """The record of a problem attachplan cannot load: which of :data:`UNLOADABLE`, and the error's first line."""
    message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return {"status": UNLOADABLE[1] if "are not supported" in message else UNLOADABLE[0], "message": message}


def search(task: Any, kb: Any, strategy: str, deadline: Any) -> dict[str, object]:
    """A strategy of :data:`SEARCH` on a loaded problem: status, length, seconds, the engine, validity."""
    from attachplan.solving import SolveOptions, load_backend, parse_modes, quiet
    from attachplan.validate import validate_plan

    options = SolveOptions(modes=parse_modes([], task), plans=1, **SEARCH[strategy])
    r = load_backend("search")(task, kb, options, quiet, deadline)
    valid = all(validate_plan(task, plan, kb).feasible for plan in r.plans)
    choice = r.extra.get("engine_choice")
    return {"status": str(r.status), "horizon": r.horizon, "seconds": round(deadline.elapsed(), 2),
            "valid": valid, "engine": choice["engine"] if isinstance(choice, dict) else r.extra.get("method"),
            "message": r.message}


def one(domain: str, problem: str, strategy: str, timeout: float, memory_mb: float = 0.0) -> None:
    """Child process: load the problem, solve and print a JSON line (status, horizon, seconds, bound); a problem
    that does not load is a line of :func:`unloadable`. ``memory_mb``: the address-space limit, if not 0."""
    sys.path.insert(0, str(ROOT))
    if memory_mb:
        import resource

        limit = int(memory_mb * 2**20)
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    from attachplan.attachments import KnowledgeBase, bind_checks
    from attachplan.checker import load_task
    from attachplan.errors import AttachplanError
    from attachplan.solving import Deadline
    from attachplan.stopping import RunStopped, abandoned, guard

    deadline = Deadline(timeout)
    try:
        with guard(deadline):  # the command line's stop at the limit, in grounding too (not only where polled)
            try:
                task = load_task(domain, problem)
            except AttachplanError as exc:
                out = {**unloadable(exc), "seconds": round(deadline.elapsed(), 2)}
            else:
                out = (search if strategy in SEARCH else asp)(task, KnowledgeBase(task, bind_checks(task)),
                                                              strategy, deadline)
    except RunStopped as stop:
        out = {"status": "limit", "seconds": round(deadline.elapsed(), 2), "message": stop.reason}
    print(json.dumps(out), flush=True)
    if abandoned():  # a grounding thread left behind at the stop: do not wait for it (as attachplan.cli.run)
        os._exit(0)


def asp(task: Any, kb: Any, strategy: str, deadline: Any) -> dict[str, object]:
    """A strategy of the asp backend on a loaded problem (the table below)."""
    from attachplan.asp.backend import solve_with
    from attachplan.asp.satisficing import Schedule
    from attachplan.asp.strategy import DEFAULT, NAIVE

    strategies = {
        "naive": NAIVE,
        "bound": NAIVE.plus("relaxed"),
        "symmetry": NAIVE.plus("relaxed", "symmetry"),
        "invariants": NAIVE.with_(invariants=True).plus("relaxed"),
        "default": DEFAULT,
        "no-symmetry": DEFAULT.without("symmetry"),
        "no-invariants": DEFAULT.with_(invariants=False),
        "before": DEFAULT.with_(invariants=False).without("symmetry"),
        "jumpy": DEFAULT.with_(clasp=("--configuration=jumpy",)),
        "distance": DEFAULT.plus("distance"),
        "no-distance": DEFAULT.without("distance"),
        "distance-bound": DEFAULT.tuned("distance", parts=""),
        "satisficing": DEFAULT,
        "sat-none": DEFAULT.with_(satisficing=Schedule(heuristic="none")),
        "sat-interleaved": DEFAULT.with_(satisficing=Schedule(kind="interleaved")),
        "sat-sign": DEFAULT.with_(satisficing=Schedule(heuristic="sign")),
        "sat-keep": DEFAULT.with_(satisficing=Schedule(drop_redundant=False)),
        "sat-exists": DEFAULT.with_(satisficing=Schedule(exists=True)),
        "sat-no-providers": DEFAULT.without("relaxed", "symk", "exhaustive"),
        "sat-rintanen": DEFAULT.with_(satisficing=Schedule(heuristic="rintanen")),
        "sat-rintanen-random": DEFAULT.with_(satisficing=Schedule(heuristic="rintanen-random")),
        "sat-rintanen-sign": DEFAULT.with_(satisficing=Schedule(heuristic="rintanen-sign")),
        "rintanen": DEFAULT.with_(planning_heuristic="first"),
        "no-projection": DEFAULT.with_(project_params=False),
        "sat-no-projection": DEFAULT.with_(project_params=False),
        "no-pairs": DEFAULT.with_(pairs=False),
        "no-oracle": DEFAULT.without("symk"),
        "jumpy-no-oracle": DEFAULT.with_(clasp=("--configuration=jumpy",)).without("symk"),
        "no-hint": DEFAULT.tuned("symk", hint=False),
        "no-at-once": DEFAULT.tuned("symk", at_once=False),
        "no-race": DEFAULT.tuned("exhaustive", race=0.0),
        "no-layers": DEFAULT.tuned("exhaustive", layers=False),
        "no-counting": DEFAULT.without("counting"),
        "no-probe": DEFAULT.tuned("counting", probe_s=0.0),
        "no-h2": DEFAULT.tuned("counting", pairs_s=0.0),
    }
    from attachplan.solving import SolveOptions, parse_modes, quiet

    sat = strategy == "satisficing" or strategy.startswith("sat-")
    options = SolveOptions(modes=parse_modes([], task), plans=1, satisficing=sat)
    r = solve_with(task, kb, options, quiet, deadline, strategies[strategy])
    from attachplan.validate import validate_plan

    out = {"status": str(r.status), "horizon": r.horizon, "seconds": round(deadline.elapsed(), 2),
           "valid": all(validate_plan(task, plan, kb).feasible for plan in r.plans),
           "bound": r.extra.get("relaxed_bound"), "dbound": r.extra.get("distance_bound"),
           "unsat_s": r.extra.get("time_unsat_s"),
           "oracle": r.extra.get("length_oracle"), "counting": r.extra.get("counting_bound")}
    if sat:
        figures = r.extra["satisficing"]
        out.update(bound=figures["lower_bound"], shortest=figures["shortest"], found_at=figures["horizon"],
                   provider=r.extra.get("shortest_plan_from"))
    if "planning_heuristic" in r.extra:
        out["heuristic"] = r.extra["planning_heuristic"]
    return out


def run(domain: Path, problem: Path, strategy: str, timeout: float, grace: float = 60.0,
        memory_mb: float = 0.0) -> dict[str, object]:
    """One child run under the lock, killed ``grace`` seconds after its limit."""
    return run_json("experiments.ipc_coverage", ["--one", str(domain), str(problem), strategy,
                                                 "--timeout", str(timeout), "--memory", str(memory_mb)],
                    timeout + grace)


def cell(strategy: str, r: dict[str, object], brief: bool = False) -> str:
    """A table cell: H (shortest) or L (satisficing) length, seconds and the bounds or the engine, or why not;
    ``brief``: without the asp backend's bounds and its SymK and counting figures."""
    if r.get("valid") is False:
        return f"INVALID {r.get('status')} H={r.get('horizon')}"
    if r.get("status") != "solved":
        why = f" ({r['message']})" if r.get("message") else ""
        return f"{r.get('status')} {r.get('seconds', '')}{why}".strip()
    if strategy in SEARCH:
        return f"{'H' if SEARCH[strategy].get('optimal') else 'L'}={r['horizon']} {r['seconds']} s ({r.get('engine')})"
    if "shortest" in r:
        proven = (", shortest" if r["shortest"] else "") + (f", {r['provider']}'s plan" if r.get("provider") else "")
        if brief:
            return f"L={r['horizon']} {r['seconds']} s" + (f" ({proven[2:]})" if proven else "")
        text = f"L={r['horizon']} {r['seconds']} s (at h {r.get('found_at')}, bound {r.get('bound')}{proven})"
    elif brief:
        return f"H={r['horizon']} {r['seconds']} s"
    else:
        text = (f"H={r['horizon']} {r['seconds']} s (bound {r.get('bound')}"
                + (f"/{r['dbound']}" if r.get("dbound") is not None else "") + ")")
    oracle = r.get("oracle")
    if isinstance(oracle, dict) and oracle.get("status") != "not started":
        answer = oracle["length"] if oracle["status"] == "plan" else oracle["status"]
        text += (f" [SymK {answer}" + (f", {oracle['seconds']:.1f} s" if "seconds" in oracle else "")
                 + (", hinted" if oracle.get("hinted") else "") + "]")
    counting = r.get("counting")
    if isinstance(counting, dict) and counting.get("bound") is not None:
        probe = counting.get("probe") or {}
        text += (f" [counting {counting['bound']}" + (
            f", probe {probe['length']} in {probe['seconds']:.1f} s" if probe else "")
            + (", hinted" if probe.get("hinted") else "") + "]")
    heur = r.get("heuristic")
    if isinstance(heur, dict):
        text += (f" [decide {heur['decide_calls']:.0f} calls, {heur['decided_calls']:.0f} own, "
                 f"{heur['decide_s']:.1f} s; init {heur['init_s']:.1f} s]")
    return text


def commit() -> str:
    """The checkout's commit, and whether attachplan/ or experiments/ differ from it (what was measured)."""
    head, dirty = describe("attachplan", "experiments")
    return head + (f" (uncommitted changes to {', '.join(dirty)})" if dirty else "")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--strategies", default="naive,default")
    ap.add_argument("--domains", default="", help="comma-separated domain names (default: every domain); "
                    "with --collection, folder names")
    ap.add_argument("--problems", default="01", help="comma-separated problem numbers NN of pNN.pddl (default: 01); "
                    "with --collection, the NN-th problem of each folder")
    ap.add_argument("--collection", type=Path, metavar="DIR",
                    help="a folder of the classical-domains layout instead of the IPC set (below)")
    ap.add_argument("--grace", type=float, default=60.0,
                    help="seconds past the limit before a child is killed (default 60)")
    ap.add_argument("--memory", type=float, default=0.0, metavar="MB",
                    help="address-space limit of each child (default 0: none)")
    ap.add_argument("--brief", action="store_true",
                    help="cells without the asp backend's bounds and SymK / counting figures")
    ap.add_argument("--one", nargs=3, metavar=("DOMAIN", "PROBLEM", "STRATEGY"))
    args = ap.parse_args()
    if args.one:
        one(args.one[0], args.one[1], args.one[2], timeout=args.timeout, memory_mb=args.memory)
        return 0
    strategies = args.strategies.split(",")
    solved = {s: 0 for s in strategies}
    numbers = tuple(args.problems.split(","))
    if args.collection:
        problems, left_out = collection_problems(args.collection, numbers, {d.name for d in ipc_dir().iterdir()})
        header = (f"classical-domains collection {args.collection}: problems {args.problems} (natural order of "
                  f"api.py's problem files) of one variant per family not in {shown(ipc_dir())} (-opt first, then not "
                  f"adl, then by name): {{}}; families left out: {', '.join(left_out)}")
    else:
        problems = first_problems(numbers)
        header = f"IPC problems p{args.problems} from {shown(ipc_dir())}: {{}}"
    if args.domains:
        wanted = args.domains.split(",")
        problems = sorted((p for p in problems if p[0].split("/")[0] in wanted),
                          key=lambda p: wanted.index(p[0].split("/")[0]))
    print(header.format(len(problems)) + f"; limit {args.timeout:.0f} s each (parse included); commit {commit()}")
    print("| domain | " + " | ".join(strategies) + " |")
    print("|---|" + "---|" * len(strategies))
    refused = {status: 0 for status in (*UNLOADABLE, "missing")}
    for name, domain, problem in problems:
        absent = [f.name for f in (domain, problem) if not f.is_file()]
        if absent:
            refused["missing"] += 1
            print(f"| {name} | missing: {', '.join(absent)} not in the collection |" + " (not run) |" * (
                len(strategies) - 1), flush=True)
            continue
        cells: list[str] = []
        for s in strategies:
            r = run(domain, problem, s, args.timeout, args.grace, args.memory)
            if r.get("status") in UNLOADABLE:  # the same load for every strategy: the row says why, once
                refused[str(r["status"])] += 1
                why = str(r.get("message")).replace(f"{problem.parent.parent}/", "")  # the path from the set
                cells = [f"{r['status']}: {why}"] + ["(not run)"] * (len(strategies) - 1)
                break
            solved[s] += r.get("status") == "solved" and r.get("valid") is not False
            cells.append(cell(s, r, args.brief))
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
    print("solved within the limit: " + ", ".join(f"{s} {solved[s]}/{len(problems)}" for s in strategies))
    if any(refused.values()):
        print("not run: " + ", ".join(f"{n} {status}" for status, n in refused.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
