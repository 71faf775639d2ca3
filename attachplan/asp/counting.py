"""The operator-counting bound beside the asp horizon loop: :class:`CountingBound`, a watch.py `Watcher`.

The bound itself (the state equation, LM-cut, the landmarks of pairs of
facts, the integer program) is a task analysis without clingo:
:mod:`attachplan.analysis.counting`.  This module runs it in a thread and
publishes it to the loop (providers/counting.py).
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from attachplan.analysis.counting import PAIRS_S, Bound, counting_bound
from attachplan.asp.watch import Watcher
from attachplan.stopping import abandon
from attachplan.task import Task


class CountingBound(Watcher):
    """:func:`counting_bound` in a background thread, after ``delay`` seconds (the provider's ``CountingConfig.after``).

    The loop never waits for it: the many tasks it solves within a second pay nothing (importing SciPy
    alone takes most of a second), and on a slow one the bound interrupts the solve call of a horizon it
    refutes, as SymK's does (watch.py).
    """

    name = "the operator-counting bound"

    def __init__(self, task: Task, delay: float, report: Callable[[str], None], pairs_s: float = PAIRS_S):
        super().__init__()
        self.task, self.delay, self.report, self.pairs_s = task, delay, report, pairs_s
        self.found: Bound | None = None
        """The result, once computed."""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._work, name="attachplan-counting-bound", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def join(self, timeout: float | None = None) -> Bound | None:
        self._thread.join(timeout)
        return self.found

    def stop(self) -> None:
        """The run is over: a bound computed from now on is not reported.

        A thread still computing is left behind (:func:`attachplan.stopping.abandon`): the integer program's
        solver (HiGHS, C++ worker threads) cannot be interrupted, and an interpreter that finalised around
        it aborted the process ("terminate called without an active exception", exit 134, after a solved
        run had written its plans).  The command line then ends with ``os._exit``; a library user's
        interpreter waits for it at exit."""
        self._stop.set()
        if self._thread.is_alive():
            abandon(self._thread)

    @property
    def bound(self) -> int | None:
        found = self.found
        return found.bound if found is not None else None

    def as_json(self) -> dict[str, object]:
        if self.found is not None:
            return self.found.as_json()
        return {"bound": None, "status": "not started" if not self._thread.is_alive() else "running"}

    def _work(self) -> None:
        if self._stop.wait(self.delay):
            return
        try:
            found = counting_bound(self.task, cancelled=self._stop.is_set, pairs_s=self.pairs_s)
        except Exception as exc:  # noqa: BLE001 - a failed bound only means no bound
            found = Bound(status=f"failed: {type(exc).__name__}: {exc}")
        with self.publishing():
            self.found = found
        if self._stop.is_set():
            return
        if found.bound is None:
            self.report(f"asp: no operator-counting bound ({found.status}, {found.seconds:.2f} s)")
        else:
            self.report(f"asp: every plan has at least {found.bound} actions (operator counting: state equation "
                        f"and {found.landmarks} landmarks of LM-cut and of pairs of facts, checks optimistic; "
                        f"{found.seconds:.2f} s)")
