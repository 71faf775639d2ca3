"""Checks of the legged-locomotion domain (paper §5, docs/domains.md).

A four-legged robot stands on a grid; cell centres are at the static numeric
values ``(x ?c)``, ``(y ?c)``.  Every leg has a nominal direction ``(sx ?l)``,
``(sy ?l)`` (each ±1: front/hind, left/right), the diagonal of its corner of
the body.

- ``reachable ?l ?foot ?cm`` (pure): the foot lies in the leg's workspace
  relative to the centre of mass: its distance from the CM is within
  ``[R_MIN, R_MAX]`` and its direction is within ``SECTOR_HALF_ANGLE`` degrees
  of the leg's nominal diagonal, so each leg keeps to its side of the body.
- ``balanced`` (state-dependent, reads ``leg-at on-ground cm-at``): the CM lies
  inside the support polygon, the convex hull of the grounded feet, at least
  ``MARGIN`` away from its boundary.  Fewer than three grounded feet, or
  collinear feet (a hull without area), are unbalanced.  An unbalanced state
  is answered with a refutation when one exists (:func:`refute_unbalanced`,
  docs/api.md#refutations): the feet that keep the CM out whatever the other
  legs do.

The geometry is in plain functions (:func:`foot_reachable`,
:func:`support_balanced`) that take coordinates; the ``@check`` wrappers only
look the coordinates up in the world.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from shapely.geometry import MultiPoint, Point

from attachplan import Refuted, State, World, check

R_MIN = 1.0
"""Shortest foot-to-CM distance (cell units): a foot never stands under the body."""
R_MAX = 2.5
"""Longest foot-to-CM distance (cell units): the leg's length."""
SECTOR_HALF_ANGLE = 50.0
"""Degrees a foot may deviate from its leg's nominal diagonal direction."""
MARGIN = 0.2
"""Stability margin: the CM must be at least this far inside the support polygon."""

Point2 = tuple[float, float]


# ---------------------------------------------------------------- pure geometry


def foot_reachable(
    dx: float,
    dy: float,
    sx: float,
    sy: float,
    r_min: float = R_MIN,
    r_max: float = R_MAX,
    half_angle_deg: float = SECTOR_HALF_ANGLE,
) -> bool:
    """Whether a foot at offset ``(dx, dy)`` from the CM is in the workspace
    of a leg with nominal direction ``(sx, sy)``: distance within
    ``[r_min, r_max]`` and angle to the nominal direction at most
    ``half_angle_deg`` (both bounds inclusive, up to 1e-9)."""
    r = math.hypot(dx, dy)
    if r < r_min - 1e-9 or r > r_max + 1e-9:
        return False
    norm = math.hypot(sx, sy)
    if r == 0.0 or norm == 0.0:
        return False
    cos_angle = (dx * sx + dy * sy) / (r * norm)
    return cos_angle >= math.cos(math.radians(half_angle_deg)) - 1e-9


