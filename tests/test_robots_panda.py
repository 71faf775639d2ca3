"""Two Franka Pandas (domains/manipulation_panda.py): IK re-checked by forward
kinematics, joint limits, collisions, batch = one by one, the instances."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import committed_plan_failure, header_counts
from test_robots_common import HINT, assert_both_backends_count_the_header, cli, robots_installed, solve_all

from attachplan.plans import read_plan
from attachplan.testing import Checks

ROOT = Path(__file__).resolve().parent.parent
PDDL = ROOT / "pddl" / "manipulation-panda"
DOMAIN = PDDL / "domain.pddl"
PROBLEMS = sorted(PDDL.glob("p[0-9][0-9].pddl"))
PAPER_SIZE = {"p05", "p06", "p07", "p08", "p09"}
"""Two rods, H* 14-15: past the slow tests' time (experiments/verify_instances.py checks them)."""
sys.path.insert(0, str(ROOT / "domains"))

if not robots_installed():
    pytest.skip(f"needs pin and example-robot-data (the robots extra: {HINT})", allow_module_level=True)

import manipulation_panda as mp  # noqa: E402
import pinocchio as pin  # noqa: E402


def assert_fk_matches(arm: int, xy: tuple[float, float], q: np.ndarray) -> None:
    """The TCP computed by forward kinematics is the grasp pose asked for."""
    tcp = mp.tcp_world(arm, q)
    target = mp.base_placement(arm) * mp.grasp_target(arm, xy)
    assert np.allclose(tcp.translation, [xy[0] * mp.CELL, xy[1] * mp.CELL, mp.Z_CARRY * mp.CELL], atol=1e-4)
    assert np.linalg.norm(pin.log6(target.actInv(tcp)).vector) < mp.IK_TOLERANCE
    p = mp.panda()
    assert np.all(q >= p.lower - 1e-12) and np.all(q <= p.upper + 1e-12)


# ---------------------------------------------------------------- kinematics


@pytest.mark.parametrize("arm, xy", [(0, (5, 5)), (1, (5, 5)), (0, (4, 8)), (1, (6, 2)), (0, (7, 3))])
def test_reachable_pose_and_forward_kinematics(arm: int, xy: tuple[float, float]) -> None:
    # 0.4-0.8 m in front of the base at 0.1 m: inside the Panda's documented 855 mm reach
    r = mp.solve_ik(arm, xy)
    assert r.q is not None and r.error < mp.IK_TOLERANCE
    assert_fk_matches(arm, xy, r.q)


def test_ik_is_deterministic() -> None:
    a, b = mp.solve_ik(0, (5, 4)), mp.solve_ik(0, (5, 4))
    assert a.q is not None and b.q is not None
    assert np.array_equal(a.q, b.q) and a.iterations == b.iterations


def test_beyond_the_reach_is_unreachable() -> None:
    # grid (10, 0) is 1.1 m ahead and 0.5 m aside of arm 1's base: 1.21 m > 0.855 m reach
    assert math.hypot(11 * mp.CELL, 5 * mp.CELL) > 0.855 + 0.2
    r = mp.solve_ik(0, (10, 0))
    assert r.q is None and r.error > 1e-2


def test_behind_the_base_is_outside_the_joint_limits() -> None:
    # grid (-4, 5) is 0.3 m straight behind arm 1's base, well inside the arm's
    # length, but facing it needs joint 1 at 180 degrees: its limit is 166 (2.8973 rad)
    p = mp.panda()
    assert math.pi > p.upper[0] and -math.pi < p.lower[0]
    assert mp.solve_ik(0, (-4, 5)).q is None
    assert mp.solve_ik(1, (14, 5)).q is None


# ---------------------------------------------------------------- collisions


def test_adjacent_grasps_are_clear() -> None:
    assert mp.arms_clear_at((4, 5), (5, 5), [])
    assert mp.arms_clear_at((5, 4), (5, 5), [])


def test_two_arms_reaching_the_same_cell_collide() -> None:
    assert mp.solve_ik(0, (5, 5)).q is not None and mp.solve_ik(1, (5, 5)).q is not None
    assert not mp.arms_clear_at((5, 5), (5, 5), [])


def test_crossed_arms_collide() -> None:
    # arm 1 (from the left) on the right-hand cell of an east-west rod
    assert mp.solve_ik(0, (5, 5)).q is not None and mp.solve_ik(1, (4, 5)).q is not None
    assert not mp.arms_clear_at((5, 5), (4, 5), [])


def test_grasp_inside_an_obstacle_collides() -> None:
    # a 0.2 m tall box on cell (4, 5): the gripper's fingers at 0.1 m are inside it
    box = (4.0, 5.0, 0.5, 0.5, 2.0)
    assert not mp.arms_clear_at((4, 5), (5, 5), [box])
    # the same box two cells away (6, 3) is clear of both arms
    assert mp.arms_clear_at((4, 5), (5, 5), [(6.0, 3.0, 0.3, 0.3, 0.4)])


