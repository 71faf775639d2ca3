"""Binding ``:python "MODULE:FUNCTION"`` to registered checks, and run-time check failures.

docs/language.md#the-attachments-extension: the module is looked up in --attachments directories, then
$ATTACHPLAN_PATH, the domain's directory, the bundled domains/ directory, then
sys.path; only functions registered with ``@attachplan.check`` may be bound;
a failed binding names the check, module, function and every directory
searched (exit 2).  docs/api.md: a check that raises or returns a non-bool stops
the run naming the check and its arguments (exit 3).
"""

from __future__ import annotations

import os
import uuid
from pathlib import Path

import pytest
from conftest import RunCli, write

from attachplan import attachments
from attachplan.attachments import KnowledgeBase, bind_checks
from attachplan.checker import load_domain, load_task
from attachplan.errors import AttachmentFailure, BindingError

DOMAIN = """\
(define (domain b)
  (:requirements :typing :attachments)
  (:types cell)
  (:predicates (at ?c - cell) (next ?a ?b - cell))
  (:attachments (:check (ok ?a ?b - cell) :python "%(module)s:%(function)s"))
  (:action go
    :parameters (?a ?b - cell)
    :precondition (and (at ?a) (next ?a ?b) (ok ?a ?b))
    :effect (and (not (at ?a)) (at ?b))))
"""

PROBLEM = """\
(define (problem b1) (:domain b)
  (:objects c1 c2 c3 - cell)
  (:init (at c1) (next c1 c2) (next c2 c3))
  (:goal (at c3)))
"""

TAGGED = """\
from attachplan import check

WHERE = %(where)r


@check
def ok(world, a, b):
    return True
"""


def _module() -> str:
    """A module name no other test (or sys.modules) has seen."""
    return "chk_" + uuid.uuid4().hex[:10]


def _domain(directory: Path, module: str, function: str = "ok") -> Path:
    write(directory / "problem.pddl", PROBLEM)
    return write(directory / "domain.pddl", DOMAIN % {"module": module, "function": function})


def _where(domain: Path, extra: list[str]) -> str:
    functions = bind_checks(load_domain(domain), extra)
    module = __import__("sys").modules[functions["ok"].func.__module__]
    return str(module.WHERE)


