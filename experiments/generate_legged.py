"""Generate the legged-locomotion instances pddl/legged/pNN.pddl (seeded).

Each instance is a 10x10 grid with occupied cells, a start stance (CM cell and
four grounded feet) and a goal cell.  Difficulty grows with the instance
number: the number of occupied cells (``--obstacles LO HI``), the
start-to-goal (Manhattan) distance (``--min-distance`` .. ``--max-distance``)
and a target shortest-plan length H* (``--min-length`` .. ``--max-length``;
scenarios are drawn until H* is within one of the target).  The defaults give
p01-p20 (obstacles 0-25, distance 1-4, H* 3-14); the paper-size instances
p21-p26, where the CM crosses most of the grid, are::

    python experiments/generate_legged.py --first 21 --count 6 --obstacles 8 18 \\
        --min-distance 5 --max-distance 9 --min-length 16 --max-length 28 --parallel

Every instance is proven solvable before it is written, by an exact search
over the domain's state space (:mod:`experiments.exact_search`: A* with a
consistent heuristic, then every state with g + h <= H* closed and the
shortest plans counted; ``--search bfs`` is the original breadth-first
search).  The checks are the domain's own, evaluated by attachplan's
:class:`attachplan.KnowledgeBase` on the loaded task (the pure ``reachable``
through its ``.batch`` form, as precomputation does; ``balanced`` on the
state's atoms restricted to its ``:reads``), so the search's check values are
the planner's.  The same search counts the shortest plans (the size of
``--plans all``'s set), and the plan it finds is re-validated with
``attachplan``'s validator and the real checks.  ``--parallel`` also proves
the shortest ∀-step plans of ``attachplan solve --parallel``
(:mod:`experiments.forall_step`) and writes them on the header's second line
and a ``pNN.parallel.plan``.

``--search planner`` counts with attachplan itself instead (issue 31): each
candidate is written to a temporary file and solved with
``attachplan.solve(..., modes="int", plans="all", max_horizon=...)`` on the
search backend, and an accepted instance is solved again on the asp backend,
which must find the same H* and number of shortest plans (the header says
so).  The checks are then evaluated lazily, as the planner's ``int`` does,
instead of on every state the exact search closes: with the Go1's ``balanced``
(about 3 ms a call) the exact search found no paper-size instance in 30
minutes.  ``--candidate-timeout`` drops a candidate whose run takes longer.

``--checks legged_go1`` generates the real-quadruped variant instead
(pddl/legged-go1/, the checks of ``domains/legged_go1.py``: the Go1's leg IK
and its real centre of mass; needs the ``robots`` extra); the search, the
scenario draws and the file format are the same, only the check module, the
``near`` box and the domain differ.

Usage::

    python experiments/generate_legged.py [--seed 2026] [--out pddl/legged] [--count 20]
    python experiments/generate_legged.py --checks legged_go1 --count 4 --max-length 7 --max-distance 2
    python experiments/generate_legged.py --checks legged_go1 --search planner --first 5 --count 5 \
        --obstacles 8 16 --min-distance 3 --max-distance 4 --min-length 14 --max-length 20

It prints one line per instance: name, obstacles, distance, H*, number of
shortest plans, states closed (and the same for parallel plans), seconds.
"""

from __future__ import annotations

import argparse
import importlib
import random
import sys
import tempfile
import time
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "domains"))
sys.path.insert(0, str(ROOT))

import legged as light  # noqa: E402  (the light check module: its leg length bounds the near box)

import attachplan  # noqa: E402
from attachplan import KnowledgeBase, load_task  # noqa: E402
from attachplan.attachments import bind_checks  # noqa: E402
from attachplan.solving import Status  # noqa: E402
from experiments import forall_step  # noqa: E402
from experiments.exact_search import Solution, astar, breadth_first  # noqa: E402
from experiments.instances import validate, validate_parallel, write_parallel_plan, write_plan  # noqa: E402

