"""Lower bounds that arrive while clasp solves: the interrupt protocol of the horizon loop (issue 16).

SymK's length (oracle.py) and the operator-counting bound (counting.py) are
computed beside the horizon loop, in a thread.  Each is a :class:`Watcher`:
the loop asks :meth:`Watcher.refutes` before it solves a horizon, and while
clasp solves one it is ``watching``, so that a bound arriving then interrupts
the solve call at once when it refutes that horizon (backend.py,
``_Session.models``, raises ``_Refuted`` and the loop moves on).
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator
from typing import Any


class Watcher:
    """A bound on the horizon, published from a background thread."""

    name = "a bound"

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._watched: tuple[int, Any] | None = None

    @property
    def bound(self) -> int | None:
        """The lower bound on the plan length, once known."""
        raise NotImplementedError

    def refutes(self, horizon: int) -> bool:
        """Whether ``horizon`` is known to have no feasible plan: it is below the bound."""
        b = self.bound
        return b is not None and b > horizon

    @contextlib.contextmanager
    def watching(self, horizon: int, ctl: Any) -> Iterator[None]:
        """While clasp solves ``horizon`` on ``ctl``: interrupt it as soon as the bound refutes the horizon.

        An interrupt that comes just after the solve call returned is kept by
        clingo for the next call, which then returns interrupted at once: the
        caller tells the two apart with :meth:`refutes` and solves that
        horizon again (backend.py, ``_Session.models``).
        """
        with self._lock:
            self._watched = (horizon, ctl)
            if self.refutes(horizon):
                ctl.interrupt()
        try:
            yield
        finally:
            with self._lock:
                self._watched = None

    @contextlib.contextmanager
    def publishing(self) -> Iterator[None]:
        """The background thread's scope for publishing its result: the watched solve is interrupted after it
        if the result refutes its horizon."""
        with self._lock:
            yield
            watched = self._watched
            if watched is not None and self.refutes(watched[0]):
                watched[1].interrupt()
