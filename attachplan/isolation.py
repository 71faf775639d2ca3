"""``--isolate``: check functions run in worker processes, so a check cannot break the planner.

A check that segfaults, calls ``os._exit``, hangs past the time limit,
changes the working directory or prints to stdout would, in-process, kill the
run without statistics, stop it silently, or corrupt its output.  With
:class:`IsolatedEvaluator` each evaluation is sent to one of a few worker
processes (``multiprocessing``, *spawn*: no state of the planner — clingo,
threads, signal handlers — is inherited).  Each worker loads the same task
and binds the same check functions, and evaluates through its own
in-process :class:`~attachplan.attachments.KnowledgeBase`, so every result
is validated exactly as in-process (bool, undeclared reads).  A worker that
dies is reported as an :class:`~attachplan.errors.AttachmentFailure` of that
check and those arguments (exit 3); the run's statistics are still written.
A limit or a signal while a check runs stops the run as in process
(:class:`~attachplan.stopping.RunStopped`, exit 11, its reason naming the
check), and the worker, whose answer is no longer wanted, is killed at once.
A worker's stdout is its stderr.

Precomputation (:meth:`IsolatedEvaluator.batch`) splits the instances of a
check without a ``.batch`` form over all workers, so ``pre`` runs in parallel
on every core; a ``.batch`` form gets all its instances in one worker (it
shares work between them — inverse kinematics per cell, say — that a split
would repeat in every worker).  The cost is a round trip through a
pipe per lazy evaluation (measured by ``experiments/bench_isolate.py``).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection
from typing import Any

from attachplan.attachments import format_key
from attachplan.errors import AttachmentFailure, Span
from attachplan.refutation import Refuted
from attachplan.stopping import POLL_S, RunStopped

Key = tuple[Any, ...]

SLACK_S = 1.0
"""Seconds past the limit a main thread without the command line's stop handlers waits for a worker's answer."""


def _worker(conn: Connection, domain: str, problem: str, dirs: list[str]) -> None:
    """A worker's loop: requests ``(kind, payload)`` in, ``("ok", value)`` or ``("error", message)`` out."""
    os.dup2(2, 1)  # a check's prints go to stderr, never into the plans on stdout
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when the run stops
    from attachplan.attachments import KnowledgeBase, bind_checks
    from attachplan.checker import load_task
    from attachplan.errors import AttachplanError

    task = load_task(domain, problem)
    kb = KnowledgeBase(task, bind_checks(task, dirs))
    conn.send(("ready", None))
    while True:
        try:
            kind, payload = conn.recv()
        except EOFError:
            return
        try:
            if kind == "call":
                conn.send(("ok", kb.call_in_process(payload)))
            elif kind == "batch":
                conn.send(("ok", kb.evaluate_many(payload)))
            else:
                return
        except AttachplanError as exc:
            conn.send(("error", exc.message))


