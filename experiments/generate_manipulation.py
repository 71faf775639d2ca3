"""Generate the manipulation instances pddl/manipulation/pNN.pddl (seeded).

Each instance is the 11x11 grid with obstacle boxes (random footprint inside
one cell, random height; some lower than the carried rod, some taller), one
or two rods resting on pairs of adjacent free cells, and a goal pair for
every rod.  :data:`SCHEDULE` fixes rods, obstacles and a target shortest plan
length per instance (4 to 10 steps); scenarios are drawn until the shortest
plan is within one step of the target.  ``--schedule paper`` draws the
paper-size instances p11-p16 (:data:`PAPER_SCHEDULE`: two rods, H* 14-20,
hundreds of shortest plans)::

    python experiments/generate_manipulation.py --schedule paper --first 11 --count 6 --max-count 1500 --parallel

Solvability is proven by an exact search over the domain's state space
(:mod:`experiments.exact_search`: A* with a consistent heuristic, every state
with g + h <= H* closed and the shortest plans counted; ``--search bfs`` is
the original breadth-first search).  The checks are the domain's own,
evaluated by attachplan's :class:`attachplan.KnowledgeBase` on the
scenario's loaded task, every instance the search can need at once through
the checks' ``.batch`` forms (as precomputation does), so the search's check
values are the planner's.  The same search counts the plans of length H*,
and its plan is re-validated with attachplan's validator and the real checks.
``--parallel`` also proves the shortest ∀-step plans of ``attachplan solve
--parallel`` (:mod:`experiments.forall_step`; in this domain every two
actions interfere -- each reads or changes ``hands-free`` or the carried
rod's ends -- so they equal the sequential ones) on the header's second line.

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
import heapq
import importlib
import random
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "domains"))
sys.path.insert(0, str(ROOT))

from attachplan import KnowledgeBase, load_task  # noqa: E402
from attachplan.attachments import bind_checks  # noqa: E402
from experiments import forall_step  # noqa: E402
from experiments.exact_search import Solution, astar, breadth_first  # noqa: E402
from experiments.instances import validate, validate_parallel, write_plan  # noqa: E402

SIZE = 11
DIRS: dict[str, tuple[int, int]] = {"east": (1, 0), "west": (-1, 0), "north": (0, 1), "south": (0, -1)}
UNREACHABLE = 10**6
"""The heuristic of a state from which a rod cannot reach its goal."""

Cell = tuple[int, int]
Box = tuple[float, float, float, float, float]
RodPos = tuple[str, Cell, Cell]
"""``("rest", a, b)`` with a < b, or ``("held", end1, end2)``."""
SearchState = tuple[RodPos, ...]
Action = tuple[str, ...]
Pose = tuple[Cell, Cell]
"""A held rod: (arm 1's end, arm 2's end)."""


@dataclass(frozen=True)
class Scenario:
    name: str
    boxes: tuple[Box, ...]
    blocked: frozenset[Cell]
    rods: tuple[tuple[Cell, Cell], ...]
    goals: tuple[tuple[Cell, Cell], ...]


def cell_name(c: Cell) -> str:
    return f"c{c[0]}_{c[1]}"


def in_grid(c: Cell) -> bool:
    return 0 <= c[0] < SIZE and 0 <= c[1] < SIZE


def add(a: Cell, d: tuple[int, int]) -> Cell:
    return (a[0] + d[0], a[1] + d[1])


POSES: tuple[Pose, ...] = tuple(
    (a, add(a, d)) for a in ((x, y) for x in range(SIZE) for y in range(SIZE)) for d in DIRS.values()
    if in_grid(add(a, d))
)
"""Every ordered pair of adjacent cells: the only arguments the checks are ever asked about."""


@dataclass(frozen=True)
class Variant:
    """Which checks the instances are proven with, and where they go."""

    checks: str
    domain: str
    """The domain's folder under pddl/ and its name."""
    schedule: tuple[tuple[int, int, int], ...]


def light_variant() -> Variant:
    return Variant("manipulation", "manipulation", SCHEDULE)


def robot_variant(module_name: str) -> Variant:
    """A real-robot check module (its arms-clear also reads the obstacles); needs its extra installed."""
    importlib.import_module(module_name)
    return Variant(module_name, module_name.replace("_", "-"), PANDA_SCHEDULE)


