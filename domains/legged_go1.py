"""Checks of the legged domain with a real quadruped, the Unitree Go1 of
example-robot-data (pddl/legged-go1/, docs/robots.md).

Why the Go1: its URDF (``go1_description/urdf/go1.urdf``) carries the
manufacturer's joint limits (hip abduction +-0.863 rad, thigh -0.686..4.501,
knee -2.818..-0.888), spherical feet of a stated radius and real link masses,
so "IK with joint limits", "the foot geometry" and "the centre of mass" all
come from the model.  Solo-12's URDF in example-robot-data gives every joint
+-10 rad (no limits at all); ANYmal's models are larger and heavier to load
for the same three-joint legs.

The domain is ``pddl/legged/domain.pddl``'s (a 10x10 grid; legs lf rf lh rh;
``(sx ?l) (sy ?l)`` say which side each leg is on): world +y is the robot's
forward direction, world +x its right.  One grid unit is :data:`CELL` = 0.2 m.
The body stands level at :data:`BODY_HEIGHT` (0.30 m, the base frame's
height) with its base frame over the centre of the CM cell; a grounded foot's
sphere (radius :data:`foot_radius`, read from the URDF: 0.02 m) touches the
ground at the centre of its cell.

- ``reachable ?l ?foot ?cm`` (pure): the leg's own IK with joint limits
  (:func:`leg_ik`): damped least squares on the foot position (3 joints, 3
  equations), joints clamped to their limits after every step, three seeds
  (the standing posture, a stretched and a crouched one); converged when the
  foot centre is within :data:`IK_TOLERANCE` (0.1 mm) of its target.  With
  these dimensions each leg reaches six cells: two columns (its side and the
  middle) by three rows; :data:`NEAR_BOX` (2) bounds them for the domain's
  ``near`` facts.
- ``balanced`` (state-dependent, reads ``leg-at on-ground cm-at``): at least
  three feet down, every grounded leg's IK converges, and the robot's real
  centre of mass (Pinocchio's ``centerOfMass`` over all links, grounded legs
  at their IK configurations, lifted legs at :data:`LIFTED`) projected on the
  ground lies inside the support polygon of the feet's contact points (their
  forward kinematics) at least :data:`MARGIN` from its edge.  The margin is
  one foot radius: a sphere foot rolls, so its contact point is only known to
  within its radius.

The one-by-one functions cache nothing between calls (only the model is
loaded once per process): their costs are the real ones.
``reachable.batch`` uses that reachability depends only on the leg and the
foot's offset from the CM cell (flat ground): one IK per distinct (leg,
offset) in the process (:func:`reaches_offset`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import legged as light
import numpy as np
from robot_models import Stopping, descend, load_urdf, pin
from shapely.geometry import MultiPoint, Point

from attachplan import State, World, check

CELL = 0.2
"""Metres per grid unit."""
BODY_HEIGHT = 0.30
"""Height of the base frame above the ground (metres)."""
LEGS: dict[str, str] = {"lf": "FL", "rf": "FR", "lh": "RL", "rh": "RR"}
"""The domain's leg names and the Go1's."""
IK_TOLERANCE = 1e-4
IK_MAX_ITERATIONS = 50
IK_STALL = 6
IK_DAMPING = 1e-8
SEEDS = ((0.0, 0.8, -1.5), (0.0, 0.3, -1.0), (0.0, 1.3, -2.2))
"""(hip, thigh, knee) seeds, tried in this order."""
LIFTED = (0.0, 1.2, -2.4)
"""A lifted leg's configuration (foot tucked up under its hip)."""
_STOPPING: Stopping[None] = Stopping(IK_TOLERANCE, IK_MAX_ITERATIONS, IK_STALL)
NEAR_BOX = 2
"""Every reachable foot is within this many cells of the CM cell in x and y."""
BODY_ROTATION = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
"""The base frame in the world: the robot's x (forward) along world +y."""
WALK_AXIS = (0, 1)
"""The one grid direction the CM travels in, either way: the robot's forward axis, world y.  A sideways step of
a cell (0.2 m) is beyond its legs' reach: from four random stances at c4_4 on an empty grid, the CM reaches
every cell of its column and no other (3 078 states; experiments/generate_legged.py draws goals there)."""

XY = tuple[float, float]


@dataclass(frozen=True)
class Go1:
    model: Any
    foot: dict[str, int]
    """Domain leg name -> frame id of its foot (sphere centre)."""
    joints: dict[str, slice]
    """Domain leg name -> its slice of the configuration vector."""
    foot_radius: float
    lower: np.ndarray
    upper: np.ndarray


