"""Stopping a run: ``--timeout``, SIGINT and SIGTERM, from the first second.

One mechanism serves all three (docs/cli.md, "Limits and signals").  A stop
request — a signal, or the timer at the time limit — marks the run's
:class:`~attachplan.solving.Deadline` as stopped, so every backend's deadline
check sees it, and calls the interrupt callbacks a backend registered for the
time it runs native code (clingo's ``Control.interrupt``).  Then, in the main
thread, :class:`RunStopped` is raised, which ends parsing, binding, grounding
or precomputation wherever they are — unless the main thread is inside a
:meth:`Deadline.interrupting` scope (inside clingo, where an exception must
not cross C code and would be lost): there the solver is interrupted and the
backend returns what it found.  A backend that has not returned
:data:`GRACE` seconds after the request gets :class:`RunStopped` all the same.

The signals are also watched from a thread (``signal.set_wakeup_fd``), so a
main thread blocked in native code without callbacks still gets its solver
interrupted at once.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import signal
import threading
from collections.abc import Iterator
from types import FrameType

from attachplan.solving import Deadline

GRACE = 2.0
"""Seconds after a stop request until RunStopped is raised even inside native code."""

RETRY_S = 0.1
"""Seconds until a forced stop is tried again when it found clingo's own code running (:func:`_in_clingo`)."""

SIGNALS = tuple(s for s in (getattr(signal, "SIGINT", None), getattr(signal, "SIGTERM", None)) if s is not None)
_WAKE = getattr(signal, "SIGALRM", None)
"""The signal the timers send the main thread (POSIX)."""


class RunStopped(BaseException):
    """The run was stopped (a BaseException, so that no ``except Exception`` swallows it)."""

    def __init__(self, reason: object, signum: int | None = None):
        # str(): clingo re-raises an exception from its callbacks as ``type(exc)(exc)``
        super().__init__(str(reason))
        self.reason = str(reason)
        self.signum = signum if signum is not None else getattr(reason, "signum", None)
        """The signal that stopped the run; None for the time limit."""


_ABANDONED: list[threading.Thread] = []


def abandon(work: threading.Thread) -> None:
    """Leave a thread running native work that does not stop in time behind at a stop (gringo grounding
    a step, clingo preparing a large program for clasp: both deaf to interrupts until they are done).

    The run ends without it.  :func:`attachplan.cli.run` then exits the
    process at once (``os._exit``, after flushing) instead of waiting for the
    thread or for the interpreter's shutdown, which its callbacks would block.
    """
    if not _ABANDONED:
        atexit.register(_settle)
    _ABANDONED.append(work)


def _settle() -> None:
    """At interpreter exit (a library user's process): wait for the abandoned threads to end.

    A daemon thread inside clingo when the interpreter finalises crashes the
    process (its callbacks need the interpreter); the work ends by itself
    (gringo finishes the step, clingo the preparation), so waiting is safe.
    The command line never gets here: it exits with ``os._exit`` first.
    """
    for w in _ABANDONED:
        w.join()
    _ABANDONED.clear()


def abandoned() -> bool:
    """Whether a thread left by :func:`abandon` is still running."""
    return any(w.is_alive() for w in _ABANDONED)


def _in_clingo(frame: FrameType | None) -> bool:
    """Whether the innermost Python frame is clingo's own module code (its callback wrappers)."""
    return frame is not None and str(frame.f_globals.get("__name__", "")).split(".")[0] == "clingo"


def _describe(signum: int) -> str:
    return f"interrupted by {signal.Signals(signum).name}"


@contextlib.contextmanager
def guard(deadline: Deadline, grace: float = GRACE) -> Iterator[None]:
    """Install the signal handlers and the time-limit timer for the enclosed run (main thread only)."""
    if threading.current_thread() is not threading.main_thread() or _WAKE is None:
        yield
        return
    main = threading.main_thread().ident
    assert main is not None
    forced = threading.Event()
    done = threading.Event()
    lock = threading.Lock()
    timers: list[threading.Timer] = []

    def wake_main() -> None:
        with lock:  # never after the handlers are restored: SIGALRM's default action ends the process
            if not done.is_set():
                signal.pthread_kill(main, _WAKE)

    def force() -> None:
        forced.set()
        wake_main()

    def requested(reason: str, signum: int | None = None) -> None:
        """A stop request from any thread: stop the deadline, then make the main thread act."""
        first = deadline.stopped is None
        deadline.stop(reason, signum)
        if first and not done.is_set():
            t = threading.Timer(grace, force)
            t.daemon = True
            timers.append(t)
            t.start()

    def on_signal(signum: int, frame: FrameType | None) -> None:
        if signum != _WAKE:
            requested(_describe(signum), signum)
        elif deadline.returned and deadline.signal is None:
            return  # the time limit, after the backend returned: its result is being written
        if deadline.stopped is not None and (deadline.shielded == 0 or forced.is_set()):
            if deadline.shielded and _in_clingo(frame):
                # clingo's own callback code is running (a solve event, at the end of a solve call, say): an
                # exception there ends the process ("going to terminate"), so try again in a moment, when the
                # main thread runs attachplan's code (a propagator callback carries an exception out cleanly)
                retry = threading.Timer(RETRY_S, wake_main)
                retry.daemon = True
                timers.append(retry)
                retry.start()
                return
            raise RunStopped(deadline.stopped, deadline.signal)

    def on_time_limit() -> None:
        requested(deadline.reason())
        wake_main()

    read_fd, write_fd = os.pipe()
    os.set_blocking(write_fd, False)

    def watch() -> None:
        # set_wakeup_fd writes each signal's number here, whatever the main thread is doing
        while True:
            data = os.read(read_fd, 64)
            if not data or done.is_set():
                return
            for signum in data:
                if signum in SIGNALS:
                    requested(_describe(signum), signum)

    previous = {s: signal.signal(s, on_signal) for s in (*SIGNALS, _WAKE)}
    old_fd = signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
    watcher = threading.Thread(target=watch, name="attachplan-signals", daemon=True)
    watcher.start()
    if deadline.seconds is not None:
        limit = threading.Timer(deadline.remaining() or 0.0, on_time_limit)
        limit.daemon = True
        timers.append(limit)
        limit.start()
    try:
        yield
    finally:
        with lock:
            done.set()
        for t in timers:
            t.cancel()
        signal.set_wakeup_fd(old_fd)
        for s, handler in previous.items():
            signal.signal(s, handler)
        os.close(write_fd)  # ends the watcher's read
        watcher.join(timeout=1.0)
        os.close(read_fd)
