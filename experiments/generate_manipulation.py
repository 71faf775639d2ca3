"""Generate the manipulation instances pddl/manipulation/pNN.pddl (seeded).

Each instance is the 11x11 grid with obstacle boxes (random footprint inside
one cell, random height; some lower than the carried rod, some taller), one
or two rods resting on pairs of adjacent free cells, and a goal pair for
every rod.  :data:`SCHEDULE` fixes rods, obstacles and a target shortest plan
length per instance (4 to 10 steps); scenarios are drawn until the shortest
plan is within one step of the target.  Solvability is proven by an exact breadth-first search over the
domain's state space that evaluates the checks with the geometry of
``domains/manipulation.py`` (IK + fcl); the same search counts the plans of
length H*, and its plan is re-validated with
:class:`attachplan.semantics.Semantics` and the real checks.

``--checks manipulation_panda`` generates the two-Panda variant
(pddl/manipulation-panda/, the checks of ``domains/manipulation_panda.py``:
Pinocchio IK and coal collision of the real arms, which also test the arms
against the obstacles; needs the ``robots`` extra) with its own
:data:`PANDA_SCHEDULE`; the search, the draws and the file format are the same.

Usage::

    python experiments/generate_manipulation.py [--seed 2026] [--out pddl/manipulation] [--count 10]
    python experiments/generate_manipulation.py --checks manipulation_panda --count 4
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

import manipulation as geometry  # noqa: E402  (the light check module's pure geometry)

from experiments.instances import validate, write_plan  # noqa: E402

SIZE = 11
DIRS: dict[str, tuple[int, int]] = {"east": (1, 0), "west": (-1, 0), "north": (0, 1), "south": (0, -1)}

Cell = tuple[int, int]
Box = tuple[float, float, float, float, float]
RodPos = tuple[str, Cell, Cell]
"""``("rest", a, b)`` with a < b, or ``("held", end1, end2)``."""
SearchState = tuple[RodPos, ...]
Step = tuple[str, ...]


@dataclass(frozen=True)
class Scenario:
    name: str
    boxes: tuple[Box, ...]
    blocked: frozenset[Cell]
    rods: tuple[tuple[Cell, Cell], ...]
    goals: tuple[tuple[Cell, Cell], ...]


@dataclass(frozen=True)
class Solution:
    length: int
    plan: tuple[Step, ...]
    count: int
    explored: int


def cell_name(c: Cell) -> str:
    return f"c{c[0]}_{c[1]}"


def in_grid(c: Cell) -> bool:
    return 0 <= c[0] < SIZE and 0 <= c[1] < SIZE


def add(a: Cell, d: tuple[int, int]) -> Cell:
    return (a[0] + d[0], a[1] + d[1])


@cache
def arms_clear(p1: Cell, p2: Cell) -> bool:
    return geometry.arms_clear_at(p1, p2)


class Checks:
    """The scenario's check values, computed on demand and cached (the light
    arms: arms-clear does not depend on the obstacles)."""

    def __init__(self, boxes: tuple[Box, ...]):
        self.boxes = boxes
        self.payload: dict[tuple[Cell, Cell], bool] = {}

    def arms(self, p1: Cell, p2: Cell) -> bool:
        return arms_clear(p1, p2)

    def ok(self, p1: Cell, p2: Cell) -> bool:
        if not self.arms(p1, p2):
            return False
        key = (p1, p2)
        if key not in self.payload:
            self.payload[key] = geometry.payload_free_at(p1, p2, self.boxes)
        return self.payload[key]


class RobotChecks(Checks):
    """The same with a real-robot module's ``Clearance`` (its arms-clear reads
    the obstacles): IK and placed arms shared by every scenario of the run,
    obstacles and pair results per scenario."""

    def __init__(self, boxes: tuple[Box, ...], module: object, table: object):
        super().__init__(boxes)
        self.scene = module.Clearance(boxes, table)  # type: ignore[attr-defined]
        self.pairs: dict[tuple[Cell, Cell], bool] = {}

    def arms(self, p1: Cell, p2: Cell) -> bool:
        if (p1, p2) not in self.pairs:
            self.pairs[(p1, p2)] = bool(self.scene.clear(p1, p2))
        return self.pairs[(p1, p2)]


@dataclass(frozen=True)
class Variant:
    """Which checks the instances are proven with, and where they go."""

    checks: str
    domain: str
    """The domain's folder under pddl/ and its name."""
    make_checks: Callable[[tuple[Box, ...]], Checks]
    schedule: tuple[tuple[int, int, int], ...]


