"""Running the grid: one process per run, own limits, spread over the cores.

Each run is a child process (``attachplan solve ... --stats FILE`` or a peer
runner) started in its own session with ``RLIMIT_AS`` set in ``preexec_fn``
(the memory limit; inherited by the planner's own children, e.g. Fast
Downward) and a wall-clock limit: the child gets ``--timeout T`` and is killed
(its whole process group, SIGKILL) at ``T + grace`` if it has not stopped by
itself.  Peak memory is the child's ``ru_maxrss`` from ``wait4`` (which
includes its waited-for descendants), combined with the ``peak_rss_mb`` that
the run reports itself.

A record (see :func:`classify` for ``outcome``) is saved atomically as soon as
its run ends; the campaign skips keys already recorded, so it resumes after
an interruption.
"""

from __future__ import annotations

import json
import os
import resource
import signal
import sys
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import IO, Any

from experiments.campaign.grid import ROOT, RunSpec
from experiments.campaign.store import Record, Store
from experiments.instances import header_counts

CLI_BOOT = "import sys; from attachplan.cli import main; sys.exit(main())"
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
    cmd += ["--timeout", f"{limits.timeout_s:g}", "--stats", str(stats_path)]
    return cmd


def command_for(spec: RunSpec, limits: Limits, stats_path: Path) -> list[str]:
    if spec.peer is None:
        return solve_command(spec, limits, stats_path)
    from experiments import peers

    return peers.PEERS[spec.peer].command(spec, limits, stats_path)


def wall_factor(spec: RunSpec) -> float:
    """How many time limits a run may take on the wall clock (peers may have phases with a limit each)."""
    if spec.peer is None:
        return 1.0
    from experiments import peers

    return peers.PEERS[spec.peer].wall_factor


def _limit_memory(memory_mb: int) -> Callable[[], None]:
    def apply() -> None:
        nbytes = memory_mb * 1024 * 1024
        resource.setrlimit(resource.RLIMIT_AS, (nbytes, nbytes))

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
    import subprocess

    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", "attachplan", "domains",
                                "pddl"], cwd=ROOT, capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return (head or "unknown") + ("-dirty" if dirty else "")