def test_search_order(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """--attachments before ATTACHPLAN_PATH before the domain dir before domains/ before sys.path."""
    name = _module()
    dirs = {k: tmp_path / k for k in ("attach", "envpath", "domaindir", "bundled", "syspath")}
    for key, d in dirs.items():
        write(d / f"{name}.py", TAGGED % {"where": key})
    domain = _domain(dirs["domaindir"], name)
    monkeypatch.setattr(attachments, "BUNDLED_DOMAINS", dirs["bundled"])
    monkeypatch.setenv("ATTACHPLAN_PATH", os.pathsep.join([str(tmp_path / "empty"), str(dirs["envpath"])]))
    monkeypatch.syspath_prepend(str(dirs["syspath"]))

    assert _where(domain, [str(dirs["attach"])]) == "attach"
    assert _where(domain, []) == "envpath"
    monkeypatch.delenv("ATTACHPLAN_PATH")
    assert _where(domain, []) == "domaindir"
    (dirs["domaindir"] / f"{name}.py").unlink()
    assert _where(domain, []) == "bundled"
    (dirs["bundled"] / f"{name}.py").unlink()
    assert _where(domain, []) == "syspath"


def test_search_order_dotted_module(tmp_path: Path) -> None:
    """A dotted module name is a package path below the searched directory."""
    write(tmp_path / "lib" / "pkg" / "__init__.py", "")
    write(tmp_path / "lib" / "pkg" / "inner.py", TAGGED % {"where": "package"})
    name = _module()
    (tmp_path / "lib" / "pkg").rename(tmp_path / "lib" / name)
    domain = _domain(tmp_path, f"{name}.inner")
    assert _where(domain, [str(tmp_path / "lib")]) == "package"


def test_unregistered_function_refused(tmp_path: Path, run_cli: RunCli) -> None:
    name = _module()
    write(tmp_path / f"{name}.py", "def ok(world, a, b):\n    return True\n")
    domain = _domain(tmp_path, name)
    with pytest.raises(BindingError) as info:
        bind_checks(load_domain(domain))
    assert f"'{name}:ok' is not registered with @attachplan.check" in info.value.message
    result = run_cli("check", domain)
    assert result.code == 2
    column = domain.read_text().splitlines()[4].index('"') + 1  # the caret is on the :python string
    assert result.err.startswith(f"{domain}:5:{column}: error: check 'ok': '{name}:ok' is not registered")
    assert "Traceback" not in result.err


def test_missing_module_lists_directories(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, run_cli: RunCli) -> None:
    extra, env = tmp_path / "extra", tmp_path / "env"
    monkeypatch.setenv("ATTACHPLAN_PATH", str(env))
    name = _module()
    domain = _domain(tmp_path / "dom", name)
    result = run_cli("check", domain, "--attachments", extra)
    assert result.code == 2
    first = result.err.splitlines()[0]
    assert first.startswith(f"{domain}:5:")
    assert f"check 'ok': module '{name}' not found (function 'ok')" in first
    searched = first.split("searched: ")[1]
    expected = [str(extra), str(env), str((tmp_path / "dom").resolve()), str(attachments.BUNDLED_DOMAINS)]
    assert searched == ", ".join(expected) + ", then sys.path"


def test_missing_function(tmp_path: Path) -> None:
    name = _module()
    write(tmp_path / f"{name}.py", TAGGED % {"where": "x"})
    domain = _domain(tmp_path, name, function="nope")
    with pytest.raises(BindingError) as info:
        bind_checks(load_domain(domain))
    assert f"module '{name}'" in info.value.message and "has no function 'nope'" in info.value.message
    assert "searched: " in info.value.message


def test_module_that_fails_to_import(tmp_path: Path, run_cli: RunCli) -> None:
    name = _module()
    write(tmp_path / f"{name}.py", TAGGED % {"where": "x"} + "\nraise RuntimeError('broken module')\n")
    domain = _domain(tmp_path, name)
    result = run_cli("check", domain)
    assert result.code == 2
    assert f"importing module '{name}' failed: RuntimeError: broken module" in result.err
    assert "Traceback" not in result.err


FAILING = """\
from attachplan import check


@check
def ok(world, a, b):
    if (a, b) == ("c2", "c3"):
        return %(bad)s
    return True
"""


@pytest.mark.parametrize(
    ("bad", "cause"),
    [("1 / 0", "raised ZeroDivisionError: division by zero"), ("'yes'", "returned str 'yes', not a bool"),
     ("None", "returned NoneType None, not a bool")],
)
def test_failing_check_exit_3(tmp_path: Path, run_cli: RunCli, bad: str, cause: str) -> None:
    """A check that raises or returns a non-bool stops validation with exit 3, naming check and arguments."""
    name = _module()
    write(tmp_path / f"{name}.py", FAILING % {"bad": bad})
    domain = _domain(tmp_path, name)
    plan = write(tmp_path / "plan", "(go c1 c2)\n(go c2 c3)\n")
    result = run_cli("validate", domain, tmp_path / "problem.pddl", plan)
    assert result.code == 3
    assert f"check (ok c2 c3) {cause}" in result.err
    assert "Traceback" not in result.err

    task = load_task(domain, tmp_path / "problem.pddl")
    kb = KnowledgeBase(task, bind_checks(task))
    assert kb.holds("ok", ("c1", "c2")) is True
    with pytest.raises(AttachmentFailure) as info:
        kb.holds("ok", ("c2", "c3"))
    assert info.value.exit_code == 3


def test_numpy_bool_is_a_bool(tmp_path: Path, run_cli: RunCli) -> None:
    name = _module()
    write(tmp_path / f"{name}.py", FAILING.replace("import check", "import check\nimport numpy") % {
        "bad": "numpy.bool_(True)"})
    domain = _domain(tmp_path, name)
    plan = write(tmp_path / "plan", "(go c1 c2)\n(go c2 c3)\n")
    assert run_cli("validate", domain, tmp_path / "problem.pddl", plan).code == 0


STATEFUL_DOMAIN = """\
(define (domain s)
  (:requirements :typing :attachments)
  (:types cell)
  (:predicates (at ?c - cell) (visited ?c - cell) (next ?a ?b - cell))
  (:attachments (:check (fine) :reads (at) :python "%(module)s:fine"))
  (:constraints (always (fine)))
  (:action go
    :parameters (?a ?b - cell)
    :precondition (and (at ?a) (next ?a ?b))
    :effect (and (not (at ?a)) (at ?b) (visited ?b))))
"""

STATEFUL = """\
from attachplan import check


@check
def fine(world, *, state):
    return %(body)s
"""


@pytest.mark.parametrize(
    "body", ['len(state.atoms("visited")) < 5', '("visited", "c2") not in state'], ids=["atoms", "contains"]
)
@pytest.mark.parametrize("command", ["solve", "validate"])
def test_undeclared_read_exit_3(tmp_path: Path, run_cli: RunCli, body: str, command: str) -> None:
    """A check that asks its state for a predicate outside :reads stops the run, naming check, predicate and fix."""
    name = _module()
    write(tmp_path / f"{name}.py", STATEFUL % {"body": body})
    domain = write(tmp_path / "domain.pddl", STATEFUL_DOMAIN % {"module": name})
    problem = write(tmp_path / "problem.pddl", PROBLEM)
    args = [domain, problem] + ([write(tmp_path / "plan", "(go c1 c2)\n(go c2 c3)\n")] if command == "validate" else [])
    result = run_cli(command, *args)
    assert result.code == 3, result.err
    assert "check 'fine' read predicate 'visited', which is not in its :reads (at); " in result.err
    assert "add it to the declaration: :reads (at visited)" in result.err
    assert "Traceback" not in result.err


PLANTED = """\
import pathlib
pathlib.Path(%(flag)r).write_text("imported")
%(body)s
"""


@pytest.mark.parametrize(("body", "message"), [
    ("def ok(world, a, b):\n    return True\n", "is not registered with @attachplan.check"),
    ("def other(world, a, b):\n    return True\n", "has no function 'ok'"),
])
def test_a_module_that_is_no_check_module_is_not_imported(tmp_path: Path, run_cli: RunCli, body: str,
                                                           message: str) -> None:
    """Naming a module whose source shows no @check function refuses it without running its code."""
    name, flag = _module(), tmp_path / "flag"
    write(tmp_path / f"{name}.py", PLANTED % {"flag": str(flag), "body": body})
    domain = _domain(tmp_path, name)
    result = run_cli("check", domain)
    assert result.code == 2 and message in result.err
    assert not flag.exists()


def test_an_installed_module_is_read_before_it_is_imported(tmp_path: Path, run_cli: RunCli,
                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    name, flag = _module(), tmp_path / "flag"
    write(tmp_path / "site" / name / "__init__.py", "raise RuntimeError('package code ran')\n")
    write(tmp_path / "site" / name / "mod.py", PLANTED % {"flag": str(flag), "body": "def ok(w, a, b): pass\n"})
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    domain = _domain(tmp_path / "dom", f"{name}.mod")
    result = run_cli("check", domain)
    assert result.code == 2 and "is not registered with @attachplan.check" in result.err
    assert not flag.exists()


@pytest.mark.parametrize("spec", ["..toychecks:ok", "a/b:ok", "mod:", ":ok", "mod.:ok", "mod:ok-1", "1mod:ok"])
def test_malformed_python_names(tmp_path: Path, run_cli: RunCli, spec: str) -> None:
    module, _, function = spec.partition(":")
    domain = _domain(tmp_path, module, function=function)
    result = run_cli("check", domain)
    assert result.code == 2, result.err
    assert f'must be "MODULE:FUNCTION" with a dotted Python module name (found by name, never by a path) and a ' \
           f'function name, got "{spec}"' in result.err
    assert "Traceback" not in result.err


def test_domain_directory_is_not_left_on_sys_path(tmp_path: Path) -> None:
    """After binding, modules planted beside a domain (say, unified-planning's optional engines) stay unreachable."""
    import sys

    name = _module()
    write(tmp_path / f"{name}.py", TAGGED % {"where": "x"})
    write(tmp_path / "up_pyperplan.py", "raise SystemExit('planted module imported')\n")
    domain = _domain(tmp_path, name)
    bind_checks(load_domain(domain))
    assert str(tmp_path) not in sys.path and str(tmp_path.resolve()) not in sys.path
    import importlib.util

    assert importlib.util.find_spec("up_pyperplan") is None or "up_pyperplan" in sys.modules


PURE_OK = "check 'ok': function '%(module)s:ok' "
STATEFUL_FINE = "check 'fine': function '%(module)s:fine' "
TWO = "must take 3 positional arguments (world and one for each of ?a ?b), but its signature "
SIGNATURE_ERRORS = [
    ("pure", "ok(world, a)", PURE_OK + TWO + "(world, a) takes 2"),
    ("pure", "ok(world, a, b, c)", PURE_OK + TWO + "(world, a, b, c) takes 4"),
    ("pure", "ok(world, a, b, c, *rest)", PURE_OK + TWO + "(world, a, b, c, *rest) takes at least 4"),
    ("pure", "ok(world, a=None)", PURE_OK + TWO + "(world, a=None) takes 1 to 2"),
    ("pure", "ok(world: World, a: str) -> bool", PURE_OK + TWO + "(world, a) takes 2"),
    ("pure", "ok(world, a, b, *, state)", PURE_OK + "has a keyword parameter 'state' (signature (world, a, b, *, "
     "state)), but the check declares no :reads, so it is called without a state; add :reads (PRED ...) to the "
     "declaration or remove the parameter"),
    ("pure", "ok(world, a, b, state=None)", PURE_OK + "has a keyword parameter 'state' (signature (world, a, b, "
     "state=None)), but the check declares no :reads"),
    ("pure", "ok(world, a, b, *, scale)", PURE_OK + "cannot be called with 3 positional arguments (world and one for "
     "each of ?a ?b): its signature (world, a, b, *, scale) refuses it (missing a required argument: 'scale')"),
    ("stateful", "fine(world)", STATEFUL_FINE + "must accept the keyword argument 'state' because the check declares "
     ":reads (at), but its signature (world) has no keyword parameter 'state' (nor **kwargs)"),
    ("stateful", "fine(world, x, *, state)", STATEFUL_FINE + "must take 1 positional argument (world), but its "
     "signature (world, x, *, state) takes 2"),
    ("stateful", "fine(world, *, state, scale)", STATEFUL_FINE + "cannot be called with 1 positional argument (world) "
     "and the keyword argument 'state': its signature (world, *, state, scale) refuses it (missing a required "
     "argument: 'scale')"),
]
SIGNATURES_THAT_FIT = [
    ("pure", "ok(world, a, b)"), ("pure", "ok(world, *args)"), ("pure", "ok(world, a, *rest)"),
    ("pure", "ok(world, a, b, c=0)"), ("pure", "ok(world, a, b, **kwargs)"), ("pure", "ok(world, /, a, b)"),
    ("stateful", "fine(world, *, state)"), ("stateful", "fine(world, state)"), ("stateful", "fine(world, **kwargs)"),
    ("stateful", "fine(world, state=None)"), ("stateful", "fine(*args, **kwargs)"),
]
SIGNED = """\
from attachplan import check, World


@check
def %(signature)s:
    return True
"""


def _signed_domain(tmp_path: Path, kind: str, signature: str) -> tuple[str, Path, Path]:
    name = _module()
    write(tmp_path / f"{name}.py", SIGNED % {"signature": signature})
    problem_text = PROBLEM if kind == "pure" else PROBLEM.replace("(:domain b)", "(:domain s)")
    problem = write(tmp_path / "problem.pddl", problem_text)
    text = (DOMAIN % {"module": name, "function": "ok"}) if kind == "pure" else STATEFUL_DOMAIN % {"module": name}
    return name, write(tmp_path / "domain.pddl", text), problem


@pytest.mark.parametrize(("kind", "signature", "message"), SIGNATURE_ERRORS, ids=[s for _, s, _ in SIGNATURE_ERRORS])
def test_signature_does_not_fit(tmp_path: Path, run_cli: RunCli, kind: str, signature: str, message: str) -> None:
    """A function that cannot be called as its declaration says is a binding error: caret on :python, exit 2."""
    name, domain, problem = _signed_domain(tmp_path, kind, signature)
    message = message % {"module": name}
    with pytest.raises(BindingError) as info:
        bind_checks(load_domain(domain))
    line = domain.read_text().splitlines()[4]
    column = line.index('"') + 1
    assert info.value.span is not None
    assert (info.value.span.file, info.value.span.line, info.value.span.column) == (str(domain), 5, column)
    assert message in info.value.message and info.value.exit_code == 2
    for command in ("check", "solve"):
        result = run_cli(command, domain, problem)
        assert result.code == 2, result.err
        first, source, caret = result.err.splitlines()[:3]
        assert first.startswith(f"{domain}:5:{column}: error: {message}")
        assert source.strip() == line.strip() and len(caret) - len(caret.lstrip()) - 4 == column - 1
        assert "Traceback" not in result.err


@pytest.mark.parametrize(("kind", "signature"), SIGNATURES_THAT_FIT, ids=[s for _, s in SIGNATURES_THAT_FIT])
def test_signature_fits(tmp_path: Path, run_cli: RunCli, kind: str, signature: str) -> None:
    """*args, defaults, **kwargs and a keyword-passable state bind, and the function is then called fine."""
    _, domain, problem = _signed_domain(tmp_path, kind, signature)
    result = run_cli("solve", domain, problem)
    assert result.code == 0 and "error" not in result.err and "warning" not in result.err, result.err
    assert "(go c2 c3)" in result.out


def test_signature_that_cannot_be_inspected_passes(tmp_path: Path, run_cli: RunCli) -> None:
    name = _module()
    write(
        tmp_path / f"{name}.py",
        "from attachplan import check\n\n\nclass Opaque:\n    __name__ = 'ok'\n    __signature__ = 'unknown'\n\n"
        "    def __call__(self, world, a, b):\n        return True\n\n\nok = check(Opaque())\n",
    )
    domain = _domain(tmp_path, name)
    with pytest.raises(TypeError):
        __import__("inspect").signature(bind_checks(load_domain(domain))["ok"].func)
    assert run_cli("solve", domain, tmp_path / "problem.pddl").code == 0
