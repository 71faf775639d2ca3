"""The command line: help texts, check, compile --to pddl, solve wiring, exit codes, atomic output.

``solve`` is tested twice: with stand-in backends (so every status and exit
code of docs/cli.md, --out, --stats, Ctrl-C and attachment failures are covered
whatever the real backends do), and, where the real backend modules exist,
end to end on the hop tasks.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.resources
import importlib.util
import json
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import pytest
from conftest import DATA, HOP, ROOT, RunCli, write

from attachplan import cli, outputs, registry, solving
from attachplan import model as m
from attachplan.attachments import KnowledgeBase
from attachplan.bundled import install_hint
from attachplan.errors import AttachmentFailure
from attachplan.solving import Deadline, SolveOptions, SolveResult, Status
from attachplan.task import Task

BYPASS = """\
(define (problem hop-bypass) (:domain hop)
  (:objects c0 c1 c2 c3 c4 - cell)
  (:init (at c0) (next c0 c1) (next c1 c2) (next c2 c3) (next c1 c4) (next c4 c3)
         (= (pos c0) 0) (= (pos c1) 1) (= (pos c2) 2) (= (pos c3) 3) (= (pos c4) 4))
  (:goal (at c3)))
"""

PURE_DOMAIN = """\
(define (domain hop2)
  (:requirements :typing :negative-preconditions :attachments)
  (:types cell)
  (:predicates (at ?c - cell) (next ?a ?b - cell))
  (:functions (pos ?c - cell))
  (:attachments (:check (can-hop ?a ?b - cell) :python "hop2checks:can_hop"))
  (:action hop
    :parameters (?a ?b - cell)
    :precondition (and (at ?a) (next ?a ?b) (can-hop ?a ?b))
    :effect (and (not (at ?a)) (at ?b))))
"""

PURE_PROBLEM = """\
(define (problem hop2-1) (:domain hop2)
  (:objects c0 c1 c2 c3 c4 - cell)
  (:init (at c0) (next c0 c1) (next c1 c2) (next c2 c3) (next c0 c4) (next c4 c2) (next c1 c3)
         (= (pos c0) 0) (= (pos c1) 1) (= (pos c2) 2) (= (pos c3) 3) (= (pos c4) 4))
  (:goal (at c3)))
"""

PURE_CHECKS = """\
from attachplan import World, check


@check
def can_hop(world: World, a: str, b: str) -> bool:
    \"\"\"The short cuts c0->c1 and c1->c3 are forbidden.\"\"\"
    return (a, b) not in {("c0", "c1"), ("c1", "c3")}
