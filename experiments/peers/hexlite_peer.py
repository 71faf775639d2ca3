"""Peer ``hexlite``: a HEX encoding of legged locomotion, solved by hexlite.

The paper's INT runs used dlvhex: an ASP program with *external atoms* that
call the low-level checks during the search.  hexlite (the HEX solver on
clingo, by one of the paper's authors) is today's implementation of that
approach.  This runner writes the HEX program of ``pddl/legged`` for one
horizon H (sequential plans: exactly one action per step, as attachplan's
default) whose external atoms call ``domains/legged.py`` through
:mod:`experiments.peers.hex_plugin`:

- ``&reachable[L,F,M]()`` in the bodies of the ``place`` choice rule and the
  ``move-cm`` precondition (constant inputs: hexlite evaluates them while
  grounding, each distinct instance once);
- ``&balanced[s_T]()`` for every time step T = 0..H, where ``s_T`` is the
  state at T (one predicate per step, so each failure teaches a nogood over
  that step's atoms only) -- the ``(always (balanced))`` constraint.

``--plans 1`` tries H = 0, 1, 2, ... (one hexlite process each, ``-n 1``)
until a model exists; ``--plans all`` does the same with ``-n N``, so the
first horizon with a model, H*, yields every model at H* (at most N).  Time
is the sum over every hexlite process.  The encoding is
written for the legged domain's three actions and two checks; another domain
is skipped.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from attachplan import model as m
from attachplan.checker import load_task
from attachplan.task import Task
from experiments.peers.common import EXIT_LIMIT, EXIT_OK, EXIT_UNSOLVABLE, PeerArgs, Skip, run_peer

PLUGIN_DIR = Path(__file__).resolve().parent
EXPECTED_ACTIONS = {"lift", "place", "move-cm"}
EXPECTED_CHECKS = {"reachable", "balanced"}
MAX_HORIZON = 100


class Names:
    """PDDL object names <-> ASP constants (lower-case, ``[a-z][a-z0-9_]*``)."""

    def __init__(self, objects: list[str]):
        self.to_asp: dict[str, str] = {}
        used: set[str] = set()
        for o in objects:
            base = re.sub(r"[^a-z0-9_]", "_", o.lower())
            base = base if base[:1].isalpha() else "o_" + base
            name, k = base, 1
            while name in used or name in ("none", "legat", "onground", "cmat"):
                name, k = f"{base}_{k}", k + 1
            used.add(name)
            self.to_asp[o] = name
        self.back = {v: k for k, v in self.to_asp.items()}

    def __call__(self, obj: str) -> str:
        return self.to_asp[obj]


def ground_goal(task: Task, f: m.Formula, binding: dict[str, str] | None = None) -> list[tuple[bool, tuple[str, ...]]]:
    """The goal as ground literals (``and``, ``not``, ``forall`` over typed objects); Skip otherwise."""
    b = binding or {}
    if isinstance(f, m.And):
        return [lit for g in f.args for lit in ground_goal(task, g, b)]
    if isinstance(f, m.Atom):
        args = tuple(b[t.name] if isinstance(t, m.Var) else t.name for t in f.args)
        return [(True, (f.pred, *args))]
    if isinstance(f, m.Not) and isinstance(f.arg, m.Atom):
        ((_, atom),) = ground_goal(task, f.arg, b)
        return [(False, atom)]
    if isinstance(f, m.Forall):
        out: list[tuple[bool, tuple[str, ...]]] = []
        combos: list[dict[str, str]] = [dict(b)]
        for p in f.params:
            combos = [{**c, p.name: o} for c in combos for o in task.objects_of(p.types)]
        for c in combos:
            out += ground_goal(task, f.body, c)
        return out
    raise Skip(f"the HEX encoding handles goals of and/not/forall over atoms, not {type(f).__name__}")


def facts(task: Task, names: Names) -> list[str]:
    """The instance as ASP facts: objects, static facts, initial state at time 0."""
    out = [f"leg({names(o)})." for o in task.objects("leg")]
    out += [f"cell({names(o)})." for o in task.objects("cell")]
    for atom in sorted(task.static_facts):
        pred, args = atom[0], atom[1:]
        if pred in ("occupied", "adjacent", "near"):
            out.append(f"{pred}({','.join(names(a) for a in args)}).")
    fluent = {"leg-at": "legat", "on-ground": "onground", "cm-at": "cmat"}
    for atom in sorted(task.init):
        if atom[0] in fluent:
            out.append(f"{fluent[atom[0]]}({','.join(names(a) for a in atom[1:])},0).")
    return out


RULES = """\
step(0..{h1}). time(0..{h}).
% actions (place and move-cm only where their static and check preconditions can hold)
{{ occ(lift(L,C),T) : leg(L), cell(C) ; occ(place(L,C,M),T) : pl(L,C,M) ;
   occ(movecm(A,B),T) : mv(A,B) }} = 1 :- step(T).
