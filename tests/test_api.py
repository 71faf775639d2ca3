"""The Python API (docs/api.md): ``attachplan.solve`` returns what ``attachplan solve`` writes, on both backends
and at every level; ``attachplan.testing``; the documented exceptions; the docs' own Python examples, executed."""

from __future__ import annotations

import inspect
import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from conftest import HOP, ROOT, write

import attachplan
from attachplan.bundled import PDDL_DIR
from attachplan.errors import AttachmentFailure, BindingError, PDDLSemanticError, PDDLSyntaxError, UsageError
from attachplan.plans import parse_plan
from attachplan.refutation import Refuted
from attachplan.solving import STATS_KEYS
from attachplan.testing import Checks, state, world

LEGGED = (PDDL_DIR / "legged" / "domain.pddl", PDDL_DIR / "legged" / "p01.pddl")
MANIPULATION = (PDDL_DIR / "manipulation" / "domain.pddl", PDDL_DIR / "manipulation" / "p01.pddl")
LOCATION = re.compile(r"^\S+:\d+:\d+: error: ")


def cli_solve(domain: Path, problem: Path, *options: str, stats: Path) -> tuple[int, list[str], dict[str, Any]]:
    """``python -m attachplan solve`` in a subprocess: exit code, the plans of stdout (one text each), stats."""
    proc = subprocess.run([sys.executable, "-m", "attachplan", "solve", str(domain), str(problem), *options,
                           "--stats", str(stats)], capture_output=True, text=True, cwd=ROOT, timeout=600)
    plans = [p + "\n" for p in re.split(r"(?<=\(unit cost\))\n|(?<=\(general cost\))\n", proc.stdout) if p.strip()]
    return proc.returncode, plans, json.loads(stats.read_text())


TIMED = {".extra.lazy.counting_bound", ".extra.shortest_plan_from"}
"""Keys present only when a run lasted long enough (docs/statistics.md: the lazy A*'s operator-counting bound
after a second, SymK's plan after its start): two runs of the same problem may differ in them."""


def same_shape(a: Any, b: Any, where: str = "") -> None:
    """Two statistics objects with the same keys everywhere (the values of timings and memory differ)."""
    assert type(a) is type(b) or None in (a, b) or {type(a), type(b)} <= {int, float}, where
    if isinstance(a, dict):
        assert [k for k in a if f"{where}.{k}" not in TIMED] == [k for k in b if f"{where}.{k}" not in TIMED], where
        for k in a:
            if f"{where}.{k}" not in TIMED:
                same_shape(a[k], b[k], f"{where}.{k}")


DETERMINED = ("instance", "domain", "backend", "modes", "status", "horizon", "plans_found", "message")


SLOW = pytest.mark.slow  # about a minute a run: the search backend's every plan of manipulation at pre


@pytest.mark.parametrize(("files", "level", "backend"), [
    pytest.param(MANIPULATION, "pre", "asp", id="manipulation-pre-asp"),
    pytest.param(MANIPULATION, "pre", "search", id="manipulation-pre-search", marks=SLOW),
    *(pytest.param(LEGGED, level, backend, id=f"legged-{level.replace('=', '-')}-{backend}")
      for level in ("reachable=pre", "int", "filt", "repl") for backend in ("asp", "search")),
])
def test_solve_matches_the_command_line(files: tuple[Path, Path], level: str, backend: str, tmp_path: Path) -> None:
    """The same plans, exit code and statistics as the command line (pre: on pure checks only)."""
    code, texts, stats = cli_solve(*files, "--backend", backend, "--mode", level, "--plans", "all",
                                   stats=tmp_path / "stats.json")
    outcome = attachplan.solve(*files, backend=backend, modes=[level], plans="all")
    assert code == outcome.exit_code == 0
    assert outcome.status == "solved" and texts
    assert sorted(str(p) for p in outcome.plans) == sorted(texts)
    assert set(outcome.plans) == {parse_plan(t) for t in texts}
    assert outcome.text == "".join(str(p) for p in outcome.plans)
    assert list(outcome.statistics)[: len(STATS_KEYS)] == list(STATS_KEYS)
    same_shape(outcome.statistics, stats)
    assert {k: outcome.statistics[k] for k in DETERMINED} == {k: stats[k] for k in DETERMINED}


CLI_ONLY = {"command", "func", "domain", "problem", "out", "stats", "explain", "traceback", "quiet"}
"""What ``attachplan solve`` has and :func:`attachplan.solve` has not: files to write, stderr (docs/api.md)."""