"""


@pytest.fixture()
def bypass(tmp_path: Path) -> tuple[Path, Path]:
    return HOP / "domain.pddl", write(tmp_path / "bypass.pddl", BYPASS)


@pytest.fixture()
def pure(tmp_path: Path) -> tuple[Path, Path]:
    write(tmp_path / "pure" / "hop2checks.py", PURE_CHECKS)
    return write(tmp_path / "pure" / "domain.pddl", PURE_DOMAIN), write(tmp_path / "pure" / "p1.pddl", PURE_PROBLEM)


# ---------------------------------------------------------------- help


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = cli.build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_every_option_documents_its_default() -> None:
    subs = _subparsers()
    assert set(subs) == {"solve", "validate", "compile", "check", "explain", "render", "examples", "lsp"}
    for name, sub in subs.items():
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction) or not action.option_strings:
                continue
            assert action.help, f"{name} {action.option_strings} has no help"
            assert "default" in action.help or "required" in action.help, f"{name} {action.option_strings}"


def test_solve_has_every_spec_option() -> None:
    options = {s for a in _subparsers()["solve"]._actions for s in a.option_strings}
    spec = "--backend --engine --mode --plans --max-plans --horizon --max-horizon --parallel --timeout --out --stats"
    extra = "--attachments --pre-scope --restart --optimal"
    assert set(spec.split()) | set(extra.split()) <= options


@pytest.mark.parametrize("command", ["solve", "validate", "compile", "check", "explain", "render", "examples"])
def test_help(command: str, run_cli: RunCli) -> None:
    result = run_cli(command, "--help")
    assert result.code == 0 and "usage: attachplan " + command in result.out


def test_python_dash_m() -> None:
    proc = subprocess.run([sys.executable, "-m", "attachplan", "--help"], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0 and "exit codes:" in proc.stdout and proc.stderr == ""


# ---------------------------------------------------------------- check


def test_check_report(bypass: tuple[Path, Path], run_cli: RunCli) -> None:
    result = run_cli("check", *bypass)
    assert result.code == 0, result.err
    lines = result.out.splitlines()
    assert lines[0] == (
        "domain hop: 1 type, 0 constants, 3 predicates (1 static, 2 fluent), 1 function, 2 actions, "
        "1 state constraint"
    )
    assert lines[1] == "checks: 2 (1 pure, 1 state-dependent)"
    assert lines[2].startswith("  (can-hop ?a ?b - cell): pure; used in action hop; bound to hopchecks:can_hop [")
    assert lines[3].startswith("  (safe): state-dependent, reads at flag; used in constraint; bound to hopchecks:safe")
    assert lines[4].startswith("problem hop-bypass: 5 objects")
    assert result.err == ""


def test_check_domain_only(run_cli: RunCli) -> None:
    result = run_cli("check", HOP / "domain.pddl")
    assert result.code == 0 and "problem" not in result.out and "checks: 2" in result.out


def test_keyboard_interrupt_exit_11(monkeypatch: pytest.MonkeyPatch, run_cli: RunCli) -> None:
    import attachplan.checker

    def interrupted(path: Any) -> Any:
        raise KeyboardInterrupt

    monkeypatch.setattr(attachplan.checker, "load_domain", interrupted)
    result = run_cli("check", HOP / "domain.pddl")
    assert result.code == 11 and "interrupted" in result.err and "Traceback" not in result.err


# ---------------------------------------------------------------- compile


def test_compile_pddl_refuses_state_dependent(bypass: tuple[Path, Path], run_cli: RunCli) -> None:
    result = run_cli("compile", *bypass, "--to", "pddl")
    assert result.code == 2 and result.out == ""
    assert "check 'safe' (:reads at flag) is state-dependent" in result.err and "--mode safe=int" in result.err


def test_compile_pddl_refuses_other_levels(pure: tuple[Path, Path], run_cli: RunCli) -> None:
    result = run_cli("compile", *pure, "--to", "pddl", "--mode", "can-hop=filt")
    assert result.code == 2 and "precomputes every check (pre)" in result.err


def test_compile_pddl_output(pure: tuple[Path, Path], tmp_path: Path, run_cli: RunCli) -> None:
    result = run_cli("compile", *pure, "--to", "pddl")
    assert result.code == 0, result.err
    domain_part, problem_part = result.out.split("\n(define (problem", 1)
    assert "(:attachments" not in domain_part and "(can-hop ?a ?b - cell)" in domain_part
    assert ":attachments" not in domain_part and "(pos" not in domain_part  # check-only data dropped
    assert "(can-hop c0 c4)" in problem_part and "(can-hop c0 c1)" not in problem_part
    assert "check can-hop: " in result.err

    out = tmp_path / "compiled"
    assert run_cli("compile", *pure, "--to", "pddl", "--out", out).code == 0
    assert (out / "domain.pddl").read_text() == domain_part
    assert (out / "problem.pddl").read_text() == "(define (problem" + problem_part
    result = run_cli("compile", *pure, "--to", "pddl", "--pre-scope", "all", "--out", tmp_path / "all")
    assert "check can-hop: 25 instances evaluated, 23 true" in result.err


def test_compiled_pddl_solved_by_fast_downward(pure: tuple[Path, Path], tmp_path: Path, run_cli: RunCli) -> None:
    """Fast Downward (through unified-planning) solves the compiled problem; the plan is feasible."""
    up = pytest.importorskip("unified_planning.shortcuts")
    from unified_planning.io import PDDLReader

    out = tmp_path / "compiled"
    assert run_cli("compile", *pure, "--to", "pddl", "--out", out).code == 0
    up.get_environment().credits_stream = None
    problem = PDDLReader().parse_problem(str(out / "domain.pddl"), str(out / "problem.pddl"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with up.OneshotPlanner(name="fast-downward") as planner:
            result = planner.solve(problem)
    assert result.plan is not None
    lines = [f"({a.action.name} {' '.join(str(p) for p in a.actual_parameters)})" for a in result.plan.actions]
    plan = write(tmp_path / "fd.plan", "\n".join(lines) + "\n")
    validated = run_cli("validate", *pure, plan)
    assert validated.code == 0, validated.out
    assert lines == ["(hop c0 c4)", "(hop c4 c2)", "(hop c2 c3)"]  # the only feasible plan


def test_validate_several_plans(pure: tuple[Path, Path], tmp_path: Path, run_cli: RunCli) -> None:
    """Several plans, as VAL takes them: a report each, in order, a summary, exit 1 if any is infeasible;
    each check instance evaluated once for all of them (-v)."""
    good = write(tmp_path / "good.plan", "(hop c0 c4)\n(hop c4 c2)\n(hop c2 c3)\n")
    cut = write(tmp_path / "cut.plan", "(hop c0 c1)\n(hop c1 c3)\n")  # classically valid, can-hop c0 c1 false
    result = run_cli("validate", *pure, good, cut, good, "-v")
    assert result.code == 1
    reports = result.out.split("\n\n")
    assert [r.splitlines()[0] for r in reports[:3]] == [f"Checking plan: {p}" for p in (good, cut, good)]
    assert reports[0].splitlines()[-2:] == ["Plan valid", "Final value: 3 (unit cost)"]
    assert reports[1].splitlines()[-1] == "Plan invalid" and "can-hop c0 c1" in reports[1]
    assert reports[2] == reports[0]
    assert reports[3].splitlines() == [f"2 of 3 plans valid; failed plans: {cut}",
                                      "check can-hop: 4 distinct, 7 lookups, 1 false"]  # 3 + 1 + 3
    both_good = run_cli("validate", *pure, good, good)
    assert both_good.code == 0 and both_good.out.endswith("\n2 of 2 plans valid\n")


def test_validate_reads_every_plan_before_it_runs_a_check(pure: tuple[Path, Path], tmp_path: Path,
                                                          run_cli: RunCli) -> None:
    """A malformed or missing plan among several is exit 2 with its position, and no report is printed."""
    good = write(tmp_path / "good.plan", "(hop c0 c4)\n(hop c4 c2)\n(hop c2 c3)\n")
    broken = write(tmp_path / "broken.plan", "(hop c0 c4)\n(((\n")
    for other, where in ((broken, f"{broken}:2:2: error:"), (tmp_path / "absent.plan", "cannot read plan file")):
        result = run_cli("validate", *pure, good, other)
        assert (result.code, result.out) == (2, "")
        assert where in result.err


TARGETS = [("asp", "attachplan.asp.compile"), ("up", "attachplan.search.up_compile")]


@pytest.mark.slow
@pytest.mark.parametrize("instance", ["p01", "p02"])
def test_compiled_manipulation_solved_by_fast_downward(instance: str, tmp_path: Path, run_cli: RunCli) -> None:
    """The manipulation domain's pure checks compile to classical PDDL; FD's plan is feasible."""
    here = ROOT / "pddl" / "manipulation"
    domain, problem = here / "domain.pddl", here / f"{instance}.pddl"
    if not problem.is_file():
        pytest.skip("no manipulation instances in this checkout")
    fd = pytest.importorskip("up_fast_downward")
    driver = Path(str(importlib.resources.files(fd).joinpath("downward", "fast-downward.py")))
    if not driver.is_file():
        pytest.skip(f"up_fast_downward has no planner driver at {driver}")

    out = tmp_path / "compiled"
    compiled = run_cli("compile", domain, problem, "--to", "pddl", "--out", out)
    assert compiled.code == 0, compiled.err
    # Fast Downward's own driver on the files: unified-planning's PDDL reader needs many minutes
    # and gigabytes for the ~24 000 precomputed facts of the compiled problem
    plan = tmp_path / "fd.plan"
    proc = subprocess.run([sys.executable, str(driver), "--plan-file", str(plan), "--alias", "lama-first",
                           str(out / "domain.pddl"), str(out / "problem.pddl")],
                          capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert proc.returncode == 0 and plan.is_file(), proc.stdout[-2000:]
    validated = run_cli("validate", domain, problem, plan)
    assert validated.code == 0, validated.out


@pytest.mark.parametrize(("target", "module"), TARGETS)
def test_compile_other_targets(target: str, module: str, pure: tuple[Path, Path], run_cli: RunCli) -> None:
    result = run_cli("compile", *pure, "--to", target)
    if importlib.util.find_spec(module.rpartition(".")[0]) is None or importlib.util.find_spec(module) is None:
        assert result.code == 2 and f"({module} is missing)" in result.err
    else:
        assert result.code == 0, result.err
        assert result.out.strip()


# ---------------------------------------------------------------- solve with stand-in backends


def _fake_backend(monkeypatch: pytest.MonkeyPatch, backend: Any) -> list[Any]:
    calls: list[Any] = []

    def load(name: str) -> Any:
        def run(task: Task, kb: KnowledgeBase, options: SolveOptions, progress: Any, deadline: Deadline) -> Any:
            calls.append((name, options))
            return backend(task, kb, options, progress, deadline)

        return run

    monkeypatch.setattr(solving, "load_backend", load)
    return calls


def _steps(*actions: str) -> m.Plan:
    return m.Plan.sequential([m.PlanStep(a.split()[0], tuple(a.split()[1:])) for a in actions])


PLAN_A = _steps("hop c0 c1", "hop c1 c4", "hop c4 c3")
PLAN_B = _steps("toggle", "toggle", "hop c0 c1", "hop c1 c4", "hop c4 c3")


def test_solve_prints_plans_and_stats(
    bypass: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch, run_cli: RunCli
) -> None:
    def backend(task: Task, kb: KnowledgeBase, options: SolveOptions, progress: Any, deadline: Deadline) -> Any:
        kb.holds("can-hop", ("c0", "c1"))
        progress("searching")
        return SolveResult(Status.SOLVED, plans=[PLAN_A, PLAN_B], horizon=3, time_first_s=0.5)

    calls = _fake_backend(monkeypatch, backend)
    stats = tmp_path / "run" / "stats.json"
    result = run_cli(
        "solve", *bypass, "--backend", "search", "--mode", "filt", "--mode", "can-hop=repl", "--mode", "filt",
        "--plans", "all", "--max-plans", "7", "--horizon", "3", "--stats", stats, "--timeout", "30",
    )
    assert result.code == 0, result.err
    assert result.out == (
        "(hop c0 c1)\n(hop c1 c4)\n(hop c4 c3)\n; cost = 3 (unit cost)\n"
        "(toggle)\n(toggle)\n(hop c0 c1)\n(hop c1 c4)\n(hop c4 c3)\n; cost = 5 (unit cost)\n"
    )
    assert "attachplan: searching" in result.err and "2 plan(s) found" in result.err
    name, options = calls[0]
    assert name == "search" and options.plans is None and options.max_plans == 7 and options.horizon == 3
    assert {c: str(lv) for c, lv in options.modes.items()} == {"can-hop": "filt", "safe": "filt"}
    data = json.loads(stats.read_text())
    assert data["status"] == "solved" and data["plans_found"] == 2 and data["backend"] == "search"
    assert data["instance"] == "hop-bypass" and data["domain"] == "hop" and data["horizon"] == 3
    assert data["checks"]["can-hop"]["distinct"] == 1
    assert not list(stats.parent.glob("*.tmp"))


def test_solve_out_dir(
    bypass: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch, run_cli: RunCli
) -> None:
    _fake_backend(monkeypatch, lambda *a: SolveResult(Status.SOLVED, plans=[PLAN_A, PLAN_B]))
    out = tmp_path / "plans"
    result = run_cli("solve", *bypass, "--out", out, "-q")
    assert result.code == 0 and result.out == ""
    assert sorted(p.name for p in out.iterdir()) == ["plan.1", "plan.2"]
    assert (out / "plan.1").read_text().endswith("; cost = 3 (unit cost)\n")
    # every written plan is feasible under attachplan validate
    assert run_cli("validate", *bypass, out / "plan.2").code == 0


@pytest.mark.parametrize(
    ("status", "plans", "code", "message"),
    [
        (Status.UNSOLVABLE, [], 10, "no feasible plan of length <= 9: proven"),
        (Status.LIMIT, [], 11, "a limit stopped the run before the first plan: proven"),
        (Status.LIMIT, [PLAN_A], 0, "a limit stopped the run after 1 plan(s)"),
        (Status.ERROR, [], 4, "the planning engine failed: proven"),
    ],
)
def test_solve_exit_codes(
    status: Status, plans: list[m.Plan], code: int, message: str,
    bypass: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch, run_cli: RunCli,
) -> None:
    _fake_backend(monkeypatch, lambda *a: SolveResult(status, plans=list(plans), horizon=9, message="proven"))
    stats = tmp_path / "s.json"
    result = run_cli("solve", *bypass, "--stats", stats)
    assert result.code == code and message in result.err
    assert json.loads(stats.read_text())["status"] == str(status)


def test_solve_attachment_failure_writes_stats(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, run_cli: RunCli
) -> None:
    write(tmp_path / "hopchecks.py", (HOP / "hopchecks.py").read_text().replace(
        'return not (a == "c1" and b == "c2")', 'return 1 / 0 if a == "c1" else True'))
    domain = write(tmp_path / "domain.pddl", (HOP / "domain.pddl").read_text())
    problem = write(tmp_path / "p.pddl", BYPASS)

    def backend(task: Task, kb: KnowledgeBase, *rest: Any) -> Any:
        kb.holds("can-hop", ("c0", "c1"))
        kb.holds("can-hop", ("c1", "c4"))
        raise AssertionError("unreachable")

    _fake_backend(monkeypatch, backend)
    stats = tmp_path / "s.json"
    result = run_cli("solve", domain, problem, "--stats", stats)
    assert result.code == 3
    assert "check (can-hop c1 c4) raised ZeroDivisionError" in result.err and "Traceback" not in result.err
    data = json.loads(stats.read_text())
    assert data["status"] == "error" and data["checks"]["can-hop"]["distinct"] == 1


def test_solve_interrupted_writes_stats(
    bypass: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch, run_cli: RunCli
) -> None:
    def backend(*args: Any) -> Any:
        raise KeyboardInterrupt

    _fake_backend(monkeypatch, backend)
    stats, out = tmp_path / "s.json", tmp_path / "plans"
    result = run_cli("solve", *bypass, "--stats", stats, "--out", out)
    assert result.code == 11 and json.loads(stats.read_text())["status"] == "limit"
    assert not out.exists()  # nothing half-written


def test_solve_backend_overrunning_timeout_is_stopped(
    bypass: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch, run_cli: RunCli
) -> None:
    """A backend that ignores the deadline is stopped by the CLI's watchdog: exit 11, stats 'limit'."""
    import time

    def backend(*args: Any) -> Any:
        while True:
            time.sleep(0.05)

    _fake_backend(monkeypatch, backend)
    stats = tmp_path / "s.json"
    result = run_cli("solve", *bypass, "--stats", stats, "--timeout", "0.2")
    assert result.code == 11 and "time limit of 0.2 s reached" in result.err
    assert json.loads(stats.read_text())["status"] == "limit"


