"""Generate the legged-locomotion instances pddl/legged/pNN.pddl (seeded).

Each instance is a 10x10 grid with occupied cells, a start stance (CM cell and
four grounded feet) and a goal cell.  Difficulty grows with the instance
number: obstacle density from 0 to 25 %, start-to-goal (Manhattan) distance
from 1 to 4, and a target shortest-plan length H* from 3 to 13 (kept
moderate: the ASP backend grounds every step over the horizon) (scenarios
are drawn until H* is within one of the target).  Every instance is proven solvable before it is written, by an
exact breadth-first search over the domain's state space that uses the very
geometry of ``domains/legged.py`` (the check functions' pure cores).  The same
search counts the shortest plans (the size of ``--plans all``'s set), and the
plan it finds is re-validated with :class:`attachplan.semantics.Semantics`
and the real checks through a :class:`attachplan.KnowledgeBase`.

``--checks legged_go1`` generates the real-quadruped variant instead
(pddl/legged-go1/, the checks of ``domains/legged_go1.py``: the Go1's leg IK
and its real centre of mass; needs the ``robots`` extra); the search, the
scenario draws and the file format are the same, only the check geometry,
the ``near`` box and the domain differ.

Usage::

    python experiments/generate_legged.py [--seed 2026] [--out pddl/legged] [--count 20]
    python experiments/generate_legged.py --checks legged_go1 --count 4 --max-length 7 --max-distance 2

It prints one line per instance: name, obstacles, distance, H*, number of
shortest plans, states explored.
"""

from __future__ import annotations

import argparse
import importlib
import random
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from functools import cache
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "domains"))
sys.path.insert(0, str(ROOT))

import legged as light  # noqa: E402  (the light check module's pure geometry)

from experiments.instances import validate, write_plan  # noqa: E402

SIZE = 10
LEGS = ("lf", "rf", "lh", "rh")
DIRECTIONS: dict[str, tuple[int, int]] = {"lf": (-1, 1), "rf": (1, 1), "lh": (-1, -1), "rh": (1, -1)}

Cell = tuple[int, int]
Feet = tuple[Cell | None, ...]
SearchState = tuple[Cell, Feet]
Step = tuple[str, ...]


@dataclass(frozen=True)
class Variant:
    """Which checks the instances are proven with, and where they go."""

    checks: str
    """The check module (in domains/)."""
    domain: str
    """The domain's folder under pddl/ and its name."""
    box: int
    """Half side of the static ``near`` box: bounds every reachable foot offset."""
    reachable: Callable[[str, Cell, Cell], bool]
    """(leg, foot, cm) -> the reachable check."""
    balanced: Callable[[Cell, dict[str, Cell]], bool]
    """(cm, grounded leg -> cell) -> the balanced check."""


def light_variant() -> Variant:
    def reach(leg: str, foot: Cell, cm: Cell) -> bool:
        sx, sy = DIRECTIONS[leg]
        return light.foot_reachable(foot[0] - cm[0], foot[1] - cm[1], sx, sy)

    def balance(cm: Cell, feet: dict[str, Cell]) -> bool:
        return light.support_balanced(sorted(feet.values()), cm)

    return Variant("legged", "legged", int(light.R_MAX), reach, balance)


def robot_variant(module_name: str) -> Variant:
    """A real-robot check module: ``foot_reachable_at(leg, cm, foot)``,
    ``stance_balanced(cm, feet)`` and ``NEAR_BOX``; its domain is
    ``pddl/legged-<robot>/``."""
    module = importlib.import_module(module_name)

    def reach(leg: str, foot: Cell, cm: Cell) -> bool:
        return bool(module.foot_reachable_at(leg, cm, foot))

    def balance(cm: Cell, feet: dict[str, Cell]) -> bool:
        return bool(module.stance_balanced(cm, feet))

    return Variant(module_name, module_name.replace("_", "-"), int(module.NEAR_BOX), reach, balance)


VARIANT = light_variant()
BOX = VARIANT.box
"""Half side of the static ``near`` box: the bounding box of the leg range."""


def use_variant(variant: Variant) -> None:
    """Switch the search's checks (and the ``near`` box) to ``variant``."""
    global VARIANT, BOX
    VARIANT, BOX = variant, variant.box
    balanced.cache_clear()
    reachable.cache_clear()


@dataclass(frozen=True)
class Scenario:
    """One instance: obstacles, start stance and goal cell."""

    name: str
    occupied: frozenset[Cell]
    cm: Cell
    feet: tuple[Cell, ...]
    goal: Cell


@dataclass(frozen=True)
class Solution:
    """The result of the exact search: H*, one plan, the number of plans of length H*."""

    length: int
    plan: tuple[Step, ...]
    count: int
    explored: int


def cell_name(c: Cell) -> str:
    return f"c{c[0]}_{c[1]}"


