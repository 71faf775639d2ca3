"""The campaign on Dask distributed: same records as the serial runner, faults, the store's lock.

Default tests: a real embedded LocalCluster of 2 worker processes runs the
``tiny`` profile (8 real runs of attachplan on p01 of both domains) and its
records are compared with the serial runner's; the retry-once rule on a real
cluster; the lock; the dependency check; the ladders' order on any number of
slots.  Slow tests (``-m slow``) start ``dask scheduler`` and ``dask worker``
processes on 127.0.0.1, kill a worker, kill the scheduler, and kill the client
with SIGKILL mid-campaign, then resume.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import pytest

distributed = pytest.importorskip("distributed")
psutil = pytest.importorskip("psutil")

from experiments.campaign import __main__ as campaign_cli  # noqa: E402
from experiments.campaign import cluster, runner  # noqa: E402
from experiments.campaign.grid import PROFILES, ROOT, RunSpec, build_grid  # noqa: E402
from experiments.campaign.schedule import LadderPlan, ProgressBar, drive  # noqa: E402
from experiments.campaign.store import Record, Store, StoreLocked, read_jsonl  # noqa: E402

TINY = PROFILES["tiny"]
TINY_LIMITS = runner.Limits(TINY.timeout_s, TINY.memory_mb, TINY.max_plans)


def _tiny_runs() -> tuple[RunSpec, ...]:
    if not (ROOT / "pddl" / "legged" / "p01.pddl").is_file():
        pytest.skip("pddl/ instances are not there")
    runs = build_grid(TINY).runs
    assert len(runs) == 8
    return runs


def _essence(records: Sequence[Record]) -> dict[str, tuple[Any, ...]]:
    """What must not depend on where a run ran: outcome, horizon, plans found, candidates."""
    out = {}
    for r in records:
        s = r.get("stats") or {}
        out[r["key"]] = (r["outcome"], s.get("horizon"), s.get("plans_found"), s.get("candidates_all"))
    return out


def _quiet_bar(n: int) -> ProgressBar:
    return ProgressBar(n, open(os.devnull, "w"))  # noqa: SIM115 - closed with the process


@pytest.fixture(scope="module")
def serial_tiny(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Any, ...]]:
    """The tiny profile on the serial runner (one thread, no Dask): the oracle."""
    runs = _tiny_runs()
    store = Store(tmp_path_factory.mktemp("serial"))
    runner.run_all(runs, TINY_LIMITS, store, 1, _quiet_bar(len(runs)))
    return _essence(store.load())


# ---------------------------------------------------------------- the embedded cluster


def test_embedded_cluster_of_two_workers_records_what_the_serial_runner_does(
        tmp_path: Path, serial_tiny: dict[str, tuple[Any, ...]], capsys: pytest.CaptureFixture[str]) -> None:
    runs = _tiny_runs()
    assert campaign_cli.main(["run", "--profile", "tiny", "--workers", "2", "--results", str(tmp_path),
                              "--no-report"]) == 0
    err = capsys.readouterr().err
    assert "embedded LocalCluster of 2 worker processes" in err and "dashboard http://127.0.0.1:" in err
    records = Store(tmp_path).load()
    assert sorted(r["key"] for r in records) == sorted(r.key for r in runs)
    assert _essence(records) == serial_tiny
    assert all(r["outcome"] == "solved" for r in records), [(r["key"], r["stderr_tail"]) for r in records]
    assert len({r["worker"] for r in records}) == 2 and {r["starts"] for r in records} == {1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["campaign.lock", "runs", "runs.jsonl"]
    assert sorted(r["key"] for r in read_jsonl(tmp_path / "runs.jsonl")) == sorted(r["key"] for r in records)


@pytest.fixture(scope="module")
def one_worker_cluster() -> Iterator[distributed.LocalCluster]:
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, memory_limit=0,
                                  host="127.0.0.1", dashboard_address="127.0.0.1:0") as lc:
        yield lc


def test_a_run_is_started_again_once_after_its_worker_died_then_recorded_as_error(
        tmp_path: Path, one_worker_cluster: distributed.LocalCluster) -> None:
    """The starts that the scheduler's metadata holds decide: one dead worker, run again; two, an error."""
    first, second = [r for r in _tiny_runs() if r.plan_mode == "first"][:2]
    with distributed.Client(one_worker_cluster, set_as_default=False) as client:
        client.set_metadata(cluster.starts_path("t1", first.key), ["tcp://127.0.0.1:1", "tcp://127.0.0.1:2"])
        client.set_metadata(cluster.starts_path("t1", second.key), ["tcp://127.0.0.1:3"])
    store = Store(tmp_path)
    cluster.run_on_dask([first, second], TINY_LIMITS, store, scheduler=one_worker_cluster.scheduler_address,
                        campaign="t1", progress=_quiet_bar(2), out=open(os.devnull, "w"))  # noqa: SIM115
    by_key = {r["key"]: r for r in store.load()}
    died = by_key[first.key]
    assert died["outcome"] == "error" and died["command"] == [] and died["died_before"] == [
        "tcp://127.0.0.1:1", "tcp://127.0.0.1:2"]
    assert "died 2 times (tcp://127.0.0.1:1, tcp://127.0.0.1:2" in died["stderr_tail"]
    again = by_key[second.key]
    assert again["outcome"] == "solved" and again["starts"] == 2 and again["died_before"] == ["tcp://127.0.0.1:3"]
    # the campaign forgets its starts when it ends
    with distributed.Client(one_worker_cluster, set_as_default=False) as client:
        assert client.get_metadata(cluster.starts_path("t1", second.key), default=None) is None


