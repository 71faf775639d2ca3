"""The instance generators' exact searches (experiments/exact_search.py, experiments/generate_*.py).

The A* search must give the same H* and the same number of shortest plans as
the original breadth-first search, and both must equal what the planner's
``--plans all`` returns on a generated instance (sequential and ``--parallel``).
"""

from __future__ import annotations

import random
import re
from pathlib import Path

import pytest
from conftest import RunCli

from experiments import exact_search, forall_step
from experiments import generate_legged as legged
from experiments import generate_manipulation as manip
from experiments.instances import header_counts, parallel_counts

ROOT = Path(__file__).resolve().parent.parent


# ---------------------------------------------------------------- the searches on a graph worked out by hand


def grid_successors(n: int) -> exact_search.Successors[tuple[int, int]]:
    """Monotone moves right/up on an n x n grid: C(2n-2, n-1) shortest paths corner to corner."""

    def succ(s: tuple[int, int]) -> list[tuple[str, tuple[int, int]]]:
        x, y = s
        out = []
        if x + 1 < n:
            out.append((f"r{x}{y}", (x + 1, y)))
        if y + 1 < n:
            out.append((f"u{x}{y}", (x, y + 1)))
        if x > 0:
            out.append((f"l{x}{y}", (x - 1, y)))
        return out

    return succ


def test_both_searches_count_the_shortest_paths_of_a_grid() -> None:
    succ, goal = grid_successors(5), (4, 4)
    bfs = exact_search.breadth_first((0, 0), succ, lambda s: s == goal, 20)
    star = exact_search.astar((0, 0), succ, lambda s: s == goal, lambda s: 8 - s[0] - s[1], 20)
    assert bfs is not None and star is not None
    assert (bfs.length, bfs.count) == (star.length, star.count) == (8, 70)  # C(8, 4)
    assert len(star.plan) == 8 and star.explored <= bfs.explored  # every state lies on a shortest path


def test_astar_proves_no_plan_within_the_bound_and_refuses_an_inconsistent_heuristic() -> None:
    succ, goal = grid_successors(5), (4, 4)
    assert exact_search.astar((0, 0), succ, lambda s: s == goal, lambda s: 8 - s[0] - s[1], 7) is None
    with pytest.raises(exact_search.InconsistentHeuristic):
        exact_search.astar((0, 0), succ, lambda s: s == goal, lambda s: 8 if s == (0, 0) else 0, 20)


def test_forall_steps_follow_the_encodings_interference_rules() -> None:
    a = forall_step.Occurrence(("a",), frozenset({("p",)}), frozenset(), ())
    b = forall_step.Occurrence(("b",), frozenset(), frozenset({("q", "x")}), (("r",),))
    c = forall_step.Occurrence(("c",), frozenset(), frozenset(), (("q", None),))  # reads every q atom
    d = forall_step.Occurrence(("d",), frozenset(), frozenset({("p",)}), ())
    groups = {tuple(o.action[0] for o in g) for g in forall_step.steps([a, b, c, d])}
    # c reads what b deletes, a adds what d deletes
    assert groups == {("a",), ("b",), ("c",), ("d",), ("a", "b"), ("a", "c"), ("b", "d"), ("c", "d")}


# ---------------------------------------------------------------- legged: A* = breadth-first search


@pytest.fixture(scope="module")
def legged_checks() -> legged.Checks:
    return legged.Checks(legged.light_variant())


def legged_scenarios(checks: legged.Checks, count: int, distance: int, obstacles: int) -> list[legged.Scenario]:
    rng = random.Random(7)
    cells = [(x, y) for x in range(legged.SIZE) for y in range(legged.SIZE)]
    found: list[legged.Scenario] = []
    while len(found) < count:
        occupied = frozenset(rng.sample(cells, obstacles))
        cm = rng.choice([c for c in cells if 2 <= c[0] <= 7 and 2 <= c[1] <= 7 and c not in occupied])
        goals = [c for c in cells if c not in occupied and abs(c[0] - cm[0]) + abs(c[1] - cm[1]) == distance]
        options = legged.stances(cm, occupied, checks)
        if goals and options:
            found.append(legged.Scenario(f"t{len(found)}", occupied, cm, rng.choice(options), rng.choice(goals)))
    return found