def test_solve_takes_every_option_of_the_command_line_with_its_default() -> None:
    from attachplan.cli import build_parser

    parsed = vars(build_parser().parse_args(["solve", "DOMAIN", "PROBLEM"]))
    dests = {"modes": "mode", "refutations": "no_refutations"}
    given = {}
    for name, parameter in inspect.signature(attachplan.solve).parameters.items():
        if parameter.kind is inspect.Parameter.KEYWORD_ONLY and name != "progress":
            default = parameter.default
            given[dests.get(name, name)] = {"modes": [], "refutations": not default}.get(name, default)
    assert set(given) == set(parsed) - CLI_ONLY
    assert {k: (list(v) if isinstance(v, tuple) else v) for k, v in given.items()} == \
        {k: v for k, v in parsed.items() if k in given}


def test_solve_a_loaded_task_with_modes_per_check_and_progress() -> None:
    task = attachplan.load_task(*LEGGED)
    said: list[str] = []
    outcome = attachplan.solve(task, modes={"balanced": "repl"}, plans=2, progress=said.append)
    assert outcome.exit_code == 0 and len(outcome.plans) == 2
    assert outcome.statistics["modes"] == {"balanced": "repl", "reachable": "int"}
    assert "modes balanced=repl reachable=int" in said
    auto = attachplan.solve(task, modes=["auto"], plans=1)
    assert set(auto.statistics["auto"]) == {"balanced", "reachable"}


def test_exit_codes_of_unsolvable_and_limit(tmp_path: Path) -> None:
    unsolvable = attachplan.solve(PDDL_DIR / "legged" / "domain.pddl", PDDL_DIR / "legged" / "u01.pddl",
                                  max_horizon=4)
    code, texts, stats = cli_solve(PDDL_DIR / "legged" / "domain.pddl", PDDL_DIR / "legged" / "u01.pddl",
                                   "--max-horizon", "4", stats=tmp_path / "stats.json")
    assert (unsolvable.status, unsolvable.exit_code, unsolvable.plans) == ("unsolvable", code, []) == \
        ("unsolvable", 10, texts)
    assert unsolvable.statistics["message"] == stats["message"]
    stopped = attachplan.solve(*MANIPULATION, timeout=1e-6)
    assert (stopped.status, stopped.exit_code, stopped.plans) == ("limit", 11, [])
    assert stopped.statistics["status"] == "limit" and list(stopped.statistics)[:len(STATS_KEYS)] == list(STATS_KEYS)
    assert stopped.signal is None  # a limit, not a signal


def test_a_signal_during_solve_is_the_outcomes_signal() -> None:
    """SIGINT while solve runs (sent at its first progress message): a limit as on the command line, and the
    outcome names the signal, so a program that solves in a loop can stop too."""
    import os
    import signal

    sent: list[int] = []

    def interrupt(message: str) -> None:
        if not sent:
            sent.append(signal.SIGINT)
            os.kill(os.getpid(), signal.SIGINT)

    stopped = attachplan.solve(*LEGGED, plans="all", progress=interrupt)
    assert sent and stopped.signal == signal.SIGINT
    assert (stopped.status, stopped.exit_code) == ("limit", 11)
    assert stopped.message.startswith("interrupted by SIGINT") and stopped.statistics["message"] == stopped.message


def test_bad_options_are_usage_errors() -> None:
    cases: list[tuple[dict[str, Any], str]] = [({"plans": 0}, "plans=0"), ({"backend": "nope"}, "backend='nope'"),
                          ({"timeout": -1.0}, "timeout=-1.0"), ({"modes": "pre"}, "state-dependent"),
                          ({"modes": {"nope": "int"}}, "no check 'nope'"), ({"threads": 1000}, "threads=1000")]
    for options, text in cases:
        with pytest.raises(UsageError, match=re.escape(text)) as info:
            attachplan.solve(*LEGGED, **options)
        assert info.value.exit_code == 2
    with pytest.raises(UsageError):
        attachplan.solve(LEGGED[0])


