"""The Unitree Go1 (domains/legged_go1.py): leg IK re-checked by forward
kinematics, joint limits, the real centre of mass over the support polygon,
batch = one by one, the instances."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import committed_plan_failure, header_counts
from test_robots_common import HINT, assert_both_backends_count_the_header, cli, robots_installed, solve_all

from attachplan.testing import Checks

ROOT = Path(__file__).resolve().parent.parent
PDDL = ROOT / "pddl" / "legged-go1"
DOMAIN = PDDL / "domain.pddl"
PROBLEMS = sorted(PDDL.glob("p[0-9][0-9].pddl"))
sys.path.insert(0, str(ROOT / "domains"))

if not robots_installed():
    pytest.skip(f"needs pin and example-robot-data (the robots extra: {HINT})", allow_module_level=True)

import legged_go1 as lg  # noqa: E402
import pinocchio as pin  # noqa: E402

NOMINAL = {"lf": (-1.0, 1.0), "rf": (1.0, 1.0), "lh": (-1.0, -1.0), "rh": (1.0, -1.0)}
"""Feet on the diagonal neighbours of the CM cell: 0.2 m aside, 0.2 m ahead/behind."""


def foot_world(leg: str, cm: tuple[float, float], q_leg: np.ndarray) -> np.ndarray:
    robot = lg.go1()
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, lg.configuration({leg: q_leg}))
    return np.asarray((lg.body_placement(cm) * data.oMf[robot.foot[leg]]).translation)


# ---------------------------------------------------------------- model facts


def test_model_facts_from_the_urdf() -> None:
    robot = lg.go1()
    assert robot.model.nq == 12
    assert lg.foot_radius() == pytest.approx(0.02)
    assert lg.margin() == lg.foot_radius()
    # the Go1's hip abduction limit is +-0.863 rad (the URDF's)
    assert robot.upper[robot.joints["lf"]][0] == pytest.approx(0.863)


# ---------------------------------------------------------------- reachable


@pytest.mark.parametrize("leg", list(lg.LEGS))
@pytest.mark.parametrize("cm", [(0.0, 0.0), (4.0, 7.0)])
def test_nominal_feet_are_reachable_and_fk_confirms(leg: str, cm: tuple[float, float]) -> None:
    foot = (cm[0] + NOMINAL[leg][0], cm[1] + NOMINAL[leg][1])
    r = lg.leg_ik(leg, cm, foot)
    assert r.q is not None and r.error < lg.IK_TOLERANCE
    robot = lg.go1()
    idx = robot.joints[leg]
    assert np.all(r.q >= robot.lower[idx]) and np.all(r.q <= robot.upper[idx])
    expected = [foot[0] * lg.CELL, foot[1] * lg.CELL, lg.foot_radius()]
    assert np.allclose(foot_world(leg, cm, r.q), expected, atol=lg.IK_TOLERANCE)


def test_foot_across_the_body_is_outside_the_hip_limit() -> None:
    # lf's foot on the right-hand cell (1, 1): 0.25 m right of its hip, 0.28 m
    # below it, 0.40 m away, less than the leg's 0.43 m (thigh + calf), but it
    # needs the hip abducted beyond its 0.863 rad limit
    robot = lg.go1()
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, lg.configuration({}))
    hip = (lg.body_placement((0, 0)) * data.oMf[robot.model.getFrameId("FL_hip")]).translation
    target = np.array([0.2, 0.2, lg.foot_radius()])
    assert np.linalg.norm(target - hip) < 0.213 * 2
    assert lg.leg_ik("lf", (0, 0), (1, 1)).q is None
    assert lg.leg_ik("rf", (0, 0), (1, 1)).q is not None


def test_far_foot_is_unreachable() -> None:
    assert lg.leg_ik("lf", (0, 0), (-1, 4)).q is None
    assert lg.leg_ik("lf", (0, 0), (-3, 1)).q is None


def test_reach_fits_the_near_box() -> None:
    box = lg.NEAR_BOX
    for leg in lg.LEGS:
        for dx in range(-box - 2, box + 3):
            for dy in range(-box - 2, box + 3):
                if max(abs(dx), abs(dy)) > box:
                    assert not lg.foot_reachable_at(leg, (0, 0), (dx, dy)), (leg, dx, dy)


def test_unknown_leg_is_an_error() -> None:
    with pytest.raises(ValueError, match="unknown leg"):
        lg.leg_ik("tail", (0, 0), (0, 1))


# ---------------------------------------------------------------- balanced


def test_nominal_stance_is_balanced() -> None:
    assert lg.stance_balanced((0, 0), NOMINAL)
    found = lg.stance((0, 0), NOMINAL)
    assert found is not None
    com, contacts = found
    for leg, xy in NOMINAL.items():
        assert contacts[leg] == pytest.approx(xy, abs=1e-3)
    # the trunk's own centre of mass is 2 cm behind the base frame: the robot's is too
    assert -0.15 < com[1] < -0.05 and abs(com[0]) < 0.01


def test_margin_decides_a_three_legged_stance() -> None:
    # lf lifted: the triangle rf (1,1), lh (-1,-1), rh (1,-1); its long edge is the
    # diagonal y = x.  The CoM (about (0.01, -0.09)) lies inside the triangle, but
    # only about 0.07 cells = 14 mm from that edge: less than the 20 mm margin
    feet = {k: v for k, v in NOMINAL.items() if k != "lf"}
    found = lg.stance((0, 0), feet)
    assert found is not None
    com, _ = found
    distance = (com[0] - com[1]) / np.sqrt(2) * lg.CELL
    assert 0 < distance < lg.margin()
    assert not lg.stance_balanced((0, 0), feet)
    # rh lifted instead: the CoM is on the wrong side of the diagonal
    assert not lg.stance_balanced((0, 0), {k: v for k, v in NOMINAL.items() if k != "rh"})


def test_stance_shifted_forward_is_balanced_on_three_feet() -> None:
    # feet further back on the left put the CoM well inside the triangle rf, lh, rh
    feet = {"rf": (1.0, 1.0), "lh": (-1.0, 0.0), "rh": (1.0, -1.0)}
    assert lg.stance_balanced((0, 0), feet)


def test_the_legs_mass_moves_the_centre_of_mass() -> None:
    stood = lg.stance((0, 0), NOMINAL)
    lifted = lg.stance((0, 0), {k: v for k, v in NOMINAL.items() if k != "lf"})
    assert stood is not None and lifted is not None
    assert not np.allclose(stood[0], lifted[0], atol=1e-4)


def test_unreachable_grounded_leg_is_unbalanced() -> None:
    assert not lg.stance_balanced((0, 0), {**NOMINAL, "lf": (1.0, 2.0)})


def test_fewer_than_three_feet_are_unbalanced() -> None:
    assert not lg.stance_balanced((0, 0), {"lf": NOMINAL["lf"], "rh": NOMINAL["rh"]})


# ---------------------------------------------------------------- through the checks


@pytest.fixture(scope="module")
def first() -> Checks:
    return Checks(DOMAIN, PROBLEMS[0])


def test_reachable_batch_agrees_with_single_calls(first: Checks) -> None:
    cells = first.world.objects("cell")
    args = [(leg, c, m) for leg in first.world.objects("leg") for c in cells[::3] for m in cells[::11]]
    args += [("lf", "c3_5", "c4_4"), ("rh", "c5_3", "c4_4")]
    single = [first.call("reachable", *a) for a in args]
    assert first.kb.functions["reachable"].batch_func(first.world, args) == single
    assert any(single) and not all(single)


def test_balanced_check_reads_its_state(first: Checks) -> None:
    atoms = {("cm-at", "c4_4")} | {("on-ground", leg) for leg in NOMINAL}
    atoms |= {("leg-at", leg, f"c{4 + int(dx)}_{4 + int(dy)}") for leg, (dx, dy) in NOMINAL.items()}
    assert first.call("balanced", state=atoms)
    assert first.kb.key("balanced", (), atoms).state == first.state(*atoms, check="balanced")
    atoms -= {("on-ground", "rh")}
    assert not first.call("balanced", state=atoms)


# ---------------------------------------------------------------- instances


PAPER_SIZE = {"p05", "p06", "p07", "p08", "p09"}
"""H* 14-20, generated by attachplan itself (generate_legged.py --search planner, issue 31)."""


def test_four_instances_and_five_paper_size_ones() -> None:
    assert [p.stem for p in PROBLEMS] == ["p01", "p02", "p03", "p04", *sorted(PAPER_SIZE)]
    assert all(14 <= header_counts(p)[0] <= 20 for p in PROBLEMS if p.stem in PAPER_SIZE)


@pytest.mark.parametrize("problem", PROBLEMS, ids=lambda p: p.stem)
def test_instance_plan_is_feasible(problem: Path) -> None:
    steps, failure = committed_plan_failure(DOMAIN, problem)
    assert steps == header_counts(problem)[0] and failure is None, failure


def test_two_legs_lifted_is_an_infeasible_plan(tmp_path: Path) -> None:
    plan = tmp_path / "two-lifted.plan"
    plan.write_text("(lift rh c7_3)\n(lift lf c6_7)\n")
    run = cli("validate", DOMAIN, PROBLEMS[0], plan)
    assert run.returncode == 1, run.stdout + run.stderr
    assert "balanced" in run.stdout + run.stderr


def test_p01_int_on_asp(tmp_path: Path) -> None:
    plans = solve_all(DOMAIN, PROBLEMS[0], ["int"], "asp", tmp_path)
    assert len(plans) == header_counts(PROBLEMS[0])[1]


@pytest.mark.slow
@pytest.mark.parametrize("problem", [p for p in PROBLEMS if p.stem in PAPER_SIZE], ids=lambda p: p.stem)
def test_paper_size_instance_at_int_on_both_backends(problem: Path, tmp_path: Path) -> None:
    assert_both_backends_count_the_header(DOMAIN, problem, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("problem", [p for p in PROBLEMS if p.stem not in PAPER_SIZE], ids=lambda p: p.stem)
@pytest.mark.parametrize("modes", [["int"], ["reachable=pre", "balanced=int"]], ids=["int", "pre"])
def test_instance_solved_on_asp(problem: Path, modes: list[str], tmp_path: Path) -> None:
    plans = solve_all(DOMAIN, problem, modes, "asp", tmp_path)
    length, count = header_counts(problem)
    assert len(plans) == count
    assert all(len(p.steps) == length for p in plans)  # type: ignore[attr-defined]


COMBOS = [
    ["int"],
    ["filt"],
    ["repl"],
    ["reachable=pre", "balanced=int"],
    ["reachable=pre", "balanced=filt"],
    ["reachable=pre", "balanced=repl"],
    ["reachable=int", "balanced=filt"],
]


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["asp", "search"])
def test_p01_every_level_gives_the_same_plan_set(backend: str, tmp_path: Path) -> None:
    sets = {" ".join(c): solve_all(DOMAIN, PROBLEMS[0], c, backend, tmp_path / f"{k}") for k, c in enumerate(COMBOS)}
    assert len(sets["int"]) == header_counts(PROBLEMS[0])[1]
    assert all(s == sets["int"] for s in sets.values()), {k: len(v) for k, v in sets.items()}