class ScenarioChecks:
    """The scenario's check values, by attachplan's knowledge base on the scenario's own task.

    Both checks are pure and take the grasp cells of the two arms; the only
    instances any action can ask about are ordered pairs of adjacent cells, so
    all of them are evaluated at once through the checks' ``.batch`` forms.
    """

    def __init__(self, variant: Variant, sc: Scenario):
        domain = ROOT / "pddl" / variant.domain / "domain.pddl"
        with tempfile.TemporaryDirectory() as tmp:
            problem = Path(tmp) / "scenario.pddl"
            problem.write_text(problem_text(sc, "scenario", variant.domain))
            task = load_task(domain, problem)
        kb = KnowledgeBase(task, bind_checks(task))
        keys = [kb.key(name, (cell_name(p1), cell_name(p2))) for p1, p2 in POSES for name in sorted(task.checks)]
        values = kb.evaluate_many(keys)
        n = len(task.checks)
        self.feasible = frozenset(pose for k, pose in enumerate(POSES) if all(values[n * k : n * k + n]))

    def ok(self, p1: Cell, p2: Cell) -> bool:
        """Every check holds with arm 1 over ``p1`` and arm 2 over ``p2``."""
        return (p1, p2) in self.feasible


class Search:
    """The domain's transition system for one scenario, with the checks' real values."""

    def __init__(self, sc: Scenario, checks: ScenarioChecks):
        self.sc, self.checks = sc, checks
        self.start: SearchState = tuple(("rest", min(a, b), max(a, b)) for a, b in sc.rods)
        self.to_goal = [self._pose_distances(goal) for goal in sc.goals]

    def _moves(self, pose: Pose, occ: frozenset[Cell] | set[Cell]) -> Iterator[tuple[Action, Pose]]:
        """carry / turn-about-1 / turn-about-2 from a held pose (``occ``: cells of resting rods)."""
        p1, p2 = pose
        ok = self.checks.ok
        for name, d in DIRS.items():
            q1, q2 = add(p1, d), add(p2, d)
            if in_grid(q1) and in_grid(q2) and q1 not in occ and q2 not in occ and ok(q1, q2):
                yield ("carry", cell_name(p1), cell_name(p2), name, cell_name(q1), cell_name(q2)), (q1, q2)
        for pivot, moving, action in ((p1, p2, "turn-about-1"), (p2, p1, "turn-about-2")):
            v = (moving[0] - pivot[0], moving[1] - pivot[1])
            for w in ((-v[1], v[0]), (v[1], -v[0])):
                p3 = add(pivot, w)
                via = (moving[0] + w[0], moving[1] + w[1])
                if not (in_grid(p3) and in_grid(via)) or p3 in occ or via in occ:
                    continue
                new = (pivot, p3) if action == "turn-about-1" else (p3, pivot)
                if ok(*new):
                    yield (action, cell_name(p1), cell_name(p2), cell_name(p3), cell_name(via)), new

    def _pose_distances(self, goal: tuple[Cell, Cell]) -> dict[Pose, int]:
        """Steps a lone held rod needs from each pose to be held over ``goal`` (either orientation): carries
        and turns, and a put-down + grasp (2 steps) that swaps the ends where both are allowed; other rods
        ignored.  A lower bound on the steps of the real problem (Dijkstra backwards; every edge is symmetric)."""
        free: set[Cell] = set()
        dist: dict[Pose, int] = {}
        heap: list[tuple[int, Pose]] = []
        for pose in ((goal[0], goal[1]), (goal[1], goal[0])):
            if self.checks.ok(*pose):
                dist[pose] = 0
                heap.append((0, pose))
        while heap:
            d, pose = heapq.heappop(heap)
            if d != dist[pose]:
                continue
            nexts = [(1, q) for _, q in self._moves(pose, free)]
            p1, p2 = pose
            if p1 not in self.sc.blocked and p2 not in self.sc.blocked and self.checks.ok(p2, p1):
                nexts.append((2, (p2, p1)))
            for cost, q in nexts:
                if d + cost < dist.get(q, UNREACHABLE):
                    dist[q] = d + cost
                    heapq.heappush(heap, (d + cost, q))
        return dist

    def heuristic(self, s: SearchState) -> int:
        """Per rod, the steps its lone journey needs (grasp + moves + put-down; 0 at rest on its goal),
        summed (every action moves one rod): admissible, and consistent (each action changes one rod's
        term by at most one, as the end-swapping edge makes a put-down drop it by at most one)."""
        total = 0
        for pos, goal, dist in zip(s, self.sc.goals, self.to_goal):
            kind, a, b = pos
            if kind == "held":
                total += dist.get((a, b), UNREACHABLE) + 1
            elif {a, b} != set(goal):
                grasps = [dist.get(pose, UNREACHABLE) for pose in ((a, b), (b, a)) if self.checks.ok(*pose)]
                total += 2 + min(grasps, default=UNREACHABLE)
        return total

    def is_goal(self, s: SearchState) -> bool:
        return all(pos[0] == "rest" and {pos[1], pos[2]} == set(g) for pos, g in zip(s, self.sc.goals))

    def successors(self, s: SearchState) -> Iterator[tuple[Action, SearchState]]:
        """The domain's applicable actions (checks evaluated for real)."""
        for occ, t in self.occurrences(s):
            yield occ.action, t

    def occurrences(self, s: SearchState) -> list[tuple[forall_step.Occurrence, SearchState]]:
        """Every applicable action with its effects and read atoms (for ∀-steps) and its successor."""
        occ = {c for kind, a, b in s if kind == "rest" for c in (a, b)}
        held = [i for i, pos in enumerate(s) if pos[0] == "held"]
        out: list[tuple[forall_step.Occurrence, SearchState]] = []
        if not held:
            for i, (_, a, b) in enumerate(s):
                r = f"r{i + 1}"
                for p1, p2 in ((a, b), (b, a)):
                    if self.checks.ok(p1, p2):
                        ends = {("rod-end", r, cell_name(p1)), ("rod-end", r, cell_name(p2))}
                        o = forall_step.Occurrence(
                            ("grasp", r, cell_name(p1), cell_name(p2)),
                            frozenset({("holding", r), ("end1", cell_name(p1)), ("end2", cell_name(p2))}),
                            frozenset(ends | {("hands-free",), ("occ", cell_name(p1)), ("occ", cell_name(p2))}),
                            (("hands-free",), *sorted(ends)),
                        )
                        out.append((o, s[:i] + (("held", p1, p2),) + s[i + 1 :]))
            return out
        i = held[0]
        r = f"r{i + 1}"
        _, p1, p2 = s[i]
        e1, e2 = ("end1", cell_name(p1)), ("end2", cell_name(p2))
        if p1 not in self.sc.blocked and p2 not in self.sc.blocked:
            o = forall_step.Occurrence(
                ("put-down", r, cell_name(p1), cell_name(p2)),
                frozenset({("hands-free",), ("rod-end", r, cell_name(p1)), ("rod-end", r, cell_name(p2)),
                           ("occ", cell_name(p1)), ("occ", cell_name(p2))}),
                frozenset({("holding", r), e1, e2}),
                (("holding", r), e1, e2),
            )
            out.append((o, s[:i] + (("rest", min(p1, p2), max(p1, p2)),) + s[i + 1 :]))
        for action, (q1, q2) in self._moves((p1, p2), occ):
            if action[0] == "carry":
                adds, dels, free = {("end1", action[4]), ("end2", action[5])}, {e1, e2}, (action[4], action[5])
            elif action[0] == "turn-about-1":
                adds, dels, free = {("end2", action[3])}, {e2}, (action[3], action[4])
            else:
                adds, dels, free = {("end1", action[3])}, {e1}, (action[3], action[4])
            o = forall_step.Occurrence(action, frozenset(adds), frozenset(dels),
                                       (e1, e2, ("occ", free[0]), ("occ", free[1])))
            out.append((o, s[:i] + (("held", q1, q2),) + s[i + 1 :]))
        return out

    def parallel_successors(self, s: SearchState) -> Iterator[tuple[tuple[Action, ...], SearchState]]:
        """The ∀-step steps from ``s`` (the domain has no ``always`` constraint)."""
        found = self.occurrences(s)
        if not found:
            return
        atoms = state_atoms(s)
        singles = {o: t for o, t in found}
        for group in forall_step.steps([o for o, _ in found]):
            t = singles[group[0]] if len(group) == 1 else from_atoms(forall_step.apply(atoms, group), len(s))
            yield tuple(sorted(o.action for o in group)), t