def test_solve_out_of_memory_is_a_limit(
    bypass: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch, run_cli: RunCli
) -> None:
    def backend(*args: Any) -> Any:
        raise MemoryError

    _fake_backend(monkeypatch, backend)
    stats = tmp_path / "s.json"
    result = run_cli("solve", *bypass, "--stats", stats)
    assert result.code == 11 and "out of memory" in result.err
    assert json.loads(stats.read_text())["status"] == "limit"


def test_solve_usage_errors(bypass: tuple[Path, Path], run_cli: RunCli) -> None:
    result = run_cli("solve", *bypass, "--mode", "safe=pre")
    assert result.code == 2 and "cannot be precomputed" in result.err
    two = (DATA / "asp_feat" / "domain.pddl", DATA / "asp_feat" / "p01.pddl")  # two state-dependent checks
    result = run_cli("solve", *two, "--mode", "pre")
    assert result.code == 2 and result.err.strip() == (
        "error: checks 'calm' (:reads holding), 'lit' (:reads at painted) are state-dependent and cannot be "
        "precomputed; use --mode calm=int --mode lit=int (or =repl)")
    result = run_cli("solve", *bypass, "--mode", "can-hop=filt", "--mode", "safe=repl")
    assert result.code == 2 and "filt and repl cannot be mixed" in result.err
    result = run_cli("solve", *bypass, "--mode", "nosuch=int")
    assert result.code == 2 and "no check 'nosuch'" in result.err
    result = run_cli("solve", *bypass, "--backend", "search", "--parallel")
    assert result.code == 2 and "--parallel: the search backend plans sequentially" in result.err
    feat = (DATA / "asp_feat" / "domain.pddl", DATA / "asp_feat" / "p01.pddl")  # has action costs
    result = run_cli("solve", *feat, "--optimal")
    assert result.code == 2 and "does not minimise their cost" in result.err and not result.out
    assert run_cli("solve", *bypass, "--optimal").code == 0  # unit costs: asp's shortest plans are optimal
    assert run_cli("solve", *bypass, "--plans", "0").code == 2
    assert run_cli("solve", *bypass, "--timeout", "-1").code == 2