pl(L,C,M) :- leg(L), near(C,M), not occupied(C), &reachable[L,C,M]().
mv(A,B) :- adjacent(A,B), not occupied(B).
% preconditions
:- occ(lift(L,C),T), not onground(L,T).
:- occ(lift(L,C),T), not legat(L,C,T).
:- occ(place(L,C,M),T), onground(L,T).
:- occ(place(L,C,M),T), not cmat(M,T).
:- occ(place(L,C,M),T), legat(O,C,T).
:- occ(movecm(A,B),T), not cmat(A,T).
% reachable(O,C,B) implies near(C,B) (near is the bounding box of the leg range): ask only inside it
:- occ(movecm(A,B),T), legat(O,C,T), not near(C,B).
:- occ(movecm(A,B),T), legat(O,C,T), near(C,B), not &reachable[O,C,B]().
% effects and inertia
lifted(L,T) :- occ(lift(L,C),T).
cmmoved(T) :- occ(movecm(A,B),T).
onground(L,T+1) :- occ(place(L,C,M),T).
legat(L,C,T+1) :- occ(place(L,C,M),T).
onground(L,T+1) :- onground(L,T), step(T), not lifted(L,T).
legat(L,C,T+1) :- legat(L,C,T), step(T), not lifted(L,T).
cmat(B,T+1) :- occ(movecm(A,B),T).
cmat(C,T+1) :- cmat(C,T), step(T), not cmmoved(T).
#show occ/2.
"""


def program(task: Task, names: Names, goal: list[tuple[bool, tuple[str, ...]]], h: int) -> str:
    """The HEX program for horizon ``h``."""
    fluent = {"leg-at": "legat", "on-ground": "onground", "cm-at": "cmat"}
    lines = facts(task, names)
    lines.append(RULES.format(h=h, h1=h - 1) if h > 0 else "time(0).")
    for t in range(h + 1):
        lines.append(f"s{t}(legat,L,C) :- legat(L,C,{t}).")
        lines.append(f"s{t}(onground,L,none) :- onground(L,{t}).")
        lines.append(f"s{t}(cmat,C,none) :- cmat(C,{t}).")
        lines.append(f":- not &balanced[s{t}]().")
    for positive, atom in goal:
        if atom[0] not in fluent:
            raise Skip(f"goal atom {atom} is not one of the encoding's fluents")
        lit = f"{fluent[atom[0]]}({','.join(names(a) for a in atom[1:])},{h})"
        lines.append(f":- not {lit}." if positive else f":- {lit}.")
    return "\n".join(lines) + "\n"


def check_domain(task: Task) -> None:
    if set(task.actions) != EXPECTED_ACTIONS or set(task.checks) != EXPECTED_CHECKS:
        raise Skip("the HEX encoding is written for pddl/legged (actions lift, place, move-cm; checks reachable, "
                   f"balanced); this domain has actions {sorted(task.actions)} and checks {sorted(task.checks)}")


def hexlite_cmd(args: PeerArgs, prog: Path, names_file: Path, stats_file: Path, n: int) -> list[str]:
    hexlite = Path(sys.executable).with_name("hexlite")
    head = [str(hexlite)] if hexlite.is_file() else [sys.executable, "-m", "hexlite.main"]
    return [*head, "--pluginpath", str(PLUGIN_DIR), "--plugin", "hex_plugin", str(args.domain), str(args.problem),
            str(names_file), str(stats_file), "--flpcheck", "none", "-n", str(n), str(prog)]


def solve_at(args: PeerArgs, task: Task, names: Names, goal: list[tuple[bool, tuple[str, ...]]], h: int, n: int,
             work: Path, checks: dict[str, dict[str, Any]]) -> int:
    """Models at horizon ``h`` (at most ``n``; 0 = all); adds the plugin's check counters to ``checks``."""
    prog = work / f"legged_h{h}.hex"
    prog.write_text(program(task, names, goal, h), encoding="utf-8")
    names_file, stats_file = work / "names.json", work / f"checks_h{h}.json"
    names_file.write_text(json.dumps(names.back), encoding="utf-8")
    remaining = args.remaining()
    if remaining <= 0:
        raise TimeoutError("time limit reached")
    try:
        proc = subprocess.run(hexlite_cmd(args, prog, names_file, stats_file, n), capture_output=True, text=True,
                              timeout=remaining, cwd=work)
    except subprocess.TimeoutExpired:
        raise TimeoutError(f"hexlite did not finish horizon {h} within the time limit") from None
    if "Exception" in proc.stderr or (proc.returncode != 0 and not proc.stdout):
        tail = "\n".join(proc.stderr.strip().splitlines()[-6:])
        if "MemoryError" in proc.stderr:
            raise MemoryError(tail)
        raise RuntimeError(f"hexlite failed at horizon {h}: {tail}")
    if stats_file.is_file():
        for c, st in json.loads(stats_file.read_text()).items():
            acc = checks.setdefault(c, {"distinct": 0, "calls": 0, "false": 0, "time_s": 0.0})
            for k in acc:
                acc[k] = round(acc[k] + (st.get(k) or 0), 6)
    return sum(1 for ln in proc.stdout.splitlines() if ln.startswith("{"))


