"""Which run starts next, on any pool of slots: the flat order, the censoring ladders, the progress bar.

A *plan* decides what may start; a *pool* runs what it is given (threads on
this machine, or a Dask cluster) and hands back finished records; :func:`drive`
joins the two and saves every record on the caller's side, as it arrives.  The
plan is pure bookkeeping, so the same plan gives the same runs on one slot or
on a hundred: a ladder's next run is handed out only after its previous run's
record came back (its streak is known), never speculatively.
"""

from __future__ import annotations

import sys
import threading
import time
from collections import Counter, deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Protocol

from experiments.campaign.grid import RunSpec
from experiments.campaign.outcomes import limited
from experiments.campaign.store import Record
from experiments.instances import header_counts

CensorFn = Callable[[RunSpec, Sequence[str]], Record]
"""Makes the record of a run not started because of the streak of keys given."""


class Plan(Protocol):
    """The order of a campaign's runs."""

    def next_runs(self, room: int) -> list[RunSpec]:
        """Up to ``room`` runs that may start now (each handed out once)."""

    def finished(self, spec: RunSpec, record: Record) -> None:
        """A run handed out by :meth:`next_runs` ended with ``record``."""

    def pop_censored(self) -> list[Record]:
        """Records made without running (censored) since the last call."""


class Pool(Protocol):
    """Slots that run specs and hand back their records."""

    def slots(self) -> int:
        """How many runs may be in flight now (at least 1; may wait for the first worker)."""

    def submit(self, spec: RunSpec) -> None:
        """Start ``spec`` (its record comes back from :meth:`wait`)."""

    def wait(self, timeout: float) -> list[tuple[RunSpec, Record]]:
        """Runs that ended, waiting up to ``timeout`` seconds for the first."""


class FlatPlan:
    """Every run, in the grid's order."""

    def __init__(self, runs: Sequence[RunSpec]):
        self.queue = deque(runs)

    def next_runs(self, room: int) -> list[RunSpec]:
        return [self.queue.popleft() for _ in range(min(room, len(self.queue)))]

    def finished(self, spec: RunSpec, record: Record) -> None:
        pass

    def pop_censored(self) -> list[Record]:
        return []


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
class Ladder:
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

        if rec.get("outcome") == "censored":
            return
        if limited(rec):
            self.streak.append(str(rec["key"]))
        else:
            self.streak = []

    def next_rank(self) -> tuple[float, str]:
        return self.steps[self.position][0] if self.position < len(self.steps) else (float("inf"), "")


def build_ladders(runs: Sequence[RunSpec], history: Sequence[Record]) -> list[Ladder]:
    """Group pending runs and finished records into ladders (in the grid's order of first appearance)."""
    grouped: dict[tuple[str, str, str, str], list[tuple[tuple[float, str], RunSpec | None, Record | None]]] = {}
    for spec in runs:
        grouped.setdefault(ladder_key(spec), []).append((instance_rank(spec.problem_file), spec, None))
    pending_keys = {spec.key for spec in runs}
    for rec in history:
        key = ladder_key(rec)
        if key in grouped and rec.get("key") not in pending_keys:
            grouped[key].append((instance_rank(str(rec.get("problem_file", ""))), None, rec))
    return [Ladder(steps) for steps in grouped.values()]


class LadderPlan:
    """Ladders climbed one run at a time; the free slot takes the ladder whose next run is easiest.

    Once ``censor_after`` consecutive runs of a ladder ended at a limit, its
    remaining runs are not handed out but recorded by ``censor``.
    ``history``: the records of the grid's finished runs (a resumed campaign
    continues each ladder's streak).
    """

    def __init__(self, runs: Sequence[RunSpec], history: Sequence[Record], censor_after: int, censor: CensorFn):
        self.ladders = build_ladders(runs, history)
        self.by_key = {ladder_key(spec): lad for lad in self.ladders for _, spec, _ in lad.steps if spec is not None}
        self.censor_after = censor_after
        self.censor = censor
        self.censored: list[Record] = []

    def next_runs(self, room: int) -> list[RunSpec]:
        out: list[RunSpec] = []
        while len(out) < room:
            best: tuple[Ladder, RunSpec] | None = None
            for lad in self.ladders:
                if lad.busy:
                    continue
                spec = lad.advance()
                if spec is None:
                    continue
                if len(lad.streak) >= self.censor_after:
                    self._censor_rest(lad)
                    continue
                if best is None or lad.next_rank() < best[0].next_rank():
                    best = (lad, spec)
            if best is None:
                break
            best[0].busy = True
            out.append(best[1])
        return out

    def finished(self, spec: RunSpec, record: Record) -> None:
        lad = self.by_key[ladder_key(spec)]
        lad.busy = False
        lad.position += 1
        lad.note(record)

    def pop_censored(self) -> list[Record]:
        out, self.censored = self.censored, []
        return out

    def _censor_rest(self, lad: Ladder) -> None:
        by = list(lad.streak)
        while lad.position < len(lad.steps):
            _, spec, _rec = lad.steps[lad.position]
            lad.position += 1
            if spec is not None:
                self.censored.append(self.censor(spec, by))


def plan_for(runs: Sequence[RunSpec], censor_after: int, history: Sequence[Record], censor: CensorFn) -> Plan:
    """The flat plan (``censor_after`` 0) or the ladders."""
    if censor_after > 0:
        return LadderPlan(runs, history, censor_after, censor)
    return FlatPlan(runs)


# ---------------------------------------------------------------- the loop


def drive(plan: Plan, pool: Pool, save: Callable[[Record], None], bar: ProgressBar) -> list[Record]:
    """Hand the plan's runs to the pool's free slots until none is left, saving each record as it comes back.

    ``save`` is called on this thread only, once per key: a record that comes
    back for a key already saved in this session is dropped.
    """
    records: list[Record] = []
    saved: set[str] = set()
    inflight: dict[str, RunSpec] = {}
    ended: list[Record] = []
    """Saved, shown on the bar once their slots took the next runs (so that it counts what runs)."""

    def keep(rec: Record) -> bool:
        if rec["key"] in saved:
            return False
        saved.add(rec["key"])
        save(rec)
        records.append(rec)
        return True

    while True:
        room = pool.slots() - len(inflight)
        specs = plan.next_runs(room) if room > 0 else []
        for rec in plan.pop_censored():
            if keep(rec):
                bar.finished(rec, started=False)
        for spec in specs:
            inflight[spec.key] = spec
            pool.submit(spec)
            bar.started(spec)
        for rec in ended:
            bar.finished(rec)
        ended.clear()
        if not inflight:
            if room > 0:
                return records  # nothing running and nothing may start: every run is recorded
            continue
        for spec, rec in pool.wait(1.0):
            if inflight.pop(spec.key, None) is None:
                continue
            plan.finished(spec, rec)
            if keep(rec):
                ended.append(rec)


# ---------------------------------------------------------------- the progress bar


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