def test_solve_backend_missing(bypass: tuple[Path, Path], monkeypatch: pytest.MonkeyPatch, run_cli: RunCli) -> None:
    missing = dataclasses.replace(registry.BACKENDS["asp"], solve="attachplan.no_such_backend:solve")
    monkeypatch.setitem(registry.BACKENDS, "asp", missing)
    result = run_cli("solve", *bypass)
    assert result.code == 2
    assert "backend 'asp' is not available (attachplan.no_such_backend is missing); try --backend search or " \
        "reference" in result.err


def test_write_to_own_stderr(capsys: pytest.CaptureFixture[str]) -> None:
    """--stats /dev/stderr writes into this process's stderr stream, in order (no device is touched)."""
    import sys as _sys

    print("before", file=_sys.stderr)
    outputs.write_file("/dev/stderr", "STATS\n")
    print("after", file=_sys.stderr)
    assert capsys.readouterr().err == "before\nSTATS\nafter\n"


# ---------------------------------------------------------------- render


def test_render_errors(bypass: tuple[Path, Path], tmp_path: Path, run_cli: RunCli) -> None:
    plan = write(tmp_path / "p.plan", "(hop c0 c1)\n")
    result = run_cli("render", *bypass, plan, "-o", tmp_path / "x.jpg")
    assert result.code == 2 and "must end in .png" in result.err
    result = run_cli("render", *bypass, plan, "-o", tmp_path / "x.png")
    assert result.code == 2  # no renderer module, or no render() in the hop check module
    assert "Traceback" not in result.err