def execute(spec: RunSpec, limits: Limits, scratch: Path, commit: str = "") -> Record | None:
    """Run one spec in a child process and return its record (never raises for run failures).

    Returns None when the campaign was interrupted meanwhile (the run is not recorded).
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
            pid = _spawn(cmd, out, err, limits, tdir)
            deadline = start + limits.timeout_s * wall_factor(spec) + limits.grace_s
            while True:
                wpid, status, rusage = os.wait4(pid, os.WNOHANG)
                if wpid == pid:
                    break
                if (_STOP.is_set() or time.monotonic() > deadline) and not killed:
                    killed = True
                    _kill_group(pid)
                time.sleep(0.05)
        wall = time.monotonic() - start
        if _STOP.is_set():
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


def _spawn(cmd: Sequence[str], out: IO[bytes], err: IO[bytes], limits: Limits, cwd: Path) -> int:
    import subprocess

    proc = subprocess.Popen(  # noqa: S603 - our own command line
        list(cmd),
        stdin=subprocess.DEVNULL,
        stdout=out,
        stderr=err,
        cwd=str(cwd),
        env=child_env(),
        preexec_fn=_limit_memory(limits.memory_mb),  # noqa: PLW1509 - single-threaded child setup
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


# ---------------------------------------------------------------- the pool and its progress bar


class ProgressBar:
    """A one-line progress bar on stderr (a line per event when stderr is not a terminal)."""

    def __init__(self, total: int, stream: IO[str] | None = None):
        self.total = total
        self.done = 0
        self.running = 0
        self.outcomes: Counter[str] = Counter()
        self.start = time.monotonic()
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self.lock = threading.Lock()

    def started(self, spec: RunSpec) -> None:
        with self.lock:
            self.running += 1
            if self.tty:
                self._draw(spec.key)

    def finished(self, record: Record, *, started: bool = True) -> None:
        """A run ended (``started`` False: recorded without being run, e.g. censored)."""
        with self.lock:
            self.running -= started
            self.done += 1
            self.outcomes[record["outcome"]] += 1
            self._draw(f"{record['key']}: {record['outcome']} {record['wall_s']:.1f}s")

    def line(self, last: str) -> str:
        width = 30
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(width * frac) + "-" * (width - int(width * frac))
        elapsed = time.monotonic() - self.start
        eta = elapsed / self.done * (self.total - self.done) if self.done else 0.0
        counts = " ".join(f"{k} {v}" for k, v in sorted(self.outcomes.items()))
        return (f"[{bar}] {self.done}/{self.total} running {self.running} | {counts} | "
                f"{_hms(elapsed)} eta {_hms(eta)} | {last}")

    def _draw(self, last: str) -> None:
        text = self.line(last)
        if self.tty:
            cols = 160
            self.stream.write("\r" + text[:cols].ljust(cols))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _hms(seconds: float) -> str:
    s = int(seconds)
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


def pending(runs: Sequence[RunSpec], store: Store, retry: Sequence[str] = ()) -> list[RunSpec]:
    """The runs not yet recorded (resume): keys already in the store are skipped."""
    done = store.done_keys(retry=retry)
    return [r for r in runs if r.key not in done]


def run_all(runs: Sequence[RunSpec], limits: Limits, store: Store, jobs: int,
            progress: ProgressBar | None = None, *, censor_after: int = 0,
            history: Sequence[Record] = ()) -> list[Record]:
    """Run ``runs`` on ``jobs`` worker slots, saving each record as soon as it ends.

    ``censor_after`` = 0: every run is run.  ``censor_after`` = N > 0: the runs
    form *ladders* (one per domain, method, backend and plan mode), each climbed
    in order of difficulty (:func:`instance_rank`), one run at a time; once N
    consecutive runs of a ladder ended at a limit (timeout or memout), its
    remaining runs are not started but recorded with outcome ``censored`` and
    the keys that censored them.  ``history`` holds the records of the same
    grid's finished runs, so that a resumed campaign continues each ladder's
    streak where it stopped.
    """
    _STOP.clear()
    scratch = store.directory.resolve() / "tmp"
    scratch.mkdir(parents=True, exist_ok=True)
    bar = progress or ProgressBar(len(runs))
    records: list[Record] = []
    commit = checkout_state()

    def one(spec: RunSpec) -> Record | None:
        if _STOP.is_set():
            return None
        bar.started(spec)
        rec = execute(spec, limits, scratch, commit)
        if rec is not None:
            store.save(rec)
        return rec

    try:
        if censor_after > 0:
            records = _run_ladders(runs, history, one, bar, limits, store, jobs, censor_after, commit)
        else:
            records = _run_flat(runs, one, bar, jobs)
    finally:
        bar.close()
        store.write_jsonl()
    return records


def _run_flat(runs: Sequence[RunSpec], one: Callable[[RunSpec], Record | None], bar: ProgressBar,
              jobs: int) -> list[Record]:
    records: list[Record] = []
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = [pool.submit(one, spec) for spec in runs]
        try:
            for fut in as_completed(futures):
                rec = fut.result()
                if rec is not None:
                    records.append(rec)
                    bar.finished(rec)
        except KeyboardInterrupt:
            _STOP.set()
            for f in futures:
                f.cancel()
            raise
    return records


# ---------------------------------------------------------------- ladders: censoring after a streak of limits

def instance_rank(problem_file: str) -> tuple[float, str]:
    """Difficulty order of an instance: the generator's H* (header comment), then the file name.

    An instance without the header sorts after every instance with one.
    """
    counts = header_counts(problem_file)
    return (float(counts[0]) if counts else float("inf"), Path(problem_file).stem)


def ladder_key(run: RunSpec | Record) -> tuple[str, str, str, str]:
    """The ladder of a run or of its record: (domain, method, backend, plan mode)."""
    if isinstance(run, RunSpec):
        return (run.domain, run.method, run.backend, run.plan_mode)
    return (str(run.get("domain")), str(run.get("method")), str(run.get("backend")), str(run.get("plan_mode")))


@dataclass
class _Ladder:
    """One ladder: its steps in difficulty order (a spec to run, or the record of a finished run)."""

    steps: list[tuple[tuple[float, str], RunSpec | None, Record | None]]
    position: int = 0
    streak: list[str] = field(default_factory=list)
    """Keys of the latest consecutive runs that ended at a limit."""
    busy: bool = False

    def __post_init__(self) -> None:
        self.steps.sort(key=lambda step: step[0])

    def advance(self) -> RunSpec | None:
        """Pass finished steps (noting their outcomes); the next spec to run, or None at the top."""
        while self.position < len(self.steps):
            _, spec, rec = self.steps[self.position]
            if spec is not None:
                return spec
            assert rec is not None
            self.note(rec)
            self.position += 1
        return None

    def note(self, rec: Record) -> None:
        """A limit (timeout, memout, an all-plans run cut by the limit) extends the streak; a finish ends it."""
        from experiments.tables import limited  # tables imports the campaign package, which imports us

        if rec.get("outcome") == "censored":
            return
        if limited(rec):
            self.streak.append(str(rec["key"]))
        else:
            self.streak = []

    def next_rank(self) -> tuple[float, str]:
        return self.steps[self.position][0] if self.position < len(self.steps) else (float("inf"), "")


def censored_record(spec: RunSpec, limits: Limits, by: Sequence[str], commit: str) -> Record:
    """The record of a run not started because its ladder hit ``len(by)`` limits in a row."""
    return make_record(spec, limits, commit, command=[], exit_code=None, killed=False, outcome="censored",
                       censored_by=list(by), wall_s=0.0, peak_mb=None, stats=None, stderr_tail="")


def build_ladders(runs: Sequence[RunSpec], history: Sequence[Record]) -> list[_Ladder]:
    """Group pending runs and finished records into ladders (in the grid's order of first appearance)."""
    grouped: dict[tuple[str, str, str, str], list[tuple[tuple[float, str], RunSpec | None, Record | None]]] = {}
    for spec in runs:
        grouped.setdefault(ladder_key(spec), []).append((instance_rank(spec.problem_file), spec, None))
    pending_keys = {spec.key for spec in runs}
    for rec in history:
        key = ladder_key(rec)
        if key in grouped and rec.get("key") not in pending_keys:
            grouped[key].append((instance_rank(str(rec.get("problem_file", ""))), None, rec))
    return [_Ladder(steps) for steps in grouped.values()]


def _run_ladders(runs: Sequence[RunSpec], history: Sequence[Record], one: Callable[[RunSpec], Record | None],
                 bar: ProgressBar, limits: Limits, store: Store, jobs: int, censor_after: int,
                 commit: str) -> list[Record]:
    ladders = build_ladders(runs, history)
    records: list[Record] = []
    cond = threading.Condition()

    def take() -> tuple[_Ladder, RunSpec] | None:
        """Under ``cond``: the idle ladder whose next run is easiest, censoring ladders on a streak."""
        while True:
            best: tuple[_Ladder, RunSpec] | None = None
            busy = False
            for lad in ladders:
                if lad.busy:
                    busy = True
                    continue
                spec = lad.advance()
                if spec is None:
                    continue
                if len(lad.streak) >= censor_after:
                    _censor_rest(lad)
                    continue
                if best is None or lad.next_rank() < best[0].next_rank():
                    best = (lad, spec)
            if best is not None or not busy or _STOP.is_set():
                return best
            cond.wait()

    def _censor_rest(lad: _Ladder) -> None:
        by = list(lad.streak)
        while lad.position < len(lad.steps):
            _, spec, _rec = lad.steps[lad.position]
            lad.position += 1
            if spec is None:
                continue
            rec = censored_record(spec, limits, by, commit)
            store.save(rec)
            records.append(rec)
            bar.finished(rec, started=False)

    def worker() -> None:
        while True:
            with cond:
                got = take()
                if got is None:
                    cond.notify_all()
                    return
                lad, spec = got
                lad.busy = True
            rec = one(spec)
            with cond:
                lad.busy = False
                lad.position += 1
                if rec is not None:
                    lad.note(rec)
                    records.append(rec)
                    bar.finished(rec)
                cond.notify_all()
            if rec is None:
                return

    threads = [threading.Thread(target=worker, daemon=True) for _ in range(max(1, jobs))]
    for t in threads:
        t.start()
    try:
        for t in threads:
            while t.is_alive():
                t.join(timeout=0.5)
    except KeyboardInterrupt:
        _STOP.set()
        with cond:
            cond.notify_all()
        for t in threads:
            t.join()
        raise
    return records
