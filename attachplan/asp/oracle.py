"""A lower bound on the plan length from an optimal classical planner, computed beside the horizon loop.

Every feasible plan is a plan of the task with its checks optimistic when
check atoms stand only in preconditions, goals and ``always`` constraints:
replacing each by ``true`` in negation normal form only removes
requirements.  A check in a ``when`` condition (docs/language.md) decides
which effects happen, so such a task gets no oracle (:func:`reason_off`).
The length of a shortest plan of that classical task is therefore a lower
bound on H*, and it is H* itself when the task has no check.  SymK's
bidirectional symbolic search (``sym_bd()``, the engine behind the search
backend's ``symk-opt``) computes that length; its backward half proves the
long horizons empty that clasp cannot (docs/asp-scaling.md, "A length bound
from SymK").

:class:`LengthOracle` writes the optimistic task as PDDL (:func:`write_pddl`:
:func:`attachplan.optimistic.optimistic_task`, printed by attachplan's own
printer, unit costs) and runs SymK's driver (``fast-downward.py`` inside the
up-symk package, :func:`driver`) in a child process, both from a thread, so
the horizon loop goes on meanwhile on the other core: the oracle only ever
skips horizons, it never delays one.  It starts after ``delay`` seconds, so
the many small tasks that the loop solves at once never pay for it.  When
the bound arrives while clasp is proving a lower horizon empty, that solve
call is interrupted (:meth:`watching`), and the loop moves on to the bound.
The child is killed, with its own children, when the run ends.  Neither
unified-planning nor the search backend is imported: the driver is found
without importing up_symk, and SymK's plan file names the task's own actions
and objects (:func:`read_plan`).
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from attachplan import model as m
from attachplan.asp.watch import Watcher
from attachplan.optimistic import Classical, optimistic_task, read_plan
from attachplan.task import Task, effect_conditions, iter_subformulas

SEARCH = "sym_bd(max_tr_time=1000)"
"""SymK's optimal bidirectional search (up_symk's ``symk-opt``), merging transition relations for at most
1 s instead of 60 (legged p01: 52 s of its 53 went into that merge; blocks, termes, logistics00 are unaffected)."""
UNSOLVABLE_CODES = (10, 11, 12)
"""Fast Downward's exit codes for a task proven unsolvable: 10 (translator), 11 (search) and 12, which
Fast Downward's planner returns for every search that ends without a plan; for SymK's complete
bidirectional search that means the state space is exhausted (limits are 22 and 23, memory and time)."""
MEMORY_LIMIT_MB = 8192
"""The driver's ``--overall-memory-limit``: the oracle gives up instead of exhausting the machine."""


def memory_limit() -> str:
    """The driver's ``--overall-memory-limit``: :data:`MEMORY_LIMIT_MB`, or this process's address-space limit
    where that is lower (``ulimit -v``, a campaign's or a cluster job's memory limit).  The driver sets the
    limit with ``setrlimit`` and cannot raise it above the inherited one: it exited at once with code 36,
    "Setting memory limit failed: not allowed to raise maximum limit", and the run had no SymK at all."""
    try:
        import resource
    except ImportError:  # pragma: no cover - not POSIX
        return f"{MEMORY_LIMIT_MB}M"
    caps = [v for v in resource.getrlimit(resource.RLIMIT_AS) if v != resource.RLIM_INFINITY]
    return f"{min([MEMORY_LIMIT_MB, *(v // 2**20 for v in caps)])}M"


OracleStatus = Literal["not started", "running", "plan", "unsolvable", "failed"]
"""Where the oracle is: the values of ``length_oracle.status`` in the statistics (docs/statistics.md)."""