SIZE = 10
LEGS = ("lf", "rf", "lh", "rh")
DIRECTIONS: dict[str, tuple[int, int]] = {"lf": (-1, 1), "rf": (1, 1), "lh": (-1, -1), "rh": (1, -1)}
MOVES = ((1, 0), (-1, 0), (0, 1), (0, -1))
UNREACHABLE = 10**6
"""The CM distance of a cell from which the goal cell cannot be reached."""

Cell = tuple[int, int]
Feet = tuple[Cell | None, ...]
SearchState = tuple[Cell, Feet]
Action = tuple[str, ...]


@dataclass(frozen=True)
class Variant:
    """Which checks the instances are proven with, and where they go."""

    checks: str
    """The check module (in domains/)."""
    domain: str
    """The domain's folder under pddl/ and its name."""
    box: int
    """Half side of the static ``near`` box: bounds every reachable foot offset."""
    axis: Cell | None = None
    """The one direction the CM can travel in (either way), if the robot cannot walk in every direction (the
    check module's ``WALK_AXIS``): goals are drawn along it from the start."""

    @property
    def folder(self) -> Path:
        """``pddl/<domain>/``: the instances' default folder."""
        return ROOT / "pddl" / self.domain

    @property
    def domain_file(self) -> Path:
        return self.folder / "domain.pddl"


def light_variant() -> Variant:
    return Variant("legged", "legged", int(light.R_MAX))


def robot_variant(module_name: str) -> Variant:
    """A real-robot check module with ``NEAR_BOX``; its domain is ``pddl/legged-<robot>/``."""
    module = importlib.import_module(module_name)
    return Variant(module_name, module_name.replace("_", "-"), int(module.NEAR_BOX), getattr(module, "WALK_AXIS", None))


@dataclass(frozen=True)
class Scenario:
    """One instance: obstacles, start stance and goal cell."""

    name: str
    occupied: frozenset[Cell]
    cm: Cell
    feet: tuple[Cell, ...]
    goal: Cell


def cell_name(c: Cell) -> str:
    return f"c{c[0]}_{c[1]}"


def in_grid(c: Cell) -> bool:
    return 0 <= c[0] < SIZE and 0 <= c[1] < SIZE


def state_atoms(cm: Cell, feet: Feet) -> frozenset[forall_step.Atom]:
    """The fluent atoms of a search state (a grounded leg has leg-at and on-ground, a lifted one neither)."""
    atoms: set[forall_step.Atom] = {("cm-at", cell_name(cm))}
    for leg, f in zip(LEGS, feet):
        if f is not None:
            atoms |= {("leg-at", leg, cell_name(f)), ("on-ground", leg)}
    return frozenset(atoms)


class Checks:
    """The domain's checks, evaluated by attachplan's knowledge base on a loaded task.

    The checks read only the cells' coordinates ``(x ?c) (y ?c)`` and the legs'
    directions ``(sx ?l) (sy ?l)``, which every generated problem states
    alike, so one task (a problem of the same grid) serves every scenario of a
    run; ``reachable`` is evaluated for every (leg, foot, CM) of the ``near``
    box at once through the check's ``.batch`` form (as precomputation does).
    """

    def __init__(self, variant: Variant):
        self.box, self.axis = variant.box, variant.axis
        template = Scenario("template", frozenset(), (4, 4), ((3, 5), (5, 5), (3, 3), (5, 3)), (5, 4))
        domain = variant.domain_file
        with tempfile.TemporaryDirectory() as tmp:
            problem = Path(tmp) / "template.pddl"
            problem.write_text(problem_text(template, "template", variant.domain, variant.box))
            task = load_task(domain, problem)
        self.kb = KnowledgeBase(task, bind_checks(task))
        cells = [(x, y) for x in range(SIZE) for y in range(SIZE)]
        args = [
            (i, c, m)
            for i in range(len(LEGS))
            for m in cells
            for c in cells
            if c != m and abs(c[0] - m[0]) <= self.box and abs(c[1] - m[1]) <= self.box
        ]
        keys = [self.kb.key("reachable", (LEGS[i], cell_name(c), cell_name(m))) for i, c, m in args]
        self.reach = {a for a, v in zip(args, self.kb.evaluate_many(keys)) if v}
        self.balance: dict[tuple[Cell, Feet], bool] = {}

    def reachable(self, leg: int, foot: Cell, cm: Cell) -> bool:
        return (leg, foot, cm) in self.reach

    def balanced(self, cm: Cell, feet: Feet) -> bool:
        """The balanced check on a stance (None: the leg is lifted)."""
        key = (cm, feet)
        value = self.balance.get(key)
        if value is None:
            value = self.balance[key] = self.kb.holds("balanced", (), state_atoms(cm, feet))
        return value