def feet_reachable_many(offsets: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Vectorised :func:`foot_reachable` with the module's constants.

    ``offsets`` and ``directions`` are ``(n, 2)`` arrays; returns ``n`` bools.
    """
    r = np.hypot(offsets[:, 0], offsets[:, 1])
    norm = np.hypot(directions[:, 0], directions[:, 1])
    in_ring = (r >= R_MIN - 1e-9) & (r <= R_MAX + 1e-9)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos_angle = (offsets * directions).sum(axis=1) / (r * norm)
    in_sector = cos_angle >= math.cos(math.radians(SECTOR_HALF_ANGLE)) - 1e-9
    return in_ring & in_sector & (r > 0) & (norm > 0)


def support_polygon(feet: Sequence[Point2]) -> Any:
    """The convex hull of the grounded feet (a shapely geometry: Polygon,
    LineString or Point, or an empty geometry for no feet)."""
    return MultiPoint([tuple(map(float, f)) for f in feet]).convex_hull


def support_balanced(feet: Sequence[Point2], cm: Point2, margin: float = MARGIN) -> bool:
    """Whether ``cm`` is balanced over ``feet``: at least three feet, a hull
    with area (collinear feet give a LineString: unbalanced), and ``cm``
    inside the hull at distance >= ``margin`` from its boundary (a CM on an
    edge is unbalanced for any positive margin)."""
    if len(set(map(tuple, feet))) < 3:
        return False
    hull = support_polygon(feet)
    if hull.geom_type != "Polygon" or hull.area <= 1e-12:
        return False
    p = Point(float(cm[0]), float(cm[1]))
    if not hull.covers(p):
        return False
    return bool(hull.exterior.distance(p) >= margin - 1e-9)


# ---------------------------------------------------------------- world lookups


def cell_xy(world: World, cell: str) -> Point2:
    """The coordinates of a cell's centre."""
    return (world.value("x", cell), world.value("y", cell))


def leg_direction(world: World, leg: str) -> Point2:
    """A leg's nominal direction (sx, sy)."""
    return (world.value("sx", leg), world.value("sy", leg))


def grounded_feet(state: State) -> dict[str, str]:
    """leg -> cell for every leg that is on the ground in ``state``."""
    on_ground = {leg for (leg,) in state.atoms("on-ground")}
    return {leg: cell for (leg, cell) in state.atoms("leg-at") if leg in on_ground}


def cm_cell(state: State) -> str | None:
    """The cell under the CM, or None if there is not exactly one."""
    cells = [c for (c,) in state.atoms("cm-at")]
    return cells[0] if len(cells) == 1 else None


# ---------------------------------------------------------------- checks


@check
def reachable(world: World, leg: str, foot: str, cm: str) -> bool:
    """The leg can put its foot on cell ``foot`` with the CM over cell ``cm``."""
    fx, fy = cell_xy(world, foot)
    cx, cy = cell_xy(world, cm)
    sx, sy = leg_direction(world, leg)
    return foot_reachable(fx - cx, fy - cy, sx, sy)


@reachable.batch
def reachable_many(world: World, args: list[tuple[str, ...]]) -> list[bool]:
    """All instances at once, vectorised with numpy (used by precomputation)."""
    if not args:
        return []
    offsets = np.array(
        [[world.value("x", f) - world.value("x", m), world.value("y", f) - world.value("y", m)] for _, f, m in args]
    )
    directions = np.array([leg_direction(world, leg) for leg, _, _ in args])
    return [bool(v) for v in feet_reachable_many(offsets, directions)]


@check
def balanced(world: World, *, state: State) -> bool | Refuted:
    """The CM is inside the support polygon of the grounded feet (with margin).

    Unbalanced: a refutation when :func:`refute_unbalanced` finds one, else False.
    """
    cm = cm_cell(state)
    if cm is None:
        return False
    feet = [cell_xy(world, c) for c in grounded_feet(state).values()]
    if support_balanced(feet, cell_xy(world, cm)):
        return True
    refuted = refute_unbalanced(world, state)
    return False if refuted is None else refuted  # (a Refuted is falsy: no `or` here)


# ---------------------------------------------------------------- refutations


def refute_unbalanced(world: World, state: State) -> Refuted | None:
    """A refutation of an unbalanced read state: the feet that keep the CM out, whatever the other legs do.

    The refutation names the CM atom ``(cm-at m)``, the positions
    ``(leg-at l c)`` of some grounded legs (*kept*), and ``(on-ground u)`` as
    absent for some lifted legs (*pinned*: lifted).  Every other leg is
    *free*: it may stand anywhere in its workspace around the CM, or be
    lifted.  Legs are freed greedily (lifted legs first, then grounded ones,
    in name order) while the CM stays unbalanced over the kept feet together
    with every cell centre in the free legs' workspaces; what remains is
    minimal in that no single kept or pinned leg can be freed.

    Why every reachable state S' with those atoms (and without the absent
    ones) is unbalanced:

    1. Balance is monotone in the set of grounded feet: for point sets
       A ⊆ B, hull(A) ⊆ hull(B), so B has at least as many distinct points,
       at least the area, covers what hull(A) covers, and a CM at distance d
       inside the convex hull(A) is at distance ≥ d inside hull(B) (the disc
       of radius d around it lies in hull(A) ⊆ hull(B)).  Hence an
       unbalanced B makes every subset of B unbalanced.  (Fewer feet can
       never restore balance; *more* feet can — which is why a refutation
       cannot simply name the grounded feet of a state with a lifted leg:
       the state before the lift contains them all and is balanced.)
    2. In S' the grounded feet are a subset of B = kept feet ∪ workspaces of
       the free legs: a kept leg has only its named position (``leg-at ?l *``
       is an at-most-one group, proved by attachplan/asp/groups.py); a pinned
       leg is not on the ground (no ``on-ground``); a free leg's foot, if any,
       is reachable from the CM; and S' has only the named CM cell
       (``cm-at`` is an at-most-one group).
    3. "Every foot is reachable from the CM" holds in every reachable state:
       ``place`` requires ``(reachable ?l ?c ?m)`` for the CM cell ``?m``,
       ``move-cm`` requires every standing foot reachable from the new CM,
       ``lift`` removes a foot — provided it holds in the initial state,
       which is checked (:func:`feet_reachable_initially`); otherwise no
       refutation is given.

    So B is unbalanced (the greedy test), and by 1 and 2 so is S'.  Returns
    None when the state has no single CM cell or a leg at two cells (outside
    the invariants).
    """
    cm = cm_cell(state)
    if cm is None or not feet_reachable_initially(world):
        return None
    legs = world.objects("leg")
    at: dict[str, str] = {}
    for leg, cell in state.atoms("leg-at"):
        if leg in at:
            return None
        at[leg] = cell
    cxy = cell_xy(world, cm)
    grounded = grounded_feet(state)
    kept = dict(grounded)
    free: list[str] = []
    pinned: list[str] = []

    def out(kept_feet: dict[str, str], free_legs: list[str]) -> bool:
        points = [cell_xy(world, c) for c in kept_feet.values()]
        for leg in free_legs:
            points += workspace(world, leg, cm)
        return not support_balanced(points, cxy)

    for leg in legs:
        if leg not in grounded:
            if out(kept, [*free, leg]):
                free.append(leg)
            else:
                pinned.append(leg)
    for leg in sorted(grounded):
        rest = {k: v for k, v in kept.items() if k != leg}
        if out(rest, [*free, leg]):
            kept, free = rest, [*free, leg]
    return Refuted(
        atoms=[("cm-at", cm), *(("leg-at", leg, cell) for leg, cell in kept.items())],
        absent=[("on-ground", leg) for leg in pinned],
    )


_WORKSPACES: weakref.WeakKeyDictionary[World, dict[tuple[str, str], list[Point2]]] = weakref.WeakKeyDictionary()
_REACHABLE_INIT: weakref.WeakKeyDictionary[World, bool] = weakref.WeakKeyDictionary()


def workspace(world: World, leg: str, cm: str) -> list[Point2]:
    """The centres of the cells where ``leg`` may stand with the CM over ``cm`` (the reachable check's geometry)."""
    memo = _WORKSPACES.setdefault(world, {})
    found = memo.get((leg, cm))
    if found is None:
        cells = world.objects("cell")
        xy = np.array([cell_xy(world, c) for c in cells], dtype=float)
        ok = feet_reachable_many(xy - np.array(cell_xy(world, cm)), np.tile(leg_direction(world, leg), (len(cells), 1)))
        found = memo[(leg, cm)] = [(float(x), float(y)) for (x, y), v in zip(xy, ok) if v]
    return found


def feet_reachable_initially(world: World) -> bool:
    """Whether, in :init, there is one CM cell and every placed foot is reachable from it (invariant 3 above)."""
    memo = _REACHABLE_INIT.get(world)
    if memo is None:
        cms = [c for (c,) in world.initial("cm-at")]
        memo = len(cms) == 1 and all(
            foot_reachable(*np.subtract(cell_xy(world, c), cell_xy(world, cms[0])), *leg_direction(world, leg))
            for leg, c in world.initial("leg-at")
        )
        _REACHABLE_INIT[world] = memo
    return memo


# ---------------------------------------------------------------- pictures


def draw_grid(ax: Any, world: World, occupied: list[str], goal_cells: list[str]) -> None:
    """The grid seen from above: occupied cells dark, goal cells outlined in red (shared with legged_go1)."""
    import matplotlib.pyplot as plt

    from attachplan.render import grid_axes

    cells = world.objects("cell")
    xs = [world.value("x", c) for c in cells]
    ys = [world.value("y", c) for c in cells]
    grid_axes(ax, xs, ys, (min(xs) - 0.5, max(xs) + 0.5), (min(ys) - 0.5, max(ys) + 0.5))
    for c in occupied:
        x, y = cell_xy(world, c)
        ax.add_patch(plt.Rectangle((x - 0.5, y - 0.5), 1, 1, color="0.35"))
    for c in goal_cells:
        x, y = cell_xy(world, c)
        ax.add_patch(plt.Rectangle((x - 0.5, y - 0.5), 1, 1, fill=False, edgecolor="red", linewidth=1.5))


def render(world: World, states: list[State], plan: Any, out: Path) -> None:
    """Draw the plan: grid, obstacles, feet, support polygon and CM per state.

    ``.gif`` gives one frame per state; anything else a multi-panel image.
    """
    import matplotlib

    matplotlib.use("Agg")

    from attachplan.render import draw_frames, step_label

    cells = world.objects("cell")
    occupied = [c for c in cells if world.holds("occupied", c)]
    goal_cells = _goal_cells(world)
    labels = ["initial state"] + [step_label(plan, i) for i in range(len(states) - 1)]
    legs = world.objects("leg")
    colours = dict(zip(legs, ["tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink"]))

    def draw(ax: Any, state: State, title: str) -> None:
        draw_grid(ax, world, occupied, goal_cells)
        feet = grounded_feet(state)
        pts = [cell_xy(world, c) for c in feet.values()]
        hull = support_polygon(pts) if pts else None
        cm = cm_cell(state)
        ok = cm is not None and support_balanced(pts, cell_xy(world, cm))
        if hull is not None and hull.geom_type == "Polygon":
            hx, hy = hull.exterior.xy
            ax.fill(hx, hy, color="tab:green" if ok else "tab:red", alpha=0.25)
        elif hull is not None and hull.geom_type == "LineString":
            hx, hy = hull.xy
            ax.plot(hx, hy, color="tab:red")
        if cm is not None:
            cx, cy = cell_xy(world, cm)
            for leg, c in feet.items():
                fx, fy = cell_xy(world, c)
                ax.plot([cx, fx], [cy, fy], color=colours.get(leg, "k"), linewidth=1.2)
                ax.plot(fx, fy, "o", color=colours.get(leg, "k"), markersize=5)
                ax.annotate(leg, (fx, fy), fontsize=5, xytext=(2, 2), textcoords="offset points")
            for leg in legs:
                if leg not in feet:
                    sx, sy = leg_direction(world, leg)
                    ax.plot(cx + 0.6 * sx, cy + 0.6 * sy, "^", color=colours.get(leg, "k"), markersize=5)
            ax.plot(cx, cy, "X", color="black", markersize=8)
        ax.set_title(title, fontsize=6)

    draw_frames(states, labels, draw, out)


def _goal_cells(world: World) -> list[str]:
    return [c for c in world.objects("cell") if world.holds("goal-cell", c)]