class _Worker:
    def __init__(self, ctx: Any, domain: str, problem: str, dirs: list[str]):
        self.conn, child = ctx.Pipe()
        # not a daemon: a check may start processes of its own (multiprocessing refuses children to a daemon);
        # close() kills the workers at the end of every run, and a worker whose planner died reads EOF and ends
        self.process = ctx.Process(target=_worker, args=(child, domain, problem, dirs), daemon=False)
        self.process.start()
        child.close()
        self.ready = False

    def send(self, message: tuple[str, Any]) -> None:
        self.conn.send(message)

    def stop(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join(timeout=5)
        self.conn.close()


class IsolatedEvaluator:
    """Evaluates check instances in ``workers`` worker processes (see the module doc)."""

    def __init__(self, domain: str, problem: str, dirs: Sequence[str], workers: int | None = None,
                 remaining: Any = None, reason: Callable[[], str] | None = None):
        self._args = (domain, problem, list(dirs))
        self._ctx = multiprocessing.get_context("spawn")
        self._n = max(1, workers or os.cpu_count() or 1)
        self._workers: list[_Worker] = []
        self._remaining = remaining or (lambda: None)
        """Seconds left in the run (None: no limit; 0 once it is stopped): a check still running then is stopped
        with its worker, and the run with it (:class:`RunStopped`, exit 11)."""
        deadline = getattr(remaining, "__self__", None)  # remaining=deadline.remaining: the run's Deadline
        self._reason = reason or getattr(deadline, "reason", None) or (lambda: "time limit reached")
        """The reason of a stop this evaluator finds itself (the run's :meth:`Deadline.reason`: it names the
        check running)."""
        # the first worker loads the task and the check modules now, before planning (not in any check's time)
        self._ready(self._get(1)[0], Span(domain, 0, 0))

    # -- the pool
    def _get(self, n: int) -> list[_Worker]:
        while len(self._workers) < n:
            self._workers.append(_Worker(self._ctx, *self._args))
        return self._workers[:n]

    def _wait(self, worker: _Worker) -> bool:
        """Whether ``worker`` answered before the run was stopped or its time was up.

        In the main thread the stop itself ends the wait (the command line's
        :class:`RunStopped`, raised inside ``poll``); :data:`SLACK_S` past the
        limit without it (no handlers: a program calling in) it ends all the
        same.  Another thread (clingo's propagator) gets no exception: it looks
        at the deadline every :data:`POLL_S`.
        """
        main = threading.current_thread() is threading.main_thread()
        while True:
            remaining = self._remaining()
            if remaining is not None and remaining <= 0.0 and not main:
                return worker.conn.poll(0)
            if main:
                wait = None if remaining is None else remaining + SLACK_S
            else:
                wait = POLL_S if remaining is None else min(POLL_S, remaining)
            if worker.conn.poll(wait):
                return True
            if main and wait is not None:
                return False

    def _receive(self, worker: _Worker, what: str, span: Span) -> Any:
        try:
            try:
                answered = self._wait(worker)
            except RunStopped:
                # a limit or a signal stopped the run while the check ran: that is a stop (exit 11, its reason
                # naming the check, as in process), and the worker's answer is no longer wanted
                self._drop(worker)
                raise
            if not answered:  # the run's time is up, or it was stopped, and no RunStopped came to this thread
                self._drop(worker)
                raise RunStopped(self._reason())
            status, value = worker.conn.recv()
        except (EOFError, OSError, ConnectionError):
            worker.process.join(timeout=5)
            code = worker.process.exitcode
            self._drop(worker)
            cause = (f"killed by signal {signal.Signals(-code).name}" if code is not None and code < 0 else
                     f"exit code {code}")
            raise AttachmentFailure(f"check {what} ended its worker process ({cause}) (--isolate)", span) from None
        if status == "error":
            raise AttachmentFailure(str(value), span)
        return value

    def _drop(self, worker: _Worker) -> None:
        worker.stop()
        self._workers.remove(worker)

    def _ready(self, worker: _Worker, span: Span) -> None:
        if not worker.ready:
            self._receive(worker, "modules (loading them)", span)
            worker.ready = True

    # -- evaluation
    def call(self, key: Key, what: str, span: Span) -> bool | Refuted:
        """One instance in a worker: its value as the check returned it (a refutation stays one)."""
        (worker,) = self._get(1)
        self._ready(worker, span)
        worker.send(("call", key))
        value = self._receive(worker, what, span)
        return value if isinstance(value, Refuted) else bool(value)

    def batch(self, keys: list[Key], what: str, span: Span, split: bool = True) -> list[bool]:
        """Values of many pure instances, split evenly over every worker (or all in one with ``split=False``:
        a check's ``.batch`` form shares work between its instances, which splitting would repeat)."""
        n = min(self._n if split else 1, len(keys))
        workers = self._get(n)
        for w in workers:
            self._ready(w, span)
        shares = [keys[i::n] for i in range(n)]
        for w, share in zip(workers, shares):
            w.send(("batch", share))
        try:
            results = [self._receive(w, what, span) for w in workers]
        except RunStopped:
            for w in workers:  # the other shares' answers are no longer wanted either
                if w in self._workers:
                    self._drop(w)
            raise
        except AttachmentFailure as failure:
            if "--isolate" not in failure.message:
                raise  # the check's own error, already naming its instance
            for k in keys:  # a worker died or hung inside the batch: find the instance, one call at a time
                self.call(k, format_key(k), span)
            raise
        out: list[bool] = [False] * len(keys)
        for i, values in enumerate(results):
            out[i::n] = values
        return out

    def close(self) -> None:
        for w in self._workers:
            try:
                w.send(("stop", None))
            except (OSError, ValueError):
                pass
            w.stop()
        self._workers.clear()

    def __enter__(self) -> IsolatedEvaluator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def available() -> bool:
    """Whether worker processes can be started here."""
    return sys.platform != "emscripten"