class Search:
    """The domain's transition system for one scenario, with the checks evaluated for real."""

    def __init__(self, sc: Scenario, checks: Checks):
        self.sc, self.checks, self.box = sc, checks, checks.box
        self.start: SearchState = (sc.cm, tuple(sc.feet))
        self.distance = cm_distances(sc.goal, sc.occupied)

    def is_goal(self, s: SearchState) -> bool:
        return s[0] == self.sc.goal and None not in s[1]

    def _leg_terms(self, feet: Feet) -> int:
        """Lift/place actions every leg still needs: 1 if lifted, 2 if grounded out of reach from the goal CM."""
        goal, reach = self.sc.goal, self.checks.reachable
        return sum(1 if f is None else 0 if reach(i, f, goal) else 2 for i, f in enumerate(feet))

    def heuristic(self, s: SearchState) -> int:
        """Sequential plans: the CM's grid distance (one cell per move-cm) plus the lifts and places
        the legs still need (each changes one leg's term by one): admissible and consistent."""
        return self.distance.get(s[0], UNREACHABLE) + self._leg_terms(s[1])

    def parallel_heuristic(self, s: SearchState) -> int:
        """∀-step plans: a move-cm shares its step with no other action (it reads every leg-at atom,
        which a lift or place changes, and cm-at, which another move-cm changes), and a step holds
        at most two lift/place actions that keep the robot balanced (one leg lifted at most), so the
        legs' term is halved, rounded up: admissible and consistent."""
        return self.distance.get(s[0], UNREACHABLE) + (self._leg_terms(s[1]) + 1) // 2

    def _places(self, i: int, cm: Cell, feet: Feet) -> Iterator[Cell]:
        for dx in range(-self.box, self.box + 1):
            for dy in range(-self.box, self.box + 1):
                c = (cm[0] + dx, cm[1] + dy)
                if (dx, dy) != (0, 0) and in_grid(c) and c not in self.sc.occupied and c not in feet:
                    if self.checks.reachable(i, c, cm):
                        yield c

    def _moves(self, cm: Cell, feet: Feet) -> Iterator[Cell]:
        for d in MOVES:
            t = (cm[0] + d[0], cm[1] + d[1])
            if in_grid(t) and t not in self.sc.occupied:
                if all(f is None or self.checks.reachable(i, f, t) for i, f in enumerate(feet)):
                    yield t

    def successors(self, s: SearchState) -> Iterator[tuple[Action, SearchState]]:
        """The domain's actions from ``s`` whose successor is balanced (always)."""
        cm, feet = s
        balanced = self.checks.balanced
        for i, f in enumerate(feet):
            if f is not None:
                nf = feet[:i] + (None,) + feet[i + 1 :]
                if balanced(cm, nf):
                    yield ("lift", LEGS[i], cell_name(f)), (cm, nf)
                continue
            for c in self._places(i, cm, feet):
                nf = feet[:i] + (c,) + feet[i + 1 :]
                if balanced(cm, nf):
                    yield ("place", LEGS[i], cell_name(c), cell_name(cm)), (cm, nf)
        for t in self._moves(cm, feet):
            if balanced(t, feet):
                yield ("move-cm", cell_name(cm), cell_name(t)), (t, feet)

    def occurrences(self, s: SearchState) -> list[tuple[forall_step.Occurrence, SearchState]]:
        """Every action applicable in ``s`` (balance is not a precondition: it constrains the
        state after a step), with its effects, the atoms it reads, and its own successor."""
        cm, feet = s
        m = cell_name(cm)
        out: list[tuple[forall_step.Occurrence, SearchState]] = []
        for i, f in enumerate(feet):
            leg = LEGS[i]
            if f is not None:
                at, down = ("leg-at", leg, cell_name(f)), ("on-ground", leg)
                occ = forall_step.Occurrence(("lift", leg, cell_name(f)), frozenset(), frozenset({at, down}),
                                             (down, at))
                out.append((occ, (cm, feet[:i] + (None,) + feet[i + 1 :])))
                continue
            for c in self._places(i, cm, feet):
                at, down = ("leg-at", leg, cell_name(c)), ("on-ground", leg)
                occ = forall_step.Occurrence(("place", leg, cell_name(c), m), frozenset({at, down}), frozenset(),
                                             (down, ("cm-at", m), ("leg-at", None, cell_name(c))))
                out.append((occ, (cm, feet[:i] + (c,) + feet[i + 1 :])))
        for t in self._moves(cm, feet):
            occ = forall_step.Occurrence(("move-cm", m, cell_name(t)), frozenset({("cm-at", cell_name(t))}),
                                         frozenset({("cm-at", m)}),
                                         (("cm-at", m), ("leg-at", None, None), ("on-ground", None)))
            out.append((occ, (t, feet)))
        return out

    def parallel_successors(self, s: SearchState) -> Iterator[tuple[tuple[Action, ...], SearchState]]:
        """The ∀-step steps from ``s`` whose resulting state is balanced."""
        found = self.occurrences(s)
        if not found:
            return
        occs, singles = zip(*found)
        index = {o: k for k, o in enumerate(occs)}
        for group in forall_step.steps(occs):
            if len(group) == 1:
                t = singles[index[group[0]]]
            else:
                t = from_atoms(forall_step.apply(state_atoms(*s), group))
            if self.checks.balanced(*t):
                yield tuple(sorted(o.action for o in group)), t