@pytest.mark.parametrize("parallel", [False, pytest.param(True, marks=pytest.mark.slow)],
                         ids=["sequential", "parallel"])
def test_legged_astar_equals_breadth_first_search(legged_checks: legged.Checks, parallel: bool) -> None:
    solved = 0
    for sc in legged_scenarios(legged_checks, 10, 2, 8):
        bfs = legged.solve(sc, legged_checks, 10, parallel=parallel, method="bfs")
        star = legged.solve(sc, legged_checks, 10, parallel=parallel)
        assert (bfs is None) == (star is None), sc
        if bfs is not None and star is not None:
            solved += 1
            assert (star.length, star.count) == (bfs.length, bfs.count), sc
            assert star.explored <= bfs.explored
    assert solved >= 3


def test_the_planner_counts_what_breadth_first_search_counts(legged_checks: legged.Checks) -> None:
    """--search planner (issue 31): attachplan's own --plans all at int, on both backends, gives the brute-force
    search's H* and number of shortest plans on small grids, and proves no plan within the bound alike."""
    planner = legged.Planner(legged.light_variant(), timeout=300)
    scenarios = legged_scenarios(legged_checks, 10, 2, 8)
    brute = [(sc, legged.solve(sc, legged_checks, 10, method="bfs")) for sc in scenarios]
    solved = [(sc, bfs) for sc, bfs in brute if bfs is not None][:3]
    unsolved = [sc for sc, bfs in brute if bfs is None][:1]
    assert len(solved) == 3 and unsolved
    for sc, bfs in solved:
        got = planner.solve(sc, 10)
        assert got is not None and (got.length, got.count) == (bfs.length, bfs.count), sc
        assert len(got.plan) == got.length
        assert planner.verify(sc, got) is None  # the asp backend's --plans all: the same
    assert planner.solve(unsolved[0], 10) is None


def test_the_generator_reproduces_the_committed_headers(legged_checks: legged.Checks) -> None:
    """Regenerating p01-p04 with the A* search gives the committed problems, headers (H*, counts) included."""
    rng = random.Random(2026)
    for k in range(4):
        sc, sol = legged.make_scenario(rng, f"legged-p{k + 1:02d}", round(25 * k / 19), 1 + (4 * k) // 20,
                                       (3 if k == 0 else round(3 + 10 * k / 19) - 1, round(3 + 10 * k / 19) + 1),
                                       legged_checks)
        committed = ROOT / "pddl" / "legged" / f"p{k + 1:02d}.pddl"
        assert (sol.length, sol.count) == header_counts(committed)
        body = legged.problem_text(sc, "x").split("\n", 1)[1]
        assert body == committed.read_text().split("\n", 1)[1]


def count_plans(out: str) -> int:
    return len(re.findall(r"^; cost = ", out, flags=re.M))


@pytest.mark.parametrize("parallel", [False, True], ids=["sequential", "parallel"])
def test_legged_generator_equals_the_planners_plans_all(tmp_path: Path, run_cli: RunCli, parallel: bool) -> None:
    """A generated instance (H* 5-6): the planner's --plans all finds the generator's H* and number of plans."""
    argv = ["--out", str(tmp_path), "--first", "1", "--count", "1", "--obstacles", "6", "6", "--min-distance", "2",
            "--max-distance", "2", "--min-length", "5", "--max-length", "5", "--parallel", "--seed", "5"]
    assert legged.main(argv) == 0
    problem = tmp_path / "p01.pddl"
    seq, par = header_counts(problem), parallel_counts(problem)
    assert seq is not None and par is not None and par[0] <= seq[0]
    length, count = par if parallel else seq
    domain = ROOT / "pddl" / "legged" / "domain.pddl"
    flags = ["--parallel"] if parallel else []
    result = run_cli("solve", domain, problem, "--plans", "all", *flags)
    assert result.code == 0, result.err
    assert count_plans(result.out) == count
    steps = {int(line.split(":")[0]) for line in result.out.splitlines() if re.match(r"^\d+: ", line)}
    assert (max(steps) + 1 if parallel else len(result.out.split("; cost")[0].strip().splitlines())) == length
    plan = tmp_path / ("p01.parallel.plan" if parallel else "p01.plan")
    assert run_cli("validate", domain, problem, plan).code == 0