def light_variant() -> Variant:
    return Variant("manipulation", "manipulation", Checks, SCHEDULE)


def robot_variant(module_name: str) -> Variant:
    """A real-robot check module with a ``Clearance(boxes, table)`` class and an ``ArmTable``."""
    module = importlib.import_module(module_name)
    table = module.ArmTable()
    return Variant(
        module_name,
        module_name.replace("_", "-"),
        lambda boxes: RobotChecks(boxes, module, table),
        PANDA_SCHEDULE,
    )


def successors(s: SearchState, sc: Scenario, checks: Checks) -> Iterator[tuple[Step, SearchState]]:
    """The domain's applicable actions (checks evaluated for real)."""
    occ = {c for kind, a, b in s if kind == "rest" for c in (a, b)}
    held = [i for i, pos in enumerate(s) if pos[0] == "held"]
    if not held:
        for i, (_, a, b) in enumerate(s):
            for p1, p2 in ((a, b), (b, a)):
                if checks.ok(p1, p2):
                    yield ("grasp", f"r{i + 1}", cell_name(p1), cell_name(p2)), s[:i] + (("held", p1, p2),) + s[i + 1 :]
        return
    i = held[0]
    _, p1, p2 = s[i]

    def with_pos(pos: RodPos) -> SearchState:
        return s[:i] + (pos,) + s[i + 1 :]

    if p1 not in sc.blocked and p2 not in sc.blocked:
        yield ("put-down", f"r{i + 1}", cell_name(p1), cell_name(p2)), with_pos(("rest", min(p1, p2), max(p1, p2)))
    for name, d in DIRS.items():
        q1, q2 = add(p1, d), add(p2, d)
        if in_grid(q1) and in_grid(q2) and q1 not in occ and q2 not in occ and checks.ok(q1, q2):
            yield (
                ("carry", cell_name(p1), cell_name(p2), name, cell_name(q1), cell_name(q2)),
                with_pos(("held", q1, q2)),
            )
    for pivot, moving, action in ((p1, p2, "turn-about-1"), (p2, p1, "turn-about-2")):
        v = (moving[0] - pivot[0], moving[1] - pivot[1])
        for w in ((-v[1], v[0]), (v[1], -v[0])):
            p3 = add(pivot, w)
            via = (moving[0] + w[0], moving[1] + w[1])
            if not (in_grid(p3) and in_grid(via)) or p3 in occ or via in occ:
                continue
            pose = (pivot, p3) if action == "turn-about-1" else (p3, pivot)
            if checks.ok(*pose):
                yield (action, cell_name(p1), cell_name(p2), cell_name(p3), cell_name(via)), with_pos(("held", *pose))


def is_goal(s: SearchState, sc: Scenario) -> bool:
    return all(pos[0] == "rest" and {pos[1], pos[2]} == set(g) for pos, g in zip(s, sc.goals))


def solve(sc: Scenario, max_depth: int, max_states: int = 600_000) -> Solution | None:
    """Breadth-first search; counts the plans of the shortest length."""
    checks = VARIANT.make_checks(sc.boxes)
    start: SearchState = tuple(("rest", min(a, b), max(a, b)) for a, b in sc.rods)
    parent: dict[SearchState, tuple[SearchState, Step] | None] = {start: None}
    count: dict[SearchState, int] = {start: 1}
    layer = [start]
    for depth in range(1, max_depth + 1):
        nxt: dict[SearchState, int] = {}
        for s in layer:
            for step, t in successors(s, sc, checks):
                if t in parent and t not in nxt:
                    continue
                if t not in parent:
                    parent[t] = (s, step)
                nxt[t] = nxt.get(t, 0) + count[s]
        count.update(nxt)
        goals = [t for t in nxt if is_goal(t, sc)]
        if goals:
            return Solution(depth, _path(parent, goals[0]), sum(nxt[g] for g in goals), len(parent))
        layer = list(nxt)
        if not layer or len(parent) > max_states:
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


