"""Running the grid: one process per run, own limits; the local pool of threads.

Each run is a child process (``attachplan solve ... --stats FILE`` or a peer
runner) started in its own session with ``RLIMIT_AS`` set in ``preexec_fn``
(the memory limit; inherited by the planner's own children, e.g. Fast
Downward) and a wall-clock limit: the child gets ``--timeout T`` and is killed
(its whole process group, SIGKILL) at ``T + grace`` if it has not stopped by
itself.  Peak memory is the child's ``ru_maxrss`` from ``wait4`` (which
includes its waited-for descendants), combined with the ``peak_rss_mb`` that
the run reports itself.

:func:`execute` runs one spec wherever it is called: on a thread of
:func:`run_all` (``--local``), or in a Dask task on a worker
(:mod:`experiments.campaign.cluster`).  A record (see :func:`classify` for
``outcome``) is saved atomically as soon as its run ends; the campaign skips
keys already recorded, so it resumes after an interruption.
"""

from __future__ import annotations

import ctypes
import json
import math
import os
import resource
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor
from concurrent.futures import wait as wait_futures
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import IO, Any

from experiments import peers
from experiments.campaign.grid import ROOT, RunSpec
from experiments.campaign.schedule import (
    Ladder,
    ProgressBar,
    build_ladders,
    drive,
    instance_rank,
    ladder_key,
    plan_for,
)
from experiments.campaign.store import Record, Store
from experiments.checkout import describe

CLI_BOOT = "from attachplan.cli import run; run()"
"""What the ``attachplan`` console script does; run with this interpreter."""

EXIT_OK, EXIT_UNSOLVABLE, EXIT_LIMIT = 0, 10, 11
EXIT_SKIPPED = 12
"""Exit code of a peer runner whose peer is not installed (or cannot run this instance)."""


MEMORY_SIGNS = ("MemoryError", "std::bad_alloc", "can't start new thread", "Cannot allocate memory")
"""What a run that hit RLIMIT_AS prints (Python, C++, thread stacks, mmap)."""

_STOP = threading.Event()
"""Set on interruption: running children are killed and their runs are not recorded."""


@dataclass(frozen=True)
class Limits:
    """Per-run limits."""

    timeout_s: float
    memory_mb: int
    max_plans: int = 10000
    grace_s: float = 10.0
    """Time past ``timeout_s`` before the campaign kills a run that did not stop itself."""


def solve_command(spec: RunSpec, limits: Limits, stats_path: Path) -> list[str]:
    """The ``attachplan solve`` command line of an attachplan run."""
    cmd = [sys.executable, "-c", CLI_BOOT, "solve", spec.domain_file, spec.problem_file, "--backend", spec.backend]
    for check, level in spec.modes:
        cmd += ["--mode", f"{check}={level}"]
    if spec.plan_mode == "all":
        cmd += ["--plans", "all", "--max-plans", str(limits.max_plans)]
    else:
        cmd += ["--plans", "1"]
    cmd += [*spec.options, "--timeout", f"{limits.timeout_s:g}", "--stats", str(stats_path)]
    return cmd


def command_for(spec: RunSpec, limits: Limits, stats_path: Path) -> list[str]:
    if spec.peer is None:
        return solve_command(spec, limits, stats_path)
    return peers.PEERS[spec.peer].command(spec, limits, stats_path)


def wall_factor(spec: RunSpec) -> float:
    """How many time limits a run may take on the wall clock (peers may have phases with a limit each)."""
    if spec.peer is None:
        return 1.0
    return peers.PEERS[spec.peer].wall_factor


def _libc_prctl() -> Callable[..., int] | None:
    try:
        return getattr(ctypes.CDLL(None, use_errno=True), "prctl", None)
    except OSError:
        return None


_PRCTL = _libc_prctl() if sys.platform.startswith("linux") else None
"""Linux ``prctl``, looked up once here: the child only calls it between fork and exec."""
PR_SET_PDEATHSIG = 1


def _child_setup(limits: Limits, wall_s: float) -> Callable[[], None]:
    """What the child does before exec: its limits, and to die with the thread that started it.

    ``RLIMIT_AS`` is the memory limit; ``RLIMIT_CPU`` (the wall budget plus
    twice the grace) only bounds a descendant that outlived the run, since the
    campaign kills the run's process group at the wall deadline, earlier.  The
    parent-death signal kills the run when the process running it (a pool
    thread here, a Dask worker on a cluster) dies without killing it.
    """
    parent = os.getpid()
    cpu_s = math.ceil(wall_s + 2 * limits.grace_s)

    def apply() -> None:
        nbytes = limits.memory_mb * 1024 * 1024
        resource.setrlimit(resource.RLIMIT_AS, (nbytes, nbytes))
        resource.setrlimit(resource.RLIMIT_CPU, (cpu_s, cpu_s + 5))
        if _PRCTL is not None:
            _PRCTL(PR_SET_PDEATHSIG, signal.SIGKILL)
            if os.getppid() != parent:  # the parent died before prctl
                os._exit(1)

    return apply


