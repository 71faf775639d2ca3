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

Three more rules make every stop a clean one:

- Signals are the planner's only when sent to the planner: a process forked
  from it (a check's ``multiprocessing`` pool, say) gets the handlers that
  were in place before :func:`guard` and no wakeup descriptor
  (``os.register_at_fork``), and the handler ignores a signal that reaches a
  process other than the planner's.
- Once the backend has returned (``Deadline.returned``) or the outputs are
  being written (:func:`committing`), a stop request no longer raises: the
  result found is written whole, as a limit if a signal came.
- A watchdog holds the limit when the main thread never comes back to Python
  (a check stuck in native code; the command line only, :data:`HARD_EXIT`):
  :data:`HARD_AFTER` seconds after the grace
  it writes the outputs through the callback of :func:`set_last_resort`
  (statistics with status ``limit``, the plans found so far) and ends the
  process with ``os._exit`` and that callback's exit code.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from types import FrameType
from typing import Any

from attachplan.attachments import running_check
from attachplan.solving import Deadline

GRACE = 2.0
"""Seconds after a stop request until RunStopped is raised even inside native code."""

POLL_S = 0.05
"""Seconds a thread that waits for another (clasp's solve call, a worker's answer, SymK) waits at a time,
so that it notices a stop request or its deadline."""

RETRY_S = 0.1
"""Seconds until a forced stop is tried again when it found clingo's own code running (:func:`_in_clingo`)."""

SIGNALS = tuple(s for s in (getattr(signal, "SIGINT", None), getattr(signal, "SIGTERM", None)) if s is not None)
_WAKE = getattr(signal, "SIGALRM", None)
"""The signal the timers send the main thread (POSIX)."""

HARD_AFTER = 1.0
"""Seconds after the grace until the watchdog writes the outputs itself and ends the process (main thread
stuck in native code); after the backend returned (formatting the plans, ``--explain``) it waits
:data:`HARD_AFTER_RETURN` more."""

HARD_AFTER_RETURN = 10.0

COMMIT_WAIT = 5.0
"""Seconds the watchdog waits for the main thread to finish writing the outputs it has begun."""

EXIT_LIMIT = 11

HARD_EXIT = False
"""Whether the watchdog may end the process (:func:`attachplan.cli.run` sets it: the command line owns its
process; a program or a test that calls :func:`attachplan.cli.main` in process is never ended by it)."""

_COMMIT = threading.RLock()
_COMMITTING = threading.Event()
_COMMITTED = threading.Event()
_REQUESTED = threading.Event()
_LAST_RESORT: list[Callable[[str], int]] = []


def set_last_resort(write: Callable[[str], int] | None) -> None:
    """The watchdog's writer: ``write(reason)`` writes the run's outputs for a stop and returns the exit
    code; it is called from the watchdog thread while the main thread is stuck (None: no writer)."""
    _LAST_RESORT.clear()
    if write is not None:
        _LAST_RESORT.append(write)


@contextlib.contextmanager
def committing() -> Iterator[None]:
    """The main thread writes the run's outputs: no stop request raises inside, and the watchdog waits
    for it (up to :data:`COMMIT_WAIT` s) instead of writing them a second time."""
    with _COMMIT:
        _COMMITTING.set()
        try:
            yield
            _COMMITTED.set()
        finally:
            _COMMITTING.clear()


def _reset_run_state() -> None:
    _COMMITTING.clear()
    _COMMITTED.clear()
    _REQUESTED.clear()


def test_pause(window: str) -> None:
    """TEST-ONLY hook: with ``ATTACHPLAN_TEST_PAUSE`` naming ``window`` (a comma-separated list of window
    names), print ``attachplan-test-pause: WINDOW`` on stderr and wait there (up to 60 s, or until a stop
    is requested), so that a test can send a signal at exactly that moment.  Never set it outside tests.

    Windows: ``load`` (before the domain is read), ``bound`` (checks bound, before planning), ``format``
    (the backend returned, before the plans are formatted), ``commit`` (the plan set written, before the
    statistics), ``plan-swap`` (the new plan set written beside ``--out``, before the swap),
    ``plan-between-renames`` (the two-rename fallback, between them), ``plan-in-place`` (after each
    ``plan.N`` written in place).
    """
    wanted = os.environ.get("ATTACHPLAN_TEST_PAUSE")
    if not wanted or window not in wanted.split(","):
        return
    print(f"attachplan-test-pause: {window}", file=sys.stderr, flush=True)
    end = time.monotonic() + 60.0
    while time.monotonic() < end and not _REQUESTED.is_set():
        time.sleep(0.02)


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
    """A signal's stop reason, naming the check running now in any thread (a state-dependent check in clingo's
    propagator, say), as the time limit's :meth:`~attachplan.solving.Deadline.reason` does."""
    running = running_check()
    return f"interrupted by {signal.Signals(signum).name}" + (f" while check {running} was running" if running else "")


@contextlib.contextmanager
def guard(deadline: Deadline, grace: float = GRACE) -> Iterator[None]:
    """Install the signal handlers and the time-limit timer for the enclosed run (main thread only)."""
    if threading.current_thread() is not threading.main_thread() or _WAKE is None:
        yield
        return
    main = threading.main_thread().ident
    assert main is not None
    pid = os.getpid()
    _reset_run_state()
    forced = threading.Event()
    raised = threading.Event()
    """RunStopped was raised once: later requests do not raise again until the grace forces it."""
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

    def hard(extra: bool = True) -> None:
        """The watchdog: the main thread did not end the run in time (stuck in native code)."""
        if done.is_set() or not HARD_EXIT:
            return
        if extra and deadline.returned:  # formatting the plans found, or --explain: give it more time
            later(HARD_AFTER_RETURN, lambda: hard(False))
            return
        if not _COMMIT.acquire(timeout=COMMIT_WAIT):
            _hard_exit(EXIT_LIMIT)  # the main thread is stuck writing the outputs; nothing more to do
        if done.is_set() or _COMMITTED.is_set():
            _COMMIT.release()
            return
        code = EXIT_LIMIT
        try:
            for write in _LAST_RESORT:
                code = write(deadline.reason())
        except BaseException:  # noqa: BLE001 - the process ends now whatever the writer does
            pass
        _hard_exit(code)

    def later(seconds: float, fn: Callable[[], None]) -> None:
        t = threading.Timer(seconds, fn)
        t.daemon = True
        timers.append(t)
        t.start()

    def requested(reason: str, signum: int | None = None) -> None:
        """A stop request from any thread: stop the deadline, then make the main thread act."""
        first = deadline.stopped is None
        deadline.stop(reason, signum)
        _REQUESTED.set()
        if first and not done.is_set() and (signum is not None or not deadline.returned):
            later(grace, force)
            later(grace + HARD_AFTER, hard)

    def on_signal(signum: int, frame: FrameType | None) -> None:
        if os.getpid() != pid:  # a forked child that still has the planner's handler: not our signal
            _default_action(signum)
            return
        if signum != _WAKE:
            requested(_describe(signum), signum)
        if deadline.returned or _COMMITTING.is_set() or _COMMITTED.is_set():
            return  # the result is in (or being written, or written): it is written whole, as a limit if a signal came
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
            if raised.is_set() and not forced.is_set():
                return  # a second request: the first one's RunStopped is being handled (a second changes nothing)
            raised.set()
            raise RunStopped(deadline.stopped, deadline.signal)

    def on_time_limit() -> None:
        if deadline.returned:
            return  # once the backend has returned, the time limit no longer interrupts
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
    _CHILD_RESET[:] = [(previous, old_fd, (read_fd, write_fd))]
    watcher = threading.Thread(target=watch, name="attachplan-signals", daemon=True)
    try:  # (the handlers are in place: a limit or signal may raise from here on, also while the threads start)
        watcher.start()
        if deadline.seconds is not None:
            limit = threading.Timer(deadline.remaining() or 0.0, on_time_limit)
            limit.daemon = True
            timers.append(limit)
            limit.start()
        yield
    finally:
        _CHILD_RESET.clear()
        with lock:
            done.set()
        for t in timers:
            t.cancel()
        signal.set_wakeup_fd(old_fd)
        for s, handler in previous.items():
            signal.signal(s, handler)
        os.close(write_fd)  # ends the watcher's read
        if watcher.ident is not None:
            watcher.join(timeout=1.0)
        os.close(read_fd)


def _hard_exit(code: int) -> None:
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os._exit(code)


def _default_action(signum: int) -> None:
    """What ``signum`` does to a process without attachplan's handler (a forked child's own signal)."""
    if signum == getattr(signal, "SIGINT", None):
        raise KeyboardInterrupt
    signal.signal(signum, signal.SIG_DFL)
    os.kill(os.getpid(), signum)


_CHILD_RESET: list[tuple[dict[int, Any], int, tuple[int, int]]] = []
"""The open guard's previous handlers, previous wakeup descriptor and pipe: what a forked child undoes."""


_FORKING: list[int] = []
"""The wakeup descriptor taken away from the process while it forks (see :func:`_before_fork`)."""

_FORK_MASK: list[Any] = []
"""The forking thread's signal mask before :func:`_before_fork` blocked SIGINT and SIGTERM."""


def _before_fork() -> None:
    """While the process forks: no wakeup descriptor, and SIGINT/SIGTERM blocked in the forking thread.

    A signal that reaches the child before :func:`_after_fork_in_child` has
    run must neither write into the planner's pipe (its watcher would stop the
    run) nor be lost to a handler that the child is about to replace: blocked,
    it waits until the child's own handlers are in place.
    """
    if not _CHILD_RESET:
        return
    with contextlib.suppress(ValueError, OSError, AttributeError):
        _FORK_MASK.append(signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS))
    with contextlib.suppress(ValueError, OSError):  # ValueError: fork from a thread other than the main one
        _FORKING.append(signal.set_wakeup_fd(-1))