def random_boxes(rng: random.Random, n: int) -> tuple[tuple[Box, ...], frozenset[Cell]]:
    """``n`` obstacle boxes on distinct cells, footprint inside the cell."""
    cells = rng.sample([(x, y) for x in range(SIZE) for y in range(SIZE)], n)
    boxes: list[Box] = []
    for cx, cy in cells:
        w, d = rng.choice([0.3, 0.5, 0.7, 0.9]), rng.choice([0.3, 0.5, 0.7, 0.9])
        ox = rng.uniform(-(1 - w) / 2, (1 - w) / 2)
        oy = rng.uniform(-(1 - d) / 2, (1 - d) / 2)
        h = rng.choice([0.4, 0.6, 1.2, 1.6, 2.0])
        boxes.append((round(cx + ox, 2), round(cy + oy, 2), w, d, h))
    return tuple(boxes), frozenset(cells)


def random_pose(rng: random.Random, taken: set[Cell], blocked: frozenset[Cell]) -> tuple[Cell, Cell]:
    while True:
        a = (rng.randrange(SIZE), rng.randrange(SIZE))
        b = add(a, rng.choice(list(DIRS.values())))
        if in_grid(b) and not ({a, b} & (taken | blocked)):
            return (a, b)


def make_scenario(
    rng: random.Random, name: str, n_rods: int, n_boxes: int, lengths: tuple[int, int]
) -> tuple[Scenario, Solution]:
    while True:
        boxes, blocked = random_boxes(rng, n_boxes)
        taken: set[Cell] = set()
        rods = []
        for _ in range(n_rods):
            pose = random_pose(rng, taken, blocked)
            rods.append(pose)
            taken |= set(pose)
        goal_taken: set[Cell] = set()
        goals = []
        for _ in range(n_rods):
            pose = random_pose(rng, goal_taken, blocked)
            goals.append(pose)
            goal_taken |= set(pose)
        sc = Scenario(name, boxes, blocked, tuple(rods), tuple(goals))
        if all({a, b} == set(g) for (a, b), g in zip(rods, goals)):
            continue
        sol = solve(sc, lengths[1])
        if sol is not None and sol.length >= lengths[0]:
            return sc, sol


def problem_text(sc: Scenario, note: str, domain: str = "manipulation") -> str:
    cells = [(x, y) for y in range(SIZE) for x in range(SIZE)]
    rods = [f"r{i + 1}" for i in range(len(sc.rods))]
    obs = [f"o{i + 1}" for i in range(len(sc.boxes))]
    lines = [f"; {note}", f"(define (problem {sc.name}) (:domain {domain})", "  (:objects"]
    lines.append("    " + " ".join(rods) + " - rod")
    for y in range(SIZE):
        lines.append("    " + " ".join(cell_name((x, y)) for x in range(SIZE)))
    lines[-1] += " - cell"
    lines.append("    east west north south - dir")
    lines.append(("    " + " ".join(obs) + " - obstacle)") if obs else "  )")
    init = ["  (:init", "    (hands-free)"]
    for r, (a, b) in zip(rods, sc.rods):
        init.append(
            f"    (rod-end {r} {cell_name(a)}) (rod-end {r} {cell_name(b)}) (occ {cell_name(a)}) (occ {cell_name(b)})"
        )
    for r, (a, b) in zip(rods, sc.goals):
        init.append(f"    (goal-end {r} {cell_name(a)}) (goal-end {r} {cell_name(b)})")
    for o, (bx, by, bw, bd, bh) in zip(obs, sc.boxes):
        init.append(f"    (= (ox {o}) {bx}) (= (oy {o}) {by}) (= (ow {o}) {bw}) (= (od {o}) {bd}) (= (oh {o}) {bh})")
    for c in sorted(sc.blocked):
        init.append(f"    (blocked {cell_name(c)})")
    for c in cells:
        init.append(f"    (= (x {cell_name(c)}) {c[0]}) (= (y {cell_name(c)}) {c[1]})")
    for c in cells:
        facts = []
        for dname, d in DIRS.items():
            n = add(c, d)
            if in_grid(n):
                facts.append(f"(adj {cell_name(c)} {cell_name(n)}) (next {cell_name(c)} {dname} {cell_name(n)})")
        init.append("    " + " ".join(facts))
    for pivot in cells:
        facts = []
        for v in DIRS.values():
            for w in ((-v[1], v[0]), (v[1], -v[0])):
                frm, to, via = add(pivot, v), add(pivot, w), (pivot[0] + v[0] + w[0], pivot[1] + v[1] + w[1])
                if in_grid(frm) and in_grid(to) and in_grid(via):
                    facts.append(f"(corner {cell_name(pivot)} {cell_name(frm)} {cell_name(to)} {cell_name(via)})")
        init.append("    " + " ".join(facts))
    goal = " ".join(f"(rod-end {r} {cell_name(a)}) (rod-end {r} {cell_name(b)})" for r, (a, b) in zip(rods, sc.goals))
    lines += init + ["  )", f"  (:goal (and (hands-free) {goal})))", ""]
    return "\n".join(lines)