def state_atoms(s: SearchState) -> frozenset[forall_step.Atom]:
    atoms: set[forall_step.Atom] = set()
    for i, (kind, a, b) in enumerate(s):
        r = f"r{i + 1}"
        if kind == "rest":
            atoms |= {("rod-end", r, cell_name(a)), ("rod-end", r, cell_name(b)), ("occ", cell_name(a)),
                      ("occ", cell_name(b))}
        else:
            atoms |= {("holding", r), ("end1", cell_name(a)), ("end2", cell_name(b))}
    if all(kind == "rest" for kind, _, _ in s):
        atoms.add(("hands-free",))
    return frozenset(atoms)


def from_atoms(atoms: frozenset[forall_step.Atom], rods: int) -> SearchState:
    """The search state of a set of fluent atoms (the inverse of :func:`state_atoms`)."""
    def cell(name: str) -> Cell:
        x, y = name[1:].split("_")
        return int(x), int(y)

    out: list[RodPos] = []
    for i in range(rods):
        r = f"r{i + 1}"
        if ("holding", r) in atoms:
            (e1,) = [cell(a[1]) for a in atoms if a[0] == "end1"]
            (e2,) = [cell(a[1]) for a in atoms if a[0] == "end2"]
            out.append(("held", e1, e2))
        else:
            a, b = sorted(cell(x[2]) for x in atoms if x[0] == "rod-end" and x[1] == r)
            out.append(("rest", a, b))
    return tuple(out)


