"""The campaign on Dask distributed: an embedded LocalCluster, or an existing cluster's scheduler.

The client (this process) keeps the plan (:mod:`experiments.campaign.schedule`)
and alone writes the store; each run is a Dask task that starts the run's own
child process on a worker (:func:`experiments.campaign.runner.execute`: its
own wall-clock and memory limits) and returns the record, which streams back
and is saved atomically as it arrives.  A task carries the instance's files
(:class:`InstanceFiles`), so a worker needs only the checkout, not the
client's filesystem.

Faults:

- a worker that dies mid-run (killed, out of memory): Dask gives the task to
  another worker; the task notes each start in the scheduler's metadata
  (``Client.set_metadata``), and its third start (the run's worker died
  twice) returns an ``error`` record naming the dead workers instead of running
  again.  A cluster configured to give up earlier (``allowed-failures`` < 2)
  raises ``KilledWorker``, recorded as ``error`` with Dask's message;
- a scheduler that goes away (:class:`SchedulerLost`): the campaign stops, with
  every record received so far saved;
- the client killed (even ``kill -9``): the scheduler releases its tasks, each
  running task sees that and kills its child; the records saved stay, and the
  same command resumes.
"""

from __future__ import annotations

import hashlib
import importlib.util
import logging
import pickle
import socket
import sys
import uuid
from collections.abc import Iterator, Sequence
from concurrent.futures import CancelledError
from contextlib import contextmanager
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path
from typing import IO, Any

from distributed import Client, Future, LocalCluster, get_client, get_worker
from distributed import wait as wait_futures
from distributed.client import FuturesCancelledError
from distributed.scheduler import KilledWorker
from distributed.worker import Worker, thread_state

from experiments.campaign.grid import ROOT, RunSpec
from experiments.campaign.runner import Limits, censored_record, checkout_state, execute, make_record
from experiments.campaign.schedule import ProgressBar, drive, plan_for
from experiments.campaign.store import Record, Store

MAX_STARTS = 2
"""A run is started at most twice: once, and once more after its worker died."""

CONNECT_TIMEOUT_S = 30.0
"""How long the client tries to reach (or reach again) the scheduler before giving up."""


class ClusterFailed(Exception):
    """The cluster cannot run the campaign (a task failed outside its run); the campaign stops."""


class SchedulerLost(ClusterFailed):
    """The scheduler went away (or could not be reached); the campaign stops."""


# ---------------------------------------------------------------- the files a run reads, sent with it


def _digest(files: Sequence[tuple[str, bytes]]) -> str:
    h = hashlib.sha256()
    for name, data in files:
        h.update(name.encode() + b"\0" + hashlib.sha256(data).digest())
    return h.hexdigest()[:20]


@dataclass(frozen=True)
class InstanceFiles:
    """A run's input files: the domain, the problem and the Python check modules beside the domain."""

    files: tuple[tuple[str, bytes], ...]
    """(name relative to the domain's directory, content); the problem is under ``instance/``."""
    domain_name: str
    problem_name: str
    digest: str

    @classmethod
    def read(cls, domain_file: str, problem_file: str) -> InstanceFiles:
        """The files as the client sees them."""
        files, domain_name, problem_name = _gather(domain_file, problem_file)
        return cls(files, domain_name, problem_name, _digest(files))

    def place(self, spec: RunSpec, cache: Path) -> RunSpec:
        """``spec`` itself when the worker sees the same files at the same paths, else a copy under ``cache``."""
        try:
            here, _, _ = _gather(spec.domain_file, spec.problem_file)
        except OSError:
            here = ()
        if here and _digest(here) == self.digest:
            return spec
        root = cache / self.digest
        if not (root / ".complete").is_file():
            for name, data in self.files:
                target = root / name
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_bytes(data)
            (root / ".complete").write_text("")
        return replace(spec, domain_file=str(root / self.domain_name), problem_file=str(root / self.problem_name))


def _gather(domain_file: str, problem_file: str) -> tuple[tuple[tuple[str, bytes], ...], str, str]:
    domain = Path(domain_file)
    problem_name = "instance/" + Path(problem_file).name
    files = [(domain.name, domain.read_bytes()), (problem_name, Path(problem_file).read_bytes())]
    files += [(p.name, p.read_bytes()) for p in sorted(domain.parent.glob("*.py"))]
    return tuple(files), domain.name, problem_name


@lru_cache(maxsize=256)
def _instance_files(domain_file: str, problem_file: str) -> InstanceFiles:
    return InstanceFiles.read(domain_file, problem_file)


# ---------------------------------------------------------------- what runs on a worker


def starts_path(campaign: str, key: str) -> list[str]:
    """Where the scheduler's metadata lists the workers that started run ``key`` of ``campaign``."""
    return ["attachplan-starts", campaign, key]


@lru_cache(maxsize=1)
def _worker_commit() -> str:
    return checkout_state()


def worker_info() -> dict[str, str]:
    """What a worker runs: its host, the checkout it imports the campaign from, that checkout's commit."""
    return {"host": socket.gethostname(), "root": str(ROOT), "commit": _worker_commit(), "python": sys.executable}