def from_atoms(atoms: frozenset[forall_step.Atom]) -> SearchState:
    """The search state of a set of fluent atoms (the inverse of :func:`state_atoms`)."""
    cms = [a[1] for a in atoms if a[0] == "cm-at"]
    assert len(cms) == 1, atoms
    feet: dict[str, Cell] = {a[1]: parse_cell(a[2]) for a in atoms if a[0] == "leg-at"}
    down = {a[1] for a in atoms if a[0] == "on-ground"}
    assert down == set(feet), atoms
    return parse_cell(cms[0]), tuple(feet.get(leg) for leg in LEGS)


def parse_cell(name: str) -> Cell:
    x, y = name[1:].split("_")
    return int(x), int(y)


def cm_distances(goal: Cell, occupied: frozenset[Cell]) -> dict[Cell, int]:
    """Grid distance of every free cell to ``goal`` (move-cm steps to adjacent free cells)."""
    dist = {goal: 0}
    queue = deque([goal])
    while queue:
        c = queue.popleft()
        for d in MOVES:
            n = (c[0] + d[0], c[1] + d[1])
            if in_grid(n) and n not in occupied and n not in dist:
                dist[n] = dist[c] + 1
                queue.append(n)
    return dist


def solve(
    sc: Scenario, checks: Checks, max_length: int = 40, *, parallel: bool = False, method: str = "astar"
) -> Solution[SearchState] | None:
    """H*, one shortest plan and the number of shortest plans (sequential, or ∀-step with ``parallel``)."""
    if not checks.balanced(sc.cm, tuple(sc.feet)):
        return None
    search = Search(sc, checks)
    successors = search.parallel_successors if parallel else search.successors
    if method == "bfs":
        return breadth_first(search.start, successors, search.is_goal, max_length)
    heuristic = search.parallel_heuristic if parallel else search.heuristic
    return astar(search.start, successors, search.is_goal, heuristic, max_length)