def test_placed_geometry_follows_the_configuration() -> None:
    r = mp.solve_ik(0, (5, 5))
    assert r.q is not None
    placed = mp.place_arm(0, r.q)
    tcp = mp.tcp_world(0, r.q).translation
    hand = [i for i, obj in enumerate(mp.panda().geometry.geometryObjects) if obj.name.startswith("panda_hand")]
    lo, hi = placed.aabbs[hand[0], :3], placed.aabbs[hand[0], 3:]
    assert np.all(lo - 0.12 <= tcp) and np.all(tcp <= hi + 0.12)


def test_broad_phase_agrees_with_the_narrow_phase_everywhere() -> None:
    boxes = [(4.2, 6.1, 0.7, 0.5, 2.0), (6.0, 4.0, 0.9, 0.9, 1.6), (5.0, 9.0, 0.3, 0.3, 0.6)]
    scene = mp.Clearance(boxes)
    pairs = [((x, y), (x + dx, y + dy)) for x in range(2, 9) for y in range(11) for dx, dy in ((1, 0), (0, 1), (0, -1))]
    single = [mp.arms_clear_at(a, b, boxes) for a, b in pairs]
    assert [scene.clear(a, b) for a, b in pairs] == single
    assert 0 < sum(single) < len(single)


def test_batch_agrees_with_single_calls() -> None:
    checks = Checks(DOMAIN, PROBLEMS[-1])
    cells = checks.world.objects("cell")
    pairs = [(a, b) for a in cells[::5] for b in cells[::4]] + [("c4_5", "c5_5"), ("c5_5", "c4_5")]
    for name in ("arms-clear", "payload-free"):
        batch = checks.kb.functions[name].batch_func(checks.world, pairs)
        assert batch == [checks.call(name, *p) for p in pairs], name


# ---------------------------------------------------------------- instances


def test_four_instances_and_five_paper_size_ones() -> None:
    assert [p.stem for p in PROBLEMS] == ["p01", "p02", "p03", "p04", *sorted(PAPER_SIZE)]


@pytest.mark.parametrize("problem", PROBLEMS, ids=lambda p: p.stem)
def test_instance_plan_is_feasible(problem: Path) -> None:
    steps, failure = committed_plan_failure(DOMAIN, problem)
    assert steps == header_counts(problem)[0] and failure is None, failure


def test_crossed_grasp_is_an_infeasible_plan(tmp_path: Path) -> None:
    """p04's first step with the arms swapped is classically applicable, but crosses the arms."""
    first = read_plan(PROBLEMS[3].with_suffix(".plan")).steps[0][0]
    assert (first.name, first.args) == ("grasp", ("r1", "c7_1", "c8_1"))
    plan = tmp_path / "crossed.plan"
    plan.write_text("(grasp r1 c8_1 c7_1)\n")
    run = cli("validate", DOMAIN, PROBLEMS[3], plan)
    assert run.returncode == 1, run.stdout + run.stderr
    assert "check (arms-clear c8_1 c7_1) is false" in run.stdout + run.stderr


def test_p01_int_on_asp(tmp_path: Path) -> None:
    plans = solve_all(DOMAIN, PROBLEMS[0], ["int"], "asp", tmp_path)
    assert len(plans) == header_counts(PROBLEMS[0])[1]


@pytest.mark.slow
@pytest.mark.parametrize("problem", [p for p in PROBLEMS if p.stem not in PAPER_SIZE], ids=lambda p: p.stem)
@pytest.mark.parametrize("mode", ["int", "pre"])
def test_instance_solved_on_asp(problem: Path, mode: str, tmp_path: Path) -> None:
    plans = solve_all(DOMAIN, problem, [mode], "asp", tmp_path)
    length, count = header_counts(problem)
    assert len(plans) == count
    assert all(len(p.steps) == length for p in plans)  # type: ignore[attr-defined]


@pytest.mark.slow
@pytest.mark.parametrize("problem", [p for p in PROBLEMS if p.stem in PAPER_SIZE], ids=lambda p: p.stem)
def test_paper_size_instance_at_int_on_both_backends(problem: Path, tmp_path: Path) -> None:
    assert_both_backends_count_the_header(DOMAIN, problem, tmp_path)


COMBOS = [
    ["int"],
    ["pre"],
    ["filt"],
    ["repl"],
    ["arms-clear=pre", "payload-free=filt"],
    ["arms-clear=pre", "payload-free=repl"],
    ["arms-clear=pre", "payload-free=int"],
]


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["asp", "search"])
def test_p01_every_level_gives_the_same_plan_set(backend: str, tmp_path: Path) -> None:
    sets = {" ".join(c): solve_all(DOMAIN, PROBLEMS[0], c, backend, tmp_path / f"{k}") for k, c in enumerate(COMBOS)}
    assert len(sets["int"]) == header_counts(PROBLEMS[0])[1]
    assert all(s == sets["int"] for s in sets.values()), {k: len(v) for k, v in sets.items()}