def _released(worker: Worker, key: str) -> bool:
    """Whether the scheduler took the task away (cancelled, its client gone) or the worker is closing."""
    ts = worker.state.tasks.get(key)
    return ts is None or ts.state not in ("executing", "long-running") or worker.status.name in ("closing", "closed")


def run_on_worker(spec: RunSpec, limits: Limits, files: InstanceFiles, campaign: str) -> Record | None:
    """The Dask task of one run: start its child process here and return its record.

    Returns None when the task was taken away meanwhile (its child is killed;
    nobody waits for the result).
    """
    worker = get_worker()
    key = str(thread_state.key)
    client = get_client()
    before = [str(a) for a in client.get_metadata(starts_path(campaign, spec.key), default=[])]
    if len(before) >= MAX_STARTS:
        return died_record(spec, limits, before, _worker_commit())
    client.set_metadata(starts_path(campaign, spec.key), [*before, worker.address])
    local_dir = Path(worker.local_directory)
    placed = files.place(spec, local_dir / "attachplan-instances")
    scratch = local_dir / "attachplan-runs"
    scratch.mkdir(parents=True, exist_ok=True)
    rec = execute(placed, limits, scratch, _worker_commit(), should_stop=lambda: _released(worker, key))
    if rec is None:
        return None
    rec.update(domain_file=spec.domain_file, problem_file=spec.problem_file, worker=worker.address,
               host=socket.gethostname(), starts=len(before) + 1)
    if before:
        rec["died_before"] = before
    return rec


@dataclass(frozen=True)
class RemoteRun:
    """One run as a Dask task's argument: unpickling it on the worker *is* the run.

    The task is ``pickle.loads(bytes)``, so the scheduler (which unpickles task
    graphs) sees only the standard library and bytes: it needs none of the
    campaign's code, only the workers do (the checkout).
    """

    spec: RunSpec
    limits: Limits
    files: InstanceFiles
    campaign: str

    def __reduce__(self) -> tuple[Any, tuple[RunSpec, Limits, InstanceFiles, str]]:
        return (run_on_worker, (self.spec, self.limits, self.files, self.campaign))

    def task(self) -> bytes:
        return pickle.dumps(self, protocol=pickle.HIGHEST_PROTOCOL)


def died_record(spec: RunSpec, limits: Limits, workers: Sequence[str], commit: str) -> Record:
    """The ``error`` record of a run whose worker died each time it was started."""
    cause = (f"the worker running it died {len(workers)} times ({', '.join(workers)}; killed, or out of "
             "memory); not started again")
    return make_record(spec, limits, commit, command=[], exit_code=None, killed=False, outcome="error",
                       wall_s=0.0, peak_mb=None, stats=None, stderr_tail=cause, died_before=list(workers))


# ---------------------------------------------------------------- the client's side


class DaskPool:
    """The slots of a Dask cluster: every worker thread is a slot (workers may come and go)."""

    def __init__(self, client: Client, limits: Limits, campaign: str, commit: str, out: IO[str]):
        self.client = client
        self.limits = limits
        self.campaign = campaign
        self.commit = commit
        self.out = out
        self.futures: dict[Future, RunSpec] = {}

    def _connected(self) -> None:
        if self.client.status not in ("running", "connecting"):
            raise SchedulerLost(f"the scheduler at {self.client.scheduler.address} went away")

    def slots(self) -> int:
        said = False
        while True:
            self._connected()
            try:
                n = sum(self.client.nthreads().values())
            except (OSError, TimeoutError) as exc:
                raise SchedulerLost(f"the scheduler does not answer: {exc}") from exc
            if n:
                return n
            if not said:
                print("dask: no worker connected yet; waiting", file=self.out)
                said = True
            try:
                self.client.wait_for_workers(1, timeout=5)
            except (OSError, TimeoutError):
                pass

    def submit(self, spec: RunSpec) -> None:
        run = RemoteRun(spec, self.limits, _instance_files(spec.domain_file, spec.problem_file), self.campaign)
        fut = self.client.submit(pickle.loads, run.task(), key=f"attachplan-{self.campaign}-{spec.key}", pure=False)
        self.futures[fut] = spec

    def wait(self, timeout: float) -> list[tuple[RunSpec, Record]]:
        self._connected()
        try:
            with self.client.as_current():
                done, _ = wait_futures(list(self.futures), timeout=timeout, return_when="FIRST_COMPLETED")
        except TimeoutError:
            return []
        except (OSError, FuturesCancelledError, CancelledError) as exc:
            raise SchedulerLost(f"the scheduler at {self.client.scheduler.address} went away ("
                                f"{type(exc).__name__})") from exc
        out: list[tuple[RunSpec, Record]] = []
        for fut in done:
            if fut.status == "cancelled":
                self._connected()
                raise SchedulerLost(f"the scheduler dropped run {self.futures[fut].key}")
            spec = self.futures.pop(fut)
            rec = self._record(spec, fut)
            fut.release()
            if rec is not None:
                out.append((spec, rec))
        return out

    def _record(self, spec: RunSpec, fut: Future) -> Record | None:
        if fut.status == "finished":
            rec: Record | None = fut.result()
            return rec
        exc = fut.exception()
        if not isinstance(exc, KilledWorker):
            raise ClusterFailed(f"run {spec.key} failed on the cluster, not in its own process: "
                                f"{type(exc).__name__}: {exc}")
        cause = f"KilledWorker: {exc}"
        return make_record(spec, self.limits, self.commit, command=[], exit_code=None, killed=False, outcome="error",
                           wall_s=0.0, peak_mb=None, stats=None, stderr_tail=cause)

    def close(self) -> None:
        """Take every submitted run away from the cluster (their workers kill the children); forget the starts."""
        if self.client.status == "running":
            try:
                if self.futures:
                    self.client.cancel(list(self.futures))
                self.client.set_metadata(["attachplan-starts", self.campaign], {})
            except (OSError, TimeoutError):
                pass
        self.futures.clear()


