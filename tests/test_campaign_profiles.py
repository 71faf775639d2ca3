"""The campaign's paper-scale profiles (experiments/campaign/grid.py): ``paper``, ``two-hours``, ``robots-paper``."""

from __future__ import annotations

from pathlib import Path

from experiments.campaign.grid import (
    PAPER_GO1,
    PAPER_LEGGED,
    PAPER_MANIPULATION,
    PAPER_PANDA,
    PROFILES,
    ROOT,
    build_grid,
)
from experiments.campaign.runner import Limits, solve_command
from experiments.campaign.schedule import ladder_key
from experiments.instances import header_counts, parallel_counts

ROBOT_DOMAINS = {"legged-go1", "manipulation-panda"}
LIGHT_DOMAINS = {"legged", "manipulation"}


def test_the_paper_size_instances_carry_their_proven_figures() -> None:
    for stem in PAPER_LEGGED:
        problem = ROOT / "pddl" / "legged" / f"{stem}.pddl"
        seq, par = header_counts(problem), parallel_counts(problem)
        assert seq is not None and par is not None
        assert 15 <= seq[0] <= 30 and par[0] <= seq[0] and seq[1] > 0 and par[1] > 0
        assert (problem.with_suffix(".plan")).is_file() and (problem.parent / f"{stem}.parallel.plan").is_file()
    for stem in PAPER_MANIPULATION:
        problem = ROOT / "pddl" / "manipulation" / f"{stem}.pddl"
        seq, par = header_counts(problem), parallel_counts(problem)
        assert seq is not None and 14 <= seq[0] <= 20 and 50 <= seq[1] <= 1500
        assert par == seq  # every two actions of the domain interfere


def test_paper_profile_has_the_papers_protocol_on_light_and_real_robot_checks() -> None:
    profile = PROFILES["paper"]
    assert profile.timeout_s == 7200 and profile.censor_after == 0 and profile.max_plans == 10000
    grid = build_grid(profile)
    domains = {r.domain for r in grid.runs}
    assert LIGHT_DOMAINS | ROBOT_DOMAINS | {"legged-parallel"} <= domains
    instances = {(r.domain, r.instance) for r in grid.runs}
    assert {("legged", s) for s in PAPER_LEGGED} | {("manipulation", s) for s in PAPER_MANIPULATION} <= instances
    assert {s for d, s in instances if d == "legged-parallel"} == set(PAPER_LEGGED)


def test_two_hours_profile_fits_two_hours_on_two_cores_even_if_every_run_hits_its_limit() -> None:
    profile = PROFILES["two-hours"]
    grid = build_grid(profile)
    assert not grid.runs or all(not r.is_peer for r in grid.runs)
    assert {r.domain for r in grid.runs} == LIGHT_DOMAINS | ROBOT_DOMAINS | {"legged-parallel"}
    worst = len(grid.runs) * (profile.timeout_s + Limits(profile.timeout_s, profile.memory_mb).grace_s) / 2
    assert worst <= 2.2 * 3600, (len(grid.runs), worst)
    assert any(r.instance in PAPER_LEGGED for r in grid.runs if r.domain == "legged")
    assert any(r.instance in PAPER_MANIPULATION for r in grid.runs if r.domain == "manipulation")


def test_robots_paper_profile_runs_every_method_on_the_paper_size_robot_instances() -> None:
    """Issue 31: the real robots at the paper's length, every method on both backends, first and all plans;
    censored after a ladder's first limit, it ends within about two hours on one worker even if the first
    run of every ladder hits its limit."""
    profile = PROFILES["robots-paper"]
    grid = build_grid(profile)
    instances = {(r.domain, r.instance) for r in grid.runs}
    assert instances == {("legged-go1", s) for s in PAPER_GO1} | {("manipulation-panda", s) for s in PAPER_PANDA}
    for domain, stem in instances:
        length, count = header_counts(ROOT / "pddl" / domain / f"{stem}.pddl")  # type: ignore[misc]
        assert 14 <= length <= 25 and count > 0
    methods = {d: {r.method for r in grid.runs if r.domain == d} for d in ROBOT_DOMAINS}
    assert methods == {d: {r.method for r in build_grid(PROFILES["two-hours"]).runs if r.domain == d}
                       for d in ROBOT_DOMAINS}  # the methods of part 2's tables
    assert {(r.backend, r.plan_mode) for r in grid.runs} == {(b, p) for b in ("asp", "search")
                                                             for p in ("first", "all")}
    ladders = {ladder_key(r) for r in grid.runs}
    assert profile.censor_after == 1
    worst = len(ladders) * (profile.timeout_s + Limits(profile.timeout_s, profile.memory_mb).grace_s)
    assert worst <= 2.2 * 3600, (len(ladders), worst)


def test_parallel_runs_pass_parallel_and_stay_on_the_asp_backend(tmp_path: Path) -> None:
    grid = build_grid(PROFILES["two-hours"])
    parallel = [r for r in grid.runs if r.domain == "legged-parallel"]
    assert parallel and {r.backend for r in parallel} == {"asp"}
    cmd = solve_command(parallel[0], Limits(45.0, 4096), tmp_path / "s.json")
    assert "--parallel" in cmd and cmd[cmd.index("solve") + 2] == parallel[0].problem_file
    sequential = [r for r in grid.runs if r.domain == "legged"]
    assert all("--parallel" not in solve_command(r, Limits(45.0, 4096), tmp_path / "s.json") for r in sequential)
    assert any("--parallel" in note and "search" in note for note in grid.notes)