def child_env() -> dict[str, str]:
    """The environment of a run: the project importable, one BLAS thread (fair on shared cores)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *[p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]])
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env[var] = "1"
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _tail(path: Path, limit: int = 1500) -> str:
    try:
        data = path.read_bytes()
    except OSError:
        return ""
    return data[-limit:].decode("utf-8", "replace")


def classify(exit_code: int | None, killed: bool, stats: dict[str, Any] | None, stderr: str, wall_s: float,
             limits: Limits) -> str:
    """The outcome of a run.

    ``solved`` (exit 0), ``unsolvable`` (exit 10: no feasible plan within the
    horizon bound), ``timeout`` (exit 11 near the time limit, or killed by the
    campaign), ``memout`` (exit 11 well before the time limit, or a
    MemoryError), ``skipped`` (a peer that is not installed or does not apply),
    ``error`` (anything else: bad input, failed attachment, crash).
    """
    if killed:
        return "timeout"
    if exit_code == EXIT_OK:
        return "solved"
    if exit_code == EXIT_UNSOLVABLE:
        return "unsolvable"
    if exit_code == EXIT_SKIPPED:
        return "skipped"
    if any(sign in stderr for sign in MEMORY_SIGNS) or ("memory" in stderr.lower() and exit_code == EXIT_LIMIT):
        return "memout"
    if exit_code == EXIT_LIMIT:
        return "timeout" if wall_s >= 0.8 * limits.timeout_s else "memout"
    return "error"


def checkout_state() -> str:
    """``git describe``-like id of the checkout the runs use (``<commit>`` plus ``-dirty`` if modified)."""
    head, dirty = describe("attachplan", "domains", "pddl")
    return head + ("-dirty" if dirty else "")


def execute(spec: RunSpec, limits: Limits, scratch: Path, commit: str = "",
            should_stop: Callable[[], bool] | None = None) -> Record | None:
    """Run one spec in a child process and return its record (never raises for run failures).

    Returns None when the campaign was interrupted meanwhile (the run is not
    recorded): ``_STOP`` was set, or ``should_stop`` (polled about once a
    second) said so.
    """
    with tempfile.TemporaryDirectory(prefix="run-", dir=scratch) as tmp:
        tdir = Path(tmp)
        stats_path = tdir / "stats.json"
        out_path, err_path = tdir / "stdout.txt", tdir / "stderr.txt"
        cmd = command_for(spec, limits, stats_path)
        start = time.monotonic()
        killed = False
        rusage: resource.struct_rusage | None = None
        status = 0
        with open(out_path, "wb") as out, open(err_path, "wb") as err:
            wall_budget = limits.timeout_s * wall_factor(spec)
            pid = _spawn(cmd, out, err, limits, tdir, wall_budget)
            deadline = start + wall_budget + limits.grace_s
            stopped, polls = False, 0
            while True:
                wpid, status, rusage = os.wait4(pid, os.WNOHANG)
                if wpid == pid:
                    break
                polls += 1
                if not stopped and (_STOP.is_set() or (should_stop is not None and polls % 20 == 0
                                                       and should_stop())):
                    stopped = True
                if (stopped or time.monotonic() > deadline) and not killed:
                    killed = True
                    _kill_group(pid)
                time.sleep(0.05)
        wall = time.monotonic() - start
        if stopped or _STOP.is_set():
            return None
        exit_code = os.waitstatus_to_exitcode(status)
        stats = _read_stats(stats_path)
        stderr = _tail(err_path)
        max_rss = round(rusage.ru_maxrss / 1024, 1) if rusage is not None else None
        own_rss = stats.get("peak_rss_mb") if stats else None
        peak = max([x for x in (max_rss, own_rss) if isinstance(x, (int, float))], default=None)
        outcome = classify(exit_code, killed, stats, stderr, wall, limits)
        return make_record(
            spec, limits, commit, command=cmd, exit_code=exit_code, killed=killed, outcome=outcome,
            wall_s=round(wall, 3), peak_mb=peak, stats=stats,
            stderr_tail=stderr if outcome not in ("solved", "unsolvable") else stderr[-300:],
        )


def make_record(spec: RunSpec, limits: Limits, commit: str, **result: Any) -> Record:
    """A run's record: the spec, the limits, when and on what checkout, and ``result`` (outcome, times...)."""
    return {
        "key": spec.key,
        **{k: v for k, v in asdict(spec).items() if k != "modes"},
        "modes": dict(spec.modes),
        "kind": "peer" if spec.peer else "attachplan",
        **result,
        "limits": asdict(limits),
        "finished_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "commit": commit,
        "problem_sha256": _sha256(spec.problem_file),
    }