def test_render_legged(tmp_path: Path, run_cli: RunCli) -> None:
    """Where the renderer and the legged domain exist, render writes a PNG of the plan."""
    legged = ROOT / "pddl" / "legged"
    if importlib.util.find_spec("attachplan.render") is None or not (legged / "p01.plan").is_file():
        pytest.skip("no renderer or no legged domain in this checkout")
    pytest.importorskip("matplotlib")  # the [render] extra
    out = tmp_path / "p01.png"
    result = run_cli("render", legged / "domain.pddl", legged / "p01.pddl", legged / "p01.plan", "-o", out)
    assert result.code == 0, result.err
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_render_missing_optional_dependency(
    bypass: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch, run_cli: RunCli
) -> None:
    """Without matplotlib (the [render] extra), render says what to install: exit 2, no traceback."""
    if importlib.util.find_spec("attachplan.render") is None:
        pytest.skip("no renderer in this checkout")
    import attachplan.render

    def render_plan(*args: Any) -> None:
        raise ModuleNotFoundError("No module named 'matplotlib'", name="matplotlib")

    monkeypatch.setattr(attachplan.render, "render_plan", render_plan)
    plan = write(tmp_path / "p.plan", "(hop c0 c1)\n")
    result = run_cli("render", *bypass, plan, "-o", tmp_path / "x.png")
    assert result.code == 2 and "rendering needs the optional package 'matplotlib'" in result.err
    assert install_hint("render") in result.err and "Traceback" not in result.err