def test_input_errors_carry_their_position(tmp_path: Path) -> None:
    bad = write(tmp_path / "domain.pddl", "(define (domain d)\n  (:predicates (p)\n  (:action a))\n")
    with pytest.raises(PDDLSyntaxError) as syntax:
        attachplan.solve(bad, LEGGED[1])
    assert str(syntax.value).startswith(f"{bad}:3:4: error: ") and syntax.value.exit_code == 2
    assert syntax.value.render().startswith(str(syntax.value) + "\n")
    typed = write(tmp_path / "typed.pddl", LEGGED[1].read_text().replace("(cm-at c3_3)", "(cm-at nowhere)"))
    with pytest.raises(PDDLSemanticError) as semantic:
        attachplan.load_task(LEGGED[0], typed)
    assert LOCATION.match(str(semantic.value)) and str(semantic.value).startswith(str(typed))
    unbound = write(tmp_path / "hop" / "domain.pddl",
                    (HOP / "domain.pddl").read_text().replace("hopchecks:can_hop", "hopchecks:nosuch"))
    with pytest.raises(BindingError) as binding:
        attachplan.solve(unbound, HOP / "p1.pddl")
    assert LOCATION.match(str(binding.value)) and "nosuch" in str(binding.value)


def test_a_failing_check_raises_attachment_failure(tmp_path: Path) -> None:
    domain = write(tmp_path / "domain.pddl", (HOP / "domain.pddl").read_text())
    checks = (HOP / "hopchecks.py").read_text()
    write(tmp_path / "hopchecks.py", checks.replace("def can_hop(world: World, a: str, b: str) -> bool:\n",
                                                    "def can_hop(world: World, a: str, b: str) -> bool:\n"
                                                    "    raise ValueError('boom')\n"))
    for backend in ("asp", "search"):
        with pytest.raises(AttachmentFailure) as info:
            attachplan.solve(domain, HOP / "p1.pddl", backend=backend)
        assert LOCATION.match(str(info.value)) and "raised ValueError: boom" in str(info.value)
        assert info.value.exit_code == 3
    with pytest.raises(AttachmentFailure, match="boom"):
        Checks(domain, HOP / "p1.pddl").call("can-hop", "c0", "c1")


def test_testing_helpers() -> None:
    checks = Checks(*LEGGED)
    assert checks.call("reachable", "lf", "c2_4", "c3_3") is True
    start = checks.initial_state()
    assert checks.call("balanced", state=start) is True
    assert checks.initial_state("balanced") == start  # every fluent predicate is read
    refuted = checks.call("balanced", state=[a for a in start if a[0] != "on-ground"])
    assert isinstance(refuted, Refuted) and not refuted
    assert checks.state("(cm-at c3_3)", ("leg-at", "LF", "c2_4")).atoms("leg-at") == {("lf", "c2_4")}
    for call, text in [(lambda: checks.call("nope"), "no check 'nope'"),
                       (lambda: checks.call("reachable", "lf"), "takes 3 argument(s), not 1"),
                       (lambda: checks.call("reachable", "lf", "c2_4", "x9"), "no object 'x9'"),
                       (lambda: checks.call("balanced"), "give state="),
                       (lambda: checks.call("reachable", "lf", "c2_4", "c3_3", state=start), "is pure")]:
        with pytest.raises(UsageError, match=re.escape(text)):
            call()
    w = world(*LEGGED)
    assert w.objects("leg") == ("lf", "rf", "lh", "rh") and w.problem_path == LEGGED[1]
    s = state("(on-ground lf)", reads={"on-ground"})
    assert ("on-ground", "lf") in s and len(s) == 1


def python_blocks(markdown: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", markdown, re.S | re.M)


def test_docs_python_examples_run(tmp_path: Path) -> None:
    """Every ```python block of docs/api.md, in order, as one script, from a directory where ``pddl/`` holds the
    bundled domains: it runs, and prints nothing but what the examples print (no engine credits banner)."""
    blocks = python_blocks((ROOT / "docs" / "api.md").read_text(encoding="utf-8"))
    assert len(blocks) >= 10 and any("attachplan.solve(" in b for b in blocks)
    assert any("OneshotPlanner" in b for b in blocks) and any("attachplan.testing" in b for b in blocks)
    script = write(tmp_path / "examples.py", "\n\n".join(blocks))
    (tmp_path / "pddl").symlink_to(PDDL_DIR, target_is_directory=True)
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "Credits" not in proc.stdout and "credits" not in proc.stdout.lower()
    lines = proc.stdout.splitlines()
    assert lines[0] == "solved 0 4" and lines[1] == "(lift rh c4_3)", proc.stdout
    assert "2 pddl/legged/no-such-problem.pddl: error: cannot read file" in proc.stdout
    assert "2 error: threads=1000: must be at most 64 (clingo's limit)" in lines  # the command line's range