PLANNER_BACKENDS = ("search", "asp")
"""The planner's backends, in the order ``--search planner`` tries them: the first counts, the other verifies."""


@dataclass(frozen=True)
class Planner:
    """``--search planner``: attachplan itself computes H* and the shortest plans (issue 31, item 1).

    ``attachplan.solve(..., modes="int", plans="all")`` on the instance written to a temporary file, with the
    domain's real checks: the lazy evaluation of a check (a few ms each for the real robots') instead of the
    exact search's evaluation of every state it closes.
    """

    variant: Variant
    backend: str = "search"
    timeout: float | None = 600.0
    """Seconds per candidate: a draw whose run hits the limit is dropped (printed), not written."""

    def run(self, sc: Scenario, max_length: int, backend: str | None = None) -> attachplan.Outcome:
        with tempfile.TemporaryDirectory(prefix="attachplan-generate-") as folder:
            path = Path(folder) / "problem.pddl"
            path.write_text(problem_text(sc, "a candidate", self.variant.domain, self.variant.box))
            return attachplan.solve(self.variant.domain_file, path, backend=backend or self.backend, modes="int",
                                    plans="all", max_horizon=max_length, timeout=self.timeout)

    def solve(self, sc: Scenario, max_length: int) -> Solution[SearchState] | None:
        """H*, one shortest plan and the number of shortest plans, or None (no plan within ``max_length``)."""
        began = time.perf_counter()
        out = self.run(sc, max_length)
        seconds = time.perf_counter() - began
        if out.signal is not None:
            raise SystemExit(f"{sc.name}: {out.message}")
        if out.status is not Status.SOLVED or not out.plans:
            why = f"dropped: {out.message}" if out.status is Status.LIMIT else f"no plan of at most {max_length} steps"
            print(f"  {sc.name}: a candidate: {why} ({seconds:.1f} s)", file=sys.stderr, flush=True)
            return None
        print(f"  {sc.name}: a candidate: H* {len(out.plans[0])}, {len(out.plans)} shortest plans ({seconds:.1f} s)",
              file=sys.stderr, flush=True)
        plan = tuple((a.name, *a.args) for a in out.plans[0].actions)
        return Solution(len(plan), plan, len(out.plans), int(out.statistics.get("candidates_all") or 0))

    def verify(self, sc: Scenario, sol: Solution[SearchState]) -> str | None:
        """The other backend's ``--plans all`` on the instance: None if it finds the same H* and count."""
        other = next(b for b in PLANNER_BACKENDS if b != self.backend)
        out = self.run(sc, sol.length, other)
        got = (len(out.plans[0].actions), len(out.plans)) if out.plans else None
        if out.status is not Status.SOLVED or got != (sol.length, sol.count):
            return f"{other} finds {got} ({out.status}: {out.message}), {self.backend} ({sol.length}, {sol.count})"
        return None


def stances(cm: Cell, occupied: frozenset[Cell], checks: Checks) -> list[tuple[Cell, ...]]:
    """Every balanced start stance at ``cm`` on free cells."""
    box = checks.box
    options = [
        [
            (cm[0] + dx, cm[1] + dy)
            for dx in range(-box, box + 1)
            for dy in range(-box, box + 1)
            if (dx, dy) != (0, 0)
            and in_grid((cm[0] + dx, cm[1] + dy))
            and (cm[0] + dx, cm[1] + dy) not in occupied
            and checks.reachable(i, (cm[0] + dx, cm[1] + dy), cm)
        ]
        for i in range(4)
    ]
    result: list[tuple[Cell, ...]] = []
    for a in options[0]:
        for b in options[1]:
            for c in options[2]:
                for d in options[3]:
                    feet = (a, b, c, d)
                    if len(set(feet)) == 4 and checks.balanced(cm, feet):
                        result.append(feet)
    return result


def along(axis: Cell | None, start: Cell, goal: Cell) -> bool:
    """Whether the CM can travel from ``start`` towards ``goal``: on the robot's axis, or anywhere without one."""
    if axis is None:
        return True
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    return dx * axis[1] == dy * axis[0]