def _spawn(cmd: Sequence[str], out: IO[bytes], err: IO[bytes], limits: Limits, cwd: Path, wall_s: float) -> int:
    import subprocess

    proc = subprocess.Popen(  # noqa: S603 - our own command line
        list(cmd),
        stdin=subprocess.DEVNULL,
        stdout=out,
        stderr=err,
        cwd=str(cwd),
        env=child_env(),
        preexec_fn=_child_setup(limits, wall_s),  # noqa: PLW1509 - setrlimit and prctl only
        start_new_session=True,
    )
    # We reap the child ourselves with wait4 (to get its rusage); keep Popen from doing it.
    proc.returncode = 0
    return proc.pid


def _kill_group(pid: int) -> None:
    try:
        os.killpg(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def _sha256(path: str) -> str | None:
    """Content hash of an instance file: records of a regenerated instance are told apart."""
    import hashlib

    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
    except OSError:
        return None


def _read_stats(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    return data if isinstance(data, dict) else None


def censored_record(spec: RunSpec, limits: Limits, by: Sequence[str], commit: str) -> Record:
    """The record of a run not started because its ladder hit ``len(by)`` limits in a row."""
    return make_record(spec, limits, commit, command=[], exit_code=None, killed=False, outcome="censored",
                       censored_by=list(by), wall_s=0.0, peak_mb=None, stats=None, stderr_tail="")


# ---------------------------------------------------------------- the local pool (threads, one run each)


class LocalPool:
    """``jobs`` threads on this machine, each running one child process at a time."""

    def __init__(self, jobs: int, run: Callable[[RunSpec], Record | None]):
        self.jobs = max(1, jobs)
        self.run = run
        self.executor = ThreadPoolExecutor(max_workers=self.jobs, thread_name_prefix="campaign-run")
        self.futures: dict[Future[Record | None], RunSpec] = {}

    def slots(self) -> int:
        return self.jobs

    def submit(self, spec: RunSpec) -> None:
        self.futures[self.executor.submit(self.run, spec)] = spec

    def wait(self, timeout: float) -> list[tuple[RunSpec, Record]]:
        done, _ = wait_futures(list(self.futures), timeout=timeout, return_when=FIRST_COMPLETED)
        out: list[tuple[RunSpec, Record]] = []
        for fut in done:
            spec = self.futures.pop(fut)
            rec = fut.result()
            if rec is not None:
                out.append((spec, rec))
        return out

    def close(self, *, interrupted: bool = False) -> None:
        """Stop: on interruption the running children are killed and nothing more starts."""
        if interrupted:
            _STOP.set()
        self.executor.shutdown(wait=True, cancel_futures=True)


def pending(runs: Sequence[RunSpec], store: Store, retry: Sequence[str] = ()) -> list[RunSpec]:
    """The runs not yet recorded (resume): keys already in the store are skipped."""
    done = store.done_keys(retry=retry)
    return [r for r in runs if r.key not in done]


def run_all(runs: Sequence[RunSpec], limits: Limits, store: Store, jobs: int,
            progress: ProgressBar | None = None, *, censor_after: int = 0,
            history: Sequence[Record] = ()) -> list[Record]:
    """Run ``runs`` on ``jobs`` threads of this machine, saving each record as soon as it ends.

    ``censor_after`` = 0: every run is run.  ``censor_after`` = N > 0: the runs
    form *ladders* (one per domain, method, backend and plan mode), each climbed
    in order of difficulty (:func:`instance_rank`), one run at a time; once N
    consecutive runs of a ladder ended at a limit (timeout or memout), its
    remaining runs are not started but recorded with outcome ``censored`` and
    the keys that censored them.  ``history`` holds the records of the same
    grid's finished runs, so that a resumed campaign continues each ladder's
    streak where it stopped.  :func:`experiments.campaign.cluster.run_on_dask`
    runs the same plan on a Dask cluster.
    """
    _STOP.clear()
    scratch = store.directory.resolve() / "tmp"
    scratch.mkdir(parents=True, exist_ok=True)
    bar = progress or ProgressBar(len(runs))
    commit = checkout_state()
    plan = plan_for(runs, censor_after, history, lambda spec, by: censored_record(spec, limits, by, commit))
    pool = LocalPool(jobs, lambda spec: execute(spec, limits, scratch, commit))
    interrupted = False
    try:
        return drive(plan, pool, store.save, bar)
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        pool.close(interrupted=interrupted)
        bar.close()
        store.write_jsonl()


__all__ = [
    "Ladder", "Limits", "LocalPool", "ProgressBar", "build_ladders", "censored_record", "checkout_state", "classify",
    "command_for", "execute", "instance_rank", "ladder_key", "make_record", "pending", "run_all", "solve_command",
]