@dataclass
class Outcome:
    """What the oracle found out, for the statistics (docs/statistics.md, ``length_oracle``)."""

    status: OracleStatus = "not started"
    """``not started`` (the run ended within the delay), ``running`` (the run ended before the answer),
    ``plan``, ``unsolvable``, ``failed``."""
    length: int | None = None
    """The shortest plan length of the optimistic task (status ``plan``)."""
    seconds: float | None = None
    """From the oracle's start to its answer."""
    detail: str = ""
    """Why it failed, when it did."""
    plan: tuple[m.PlanStep, ...] | None = None
    """SymK's plan (status ``plan``): ground actions of the task given to the oracle.  The backend uses it
    only as a decision hint at the horizon of its length (backend.py, ``Strategy.length_oracle_hint``)."""
    hinted: bool = False
    """Whether the backend gave the plan to clasp as a hint (with one plan wanted, at the horizon of its length)."""

    def as_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"status": self.status, "length": self.length}
        if self.seconds is not None:
            out["seconds"] = round(self.seconds, 3)
        if self.detail:
            out["detail"] = self.detail
        if self.status == "plan":
            out["hinted"] = self.hinted
        return out


def reason_off(task: Task) -> str | None:
    """Why the optimistic task is no relaxation of ``task`` (a check in a ``when`` condition), or None.

    A check decides there which effects happen, so "true" is not the optimistic value: it adds some
    effects and, negated, removes others (docs/language.md allows checks in ``when`` conditions).
    """
    for action in task.actions.values():
        for cond in effect_conditions(action.effects):
            for f in iter_subformulas(cond):
                if isinstance(f, m.Atom) and f.pred in task.checks:
                    return f"the check {f.pred} decides an effect of {action.name}"
    return None


def driver() -> str | None:
    """The path of SymK's ``fast-downward.py`` inside the up-symk package, None when it is not installed.

    Found without importing up_symk (its ``__init__`` imports unified-planning): the same file as
    ``up_symk.symk_base.get_resource_path()``, which the search backend's SymK engines run.
    """
    spec = importlib.util.find_spec("up_symk")
    if spec is None or not spec.submodule_search_locations:  # pragma: no cover - a dependency in pyproject.toml
        return None
    for location in spec.submodule_search_locations:
        path = Path(location) / "symk" / "fast-downward.py"
        if path.is_file():
            return str(path)
    return None  # pragma: no cover - an up-symk without its build