def make_scenario(
    rng: random.Random,
    name: str,
    n_obstacles: int,
    distance: int,
    lengths: tuple[int, int],
    checks: Checks,
    method: str = "astar",
    planner: Planner | None = None,
) -> tuple[Scenario, Solution[SearchState]]:
    """Draw scenarios until one's shortest plan length lies in ``lengths`` (inclusive)."""
    cells = [(x, y) for x in range(SIZE) for y in range(SIZE)]
    while True:
        occupied = frozenset(rng.sample(cells, n_obstacles))
        cm = rng.choice([c for c in cells if 2 <= c[0] <= 7 and 2 <= c[1] <= 7 and c not in occupied])
        goals = [c for c in cells if c not in occupied and abs(c[0] - cm[0]) + abs(c[1] - cm[1]) == distance
                 and along(checks.axis, cm, c)]
        options = stances(cm, occupied, checks)
        if not goals or not options:
            continue
        sc = Scenario(name, occupied, cm, rng.choice(options), rng.choice(goals))  # (options: balanced stances)
        if sc.goal not in cm_distances(sc.cm, occupied) or not stances(sc.goal, occupied, checks):
            continue  # no plan: the CM cannot get there, or the robot cannot stand there
        sol = planner.solve(sc, lengths[1]) if planner is not None else solve(sc, checks, lengths[1], method=method)
        if sol is not None and sol.length >= lengths[0]:
            return sc, sol


def problem_text(sc: Scenario, note: str, domain: str = "legged", box: int = int(light.R_MAX)) -> str:
    """The PDDL problem of a scenario (``note`` may hold several lines)."""
    cells = [(x, y) for y in range(SIZE) for x in range(SIZE)]
    header = [f"; {line}" for line in note.splitlines()]
    lines = header + [f"(define (problem {sc.name}) (:domain {domain})", "  (:objects lf rf lh rh - leg"]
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
        nbrs = [(c[0] + dx, c[1] + dy) for dx, dy in MOVES]
        init.append("    " + " ".join(f"(adjacent {cell_name(c)} {cell_name(n)})" for n in nbrs if in_grid(n)))
    for m in cells:
        near = [
            (m[0] + dx, m[1] + dy)
            for dx in range(-box, box + 1)
            for dy in range(-box, box + 1)
            if in_grid((m[0] + dx, m[1] + dy)) and (dx, dy) != (0, 0)
        ]
        init.append("    " + " ".join(f"(near {cell_name(c)} {cell_name(m)})" for c in near))
    lines += init + ["  )", f"  (:goal (and (cm-at {cell_name(sc.goal)}) (forall (?l - leg) (on-ground ?l)))))", ""]
    return "\n".join(lines)


DEFAULTS = {"checks": "legged", "search": "astar", "first": 1, "count": 20, "obstacles": [0, 25], "min_distance": 1,
            "max_distance": 4, "min_length": 3, "max_length": 13}