@contextmanager
def connect(scheduler: str | None, workers: int, out: IO[str], *,
            dashboard: str = "127.0.0.1:8787") -> Iterator[Client]:
    """A client of the scheduler at ``scheduler``, or of an embedded LocalCluster of ``workers`` processes.

    Prints the scheduler and the dashboard's address.  The embedded cluster
    has one single-threaded worker process per slot, on 127.0.0.1, without a
    memory limit of its own (each run has its own).
    """
    if scheduler:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise SchedulerLost(f"cannot reach the scheduler at {scheduler}: {exc}") from exc
        try:
            print(f"dask: scheduler {scheduler}; dashboard {_dashboard(client, local=False)}", file=out)
            yield client
        finally:
            with _quiet("distributed", "distributed.client"):  # a closed client logs its lost reconnection
                client.close()
        return
    cluster = LocalCluster(n_workers=max(1, workers), threads_per_worker=1, processes=True, memory_limit=0,
                           host="127.0.0.1", dashboard_address=dashboard, silence_logs=logging.ERROR)
    try:
        client = Client(cluster, set_as_default=False)
        try:
            print(f"dask: embedded LocalCluster of {len(cluster.workers)} worker processes at "
                  f"{cluster.scheduler_address}; dashboard {_dashboard(client, local=True)}", file=out)
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


@contextmanager
def _quiet(*loggers: str) -> Iterator[None]:
    """Silence ``loggers`` for the duration (Dask logs tracebacks of what the campaign reports itself)."""
    logs = [logging.getLogger(name) for name in loggers]
    levels = [log.level for log in logs]
    for log in logs:
        log.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for log, level in zip(logs, levels):
            log.setLevel(level)


def _dashboard(client: Client, *, local: bool) -> str:
    """The dashboard's address (or why there is none); a local scheduler without bokeh serves only a notice."""
    try:
        link = client.dashboard_link
    except KeyError:  # the scheduler serves no HTTP
        link = ""
    if not link:
        return "none"
    if local and importlib.util.find_spec("bokeh") is None:
        return link + ' (its plots need bokeh: pip install -e ".[experiments]")'
    return link


def check_workers(client: Client, commit: str, out: IO[str]) -> None:
    """Ask every connected worker what it runs; say when its checkout is not the client's."""
    try:
        infos: dict[str, dict[str, str]] = client.run(worker_info)
    except Exception as exc:  # noqa: BLE001 - a worker that cannot import the campaign answers with its error
        raise ClusterFailed(f"a worker cannot run the campaign ({type(exc).__name__}: {exc}); start workers from "
                            "the checkout: PYTHONPATH=/path/to/checkout dask worker ...") from exc
    for address, info in sorted(infos.items()):
        if info["commit"] != commit:
            print(f"note: worker {address} on {info['host']} runs checkout {info['root']} at {info['commit']}, "
                  f"the client {commit}", file=out)


def run_on_dask(runs: Sequence[RunSpec], limits: Limits, store: Store, *, scheduler: str | None = None,
                workers: int = 1, censor_after: int = 0, history: Sequence[Record] = (),
                progress: ProgressBar | None = None, campaign: str | None = None, out: IO[str] | None = None,
                dashboard: str = "127.0.0.1:8787") -> list[Record]:
    """Run ``runs`` on Dask (same plan as :func:`experiments.campaign.runner.run_all`), saving records as they come.

    Raises :class:`ClusterFailed` (:class:`SchedulerLost`: the scheduler went away); what finished is saved.
    """
    stream = out or sys.stderr
    commit = checkout_state()
    campaign = campaign or uuid.uuid4().hex[:12]
    with connect(scheduler, workers, stream, dashboard=dashboard) as client:
        check_workers(client, commit, stream)
        bar = progress or ProgressBar(len(runs), stream)
        plan = plan_for(runs, censor_after, history, lambda spec, by: censored_record(spec, limits, by, commit))
        pool = DaskPool(client, limits, campaign, commit, stream)
        try:
            return drive(plan, pool, store.save, bar)
        finally:
            pool.close()
            bar.close()
            store.write_jsonl()