@cache
def go1() -> Go1:
    model, collision = load_urdf("go1_description/urdf/go1.urdf")
    foot: dict[str, int] = {}
    joints: dict[str, slice] = {}
    radii = []
    for leg, name in LEGS.items():
        foot[leg] = model.getFrameId(f"{name}_foot")
        first = model.joints[model.getJointId(f"{name}_hip_joint")].idx_q
        joints[leg] = slice(first, first + 3)
        for obj in collision.geometryObjects:
            if model.frames[obj.parentFrame].name == f"{name}_foot" and hasattr(obj.geometry, "radius"):
                radii.append(float(obj.geometry.radius))
    if len(radii) != len(LEGS):
        raise ImportError(f"go1.urdf: expected one collision sphere per foot, found {len(radii)}")
    return Go1(model, foot, joints, max(radii), model.lowerPositionLimit.copy(), model.upperPositionLimit.copy())


@cache
def _data() -> Any:
    return go1().model.createData()


def foot_radius() -> float:
    """The feet's collision-sphere radius from the URDF (metres)."""
    return go1().foot_radius


def margin() -> float:
    """The stability margin (metres): one foot radius."""
    return foot_radius()


def body_placement(cm: XY) -> Any:
    """The base frame over grid point ``cm``."""
    return pin.SE3(BODY_ROTATION, np.array([cm[0] * CELL, cm[1] * CELL, BODY_HEIGHT]))


def foot_target(cm: XY, foot: XY) -> np.ndarray:
    """The foot sphere's centre on grid point ``foot``, in the base frame over ``cm``."""
    world = np.array([foot[0] * CELL, foot[1] * CELL, foot_radius()])
    return np.asarray(body_placement(cm).actInv(pin.SE3(np.eye(3), world)).translation)


@dataclass(frozen=True)
class LegIK:
    q: np.ndarray | None
    """The leg's three joint angles, or None if no seed converged."""
    error: float
    iterations: int


def leg_ik(leg: str, cm: XY, foot: XY) -> LegIK:
    """The leg's joint angles putting its foot on grid point ``foot`` with the body over ``cm``."""
    robot = go1()
    if leg not in LEGS:
        raise ValueError(f"unknown leg '{leg}' (the Go1's legs are {', '.join(LEGS)})")
    data = _data()
    frame, idx = robot.foot[leg], robot.joints[leg]
    lo, hi = robot.lower[idx], robot.upper[idx]
    target = foot_target(cm, foot)

    def residual(q: np.ndarray) -> tuple[np.ndarray, None]:
        pin.forwardKinematics(robot.model, data, q)
        pin.updateFramePlacement(robot.model, data, frame)
        return data.oMf[frame].translation - target, None

    def step(q: np.ndarray, err: np.ndarray, _: None, seed: np.ndarray) -> np.ndarray:
        jac = pin.computeFrameJacobian(robot.model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)[:3, idx]
        out = q.copy()
        out[idx] = np.clip(q[idx] - jac.T @ np.linalg.solve(jac @ jac.T + IK_DAMPING * np.eye(3), err), lo, hi)
        return out

    seeds = []
    for angles in SEEDS:
        q0 = pin.neutral(robot.model)
        q0[idx] = angles
        seeds.append(q0)
    found = descend(seeds, residual, step, _STOPPING)
    return LegIK(None if found.q is None else found.q[idx].copy(), found.error, found.iterations)


def configuration(legs: Mapping[str, np.ndarray]) -> np.ndarray:
    """The whole robot's configuration: given legs as given, the others lifted."""
    robot = go1()
    q = pin.neutral(robot.model)
    for leg, idx in robot.joints.items():
        q[idx] = legs[leg] if leg in legs else LIFTED
    return q


def stance(cm: XY, feet: Mapping[str, XY]) -> tuple[np.ndarray, dict[str, XY]] | None:
    """The robot's centre of mass and the feet's contact points (world, grid
    units, xy) with the body over ``cm`` and ``feet`` (leg -> grid point)
    grounded; None if a grounded leg's IK fails."""
    solved = {}
    for leg, xy in feet.items():
        r = leg_ik(leg, cm, xy)
        if r.q is None:
            return None
        solved[leg] = r.q
    robot = go1()
    data = _data()
    q = configuration(solved)
    com = pin.centerOfMass(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)
    body = body_placement(cm)
    contacts = {leg: tuple(float(v) for v in (body * data.oMf[robot.foot[leg]]).translation[:2] / CELL) for leg in feet}
    com_world = (body.rotation @ com + body.translation)[:2] / CELL
    return com_world, contacts  # type: ignore[return-value]


def stance_balanced(cm: XY, feet: Mapping[str, XY]) -> bool:
    """The ``balanced`` geometry: see the module docstring."""
    if len(set(feet.values())) < 3:
        return False
    found = stance(cm, feet)
    if found is None:
        return False
    com, contacts = found
    hull = MultiPoint(list(contacts.values())).convex_hull
    if hull.geom_type != "Polygon" or hull.area <= 1e-12:
        return False
    p = Point(float(com[0]), float(com[1]))
    return bool(hull.covers(p) and hull.exterior.distance(p) >= margin() / CELL - 1e-9)


def foot_reachable_at(leg: str, cm: XY, foot: XY) -> bool:
    return leg_ik(leg, cm, foot).q is not None


# ---------------------------------------------------------------- checks

cell_xy = light.cell_xy