def in_grid(c: Cell) -> bool:
    return 0 <= c[0] < SIZE and 0 <= c[1] < SIZE


@cache
def balanced(cm: Cell, feet: Feet) -> bool:
    """The balanced check on a stance (None: the leg is lifted)."""
    return VARIANT.balanced(cm, {LEGS[i]: f for i, f in enumerate(feet) if f is not None})


@cache
def reachable(leg: int, foot: Cell, cm: Cell) -> bool:
    return VARIANT.reachable(LEGS[leg], foot, cm)


def successors(s: SearchState, occupied: frozenset[Cell]) -> Iterator[tuple[Step, SearchState]]:
    """The domain's actions from ``s`` whose successor is balanced (always)."""
    cm, feet = s
    for i, f in enumerate(feet):
        if f is not None:
            nf = feet[:i] + (None,) + feet[i + 1 :]
            if balanced(cm, nf):
                yield ("lift", LEGS[i], cell_name(f)), (cm, nf)
            continue
        for dx in range(-BOX, BOX + 1):
            for dy in range(-BOX, BOX + 1):
                c = (cm[0] + dx, cm[1] + dy)
                if (dx, dy) == (0, 0) or not in_grid(c) or c in occupied or c in feet or not reachable(i, c, cm):
                    continue
                nf = feet[:i] + (c,) + feet[i + 1 :]
                if balanced(cm, nf):
                    yield ("place", LEGS[i], cell_name(c), cell_name(cm)), (cm, nf)
    for d in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        t = (cm[0] + d[0], cm[1] + d[1])
        if not in_grid(t) or t in occupied:
            continue
        if all(f is None or reachable(i, f, t) for i, f in enumerate(feet)) and balanced(t, feet):
            yield ("move-cm", cell_name(cm), cell_name(t)), (t, feet)


def solve(sc: Scenario, max_depth: int = 40) -> Solution | None:
    """Breadth-first search to the first layer with a goal state; counts the
    shortest plans (distinct actions always lead to distinct states here, so
    plans are paths)."""
    start: SearchState = (sc.cm, tuple(sc.feet))
    if not balanced(sc.cm, tuple(sc.feet)):
        return None
    parent: dict[SearchState, tuple[SearchState, Step] | None] = {start: None}
    count: dict[SearchState, int] = {start: 1}
    layer = [start]
    for depth in range(1, max_depth + 1):
        nxt: dict[SearchState, int] = {}
        for s in layer:
            for step, t in successors(s, sc.occupied):
                if t in parent and t not in nxt:
                    continue
                if t not in parent:
                    parent[t] = (s, step)
                nxt[t] = nxt.get(t, 0) + count[s]
        count.update(nxt)
        goals = [t for t in nxt if t[0] == sc.goal and None not in t[1]]
        if goals:
            return Solution(depth, _path(parent, goals[0]), sum(nxt[g] for g in goals), len(parent))
        layer = list(nxt)
        if not layer:
            return None
    return None


def _path(parent: dict[SearchState, tuple[SearchState, Step] | None], s: SearchState) -> tuple[Step, ...]:
    steps: list[Step] = []
    link = parent[s]
    while link is not None:
        s, step = link
        steps.append(step)
        link = parent[s]
    return tuple(reversed(steps))


def stances(cm: Cell, occupied: frozenset[Cell]) -> list[tuple[Cell, ...]]:
    """Every balanced start stance at ``cm`` on free cells."""
    options = [
        [
            (cm[0] + dx, cm[1] + dy)
            for dx in range(-BOX, BOX + 1)
            for dy in range(-BOX, BOX + 1)
            if (dx, dy) != (0, 0)
            and in_grid((cm[0] + dx, cm[1] + dy))
            and (cm[0] + dx, cm[1] + dy) not in occupied
            and reachable(i, (cm[0] + dx, cm[1] + dy), cm)
        ]
        for i in range(4)
    ]
    result: list[tuple[Cell, ...]] = []
    for a in options[0]:
        for b in options[1]:
            for c in options[2]:
                for d in options[3]:
                    feet = (a, b, c, d)
                    if len(set(feet)) == 4 and balanced(cm, feet):
                        result.append(feet)
    return result


def make_scenario(
    rng: random.Random, name: str, n_obstacles: int, distance: int, lengths: tuple[int, int]
) -> tuple[Scenario, Solution]:
    """Draw scenarios until one's shortest plan length lies in ``lengths`` (inclusive)."""
    cells = [(x, y) for x in range(SIZE) for y in range(SIZE)]
    while True:
        occupied = frozenset(rng.sample(cells, n_obstacles))
        cm = rng.choice([c for c in cells if 2 <= c[0] <= 7 and 2 <= c[1] <= 7 and c not in occupied])
        goals = [c for c in cells if c not in occupied and abs(c[0] - cm[0]) + abs(c[1] - cm[1]) == distance]
        options = stances(cm, occupied)
        if not goals or not options:
            continue
        sc = Scenario(name, occupied, cm, rng.choice(options), rng.choice(goals))
        sol = solve(sc, lengths[1])
        if sol is not None and sol.length >= lengths[0]:
            return sc, sol


