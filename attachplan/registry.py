"""The backends attachplan can plan with: one entry each, read by the command line and the tests.

A backend is a package with a ``solve(task, kb, options, progress,
deadline) -> SolveResult`` function (:data:`attachplan.solving.Backend`); its
entry here declares what it can do, so that the CLI's choices, refusals and
hints, ``compile --to`` and the cross-backend tests follow from the table
instead of from backend names written into them.  Modules are named, not
imported: a backend's dependencies are loaded only when it is used (the asp
backend never pays for unified-planning's import, and vice versa).
Adding a backend is one package and one entry (docs/architecture.md).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Capabilities:
    """What a backend offers; an option that needs a capability the backend lacks is bad usage (exit 2)."""

    shortest: bool
    """Its first plan is a shortest one (fewest steps) without being asked."""
    optimal_option: bool
    """``--optimal`` asks it for a shortest (and, with action costs, cheapest) first plan."""
    parallel: bool
    """``--parallel``: ∀-step parallel plans."""
    all_plans: bool
    """``--plans all``: every feasible plan of the shortest feasible length."""
    engines: bool
    """``--engine NAME`` picks the unified-planning engine it hands classical problems to."""
    threads: bool
    """``--threads N``: parallel solving."""
    scales: bool
    """Fit for real problems (the experiments' grid); False for an exhaustive reference."""
    satisficing_option: bool = False
    """``--satisficing`` asks it for a first feasible plan of any length, found fast (docs/satisficing.md)."""
    repl_batch: int = 1
    """The default of ``--repl-batch``: repl candidates checked per solver call before learning (0: every
    candidate of the call; see :mod:`attachplan.driver`)."""


@dataclass(frozen=True)
class Compiler:
    """What ``attachplan compile --to NAME`` prints: the problem as a backend plans on it."""

    name: str
    """The ``--to`` name."""
    target: str
    """``module:function``, ``function(task, kb, options) -> str``."""
    what: str
    filename: str
    """The file written under ``compile --out DIR``."""


@dataclass(frozen=True)
class BackendInfo:
    name: str
    solve: str
    """``module:function`` of the backend's solve function."""
    summary: str
    capabilities: Capabilities
    compiler: Compiler | None = None
    default_engine: str | None = None
    """With ``engines``: the engine classical problems go to when ``--engine`` names none."""


BACKENDS: dict[str, BackendInfo] = {
    b.name: b
    for b in (
        BackendInfo(
            "asp",
            "attachplan.asp.backend:solve",
            "clingo, incremental over the plan length",
            Capabilities(shortest=True, optimal_option=False, parallel=True, all_plans=True, engines=False,
                         threads=True, scales=True, satisficing_option=True),
            Compiler("asp", "attachplan.asp.compile:compile_text", "the asp backend's compiler", "program.lp"),
        ),
        BackendInfo(
            "search",
            "attachplan.search.backend:solve",
            "unified-planning engines (Fast Downward, SymK) and attachplan's lazy forward search",
            Capabilities(shortest=False, optimal_option=True, parallel=False, all_plans=True, engines=True,
                         threads=False, scales=True, repl_batch=0),
            Compiler("up", "attachplan.search.up_compile:compile_text", "the unified-planning compiler", "problem.up"),
            default_engine="fast-downward",
        ),
        BackendInfo(
            "reference",
            "attachplan.reference.backend:solve",
            "exhaustive breadth-first enumeration over the ground task: small problems, exact answers",
            Capabilities(shortest=True, optimal_option=False, parallel=False, all_plans=True, engines=False,
                         threads=False, scales=False, repl_batch=0),
        ),
    )
}
"""Every backend, by name; the first is the default."""

DEFAULT_BACKEND = next(iter(BACKENDS))


def backend_info(name: str) -> BackendInfo:
    return BACKENDS[name]


def compilers() -> dict[str, Compiler]:
    """``compile --to`` targets provided by backends (``pddl`` is the CLI's own)."""
    return {b.compiler.name: b.compiler for b in BACKENDS.values() if b.compiler is not None}


def with_capability(flag: str) -> list[str]:
    """Names of the backends whose :class:`Capabilities` has ``flag`` set."""
    return [name for name, b in BACKENDS.items() if getattr(b.capabilities, flag)]