def solve(
    sc: Scenario, checks: ScenarioChecks, max_depth: int, *, parallel: bool = False, method: str = "astar",
    max_states: int = 600_000,
) -> Solution[SearchState] | None:
    """H*, one shortest plan and the number of plans of that length (sequential, or ∀-step)."""
    search = Search(sc, checks)
    successors = search.parallel_successors if parallel else search.successors
    if method == "bfs":
        return breadth_first(search.start, successors, search.is_goal, max_depth, max_states)
    return astar(search.start, successors, search.is_goal, search.heuristic, max_depth, max_states)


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


def feasible_pose(
    rng: random.Random, taken: set[Cell], blocked: frozenset[Cell], checks: ScenarioChecks
) -> Pose | None:
    """A resting pose both arms can grasp (in some orientation), on free cells (None: there is none)."""
    options = sorted({(min(a, b), max(a, b)) for a, b in checks.feasible if not ({a, b} & (taken | blocked))})
    return rng.choice(options) if options else None


def make_scenario(
    rng: random.Random, name: str, n_rods: int, n_boxes: int, lengths: tuple[int, int], variant: Variant,
    method: str = "astar", max_count: int | None = None, graspable: bool = False,
) -> tuple[Scenario, Solution[SearchState]]:
    """Draw scenarios until one's H* lies in ``lengths`` (inclusive), with at most ``max_count`` shortest plans.

    ``graspable``: rods and goals are drawn among the poses the checks allow (the checks read the
    obstacles and the cells' coordinates, not the rods, so they are evaluated once per obstacle set);
    else anywhere on free cells."""
    while True:
        boxes, blocked = random_boxes(rng, n_boxes)
        checks = None
        if graspable:
            checks = ScenarioChecks(variant, Scenario(name, boxes, blocked, (((0, 0), (0, 1)),), (((0, 0), (0, 1)),)))
            if len({(min(a, b), max(a, b)) for a, b in checks.feasible}) < 2 * n_rods:
                continue
        sides: list[list[Pose]] = [[], []]
        for side in sides:
            taken: set[Cell] = set()
            for _ in range(n_rods):
                pose = (random_pose(rng, taken, blocked) if checks is None
                        else feasible_pose(rng, taken, blocked, checks))
                if pose is None:
                    break
                side.append(pose)
                taken |= set(pose)
        rods, goals = sides
        if len(rods) < n_rods or len(goals) < n_rods:
            continue
        sc = Scenario(name, boxes, blocked, tuple(rods), tuple(goals))
        if all({a, b} == set(g) for (a, b), g in zip(rods, goals)):
            continue
        sol = solve(sc, checks or ScenarioChecks(variant, sc), lengths[1], method=method)
        if sol is not None and sol.length >= lengths[0] and (max_count is None or sol.count <= max_count):
            return sc, sol


def problem_text(sc: Scenario, note: str, domain: str = "manipulation") -> str:
    cells = [(x, y) for y in range(SIZE) for x in range(SIZE)]
    rods = [f"r{i + 1}" for i in range(len(sc.rods))]
    obs = [f"o{i + 1}" for i in range(len(sc.boxes))]
    header = [f"; {line}" for line in note.splitlines()]
    lines = header + [f"(define (problem {sc.name}) (:domain {domain})", "  (:objects"]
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