def body(args: PeerArgs, stats: dict[str, Any]) -> int:
    try:
        import hexlite  # noqa: F401
    except ImportError:
        raise Skip("hexlite is not installed (pip install --no-deps hexlite==1.4.1 ply)") from None
    task = load_task(args.domain, args.problem)
    check_domain(task)
    names = Names(sorted(task.object_types))
    goal = ground_goal(task, task.problem.goal)
    stats["domain"], stats["instance"] = task.domain.name, task.problem.name
    stats["modes"] = {c: "int" for c in task.checks}
    checks: dict[str, dict[str, Any]] = {}
    stats["checks"] = checks
    start = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="hexlite-") as tmp:
        work = Path(tmp)
        try:
            h, found = 0, 0
            while found == 0:
                found = solve_at(args, task, names, goal, h, args.plan_cap, work, checks)
                if found == 0:
                    h += 1
                    if h > MAX_HORIZON:
                        return EXIT_UNSOLVABLE
            stats["horizon"] = h
            stats["time_all_s" if args.all_plans else "time_first_s"] = round(time.monotonic() - start, 6)
        except TimeoutError as exc:
            print(f"hexlite: {exc}", file=sys.stderr)
            return EXIT_LIMIT
    stats["time_total_s"] = round(time.monotonic() - start, 6)
    stats["plans_found"] = found
    stats["infeasible_first"] = stats["infeasible_all"] = 0
    stats["feasible_pct"] = 100.0
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    return run_peer(argv, "hexlite", body)


if __name__ == "__main__":
    sys.exit(main())