# ---------------------------------------------------------------- manipulation: A* = breadth-first search


def manipulation_scenarios(rods: int, count: int) -> list[manip.Scenario]:
    rng = random.Random(11)
    found = []
    while len(found) < count:
        boxes, blocked = manip.random_boxes(rng, 10)
        poses: list[list[tuple[manip.Cell, manip.Cell]]] = [[], []]
        for side in poses:
            taken: set[manip.Cell] = set()
            for _ in range(rods):
                pose = manip.random_pose(rng, taken, blocked)
                side.append(pose)
                taken |= set(pose)
        found.append(manip.Scenario("t", boxes, blocked, tuple(poses[0]), tuple(poses[1])))
    return found


def test_manipulation_astar_equals_breadth_first_search_with_one_rod() -> None:
    solved = 0
    depth = 9
    for sc in manipulation_scenarios(1, 6):
        checks = manip.ScenarioChecks(manip.light_variant(), sc)
        bfs = manip.solve(sc, checks, depth, method="bfs")
        star = manip.solve(sc, checks, depth)
        assert (bfs is None) == (star is None), sc
        if bfs is not None and star is not None:
            solved += 1
            assert (star.length, star.count) == (bfs.length, bfs.count), sc
            par = manip.solve(sc, checks, depth, parallel=True)
            assert par is not None and (par.length, par.count) == (star.length, star.count)
    assert solved >= 1


@pytest.mark.parametrize("lengths", [pytest.param((5, 7), marks=pytest.mark.slow), (14, 16)], ids=["short", "paper"])
def test_manipulation_astar_equals_breadth_first_search_with_two_rods(lengths: tuple[int, int]) -> None:
    """Two-rod scenarios drawn as the generator draws them (accepted by the breadth-first search)."""
    rng = random.Random(3)
    variant = manip.light_variant()
    for _ in range(2):
        sc, bfs = manip.make_scenario(rng, "t", 2, 12, lengths, variant, "bfs")
        checks = manip.ScenarioChecks(variant, sc)
        star = manip.solve(sc, checks, lengths[1])
        assert star is not None and (star.length, star.count) == (bfs.length, bfs.count)
        assert star.explored <= bfs.explored


def test_manipulation_generator_equals_the_planners_plans_all(tmp_path: Path, run_cli: RunCli) -> None:
    """The first default instance, regenerated: header as committed, and the planner's --plans all agrees."""
    assert manip.main(["--out", str(tmp_path), "--count", "1"]) == 0
    problem = tmp_path / "p01.pddl"
    committed = ROOT / "pddl" / "manipulation" / "p01.pddl"
    assert problem.read_text().split("\n", 1)[1] == committed.read_text().split("\n", 1)[1]
    assert header_counts(problem) == header_counts(committed)
    length, count = header_counts(problem)  # type: ignore[misc]
    domain = ROOT / "pddl" / "manipulation" / "domain.pddl"
    result = run_cli("solve", domain, problem, "--plans", "all")
    assert result.code == 0, result.err
    assert count_plans(result.out) == count
    assert len(result.out.split("; cost")[0].strip().splitlines()) == length
    assert run_cli("validate", domain, problem, tmp_path / "p01.plan").code == 0
