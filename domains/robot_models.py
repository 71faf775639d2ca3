"""The real robot models shared by the real-robot check modules
(``manipulation_panda``, ``legged_go1``): where example-robot-data put its
files, and Pinocchio models loaded once per process.

Both packages come with the optional extra ``robots``
(``pip install "attachplan[robots]"``: Pinocchio ``pin`` with coal, and
``example-robot-data``, about 800 MB).  Without them, importing this module
(and so any real-robot check module) raises :class:`ImportError` with that
command in its message; the binder reports it as a bad-input error.

example-robot-data ships only data: its URDFs and meshes are under
``<site-packages>/cmeel.prefix/share/example-robot-data/robots/``.  The
directory is found from the installed distribution's own file list
(:mod:`importlib.metadata`), then from the interpreter's site directories
(:mod:`sysconfig`), never from a fixed machine path.
"""

from __future__ import annotations

import importlib.metadata
import math
import sysconfig
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any, Generic, TypeVar

import numpy as np

INSTALL_HINT = 'pip install "attachplan[robots]"'
"""What to run when the real-robot packages are missing (in every ImportError)."""

MISSING = (
    "the real-robot checks need Pinocchio (pin) and example-robot-data, "
    f"which come with the 'robots' extra: {INSTALL_HINT}"
)

try:
    import coal
    import pinocchio as pin
except ImportError as exc:  # pin is not installed (or broken)
    raise ImportError(f"{MISSING} ({exc})") from exc

__all__ = ["INSTALL_HINT", "MISSING", "Descent", "coal", "descend", "load_urdf", "pin", "robots_dir", "share_dir",
           "urdf_path"]

_ROBOTS = Path("cmeel.prefix") / "share" / "example-robot-data" / "robots"


def _candidates() -> list[Path]:
    found: list[Path] = []
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        dist = None
    if dist is not None:
        found.append(Path(str(dist.locate_file(_ROBOTS))))
    for key in ("purelib", "platlib"):
        found.append(Path(sysconfig.get_paths()[key]) / _ROBOTS)
    return found


@cache
def robots_dir() -> Path:
    """``.../share/example-robot-data/robots`` of the installed example-robot-data."""
    for path in _candidates():
        if path.is_dir():
            return path
    raise ImportError(f"{MISSING} (example-robot-data's robots directory was not found)")


def share_dir() -> Path:
    """The ``share`` directory that ``package://example-robot-data/...`` mesh paths resolve against."""
    return robots_dir().parent.parent


def urdf_path(relative: str) -> Path:
    """A file under the robots directory, e.g. ``panda_description/urdf/panda.urdf``."""
    path = robots_dir() / relative
    if not path.is_file():
        raise ImportError(f"{MISSING} ({relative} is missing from {robots_dir()})")
    return path


def load_urdf(relative: str) -> tuple[Any, Any]:
    """The kinematic model and the collision geometry model of a URDF under the robots directory
    (its ``package://`` mesh paths resolved against :func:`share_dir`)."""
    urdf = urdf_path(relative)
    model = pin.buildModelFromUrdf(str(urdf))
    collision = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION, package_dirs=[str(share_dir())])
    return model, collision


Ctx = TypeVar("Ctx")


@dataclass(frozen=True)
class Descent:
    """The outcome of :func:`descend`."""

    q: np.ndarray | None
    """The configuration that met the tolerance, or None if no seed converged."""
    error: float
    """The smallest residual norm seen over all seeds."""
    iterations: int
    """Steps over all seeds tried."""


@dataclass(frozen=True)
class Stopping(Generic[Ctx]):
    """When :func:`descend` accepts a configuration and when it gives up on a seed."""

    tolerance: float
    """Residual norm (metres, or the SE(3) log's norm) below which the configuration is accepted."""
    max_iterations: int
    """Steps per seed at most."""
    stall: int
    """Consecutive steps that improve the best residual by less than 0.5 % before the seed is given up."""


def descend(seeds: Iterable[np.ndarray], residual: Callable[[np.ndarray], tuple[np.ndarray, Ctx]],
            step: Callable[[np.ndarray, np.ndarray, Ctx, np.ndarray], np.ndarray], stopping: Stopping[Ctx]) -> Descent:
    """Inverse kinematics by iterated steps from each seed in turn (deterministic: the seeds' order).

    ``residual(q)`` runs the forward kinematics and gives the error vector
    with whatever the step needs again (a placement, say); ``step(q, error,
    that, seed)`` gives the next configuration (a damped least-squares step
    clipped to the joint limits, for both robots).  The first configuration
    whose residual norm is below the tolerance is returned.
    """
    iterations, best_error = 0, math.inf
    for seed in seeds:
        q = seed.copy()
        best, stalled = math.inf, 0
        for _ in range(stopping.max_iterations):
            iterations += 1
            err, ctx = residual(q)
            norm = float(np.linalg.norm(err))
            best_error = min(best_error, norm)
            if norm < stopping.tolerance:
                return Descent(q, norm, iterations)
            if norm > best * 0.995:
                stalled += 1
                if stalled >= stopping.stall:
                    break
            else:
                best, stalled = norm, 0
            q = step(q, err, ctx, seed)
    return Descent(None, best_error, iterations)