SCHEDULE: tuple[tuple[int, int, int], ...] = (
    (1, 8, 4),
    (1, 10, 5),
    (1, 12, 6),
    (1, 14, 7),
    (1, 16, 8),
    (1, 18, 9),
    (1, 20, 10),
    (2, 12, 6),
    (2, 16, 6),
    (2, 20, 7),
)
"""Per instance: rods, obstacles, target shortest plan length (within one step).

Longer two-rod plans are out: the ASP backend's proofs that no shorter plan
exists grow steeply with the number of movable rods (a two-rod instance with
H* = 11 did not finish in 190 s of CPU even with both checks precomputed;
H* = 7 takes 8 s at int; H* = 9 did not finish in 94 s of CPU at int;
one rod at H* = 16 did not finish in 97 s at int, H* = 9 takes 4-8 s)."""

PANDA_SCHEDULE: tuple[tuple[int, int, int], ...] = (
    (1, 6, 3),
    (1, 8, 4),
    (1, 10, 5),
    (2, 6, 5),
)
"""The two-Panda instances: the arms share a band of columns 3-7 only
(docs/robots.md), so rods and goals drawn over the whole grid are mostly
rejected; short plans keep the instances quick at int."""

VARIANT = light_variant()
"""The checks the search uses (main switches it with --checks)."""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument(
        "--checks", default="manipulation", help="check module in domains/ (manipulation, or manipulation_panda)"
    )
    ap.add_argument("--out", type=Path, default=None, help="default: pddl/<the checks' domain>")
    ap.add_argument("--count", type=int, default=10)
    args = ap.parse_args(argv)
    global VARIANT
    VARIANT = light_variant() if args.checks == "manipulation" else robot_variant(args.checks)
    out = args.out if args.out is not None else ROOT / "pddl" / VARIANT.domain
    rng = random.Random(args.seed)
    out.mkdir(parents=True, exist_ok=True)
    domain = ROOT / "pddl" / VARIANT.domain / "domain.pddl"
    flag = "" if args.checks == "manipulation" else f" --checks {args.checks} --count {args.count}"
    print("instance rods obstacles H* shortest-plans explored")
    for k in range(args.count):
        n_rods, n_boxes, target = VARIANT.schedule[k % len(VARIANT.schedule)]
        name = f"{VARIANT.domain}-p{k + 1:02d}"
        sc, sol = make_scenario(rng, name, n_rods, n_boxes, (target - 1 if k else target, target + 1))
        note = (
            f"generated by experiments/generate_manipulation.py{flag} --seed {args.seed}: {n_rods} rods, "
            f"{n_boxes} obstacles, shortest plan {sol.length} steps, {sol.count} shortest plans"
        )
        path = out / f"p{k + 1:02d}.pddl"
        path.write_text(problem_text(sc, note, VARIANT.domain))
        write_plan(out / f"p{k + 1:02d}.plan", sol.plan)
        failure = validate(domain, path, sol.plan)
        if failure is not None:
            print(f"{name}: the search's plan is not feasible under Semantics: {failure}", file=sys.stderr)
            return 1
        print(f"{name} {n_rods} {n_boxes} {sol.length} {sol.count} {sol.explored}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
