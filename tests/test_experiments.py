"""Experiments: method table, resume logic, tables (pure functions) and the quick profile (slow).

The fast tests feed synthetic records to the table builders and the store;
the slow test runs a reduced quick profile through the real CLI and asserts
the structural facts of the paper's tables that hold on any machine.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from experiments import tables  # noqa: E402
from experiments.campaign.grid import METHOD_BY_SLUG, PROFILES, RunSpec, build_grid, methods_for  # noqa: E402
from experiments.campaign.runner import Limits, classify, pending, solve_command  # noqa: E402
from experiments.campaign.store import Store, atomic_write_text, read_jsonl, record_filename  # noqa: E402

LIMITS = {"timeout_s": 10.0, "memory_mb": 2048, "max_plans": 10000, "grace_s": 15.0}


def rec(method: str, backend: str, mode: str, instance: str = "p01", outcome: str = "solved", *,
        domain: str = "legged", **stats: Any) -> dict[str, Any]:
    base: dict[str, Any] = {"time_total_s": 1.0, "plans_found": 1, "checks": {"a": {"distinct": 5, "time_s": 0.5},
                                                                           "b": {"distinct": 2, "time_s": 0.25}}}
    base.update(stats)
    return {"key": f"{domain}/{instance}/{method}/{backend}/{mode}", "domain": domain, "instance": instance,
            "method": method, "backend": backend, "plan_mode": mode, "kind": "attachplan", "outcome": outcome,
            "wall_s": 2.0, "peak_mb": 100.0, "limits": LIMITS, "stats": base}


# ---------------------------------------------------------------- the method table


def test_methods_of_locomotion_are_the_papers_rows() -> None:
    kinds = {"reachable": False, "balanced": True}
    names = [m.name for m in methods_for(kinds)]
    assert names == ["FILT", "REPL", "INT", "PRE/FILT", "PRE/REPL", "PRE/INT"]
    assert METHOD_BY_SLUG["pre-repl"].modes(kinds) == {"balanced": "repl", "reachable": "pre"}


def test_methods_of_manipulation_are_the_papers_rows() -> None:
    kinds = {"arms-clear": False, "payload-free": False}
    assert [m.name for m in methods_for(kinds)] == ["FILT", "REPL", "PRE", "INT"]
    assert METHOD_BY_SLUG["pre"].modes(kinds) == {"arms-clear": "pre", "payload-free": "pre"}


def test_solve_command_follows_the_cli_contract(tmp_path: Path) -> None:
    spec = RunSpec("legged", "p01", "pre-filt", "asp", "all", "d.pddl", "p.pddl",
                   (("balanced", "filt"), ("reachable", "pre")))
    cmd = solve_command(spec, Limits(5.0, 1000, 77), tmp_path / "s.json")
    tail = cmd[cmd.index("solve"):]
    assert tail == ["solve", "d.pddl", "p.pddl", "--backend", "asp", "--mode", "balanced=filt", "--mode",
                    "reachable=pre", "--plans", "all", "--max-plans", "77", "--timeout", "5", "--stats",
                    str(tmp_path / "s.json")]


def test_smoke_grid_covers_every_method_backend_and_mode() -> None:
    grid = build_grid(PROFILES["smoke"])
    keys = {r.key for r in grid.runs}
    assert len(keys) == len(grid.runs)
    # hop: one pure and one state-dependent check -> the locomotion rows
    assert {r.method for r in grid.runs} == {"filt", "repl", "int", "pre-filt", "pre-repl", "pre-int"}
    assert {(r.backend, r.plan_mode) for r in grid.runs} == {(b, m) for b in ("asp", "search")
                                                              for m in ("first", "all")}


# ---------------------------------------------------------------- store and resume


def test_store_resume_skips_recorded_keys_and_retries_errors(tmp_path: Path) -> None:
    store = Store(tmp_path)
    specs = [RunSpec("hop", f"p{i}", "int", "asp", "first", "d", "p") for i in range(4)]
    store.save({"key": specs[0].key, "outcome": "solved"})
    store.save({"key": specs[1].key, "outcome": "error"})
    store.save({"key": specs[2].key, "outcome": "timeout"})
    assert [s.key for s in pending(specs, store)] == [specs[3].key]
    assert [s.key for s in pending(specs, store, retry=["error"])] == [specs[1].key, specs[3].key]
    # a half-written temporary file is not a record
    (store.runs_dir / ".x.json.123.tmp").write_text('{"key": "hop/p3/int/asp/first"')
    (store.runs_dir / "broken.json").write_text('{"key": ')
    assert len(store.load()) == 3
    lines = read_jsonl(store.write_jsonl())
    assert [r["key"] for r in lines] == sorted(s.key for s in specs[:3])


def _ladder_specs(tmp_path: Path, hstars: dict[str, int], method: str = "filt") -> list[RunSpec]:
    specs = []
    for stem, h in hstars.items():
        prob = tmp_path / f"{stem}.pddl"
        prob.write_text(f"; generated: shortest plan {h} steps, 1 shortest plans\n(define (problem x))\n")
        specs.append(RunSpec("dom", stem, method, "asp", "first", "d.pddl", str(prob)))
    return specs


def _fake_execute(outcomes: dict[str, str], order: list[str]) -> Any:
    def execute(spec: RunSpec, limits: Limits, scratch: Path, commit: str = "") -> dict[str, Any]:
        order.append(spec.key)
        return {"key": spec.key, "domain": spec.domain, "instance": spec.instance, "method": spec.method,
                "backend": spec.backend, "plan_mode": spec.plan_mode, "problem_file": spec.problem_file,
                "outcome": outcomes[spec.instance], "wall_s": 0.0, "stats": None, "limits": {"timeout_s": 5.0}}
    return execute


def test_ladder_climbs_by_hstar_and_censors_after_two_limits(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from experiments.campaign import runner

    # file order p1..p6, H* order p2 (3), p1 (5), p4 (6), p3 (8), p5 (9), p6 (12)
    specs = _ladder_specs(tmp_path, {"p1": 5, "p2": 3, "p3": 8, "p4": 6, "p5": 9, "p6": 12})
    outcomes = {"p2": "solved", "p1": "timeout", "p4": "solved", "p3": "timeout", "p5": "memout", "p6": "solved"}
    order: list[str] = []
    monkeypatch.setattr(runner, "execute", _fake_execute(outcomes, order))
    store = Store(tmp_path / "res")
    records = runner.run_all(specs, runner.Limits(5.0, 100), store, jobs=2, censor_after=2)
    # one run at a time per ladder, easiest first; a solved run between two limits resets the streak
    assert [k.split("/")[1] for k in order] == ["p2", "p1", "p4", "p3", "p5"]
    saved = {r["instance"]: r for r in store.load()}
    assert saved["p6"]["outcome"] == "censored"
    assert saved["p6"]["censored_by"] == ["dom/p3/filt/asp/first", "dom/p5/filt/asp/first"]
    assert len(records) == 6 and tables.limited(saved["p6"]) and tables.run_time(saved["p6"]) == 5.0


def test_ladder_resume_continues_the_streak_from_history(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from experiments.campaign import runner

    specs = _ladder_specs(tmp_path, {"p1": 3, "p2": 5, "p3": 8})
    other = _ladder_specs(tmp_path, {"p1": 3, "p2": 5, "p3": 8}, method="int")
    order: list[str] = []
    monkeypatch.setattr(runner, "execute", _fake_execute({"p1": "timeout", "p2": "timeout", "p3": "solved"}, order))
    store = Store(tmp_path / "res")
    history = [runner.execute(specs[0], runner.Limits(5.0, 100), tmp_path)]  # p1 timed out in an earlier session
    order.clear()
    runner.run_all(specs[1:] + other, runner.Limits(5.0, 100), store, jobs=1, censor_after=2, history=history)
    by_key = {r["key"]: r["outcome"] for r in store.load()}
    assert by_key["dom/p3/filt/asp/first"] == "censored"  # p1 (history) + p2 = two limits in a row
    assert by_key["dom/p3/int/asp/first"] == "censored"  # the int ladder: its own p1 and p2
    assert "dom/p3/filt/asp/first" not in order and "dom/p2/int/asp/first" in order
    # without censoring every run is run
    order.clear()
    runner.run_all(specs, runner.Limits(5.0, 100), Store(tmp_path / "flat"), jobs=2)
    assert sorted(order) == sorted(s.key for s in specs)


def test_censoring_check_takes_the_easiest_censored_run_of_each_ladder(tmp_path: Path) -> None:
    from experiments.check_censoring import first_censored_per_ladder, spec_of

    specs = _ladder_specs(tmp_path, {"p1": 3, "p2": 9, "p3": 6, "p4": 12})
    recs = [{**rec("filt", "asp", "first", s.instance, "censored" if s.instance != "p1" else "timeout"),
             "domain": "dom", "problem_file": s.problem_file, "domain_file": "d.pddl", "modes": {"a": "filt"}}
            for s in specs]
    (chosen,) = first_censored_per_ladder(recs)
    assert chosen["instance"] == "p3"  # H* 6: the easiest of the censored p2 (9), p3 (6), p4 (12)
    spec = spec_of(chosen)
    assert (spec.instance, spec.modes, spec.problem_file) == ("p3", (("a", "filt"),), specs[2].problem_file)


def test_atomic_write_replaces_whole_file(tmp_path: Path) -> None:
    target = tmp_path / "a" / "t.txt"
    atomic_write_text(target, "one\n")
    atomic_write_text(target, "two\n")
    assert target.read_text() == "two\n"
    assert [p.name for p in target.parent.iterdir()] == ["t.txt"]
    assert "/" not in record_filename("legged/p01/peer:hexlite/hexlite/all")


def test_read_jsonl_ignores_a_truncated_last_line(tmp_path: Path) -> None:
    p = tmp_path / "r.jsonl"
    p.write_text(json.dumps({"key": "a"}) + "\n" + '{"key": "b", "x"')
    assert read_jsonl(p) == [{"key": "a"}]


def test_classify_outcomes() -> None:
    lim = Limits(10.0, 100)
    assert classify(0, False, None, "", 1.0, lim) == "solved"
    assert classify(10, False, None, "", 1.0, lim) == "unsolvable"
    assert classify(11, False, None, "", 9.5, lim) == "timeout"
    assert classify(11, False, None, "", 1.0, lim) == "memout"
    assert classify(-9, True, None, "", 25.0, lim) == "timeout"
    assert classify(1, False, None, "Traceback...\nMemoryError\n", 1.0, lim) == "memout"
    assert classify(70, False, None, "RuntimeError: can't start new thread\n", 3.0, lim) == "memout"
    assert classify(2, False, None, "d.pddl:1:1: error: x", 1.0, lim) == "error"
    assert classify(12, False, None, "hexlite missing", 0.1, lim) == "skipped"


# ---------------------------------------------------------------- tables


def test_table_rows_average_with_limits_at_the_limit() -> None:
    records = [
        rec("filt", "asp", "first", "p01", time_total_s=2.0, infeasible_first=3),
        rec("filt", "asp", "first", "p02", "timeout", time_total_s=None),
        rec("filt", "asp", "all", "p01", time_total_s=4.0, plans_found=2, candidates_all=10, infeasible_all=8),
        rec("filt", "asp", "all", "p02", "timeout", plans_found=1, candidates_all=4, infeasible_all=3),
        rec("int", "asp", "first", "p01", time_total_s=1.0),
        rec("int", "asp", "all", "p01", time_total_s=3.0, plans_found=2),
        rec("int", "asp", "all", "p02", "error"),
    ]
    rows = {r.method: r for r in tables.rows(records)}
    filt, int_ = rows["filt"], rows["int"]
    assert filt.time_first == pytest.approx((2.0 + 10.0) / 2) and filt.limits_first == 1
    assert filt.time_all == pytest.approx((4.0 + 10.0) / 2) and filt.limits_all == 1
    assert filt.infeasible_first == 3 and filt.infeasible_all == pytest.approx(5.5)
    assert filt.feasible_pct_all == pytest.approx((20.0 + 25.0) / 2)
    assert filt.lowlevel_time_all == pytest.approx(0.75) and filt.lowlevel_count_all == pytest.approx(7)
    # INT: no post level -> zero infeasible candidates; the error is counted, not averaged
    assert int_.infeasible_first == 0 and int_.infeasible_all == 0
    assert int_.errors == 1 and int_.time_all == pytest.approx(3.0)
    md = tables.table1_markdown(tables.rows(records))
    assert "7.00 [1]" in md and "| FILT |" in md and "| INT |" in md


def test_feasible_pct_prefers_reported_then_recomputes() -> None:
    assert tables.feasible_pct(rec("filt", "asp", "all", feasible_pct=12.5)) == 12.5
    assert tables.feasible_pct(rec("filt", "asp", "all", plans_found=1, candidates_all=4)) == 25.0
    assert tables.feasible_pct(rec("repl", "asp", "all", plans_found=3, infeasible_all=1)) == 75.0


def test_plan_count_disagreements_compare_only_finished_uncapped_runs() -> None:
    records = [
        rec("int", "asp", "all", plans_found=4),
        rec("pre-int", "search", "all", plans_found=4),
        rec("filt", "asp", "all", "p01", "timeout", plans_found=1),
        rec("repl", "asp", "all", plans_found=10000),
    ]
    assert tables.plan_count_disagreements(records) == []
    records.append(rec("repl", "search", "all", plans_found=3))
    (msg,) = tables.plan_count_disagreements(records)
    assert "repl/search=3" in msg and "int/asp=4" in msg


def test_peer_rows_pair_with_the_compared_run() -> None:
    mine = rec("int", "asp", "first", time_total_s=2.0)
    peer = {**rec("peer:hexlite", "hexlite", "first", time_total_s=6.0), "kind": "peer", "peer": "hexlite",
            "compare_to": "int/asp", "key": "legged/p01/peer:hexlite/hexlite/first"}
    (row,) = tables.peer_rows([mine, peer])
    assert row.ratio_median == pytest.approx(3.0) and row.peer_solved == 1 and row.ours_solved == 1


def test_write_all_and_plots(tmp_path: Path) -> None:
    from experiments import plots

    records = [rec(m, b, pm, inst, time_total_s=t) for m in ("filt", "int") for b in ("asp", "search")
               for pm in ("first", "all") for inst, t in (("p01", 0.5), ("p02", 3.0))]
    written = tables.write_all(records, tmp_path, profile="test")
    assert {p.name for p in written} == {"tables.md", "table.csv", "summary.csv", "peers.csv"}
    assert "## Legged Locomotion — backend asp" in (tmp_path / "tables.md").read_text()
    pics = plots.write_all(records, tmp_path / "plots")
    assert {p.name for p in pics} >= {"time_legged.png", "cactus_legged.pdf", "checks_legged.png"}
    assert all(p.stat().st_size > 0 for p in pics)


# ---------------------------------------------------------------- the quick profile (slow)


def _structural_facts(records: list[dict[str, Any]]) -> None:
    ours = [r for r in records if r.get("kind") == "attachplan"]
    assert ours, "no attachplan runs recorded"
    assert not [r["key"] for r in ours if r["outcome"] == "error"], [
        (r["key"], r["stderr_tail"][-300:]) for r in ours if r["outcome"] == "error"]
    # every method (and backend) finds the same number of feasible plans where it finishes
    assert tables.plan_count_disagreements(ours) == []
    for r in ours:
        s = r.get("stats") or {}
        if r["outcome"] != "solved":
            continue
        if not tables.has_post(r["method"]):
            assert s.get("infeasible_first") in (0, None) and s.get("infeasible_all") in (0, None), r["key"]
        if r["method"] == "filt" and r["plan_mode"] == "all" and s.get("candidates_all"):
            assert s["feasible_pct"] == pytest.approx(100.0 * s["plans_found"] / s["candidates_all"], abs=1e-3)


@pytest.mark.slow
def test_quick_profile_structural_facts(tmp_path: Path) -> None:
    from experiments.campaign.__main__ import main

    profile = "quick" if (ROOT / "pddl" / "legged" / "domain.pddl").is_file() else "smoke"
    code = main(["run", "--profile", profile, "--results", str(tmp_path), "--jobs", "2", "--peers"])
    assert code == 0
    records = Store(tmp_path).load()
    _structural_facts(records)
    assert (tmp_path / "tables.md").is_file() and (tmp_path / "plots").is_dir()
    # resume: a second run finds nothing to do
    before = {r["key"]: r["finished_at"] for r in records}
    assert main(["run", "--profile", profile, "--results", str(tmp_path), "--no-report", "--peers"]) == 0
    assert {r["key"]: r["finished_at"] for r in Store(tmp_path).load()} == before


# ---------------------------------------------------------------- peers


def test_hexlite_encoding_facts_and_goal_of_legged_p01() -> None:
    from attachplan.checker import load_task
    from experiments.peers import hexlite_peer as hp

    d = ROOT / "pddl" / "legged"
    if not (d / "p01.pddl").is_file():
        pytest.skip("pddl/legged is not there")
    task = load_task(d / "domain.pddl", d / "p01.pddl")
    hp.check_domain(task)
    names = hp.Names(sorted(task.object_types))
    goal = hp.ground_goal(task, task.problem.goal)
    # (cm-at c4_3) and (on-ground ?l) for the four legs
    assert sorted(goal) == sorted([(True, ("cm-at", "c4_3"))] + [(True, ("on-ground", leg)) for leg in
                                                               task.objects("leg")])
    text = hp.program(task, names, goal, 3)
    assert ":- not cmat(c4_3,3)." in text and text.count("&balanced[") == 4
    assert "legat(lf,c2_4,0)." in text


def test_peer_registry_skips_with_reasons() -> None:
    from experiments.peers import PEERS

    assert PEERS["fd-oracle"].unsupported("legged", {"reachable": False, "balanced": True})
    assert PEERS["hexlite"].unsupported("manipulation", {"a": False}) is not None
    from experiments.peers import up_if

    # UP 1.3.0 has no InterpretedFunction: up-if runs only beside a development release
    assert (PEERS["up-if"].unsupported("manipulation", {"a": False}) is None) == (up_if.probe() is None)


@pytest.mark.slow
def test_hexlite_peer_finds_the_shortest_plan_set_of_p01(tmp_path: Path) -> None:
    """The HEX encoding and attachplan agree: p01 has 4 feasible plans of length H* = 3 (pddl/legged/README.md)."""
    pytest.importorskip("hexlite")
    from experiments.peers import hexlite_peer

    d = ROOT / "pddl" / "legged"
    stats = tmp_path / "s.json"
    code = hexlite_peer.main([str(d / "domain.pddl"), str(d / "p01.pddl"), "--plans", "all", "--timeout", "600",
                              "--stats", str(stats)])
    data = json.loads(stats.read_text())
    assert code == 0 and data["horizon"] == 3 and data["plans_found"] == 4
    assert data["checks"]["balanced"]["distinct"] > 0


def test_generator_count_joins_the_disagreement_check(tmp_path: Path) -> None:
    prob = tmp_path / "p01.pddl"
    prob.write_text("; generated by gen.py: shortest plan 3 steps, 4 shortest plans\n(define (problem x))\n")
    assert tables.generator_count(str(prob)) == 4
    good = {**rec("int", "asp", "all", plans_found=4), "problem_file": str(prob)}
    bad = {**rec("repl", "asp", "all", plans_found=5), "problem_file": str(prob)}
    assert tables.plan_count_disagreements([good]) == []
    (msg,) = tables.plan_count_disagreements([good, bad])
    assert "generator=4" in msg and "repl/asp=5" in msg


def test_an_all_run_cut_by_the_limit_is_not_finished() -> None:
    cut = rec("repl", "search", "all", time_total_s=10.0, plans_found=3)
    full = rec("int", "asp", "all", time_total_s=2.0, plans_found=7)
    assert tables.partial_all(cut) and tables.limited(cut) and not tables.finished(cut)
    assert tables.plan_count_disagreements([cut, full]) == []
    (row,) = [r for r in tables.rows([cut]) if r.method == "repl"]
    assert row.limits_all == 1 and row.solved_all == 0