def _restore_mask() -> None:
    while _FORK_MASK:
        mask = _FORK_MASK.pop()
        with contextlib.suppress(ValueError, OSError):
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)


def _after_fork_in_parent() -> None:
    while _FORKING:
        fd = _FORKING.pop()
        with contextlib.suppress(ValueError, OSError):
            signal.set_wakeup_fd(fd, warn_on_full_buffer=False)
    _restore_mask()


def _after_fork_in_child() -> None:
    """A process forked while a run is guarded (a check's fork pool): its signals are its own."""
    if not _CHILD_RESET:
        _restore_mask()
        return
    previous, old_fd, pipe = _CHILD_RESET[0]
    _CHILD_RESET.clear()
    _FORKING.clear()
    with contextlib.suppress(ValueError, OSError):
        signal.set_wakeup_fd(old_fd if old_fd != pipe[1] else -1)
    for signum, handler in previous.items():
        with contextlib.suppress(ValueError, OSError, TypeError):
            signal.signal(signum, handler)
    for fd in pipe:
        with contextlib.suppress(OSError):
            os.close(fd)
    _restore_mask()  # a signal sent to the child meanwhile is delivered now, to the child's own handler


if hasattr(os, "register_at_fork"):
    os.register_at_fork(before=_before_fork, after_in_parent=_after_fork_in_parent,
                        after_in_child=_after_fork_in_child)