def problem_text(sc: Scenario, note: str, domain: str = "legged") -> str:
    """The PDDL problem of a scenario."""
    cells = [(x, y) for y in range(SIZE) for x in range(SIZE)]
    lines = [f"; {note}", f"(define (problem {sc.name}) (:domain {domain})", "  (:objects lf rf lh rh - leg"]
    for y in range(SIZE):
        lines.append("    " + " ".join(cell_name((x, y)) for x in range(SIZE)) + (" - cell)" if y == SIZE - 1 else ""))
    init = ["  (:init", f"    (cm-at {cell_name(sc.cm)}) (goal-cell {cell_name(sc.goal)})"]
    for leg, f in zip(LEGS, sc.feet):
        init.append(f"    (leg-at {leg} {cell_name(f)}) (on-ground {leg})")
    for leg in LEGS:
        sx, sy = DIRECTIONS[leg]
        init.append(f"    (= (sx {leg}) {sx}) (= (sy {leg}) {sy})")
    for c in sorted(sc.occupied):
        init.append(f"    (occupied {cell_name(c)})")
    for c in cells:
        init.append(f"    (= (x {cell_name(c)}) {c[0]}) (= (y {cell_name(c)}) {c[1]})")
    for c in cells:
        nbrs = [(c[0] + dx, c[1] + dy) for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))]
        init.append("    " + " ".join(f"(adjacent {cell_name(c)} {cell_name(n)})" for n in nbrs if in_grid(n)))
    for m in cells:
        box = [
            (m[0] + dx, m[1] + dy)
            for dx in range(-BOX, BOX + 1)
            for dy in range(-BOX, BOX + 1)
            if in_grid((m[0] + dx, m[1] + dy)) and (dx, dy) != (0, 0)
        ]
        init.append("    " + " ".join(f"(near {cell_name(c)} {cell_name(m)})" for c in box))
    lines += init + ["  )", f"  (:goal (and (cm-at {cell_name(sc.goal)}) (forall (?l - leg) (on-ground ?l)))))", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument(
        "--checks", default="legged", help="check module in domains/ (legged, or a real robot's: legged_go1)"
    )
    ap.add_argument("--out", type=Path, default=None, help="default: pddl/<the checks' domain>")
    ap.add_argument("--count", type=int, default=20)
    ap.add_argument("--min-length", type=int, default=3, help="target H* of the first instance")
    ap.add_argument("--max-length", type=int, default=13, help="target H* of the last instance")
    ap.add_argument("--max-distance", type=int, default=4, help="start-to-goal distance grows from 1 towards this")
    args = ap.parse_args(argv)
    variant = light_variant() if args.checks == "legged" else robot_variant(args.checks)
    use_variant(variant)
    out = args.out if args.out is not None else ROOT / "pddl" / variant.domain
    rng = random.Random(args.seed)
    out.mkdir(parents=True, exist_ok=True)
    domain = ROOT / "pddl" / variant.domain / "domain.pddl"
    flag = (
        ""
        if args.checks == "legged"
        else f" --checks {args.checks} --count {args.count} --min-length {args.min_length}"
        f" --max-length {args.max_length} --max-distance {args.max_distance}"
    )
    print("instance obstacles distance H* shortest-plans explored")
    for k in range(args.count):
        n_obstacles = round(25 * k / max(1, args.count - 1))
        distance = 1 + (args.max_distance * k) // args.count
        name = f"{variant.domain}-p{k + 1:02d}"
        target = round(args.min_length + (args.max_length - args.min_length) * k / max(1, args.count - 1))
        sc, sol = make_scenario(rng, name, n_obstacles, distance, (target - 1 if k else target, target + 1))
        note = (
            f"generated by experiments/generate_legged.py{flag} --seed {args.seed}: {n_obstacles} occupied cells, "
            f"distance {distance}, shortest plan {sol.length} steps, {sol.count} shortest plans"
        )
        path = out / f"p{k + 1:02d}.pddl"
        path.write_text(problem_text(sc, note, variant.domain))
        write_plan(out / f"p{k + 1:02d}.plan", sol.plan)
        failure = validate(domain, path, sol.plan)
        if failure is not None:
            print(f"{name}: the search's plan is not feasible under Semantics: {failure}", file=sys.stderr)
            return 1
        print(f"{name} {n_obstacles} {distance} {sol.length} {sol.count} {sol.explored}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