# ---------------------------------------------------------------- solve end to end (real backends)


def _backend_available(name: str) -> bool:
    module = registry.BACKENDS[name].solve.partition(":")[0]
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:
        return False


@pytest.mark.parametrize("backend", list(registry.BACKENDS))
def test_solve_end_to_end(backend: str, bypass: tuple[Path, Path], tmp_path: Path, run_cli: RunCli) -> None:
    if not _backend_available(backend):
        result = run_cli("solve", *bypass, "--backend", backend)
        assert result.code == 2 and f"backend '{backend}' is not available" in result.err
        return
    out = tmp_path / "plans"
    result = run_cli("solve", *bypass, "--backend", backend, "--plans", "all", "--out", out, "--timeout", "120")
    assert result.code == 0, result.err
    plans = sorted(out.glob("plan.*"))
    assert plans
    for p in plans:
        assert run_cli("validate", *bypass, p).code == 0
    texts = {p.read_text() for p in plans}
    assert "(hop c0 c1)\n(hop c1 c4)\n(hop c4 c3)\n; cost = 3 (unit cost)\n" in texts
    unsolvable = run_cli("solve", HOP / "domain.pddl", HOP / "p1.pddl", "--backend", backend, "--max-horizon", "6")
    assert unsolvable.code == 10, unsolvable.err


def test_attachment_failure_class_is_exit_3() -> None:
    assert AttachmentFailure("x").exit_code == 3


def test_an_engine_failure_is_not_a_check_failure(
    bypass: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch, run_cli: RunCli
) -> None:
    """A backend's error status (the engine's own failure) exits 4, a check's failure 3 (docs/cli.md)."""

    def backend(*args: Any) -> Any:
        return SolveResult(Status.ERROR, message="engine 'fast-downward' returned INTERNAL_ERROR: translate failed")

    _fake_backend(monkeypatch, backend)
    stats = tmp_path / "s.json"
    result = run_cli("solve", *bypass, "--stats", stats)
    assert result.code == 4
    assert "error: the planning engine failed: engine 'fast-downward' returned INTERNAL_ERROR" in result.err
    data = json.loads(stats.read_text())
    assert data["status"] == "error" and "translate failed" in data["message"]