"""The options that give pddl/legged/p01-p20 (a header names the ones that differ)."""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument(
        "--checks", default="legged", help="check module in domains/ (legged, or a real robot's: legged_go1)"
    )
    ap.add_argument("--out", type=Path, default=None, help="default: pddl/<the checks' domain>")
    ap.add_argument("--first", type=int, default=1, help="number of the first instance (pNN)")
    ap.add_argument("--count", type=int, default=20)
    ap.add_argument("--obstacles", type=int, nargs=2, default=[0, 25], metavar=("LO", "HI"),
                    help="occupied cells of the first and of the last instance")
    ap.add_argument("--min-length", type=int, default=3, help="target H* of the first instance")
    ap.add_argument("--max-length", type=int, default=13, help="target H* of the last instance")
    ap.add_argument("--min-distance", type=int, default=1, help="start-to-goal distance of the first instance")
    ap.add_argument("--max-distance", type=int, default=4, help="start-to-goal distance grows towards this")
    ap.add_argument("--parallel", action="store_true",
                    help="also prove the shortest ∀-step plans (attachplan solve --parallel)")
    ap.add_argument("--search", choices=("astar", "bfs", "planner"), default="astar",
                    help="how H* and the shortest plans are counted: the exact search (astar; bfs: the original "
                         "breadth-first search; same H* and counts), or planner: attachplan solve --mode int "
                         "--plans all on the search backend, verified by the asp backend's")
    ap.add_argument("--candidate-timeout", type=float, default=600.0,
                    help="--search planner: seconds per candidate instance (a candidate at the limit is dropped)")
    args = ap.parse_args(argv)
    variant = light_variant() if args.checks == "legged" else robot_variant(args.checks)
    started = time.perf_counter()
    checks = Checks(variant)
    planner = Planner(variant, timeout=args.candidate_timeout) if args.search == "planner" else None
    if planner is not None and args.parallel:
        ap.error("--parallel needs the exact search (--search astar or bfs)")
    out = args.out if args.out is not None else variant.folder
    rng = random.Random(args.seed)
    out.mkdir(parents=True, exist_ok=True)
    domain = variant.domain_file
    flag = "".join(
        f" --{key.replace('_', '-')} " + (" ".join(map(str, value)) if isinstance(value, list) else str(value))
        for key, value in vars(args).items()
        if key in DEFAULTS and value != DEFAULTS[key]
    ) + (" --parallel" if args.parallel else "")
    print(f"checks loaded in {time.perf_counter() - started:.1f} s", flush=True)
    # the exact search counts the states it closed; the planner, the candidates its run enumerated
    effort = "candidates" if planner is not None else "closed"
    print(f"instance obstacles distance H* shortest-plans {effort} [parallel-H* plans closed] seconds")
    lo, hi = args.obstacles
    for k in range(args.count):
        began = time.perf_counter()
        n_obstacles = round(lo + (hi - lo) * k / max(1, args.count - 1))
        distance = args.min_distance + ((args.max_distance - args.min_distance + 1) * k) // args.count
        number = args.first + k
        name = f"{variant.domain}-p{number:02d}"
        target = round(args.min_length + (args.max_length - args.min_length) * k / max(1, args.count - 1))
        lengths = (target - 1 if k else target, target + 1)
        sc, sol = make_scenario(rng, name, n_obstacles, distance, lengths, checks, args.search, planner)
        note = (
            f"generated by experiments/generate_legged.py{flag} --seed {args.seed}: {n_obstacles} occupied cells, "
            f"distance {distance}, shortest plan {sol.length} steps, {sol.count} shortest plans"
        )
        if planner is not None:
            disagreement = planner.verify(sc, sol)
            if disagreement is not None:
                print(f"{name}: the backends disagree: {disagreement}", file=sys.stderr)
                return 1
            note += " (attachplan --mode int --plans all, search and asp backends)"
        par = solve(sc, checks, sol.length, parallel=True, method=args.search) if args.parallel else None
        if par is not None:
            note += (
                f"\nparallel (--parallel, ∀-step): shortest plan {par.length} steps, {par.count} shortest plans"
            )
        path = out / f"p{number:02d}.pddl"
        path.write_text(problem_text(sc, note, variant.domain, variant.box))
        write_plan(out / f"p{number:02d}.plan", sol.plan)  # type: ignore[arg-type]
        failure = validate(domain, path, sol.plan)  # type: ignore[arg-type]
        if failure is None and par is not None:
            write_parallel_plan(out / f"p{number:02d}.parallel.plan", par.plan)  # type: ignore[arg-type]
            failure = validate_parallel(domain, path, par.plan)  # type: ignore[arg-type]
        if failure is not None:
            print(f"{name}: the search's plan is not feasible under Semantics: {failure}", file=sys.stderr)
            return 1
        extra = f" {par.length} {par.count} {par.explored}" if par is not None else ""
        print(f"{name} {n_obstacles} {distance} {sol.length} {sol.count} {sol.explored}{extra}"
              f" {time.perf_counter() - began:.1f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
