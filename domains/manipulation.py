"""Checks of the cooperative-manipulation domain (paper §5, docs/domains.md).

Two fixed-base arms stand at opposite sides of an 11x11 grid (cell centres at
integer coordinates 0..10, one unit a cell) and carry rods together: arm 1
(base left of the grid) holds one end, arm 2 (base right of it) the other, at
carrying height ``Z_CARRY``.  Obstacles are axis-aligned boxes given in the
problem as static functions of objects of type ``obstacle``: centre
``(ox ?o) (oy ?o)``, footprint ``(ow ?o)`` x ``(od ?o)``, height ``(oh ?o)``.

- ``arms-clear ?p1 ?p2`` (pure): inverse kinematics of arm 1 to the grasp
  point over cell ``?p1`` and of arm 2 to the one over ``?p2`` (an analytic
  yaw/shoulder/elbow chain with joint limits and a vertical gripper); false if
  either is unreachable; otherwise true iff the two arms' links (capsules) do
  not collide (python-fcl).
- ``payload-free ?p1 ?p2`` (pure): the rod between the two grasp points, as a
  capsule extended past its ends by ``ROD_OVERHANG``, does not collide with
  any obstacle box (python-fcl).

The one-by-one functions build everything per call; the ``.batch`` forms do
IK once per (arm, cell), build each geometry once, and filter pairs by
axis-aligned bounding boxes (numpy) before the exact fcl test, which is what
makes precomputing all 11^4 pairs cheap (experiments/bench_manipulation_batch.py).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import fcl
import numpy as np

from attachplan import State, World, check

Vec3 = tuple[float, float, float]
Segment = tuple[np.ndarray, np.ndarray, float]
"""A capsule: its two axis end points and its radius."""

Z_CARRY = 1.0
"""Height of the grasp points (the rod's axis) while carrying."""
ROD_RADIUS = 0.12
ROD_OVERHANG = 0.3
"""How far the rod extends past each grasp point."""


@dataclass(frozen=True)
class Arm:
    """A yaw-shoulder-elbow arm with a vertical gripper.

    Joint 1 turns about the vertical axis through ``base`` (angle relative to
    ``facing``); joint 2 lifts the upper arm (angle above the horizontal);
    joint 3 bends the forearm relative to the upper arm (negative: elbow up).
    The gripper hangs ``grip`` below the wrist; its tip is the grasp point.
    """

    base: Vec3
    facing: float
    """Yaw (radians) of the arm's neutral direction."""
    shoulder_height: float = 1.5
    upper: float = 5.8
    fore: float = 5.8
    grip: float = 1.0
    yaw_limit: float = math.radians(100.0)
    shoulder_limits: tuple[float, float] = (math.radians(-30.0), math.radians(110.0))
    elbow_limits: tuple[float, float] = (math.radians(-170.0), 0.0)
    radii: tuple[float, float, float] = (0.3, 0.25, 0.1)
    """Capsule radii of upper arm, forearm and gripper."""


ARM1 = Arm(base=(-1.0, 5.0, 0.0), facing=0.0)
ARM2 = Arm(base=(11.0, 5.0, 0.0), facing=math.pi)
ARMS = (ARM1, ARM2)


# ---------------------------------------------------------------- kinematics


def wrap(angle: float) -> float:
    """``angle`` in (-pi, pi]."""
    return math.atan2(math.sin(angle), math.cos(angle))


def ik(arm: Arm, target: Vec3) -> tuple[float, float, float] | None:
    """Joint angles (yaw, shoulder, elbow) putting the gripper tip on
    ``target``, elbow up, or None if the target is out of reach or every
    solution violates a joint limit."""
    bx, by, bz = arm.base
    wx, wy, wz = target[0], target[1], target[2] + arm.grip
    dx, dy = wx - bx, wy - by
    r = math.hypot(dx, dy)
    if r < 1e-9:
        return None
    yaw = wrap(math.atan2(dy, dx) - arm.facing)
    if abs(yaw) > arm.yaw_limit + 1e-12:
        return None
    h = wz - (bz + arm.shoulder_height)
    d2 = r * r + h * h
    cos3 = (d2 - arm.upper**2 - arm.fore**2) / (2 * arm.upper * arm.fore)
    if cos3 < -1.0 - 1e-12 or cos3 > 1.0 + 1e-12:
        return None
    q3 = -math.acos(max(-1.0, min(1.0, cos3)))
    q2 = math.atan2(h, r) - math.atan2(arm.fore * math.sin(q3), arm.upper + arm.fore * math.cos(q3))
    lo2, hi2 = arm.shoulder_limits
    lo3, hi3 = arm.elbow_limits
    if not (lo2 - 1e-12 <= q2 <= hi2 + 1e-12 and lo3 - 1e-12 <= q3 <= hi3 + 1e-12):
        return None
    return (yaw, q2, q3)


def forward(arm: Arm, q: tuple[float, float, float]) -> list[np.ndarray]:
    """Joint positions: base, shoulder, elbow, wrist, gripper tip."""
    yaw, q2, q3 = q
    heading = arm.facing + yaw
    u = np.array([math.cos(heading), math.sin(heading), 0.0])
    z = np.array([0.0, 0.0, 1.0])
    base = np.array(arm.base, dtype=float)
    shoulder = base + z * arm.shoulder_height
    elbow = shoulder + arm.upper * (math.cos(q2) * u + math.sin(q2) * z)
    wrist = elbow + arm.fore * (math.cos(q2 + q3) * u + math.sin(q2 + q3) * z)
    tip = wrist - z * arm.grip
    return [base, shoulder, elbow, wrist, tip]


def arm_links(arm: Arm, q: tuple[float, float, float]) -> list[Segment]:
    """The arm's moving links as capsules: upper arm, forearm, gripper."""
    _, shoulder, elbow, wrist, tip = forward(arm, q)
    r1, r2, r3 = arm.radii
    return [(shoulder, elbow, r1), (elbow, wrist, r2), (wrist, tip, r3)]


# ---------------------------------------------------------------- fcl geometry


def _rotation_z_to(v: np.ndarray) -> np.ndarray:
    """A rotation matrix taking the z axis onto the unit vector ``v``."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, v))
    if c > 1.0 - 1e-12:
        return np.eye(3)
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    axis = np.cross(z, v)
    s = float(np.linalg.norm(axis))
    k = axis / s
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + s * kx + (1.0 - c) * (kx @ kx)


def capsule_object(seg: Segment) -> fcl.CollisionObject:
    """An fcl capsule between the segment's end points (a sphere if they coincide)."""
    a, b, radius = seg
    v = b - a
    length = float(np.linalg.norm(v))
    centre = (a + b) / 2.0
    if length < 1e-9:
        return fcl.CollisionObject(fcl.Sphere(radius), fcl.Transform(centre))
    return fcl.CollisionObject(fcl.Capsule(radius, length), fcl.Transform(_rotation_z_to(v / length), centre))


Box = tuple[float, float, float, float, float]
"""An obstacle: centre x, centre y, width (x), depth (y), height (from the floor)."""


def box_object(box: Box) -> fcl.CollisionObject:
    cx, cy, w, d, h = box
    return fcl.CollisionObject(fcl.Box(w, d, h), fcl.Transform(np.array([cx, cy, h / 2.0])))


def collide(a: fcl.CollisionObject, b: fcl.CollisionObject) -> bool:
    """Whether two fcl objects intersect (a fresh result object per query)."""
    return bool(fcl.collide(a, b, fcl.CollisionRequest(), fcl.CollisionResult()) > 0)


def segment_aabb(seg: Segment) -> np.ndarray:
    """``[xmin, ymin, zmin, xmax, ymax, zmax]`` of a capsule."""
    a, b, r = seg
    return np.concatenate([np.minimum(a, b) - r, np.maximum(a, b) + r])


def box_aabb(box: Box) -> np.ndarray:
    cx, cy, w, d, h = box
    return np.array([cx - w / 2, cy - d / 2, 0.0, cx + w / 2, cy + d / 2, h])


# ---------------------------------------------------------------- the pure geometry of the checks


def grasp_point(xy: tuple[float, float]) -> Vec3:
    return (float(xy[0]), float(xy[1]), Z_CARRY)


def arms_clear_at(p1: tuple[float, float], p2: tuple[float, float]) -> bool:
    """Arm 1 reaches ``p1``, arm 2 reaches ``p2`` (both at carrying height),
    and their links do not collide."""
    q1 = ik(ARM1, grasp_point(p1))
    q2 = ik(ARM2, grasp_point(p2))
    if q1 is None or q2 is None:
        return False
    links1 = [capsule_object(s) for s in arm_links(ARM1, q1)]
    links2 = [capsule_object(s) for s in arm_links(ARM2, q2)]
    return not any(collide(a, b) for a in links1 for b in links2)


def rod_segment(p1: tuple[float, float], p2: tuple[float, float]) -> Segment:
    """The carried rod: the axis between the grasp points, extended by the overhang."""
    a = np.array(grasp_point(p1))
    b = np.array(grasp_point(p2))
    v = b - a
    n = float(np.linalg.norm(v))
    if n > 1e-9:
        a, b = a - v / n * ROD_OVERHANG, b + v / n * ROD_OVERHANG
    return (a, b, ROD_RADIUS)


def payload_free_at(p1: tuple[float, float], p2: tuple[float, float], boxes: Sequence[Box]) -> bool:
    """The rod carried between ``p1`` and ``p2`` touches none of ``boxes``."""
    rod = capsule_object(rod_segment(p1, p2))
    return not any(collide(rod, box_object(b)) for b in boxes)


# ---------------------------------------------------------------- world lookups


def cell_xy(world: World, cell: str) -> tuple[float, float]:
    return (world.value("x", cell), world.value("y", cell))


def obstacles(world: World) -> list[Box]:
    """The problem's obstacle boxes."""
    return [
        (world.value("ox", o), world.value("oy", o), world.value("ow", o), world.value("od", o), world.value("oh", o))
        for o in world.objects("obstacle")
    ]


# ---------------------------------------------------------------- checks (one by one)


@check
def arms_clear(world: World, p1: str, p2: str) -> bool:
    """Both arms reach their ends of the rod over cells p1, p2 without colliding."""
    return arms_clear_at(cell_xy(world, p1), cell_xy(world, p2))


@check
def payload_free(world: World, p1: str, p2: str) -> bool:
    """The rod carried between p1 and p2 is clear of every obstacle."""
    return payload_free_at(cell_xy(world, p1), cell_xy(world, p2), obstacles(world))


# ---------------------------------------------------------------- batches


@dataclass
class _ArmTable:
    """Per (arm, cell): reachable?, link fcl objects and their AABBs."""

    objects: dict[tuple[int, str], list[fcl.CollisionObject]]
    aabbs: dict[tuple[int, str], np.ndarray]


def _arm_table(world: World, cells: Iterable[str]) -> _ArmTable:
    objects: dict[tuple[int, str], list[fcl.CollisionObject]] = {}
    aabbs: dict[tuple[int, str], np.ndarray] = {}
    for c in cells:
        xy = cell_xy(world, c)
        for i, arm in enumerate(ARMS):
            q = ik(arm, grasp_point(xy))
            if q is None:
                continue
            links = arm_links(arm, q)
            objects[(i, c)] = [capsule_object(s) for s in links]
            aabbs[(i, c)] = np.array([segment_aabb(s) for s in links])
    return _ArmTable(objects, aabbs)


def _overlaps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise AABB overlap of ``(n,6)`` and ``(m,6)`` arrays: an ``(n,m)`` bool matrix."""
    lo = np.maximum(a[:, None, :3], b[None, :, :3])
    hi = np.minimum(a[:, None, 3:], b[None, :, 3:])
    return np.all(lo <= hi + 1e-9, axis=2)


@arms_clear.batch
def arms_clear_many(world: World, args: list[tuple[str, ...]]) -> list[bool]:
    """IK and link geometry once per (arm, cell); per pair an AABB filter,
    then fcl on the link pairs whose boxes overlap."""
    cells = {c for pair in args for c in pair}
    table = _arm_table(world, cells)
    result: list[bool] = []
    for p1, p2 in args:
        k1, k2 = (0, p1), (1, p2)
        if k1 not in table.objects or k2 not in table.objects:
            result.append(False)
            continue
        candidates = np.argwhere(_overlaps(table.aabbs[k1], table.aabbs[k2]))
        o1, o2 = table.objects[k1], table.objects[k2]
        result.append(not any(collide(o1[i], o2[j]) for i, j in candidates))
    return result


def rod_footprint_overlaps(segments: list[Segment], boxes: Sequence[Box]) -> np.ndarray:
    """A conservative broad phase: ``(n_rods, n_boxes)`` bools, true where the
    rod's oriented bounding box may touch the box.

    Rods are horizontal (both grasp points at carrying height), so the test is
    the z-interval test plus a 2D separating-axis test of the rod's oriented
    rectangle (length + 2 radius by 2 radius, which contains the capsule's
    footprint) against the box's footprint, on the axes x, y, the rod's
    direction and its normal.  False means certainly apart; true goes to fcl.
    """
    if not segments or not boxes:
        return np.zeros((len(segments), len(boxes)), dtype=bool)
    a = np.array([s[0] for s in segments])
    b = np.array([s[1] for s in segments])
    r = np.array([s[2] for s in segments])
    centre = (a[:, :2] + b[:, :2]) / 2.0
    v = b[:, :2] - a[:, :2]
    length = np.linalg.norm(v, axis=1)
    safe = np.where(length > 1e-12, length, 1.0)
    u = np.where(length[:, None] > 1e-12, v / safe[:, None], np.array([1.0, 0.0]))
    n = np.stack([-u[:, 1], u[:, 0]], axis=1)
    hl, hw = length / 2.0 + r, r
    bx = np.array(boxes)
    bc, hx, hy, top = bx[:, :2], bx[:, 2] / 2.0, bx[:, 3] / 2.0, bx[:, 4]
    d = centre[:, None, :] - bc[None, :, :]
    ok = (np.minimum(a[:, 2], b[:, 2]) - r)[:, None] <= top[None, :] + 1e-9
    ext_x = np.abs(u[:, 0]) * hl + np.abs(n[:, 0]) * hw
    ext_y = np.abs(u[:, 1]) * hl + np.abs(n[:, 1]) * hw
    ok &= np.abs(d[:, :, 0]) <= ext_x[:, None] + hx[None, :] + 1e-9
    ok &= np.abs(d[:, :, 1]) <= ext_y[:, None] + hy[None, :] + 1e-9
    proj_u = np.abs(u[:, None, 0]) * hx[None, :] + np.abs(u[:, None, 1]) * hy[None, :]
    proj_n = np.abs(n[:, None, 0]) * hx[None, :] + np.abs(n[:, None, 1]) * hy[None, :]
    ok &= np.abs((d * u[:, None, :]).sum(axis=2)) <= hl[:, None] + proj_u + 1e-9
    ok &= np.abs((d * n[:, None, :]).sum(axis=2)) <= hw[:, None] + proj_n + 1e-9
    return ok


@payload_free.batch
def payload_free_many(world: World, args: list[tuple[str, ...]]) -> list[bool]:
    """Obstacle geometry once; every pose through the vectorised broad phase
    (:func:`rod_footprint_overlaps`), then fcl on the remaining rod-box pairs.
    A rod and its reverse are the same body, computed once."""
    boxes = obstacles(world)
    objs = [box_object(b) for b in boxes]
    poses = list(dict.fromkeys(frozenset(p) if p[0] != p[1] else frozenset((p[0],)) for p in args))
    ends = [sorted(p) * (2 if len(p) == 1 else 1) for p in poses]
    segments = [rod_segment(cell_xy(world, e[0]), cell_xy(world, e[1])) for e in ends]
    maybe = rod_footprint_overlaps(segments, boxes)
    free: dict[frozenset[str], bool] = {}
    for k, (pose, seg) in enumerate(zip(poses, segments)):
        hits = np.nonzero(maybe[k])[0]
        if len(hits) == 0:
            free[pose] = True
        else:
            rod = capsule_object(seg)
            free[pose] = not any(collide(rod, objs[i]) for i in hits)
    return [free[frozenset(p) if p[0] != p[1] else frozenset((p[0],))] for p in args]


# ---------------------------------------------------------------- pictures

_IK_CACHE: weakref.WeakKeyDictionary[World, dict[tuple[int, str], Any]] = weakref.WeakKeyDictionary()


def _arm_polyline(world: World, arm_index: int, cell: str) -> list[np.ndarray] | None:
    cache = _IK_CACHE.setdefault(world, {})
    key = (arm_index, cell)
    if key not in cache:
        arm = ARMS[arm_index]
        q = ik(arm, grasp_point(cell_xy(world, cell)))
        cache[key] = None if q is None else forward(arm, q)
    value: list[np.ndarray] | None = cache[key]
    return value


def scene(world: World) -> tuple[list[Box], list[float], list[float], float, dict[str, str],
                                  dict[str, tuple[str, str]]]:
    """What both manipulation renderers draw from: obstacles, cell coordinates, the tallest obstacle,
    a colour per rod and the rods' goal places."""
    boxes = obstacles(world)
    cells = world.objects("cell")
    xs = [world.value("x", c) for c in cells]
    ys = [world.value("y", c) for c in cells]
    hmax = max([b[4] for b in boxes], default=1.0)
    colours = dict(zip(world.objects("rod"), ["tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown"]))
    return boxes, xs, ys, hmax, colours, _goal_rods(world)


def draw_rods(ax: Any, world: World, state: State, goals: dict[str, tuple[str, str]],
              colours: dict[str, str]) -> None:
    """The rods' goal places (faint) and where the resting rods lie (shared with manipulation_panda)."""
    for rod, (a, b) in goals.items():
        (ax_, ay), (bx, by) = cell_xy(world, a), cell_xy(world, b)
        ax.plot([ax_, bx], [ay, by], color=colours.get(rod, "k"), linewidth=6, alpha=0.2)
    ends: dict[str, list[str]] = {}
    for rod, cell in state.atoms("rod-end"):
        ends.setdefault(rod, []).append(cell)
    for rod, cs in ends.items():
        pts = [cell_xy(world, c) for c in sorted(cs)]
        ax.plot([p[0] for p in pts], [p[1] for p in pts], color=colours.get(rod, "k"), linewidth=3)


def draw_carried(ax: Any, world: World, e1: list[str], e2: list[str], held: list[str],
                 colours: dict[str, str]) -> None:
    """The carried rod between the two grasped cells, dashed (shared with manipulation_panda)."""
    if e1 and e2:
        (x1, y1), (x2, y2) = cell_xy(world, e1[0]), cell_xy(world, e2[0])
        colour = colours.get(held[0], "k") if held else "k"
        ax.plot([x1, x2], [y1, y2], color=colour, linewidth=3, linestyle="--")


def render(world: World, states: list[State], plan: Any, out: Path) -> None:
    """Top view per state: obstacles (darker = taller; hatched if taller than
    the rod's underside), resting rods, the carried rod and both arms."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from attachplan.render import draw_frames, grid_axes, step_label

    boxes, xs, ys, hmax, rod_colour, goals = scene(world)
    labels = ["initial state"] + [step_label(plan, i) for i in range(len(states) - 1)]

    def draw(ax: Any, state: State, title: str) -> None:
        grid_axes(ax, xs, ys, (-2.0, 12.0), (-1.0, 11.0), labelsize=4)
        for cx, cy, w, d, h in boxes:
            tall = h > Z_CARRY - ROD_RADIUS
            ax.add_patch(
                plt.Rectangle(
                    (cx - w / 2, cy - d / 2), w, d, color=str(0.85 - 0.6 * h / hmax), hatch="xx" if tall else None
                )
            )
        draw_rods(ax, world, state, goals, rod_colour)
        e1 = [c for (c,) in state.atoms("end1")]
        e2 = [c for (c,) in state.atoms("end2")]
        held = [r for (r,) in state.atoms("holding")]
        for i, cell_list in enumerate((e1, e2)):
            bx, by, _ = ARMS[i].base
            ax.plot(bx, by, "s", color="0.2", markersize=6)
            if cell_list:
                line = _arm_polyline(world, i, cell_list[0])
                if line is not None:
                    ax.plot([p[0] for p in line[1:4]], [p[1] for p in line[1:4]], "-o", color="0.3", markersize=2)
        draw_carried(ax, world, e1, e2, held, rod_colour)
        ax.set_title(title, fontsize=6)

    draw_frames(states, labels, draw, out)


def _goal_rods(world: World) -> dict[str, tuple[str, str]]:
    """rod -> its goal cells, from the static ``goal-end`` facts (for pictures)."""
    ends: dict[str, list[str]] = {}
    for rod, cell in sorted(world.facts("goal-end")):
        ends.setdefault(rod, []).append(cell)
    return {r: (cs[0], cs[-1]) for r, cs in ends.items()}