def test_instance_files_travel_with_the_run(tmp_path: Path) -> None:
    """A worker that cannot see the client's files gets a copy; one that can uses them in place."""
    spec = _tiny_runs()[0]
    files = cluster.InstanceFiles.read(spec.domain_file, spec.problem_file)
    assert files.place(spec, tmp_path) == spec
    elsewhere = RunSpec(spec.domain, spec.instance, spec.method, spec.backend, spec.plan_mode,
                        "/nonexistent/domain.pddl", "/nonexistent/p01.pddl", spec.modes)
    placed = files.place(elsewhere, tmp_path)
    assert Path(placed.domain_file).read_bytes() == Path(spec.domain_file).read_bytes()
    assert Path(placed.problem_file).read_bytes() == Path(spec.problem_file).read_bytes()
    assert Path(placed.domain_file).parent == tmp_path / files.digest


# ---------------------------------------------------------------- the store's lock and the dependency check


def test_a_second_campaign_on_the_same_store_refuses_naming_the_first_pid(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    store = Store(tmp_path)
    with store.locked():
        assert f"pid {os.getpid()} " in (tmp_path / "campaign.lock").read_text()
        code = campaign_cli.main(["run", "--profile", "tiny", "--results", str(tmp_path), "--no-report"])
        assert code == campaign_cli.EXIT_REFUSED
        assert f"in use by another campaign (pid {os.getpid()} on " in capsys.readouterr().err
        with pytest.raises(StoreLocked):
            with store.locked():
                pass
    assert not store.runs_dir.exists()
    # a holder killed with SIGKILL leaves the file but not the lock; its half-written temporary goes
    hold = ("import sys, time; from pathlib import Path; from experiments.campaign.store import Store; "
            "held = Store(Path(sys.argv[1])).locked(); held.__enter__(); print('locked', flush=True); time.sleep(60)")
    holder = subprocess.Popen([sys.executable, "-c", hold, str(tmp_path)], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    assert holder.stdout is not None and holder.stdout.readline().strip() == "locked"
    with pytest.raises(StoreLocked, match=f"pid {holder.pid} "):
        with store.locked():
            pass
    holder.kill()
    holder.wait()
    store.runs_dir.mkdir()
    (store.runs_dir / ".a.json.x1.tmp").write_text('{"key": "a"')
    with store.locked():
        assert list(store.runs_dir.iterdir()) == []


def test_missing_optional_dependencies_refuse_before_the_first_run(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    real = campaign_cli.importlib.util.find_spec

    def find_spec(name: str, *args: Any) -> Any:
        return None if name in ("distributed", "matplotlib") else real(name, *args)

    monkeypatch.setattr(campaign_cli.importlib.util, "find_spec", find_spec)
    assert campaign_cli.main(["run", "--profile", "tiny", "--results", str(tmp_path)]) == campaign_cli.EXIT_REFUSED
    err = capsys.readouterr().err
    assert "distributed (running on Dask)" in err and "matplotlib (the plots)" in err
    assert 'pip install -e ".[experiments]"' in err
    assert list(tmp_path.iterdir()) == []  # refused before the lock, the store, any run
    # --local --no-report needs neither
    assert campaign_cli.missing_dependencies(dask=False, plots=False) == []


# ---------------------------------------------------------------- ladders: the same runs on any number of slots


class _ShuffledPool:
    """``n`` slots that finish their runs in a random order (as a cluster of uneven workers would)."""

    def __init__(self, n: int, outcomes: dict[str, str], seed: int):
        self.n = n
        self.outcomes = outcomes
        self.rng = random.Random(seed)
        self.running: list[RunSpec] = []
        self.started: list[str] = []

    def slots(self) -> int:
        return self.n

    def submit(self, spec: RunSpec) -> None:
        self.running.append(spec)
        self.started.append(spec.key)

    def wait(self, timeout: float) -> list[tuple[RunSpec, Record]]:
        spec = self.running.pop(self.rng.randrange(len(self.running)))
        return [(spec, {"key": spec.key, "domain": spec.domain, "method": spec.method, "backend": spec.backend,
                        "plan_mode": spec.plan_mode, "outcome": self.outcomes[spec.instance], "wall_s": 0.0,
                        "stats": None})]


def test_ladders_start_and_censor_the_same_runs_on_any_number_of_slots(tmp_path: Path) -> None:
    hstar = {f"p{i}": h for i, h in enumerate([3, 9, 5, 12, 7, 4, 10, 6], 1)}
    outcomes = {"p1": "solved", "p6": "timeout", "p3": "solved", "p8": "timeout", "p5": "memout", "p2": "solved",
                "p7": "solved", "p4": "solved"}
    specs = []
    for stem, h in hstar.items():
        prob = tmp_path / f"{stem}.pddl"
        prob.write_text(f"; generated: shortest plan {h} steps, 1 shortest plans\n(define (problem x))\n")
        for method in ("filt", "int", "repl"):
            specs.append(RunSpec("dom", stem, method, "asp", "first", "d.pddl", str(prob)))

    def campaign(slots: int, seed: int) -> tuple[list[str], dict[str, tuple[str, tuple[str, ...]]]]:
        pool = _ShuffledPool(slots, outcomes, seed)
        plan = LadderPlan(specs, [], 2, lambda spec, by: {"key": spec.key, "outcome": "censored",
                                                          "censored_by": list(by), "wall_s": 0.0})
        recs = drive(plan, pool, lambda rec: None, _quiet_bar(len(specs)))
        per_ladder = sorted(pool.started, key=lambda k: k.split("/")[2])
        return per_ladder, {r["key"]: (r["outcome"], tuple(r.get("censored_by", ()))) for r in recs}

    one = campaign(1, 0)
    # H* order 3 (p1) 4 (p6) 5 (p3) 6 (p8) 7 (p5): p8 and p5 are two limits in a row, the rest is censored
    assert [k.split("/")[1] for k in one[0] if "/filt/" in k] == ["p1", "p6", "p3", "p8", "p5"]
    assert one[1]["dom/p2/int/asp/first"] == ("censored", ("dom/p8/int/asp/first", "dom/p5/int/asp/first"))
    for slots in (2, 3, 5):
        for seed in range(3):
            many = campaign(slots, seed)
            assert sorted(many[0]) == sorted(one[0]) and many[1] == one[1]
            # each ladder's own order is the same too
            for method in ("filt", "int", "repl"):
                assert [k for k in many[0] if f"/{method}/" in k] == [k for k in one[0] if f"/{method}/" in k]


# ---------------------------------------------------------------- slow: a cluster of separate processes


def _descendants(pid: int) -> list[Any]:
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def _runs_under(pid: int) -> list[Any]:
    """The run processes (``attachplan solve`` children) below process ``pid``."""
    out = []
    for p in _descendants(pid):
        try:
            if runner.CLI_BOOT in " ".join(p.cmdline()):
                out.append(p)
        except psutil.Error:
            pass
    return out


def _all_gone(procs: Sequence[Any]) -> bool:
    def alive(p: Any) -> bool:
        try:
            return bool(p.is_running() and p.status() != psutil.STATUS_ZOMBIE)
        except psutil.NoSuchProcess:
            return False

    return not any(alive(p) for p in procs)


def _start(cmd: list[str], log: Path) -> subprocess.Popen[bytes]:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    with open(log, "wb") as fh:
        return subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True)


class LocalDask:
    """``dask scheduler`` and ``dask worker`` processes on 127.0.0.1 (workers without a nanny: one process each)."""

    def __init__(self, where: Path):
        self.where = where
        where.mkdir(parents=True, exist_ok=True)
        self.procs: list[subprocess.Popen[bytes]] = []
        self.workers: list[subprocess.Popen[bytes]] = []
        self.file = where / "scheduler.json"
        self.scheduler = self._spawn(["scheduler", "--host", "127.0.0.1", "--port", "0", "--dashboard-address",
                                      "127.0.0.1:0", "--scheduler-file", str(self.file)], "scheduler")
        deadline = time.monotonic() + 60
        while not (self.file.is_file() and self.file.read_text().strip()):
            assert time.monotonic() < deadline and self.scheduler.poll() is None, "dask scheduler did not start"
            time.sleep(0.2)
        self.address = json.loads(self.file.read_text())["address"]
        assert self.address.startswith("tcp://127.0.0.1:")

    def _spawn(self, args: list[str], name: str) -> subprocess.Popen[bytes]:
        dask = str(Path(sys.executable).with_name("dask"))
        proc = _start([dask, *args], self.where / f"{name}.log")
        self.procs.append(proc)
        return proc

    def add_workers(self, n: int) -> None:
        for _ in range(n):
            i = len(self.workers)
            self.workers.append(self._spawn(
                ["worker", "--scheduler-file", str(self.file), "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny",
                 "--dashboard-address", "127.0.0.1:0", "--memory-limit", "0", "--local-directory",
                 str(self.where / f"w{i}")], f"worker{i}"))
        with distributed.Client(self.address, set_as_default=False, timeout=60) as client:
            client.wait_for_workers(len([w for w in self.workers if w.poll() is None]), timeout=120)

    def close(self) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                proc.terminate()
        for proc in self.procs:
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


@pytest.fixture
def local_dask(tmp_path: Path) -> Iterator[LocalDask]:
    cl = LocalDask(tmp_path)
    try:
        yield cl
    finally:
        cl.close()


def _client(results: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "experiments.campaign", "run", "--profile", "tiny", "--results", str(results),
            "--no-report", *extra]


def _records_by_file(results: Path) -> dict[str, Record]:
    """Every record file, parsed (a truncated one fails here); one file per key."""
    out: dict[str, Record] = {}
    for p in sorted((results / "runs").glob("*.json")):
        rec = json.loads(p.read_text())
        assert rec["key"] not in out
        out[rec["key"]] = rec
    return out


def _wait_for(pred: Any, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not pred():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.1)


@pytest.mark.slow
def test_a_worker_killed_mid_campaign_costs_one_retry_and_every_run_is_recorded_once(
        tmp_path: Path, local_dask: LocalDask, serial_tiny: dict[str, tuple[Any, ...]]) -> None:
    local_dask.add_workers(2)
    results = tmp_path / "results"
    client = _start(_client(results, "--scheduler", local_dask.address), tmp_path / "client.log")
    try:
        # a worker mid-run: its run's child process exists, and the campaign is under way (a record is in)
        def busy_worker() -> subprocess.Popen[bytes] | None:
            if not (results / "runs").is_dir() or not any((results / "runs").glob("*.json")):
                return None
            return next((w for w in local_dask.workers if _runs_under(w.pid)), None)

        _wait_for(lambda: busy_worker() is not None, 180, "a busy worker")
        victim = busy_worker()
        assert victim is not None
        orphans = _runs_under(victim.pid)
        victim.send_signal(signal.SIGKILL)
        victim.wait()
        assert client.wait(timeout=300) == 0, (tmp_path / "client.log").read_text()[-3000:]
        # the run's own process died with its worker (parent-death signal), it did not linger
        _wait_for(lambda: _all_gone(orphans), 30, "the killed worker's run to die")
    finally:
        if client.poll() is None:
            client.kill()
    records = _records_by_file(results)
    assert sorted(records) == sorted(s.key for s in _tiny_runs())
    assert _essence(records.values()) == serial_tiny
    retried = [r for r in records.values() if r["starts"] == 2]
    assert len(retried) == 1 and retried[0]["worker"] != retried[0]["died_before"][0]
    lines = (results / "runs.jsonl").read_text().splitlines()
    assert len(lines) == len(set(lines)) == 8
    # the store resumes: nothing left to run, nothing run again
    again = subprocess.run(_client(results, "--scheduler", local_dask.address), cwd=ROOT, capture_output=True,
                           text=True, timeout=300)
    assert again.returncode == 0 and "8 already done, 0 to run" in again.stderr
    assert _records_by_file(results) == records


@pytest.mark.slow
def test_a_vanished_scheduler_stops_the_campaign_with_what_finished_saved(tmp_path: Path) -> None:
    results = tmp_path / "results"
    first = LocalDask(tmp_path / "a")
    try:
        first.add_workers(1)
        client = _start(_client(results, "--scheduler", first.address), tmp_path / "client.log")
        _wait_for(lambda: (results / "runs").is_dir() and len(list((results / "runs").glob("*.json"))) >= 2, 180,
                  "two records")
        first.scheduler.send_signal(signal.SIGKILL)
        assert client.wait(timeout=120) == campaign_cli.EXIT_LOST
    finally:
        first.close()
    log = (tmp_path / "client.log").read_text()
    assert "went away" in log and "run the same command again to resume" in log and "Traceback" not in log
    saved = _records_by_file(results)
    assert 2 <= len(saved) < 8 and all(r["outcome"] == "solved" for r in saved.values())
    second = LocalDask(tmp_path / "b")
    try:
        second.add_workers(1)
        done = subprocess.run(_client(results, "--scheduler", second.address), cwd=ROOT, capture_output=True,
                              text=True, timeout=300)
    finally:
        second.close()
    assert done.returncode == 0, done.stderr[-3000:]
    after = _records_by_file(results)
    assert len(after) == 8 and all(after[k] == saved[k] for k in saved)


@pytest.mark.slow
def test_the_client_killed_with_sigkill_mid_campaign_resumes_without_redoing_or_duplicating(tmp_path: Path) -> None:
    """The default command (embedded cluster) killed with kill -9 after some records: they stay, the rest runs."""
    results = tmp_path / "results"
    client = _start(_client(results, "--workers", "2"), tmp_path / "client.log")
    try:
        _wait_for(lambda: (results / "runs").is_dir() and len(list((results / "runs").glob("*.json"))) >= 3, 240,
                  "three records")
        family = _descendants(client.pid)
        client.send_signal(signal.SIGKILL)
        client.wait()
        # its cluster (worker processes and their runs) goes with it
        _wait_for(lambda: _all_gone(family), 60, "the killed client's workers and runs to exit")
    finally:
        for p in _descendants(client.pid):
            p.kill()
        if client.poll() is None:
            client.kill()
    before = _records_by_file(results)
    assert 3 <= len(before) < 8
    resumed = subprocess.run(_client(results, "--workers", "2"), cwd=ROOT, capture_output=True, text=True,
                             timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert f"{len(before)} already done, {8 - len(before)} to run" in resumed.stderr
    after = _records_by_file(results)
    assert sorted(after) == sorted(s.key for s in _tiny_runs())
    assert all(after[k] == before[k] for k in before)  # no finished run redone
    assert not list((results / "runs").glob(".*.tmp"))  # no half-written record left
    lines = [json.loads(line) for line in (results / "runs.jsonl").read_text().splitlines()]
    assert sorted(r["key"] for r in lines) == sorted(after)