PAPER_SCHEDULE: tuple[tuple[int, int, int], ...] = (
    (2, 10, 14),
    (2, 12, 15),
    (2, 14, 16),
    (2, 14, 17),
    (2, 16, 18),
    (2, 16, 20),
)
"""The paper-size instances (``--schedule paper``): two rods, H* 14-20 (the paper's plans have up to 20
steps), which gives hundreds of shortest plans (the orders in which the rods are moved, and the
detours of equal length)."""

SCHEDULES = {"default": None, "paper": PAPER_SCHEDULE}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument(
        "--checks", default="manipulation", help="check module in domains/ (manipulation, or manipulation_panda)"
    )
    ap.add_argument("--out", type=Path, default=None, help="default: pddl/<the checks' domain>")
    ap.add_argument("--first", type=int, default=1, help="number of the first instance (pNN)")
    ap.add_argument("--count", type=int, default=10)
    ap.add_argument("--schedule", choices=sorted(SCHEDULES), default="default",
                    help="default: the variant's own schedule; paper: PAPER_SCHEDULE")
    ap.add_argument("--max-count", type=int, default=None, metavar="N",
                    help="draw again when a scenario has more than N shortest plans (default: any number)")
    ap.add_argument("--graspable", action="store_true",
                    help="draw rods and goals among the poses the checks allow (for the Pandas' narrow shared band)")
    ap.add_argument("--parallel", action="store_true",
                    help="also prove the shortest ∀-step plans (attachplan solve --parallel)")
    ap.add_argument("--search", choices=("astar", "bfs"), default="astar",
                    help="the exact search (bfs: the original breadth-first search; same H* and counts)")
    args = ap.parse_args(argv)
    variant = light_variant() if args.checks == "manipulation" else robot_variant(args.checks)
    schedule = SCHEDULES[args.schedule] or variant.schedule
    out = args.out if args.out is not None else ROOT / "pddl" / variant.domain
    rng = random.Random(args.seed)
    out.mkdir(parents=True, exist_ok=True)
    domain = ROOT / "pddl" / variant.domain / "domain.pddl"
    flag = "" if args.checks == "manipulation" else f" --checks {args.checks}"
    if args.checks != "manipulation" or args.count != 10 or args.schedule != "default":
        flag += f" --count {args.count}"
    if args.schedule != "default":
        flag += f" --schedule {args.schedule}"
    if args.first != 1:
        flag += f" --first {args.first}"
    if args.max_count is not None:
        flag += f" --max-count {args.max_count}"
    if args.graspable:
        flag += " --graspable"
    if args.parallel:
        flag += " --parallel"
    print("instance rods obstacles H* shortest-plans closed [parallel-H* plans closed] seconds")
    for k in range(args.count):
        began = time.perf_counter()
        n_rods, n_boxes, target = schedule[k % len(schedule)]
        number = args.first + k
        name = f"{variant.domain}-p{number:02d}"
        sc, sol = make_scenario(rng, name, n_rods, n_boxes, (target - 1 if k else target, target + 1), variant,
                                args.search, args.max_count, args.graspable)
        note = (
            f"generated by experiments/generate_manipulation.py{flag} --seed {args.seed}: {n_rods} rods, "
            f"{n_boxes} obstacles, shortest plan {sol.length} steps, {sol.count} shortest plans"
        )
        par = None
        if args.parallel:
            par = solve(sc, ScenarioChecks(variant, sc), sol.length, parallel=True, method=args.search)
            assert par is not None, "a sequential plan is a parallel plan"
            note += f"\nparallel (--parallel, ∀-step): shortest plan {par.length} steps, {par.count} shortest plans"
        path = out / f"p{number:02d}.pddl"
        path.write_text(problem_text(sc, note, variant.domain))
        write_plan(out / f"p{number:02d}.plan", sol.plan)  # type: ignore[arg-type]
        failure = validate(domain, path, sol.plan)  # type: ignore[arg-type]
        if failure is None and par is not None:
            failure = validate_parallel(domain, path, par.plan)  # type: ignore[arg-type]
        if failure is not None:
            print(f"{name}: the search's plan is not feasible under Semantics: {failure}", file=sys.stderr)
            return 1
        extra = f" {par.length} {par.count} {par.explored}" if par is not None else ""
        print(f"{name} {n_rods} {n_boxes} {sol.length} {sol.count} {sol.explored}{extra}"
              f" {time.perf_counter() - began:.1f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