def grounded_feet(state: State) -> dict[str, str]:
    """leg -> cell for every leg on the ground."""
    down = {a[0] for a in state.atoms("on-ground")}
    return {leg: c for leg, c in state.atoms("leg-at") if leg in down}


def cm_cell(state: State) -> str | None:
    cells = [a[0] for a in state.atoms("cm-at")]
    return cells[0] if len(cells) == 1 else None


@check
def reachable(world: World, leg: str, foot: str, cm: str) -> bool:
    """The Go1's leg reaches cell ``foot`` with the body over cell ``cm`` (IK with joint limits)."""
    return foot_reachable_at(leg, cell_xy(world, cm), cell_xy(world, foot))


@cache
def reaches_offset(leg: str, dx: float, dy: float) -> bool:
    """Whether ``leg`` reaches the foot offset (dx, dy) from the CM cell, in grid units (one IK)."""
    return foot_reachable_at(leg, (0.0, 0.0), (dx, dy))


@reachable.batch
def reachable_many(world: World, args: list[tuple[str, ...]]) -> list[bool]:
    """One IK per distinct (leg, foot offset from the CM cell) in this process: flat ground, so reachability is
    invariant under translation.  The asp backend's int asks in one batch per step (its probe): a memo per call
    made every step pay the IKs of the offsets again (Go1 p05: 33 000 instances, 73 s of IK at int)."""
    out = []
    for leg, foot, cm in args:
        (fx, fy), (mx, my) = cell_xy(world, foot), cell_xy(world, cm)
        out.append(reaches_offset(leg, fx - mx, fy - my))
    return out


@check
def balanced(world: World, *, state: State) -> bool:
    """The Go1's centre of mass lies over its support polygon, with margin."""
    cm = cm_cell(state)
    if cm is None:
        return False
    feet = {leg: cell_xy(world, c) for leg, c in grounded_feet(state).items()}
    return stance_balanced(cell_xy(world, cm), feet)


# ---------------------------------------------------------------- pictures


def render(world: World, states: list[State], plan: Any, out: Path) -> None:
    """Top view per state: occupied cells, the body (its base outline between
    the hips), the feet's contact points and foot circles, the support polygon
    (green if balanced) shrunk by the margin, and the real centre of mass."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from attachplan.render import draw_frames, step_label

    cells = world.objects("cell")
    occupied = [c for c in cells if world.holds("occupied", c)]
    goal_cells = [c for c in cells if world.holds("goal-cell", c)]
    labels = ["initial state"] + [step_label(plan, i) for i in range(len(states) - 1)]
    colours = dict(zip(LEGS, ["tab:blue", "tab:orange", "tab:green", "tab:purple"]))
    robot = go1()
    data = _data()

    def hips(cm: XY) -> dict[str, XY]:
        pin.framesForwardKinematics(robot.model, data, configuration({}))
        body = body_placement(cm)
        out_: dict[str, XY] = {}
        for leg, name in LEGS.items():
            fid = robot.model.getFrameId(f"{name}_hip")
            p = (body * data.oMf[fid]).translation[:2] / CELL
            out_[leg] = (float(p[0]), float(p[1]))
        return out_

    def draw(ax: Any, state: State, title: str) -> None:
        light.draw_grid(ax, world, occupied, goal_cells)
        cm = cm_cell(state)
        if cm is None:
            ax.set_title(title, fontsize=6)
            return
        cxy = cell_xy(world, cm)
        feet = {leg: cell_xy(world, c) for leg, c in grounded_feet(state).items()}
        hip = hips(cxy)
        corners = [hip["lf"], hip["rf"], hip["rh"], hip["lh"]]
        ax.fill([p[0] for p in corners], [p[1] for p in corners], color="0.6", alpha=0.6)
        found = stance(cxy, feet)
        if found is not None:
            com, contacts = found
            ok = stance_balanced(cxy, feet)
            hull = MultiPoint(list(contacts.values())).convex_hull
            if hull.geom_type == "Polygon":
                hx, hy = hull.exterior.xy
                ax.fill(hx, hy, color="tab:green" if ok else "tab:red", alpha=0.25)
                inner = hull.buffer(-margin() / CELL)
                if not inner.is_empty and inner.geom_type == "Polygon":
                    ix, iy = inner.exterior.xy
                    ax.plot(ix, iy, color="tab:green" if ok else "tab:red", linewidth=0.6, linestyle=":")
            for leg, p in contacts.items():
                ax.plot([hip[leg][0], p[0]], [hip[leg][1], p[1]], color=colours[leg], linewidth=1.2)
                ax.add_patch(plt.Circle(p, foot_radius() / CELL, color=colours[leg]))
                ax.annotate(leg, p, fontsize=5, xytext=(3, 3), textcoords="offset points")
            ax.plot(com[0], com[1], "X", color="black", markersize=7)
        for leg in LEGS:
            if leg not in feet:
                ax.plot(*hip[leg], "^", color=colours[leg], markersize=5)
        ax.set_title(title, fontsize=6)

    draw_frames(states, labels, draw, out)