class LengthOracle(Watcher):
    """SymK's shortest plan length of ``task`` with every check optimistic, computed in the background."""

    name = "SymK's bound"

    def __init__(self, task: Task, delay: float, report: Callable[[str], None], limit: float | None = None):
        super().__init__()
        self.task, self.delay, self.report = task, delay, report
        self.limit = limit
        """Seconds SymK may take in all (its driver's ``--overall-time-limit``), None: no limit.  The
        child is killed when the run ends; the limit also ends it should this process die first."""
        self.outcome = Outcome()
        self._stop = threading.Event()
        self._child: subprocess.Popen[bytes] | None = None
        self._thread = threading.Thread(target=self._work, name="attachplan-length-oracle", daemon=True)

    # ---------------------------------------------------------------- the loop's side
    def start(self) -> None:
        self._thread.start()

    def join(self, timeout: float | None = None) -> Outcome:
        """Wait for the oracle's answer (at most ``timeout`` seconds); the outcome so far."""
        self._thread.join(timeout)
        return self.outcome

    def stop(self) -> None:
        """End the oracle: kill the child if it runs; the thread finishes on its own."""
        self._stop.set()
        with self._lock:
            child = self._child
        if child is not None and child.poll() is None:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(child.pid, signal.SIGKILL)

    @property
    def bound(self) -> int | None:
        """The lower bound on the plan length, once known."""
        return self.outcome.length if self.outcome.status == "plan" else None

    @property
    def answered(self) -> bool:
        """SymK has a plan, or proved there is none."""
        return self.outcome.status in ("plan", "unsolvable")

    @property
    def working(self) -> bool:
        """SymK may still answer: it has not been stopped, and its thread waits to start it or runs it."""
        return self._thread.is_alive() and not self._stop.is_set()

    @property
    def unsolvable(self) -> bool:
        """SymK proved that the task has no plan even with every check optimistic."""
        return self.outcome.status == "unsolvable"

    def refutes(self, horizon: int) -> bool:
        """Whether ``horizon`` is known to have no feasible plan."""
        return self.unsolvable or super().refutes(horizon)

    # ---------------------------------------------------------------- the oracle's thread
    def _work(self) -> None:
        if self._stop.wait(self.delay):
            return
        started = time.perf_counter()
        self.outcome.status = "running"
        folder = tempfile.mkdtemp(prefix="attachplan-oracle-")
        try:
            outcome = self._run(Path(folder))
        except _Stopped:
            outcome = Outcome("running", detail="the run ended first")
        except Exception as exc:  # noqa: BLE001 - a failed oracle only means no bound
            outcome = Outcome("failed", detail=f"{type(exc).__name__}: {exc}")
        finally:
            shutil.rmtree(folder, ignore_errors=True)
        outcome.seconds = time.perf_counter() - started
        with self.publishing():
            self.outcome = outcome
        if self._stop.is_set():
            return
        if outcome.status == "plan":
            steps = f"{outcome.length} step" + ("" if outcome.length == 1 else "s")
            self.report(f"asp: SymK's shortest plan of the task with checks optimistic has {steps} "
                        f"({outcome.seconds:.1f} s): no shorter feasible plan exists")
        elif outcome.status == "unsolvable":
            self.report(f"asp: SymK proved the task unsolvable with every check optimistic ({outcome.seconds:.1f} s)")
        else:
            self.report(f"asp: no length bound from SymK: {outcome.detail}")

    def _run(self, folder: Path) -> Outcome:
        path = driver()
        if path is None:  # pragma: no cover - up-symk is a dependency
            return Outcome("failed", detail="up-symk is not installed")
        # in this thread: a child process for it answered 2-4 s later and did not make the loop faster
        write_pddl(self.task, folder)
        plan = folder / "plan"
        limits = ["--overall-memory-limit", memory_limit()]
        if self.limit is not None:
            limits += ["--overall-time-limit", f"{max(1, int(self.limit - self.delay) + 1)}s"]
        code, err = self._call([sys.executable, path, *limits, "--plan-file", str(plan), str(folder / "domain.pddl"),
                                str(folder / "problem.pddl"), "--search-options", "--search", SEARCH], folder)
        if code == 0 and plan.is_file():
            return plan_outcome(plan.read_text(), self.task)
        if code in UNSOLVABLE_CODES:
            return Outcome("unsolvable")
        return Outcome("failed", detail=_last_line(err, f"SymK exited with code {code}"))

    def _call(self, cmd: list[str], folder: Path) -> tuple[int | None, bytes]:
        """Run ``cmd`` in its own session, so that :meth:`stop` kills it with its children."""
        with self._lock:
            if self._stop.is_set():
                raise _Stopped
            self._child = subprocess.Popen(cmd, cwd=folder, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                           stderr=subprocess.PIPE, start_new_session=True)
        _, err = self._child.communicate()
        if self._stop.is_set():
            raise _Stopped
        return self._child.returncode, err


class _Stopped(Exception):
    """The run ended while the oracle worked."""


def _last_line(err: bytes, head: str) -> str:
    lines = err.decode(errors="replace").strip().splitlines()
    return head + (f": {lines[-1]}" if lines else "")


def write_pddl(task: Task, folder: Path) -> Classical:
    """The optimistic task (each check ``true`` where it stands, unit costs) as ``domain.pddl``, ``problem.pddl``.

    Printed by attachplan's printer (:func:`attachplan.optimistic.optimistic_task`); the names are the
    task's own, so SymK's plan reads back without a map (:func:`read_plan`).
    """
    classical = optimistic_task(task)
    (folder / "domain.pddl").write_text(classical.domain_text, encoding="utf-8")
    (folder / "problem.pddl").write_text(classical.problem_text, encoding="utf-8")
    return classical


def plan_outcome(text: str, task: Task) -> Outcome:
    """SymK's plan file as the oracle's answer: its length, and its steps when they can be read back.

    The length is the bound and needs only the count of action lines; a name that does not map back
    (it cannot happen for a file SymK wrote for this problem, but the bound must not depend on it) only
    loses the plan, which is a hint and nothing more.
    """
    length = sum(1 for line in text.splitlines() if line.strip().startswith("("))
    try:
        steps: tuple[m.PlanStep, ...] | None = read_plan(text, task)
    except KeyError:  # an action or object the task does not have
        steps = None
    return Outcome("plan", length, plan=steps)


__all__ = ["LengthOracle", "Outcome", "driver", "plan_outcome", "read_plan", "reason_off", "write_pddl", "SEARCH"]
