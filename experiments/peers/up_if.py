"""Peer ``up-if``: unified-planning's ``InterpretedFunctionsPlanner`` against the search backend's REPL.

The checks become UP ``InterpretedFunction``s (compiled by
:func:`attachplan.search.up_compile.compile_task` with ``interpreted=...``; a
state-dependent check gets its read atoms as boolean arguments), evaluated
through attachplan's knowledge base, and UP's meta-engine
``interpreted_functions_planning[fast-downward]`` plans optimistically,
validates, learns the failed point values and plans again -- the algorithm of
attachplan's ``repl`` on the search backend, implemented by UP.

unified-planning 1.3.0 (the release this project pins) has no
``InterpretedFunction``; UP's development releases on PyPI do.  Install one
*beside* the project's environment (nothing in the venv changes)::

    pip install --no-deps --target experiments/results/up-dev "unified-planning==1.3.0.558.dev1" pddl

This runner puts that directory (or ``$ATTACHPLAN_UP_DEV``) first on its own
``sys.path``; without it the peer is skipped with this message.  The
meta-engine is one-shot: ``--plans all`` is skipped.  Every plan it returns is
re-validated with attachplan's semantics and the real checks.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Any

from experiments.peers.common import EXIT_LIMIT, EXIT_OK, EXIT_UNSOLVABLE, PeerArgs, Skip, run_peer

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_DEV = ROOT / "experiments" / "results" / "up-dev"
INSTALL = 'pip install --no-deps --target experiments/results/up-dev "unified-planning==1.3.0.558.dev1" pddl'
ENGINE = "interpreted_functions_planning[fast-downward]"


def dev_dir() -> Path | None:
    """The directory holding a unified-planning with InterpretedFunctions, if any."""
    given = os.environ.get("ATTACHPLAN_UP_DEV")
    for d in ([Path(given)] if given else []) + [DEFAULT_DEV]:
        if (d / "unified_planning" / "model" / "interpreted_function.py").is_file():
            return d
    return None


def probe() -> str | None:
    """Why the peer cannot run (None: a unified-planning with InterpretedFunctions is available)."""
    if dev_dir() is not None:
        return None
    try:
        import importlib.util

        spec = importlib.util.find_spec("unified_planning")
    except ImportError:
        spec = None
    if spec is not None and spec.origin:
        if (Path(spec.origin).parent / "model" / "interpreted_function.py").is_file():
            return None
    return ("the installed unified-planning has no InterpretedFunction (1.3.0 has none; a development release "
            f"does): {INSTALL}")


def body(args: PeerArgs, stats: dict[str, Any]) -> int:
    if args.all_plans:
        raise Skip("UP's InterpretedFunctionsPlanner is one-shot: there is no all-plans mode to compare")
    why = probe()
    if why:
        raise Skip(why)
    from attachplan.attachments import KnowledgeBase, bind_checks
    from attachplan.checker import load_task
    from attachplan.semantics import Semantics

    task = load_task(args.domain, args.problem)
    kb = KnowledgeBase(task, bind_checks(task))
    import unified_planning.shortcuts as ups

    from attachplan.search.backend import fast_plan_parsing
    from attachplan.search.up_compile import compile_task, up_environment

    up_environment()
    stats["domain"], stats["instance"] = task.domain.name, task.problem.name
    stats["modes"] = {c: "repl" for c in task.checks}
    stats["versions"]["unified-planning (peer)"] = getattr(sys.modules["unified_planning"], "__version__", "?")
    start = time.monotonic()
    compiled = compile_task(task, kb, interpreted=list(task.checks), metric=None)
    with ups.OneshotPlanner(name=ENGINE) as planner:
        fast_plan_parsing(getattr(planner, "engine", planner))
        result = planner.solve(compiled.problem, timeout=max(1.0, args.remaining()))
    elapsed = time.monotonic() - start
    stats["time_total_s"] = round(elapsed, 6)
    if any(st["calls"] for st in kb.stats_dict().values()):
        stats["checks"] = kb.stats_dict()
    name = result.status.name
    if result.plan is None:
        if "UNSOLVABLE" in name:
            return EXIT_UNSOLVABLE
        if "TIMEOUT" in name or "MEMOUT" in name:
            return EXIT_LIMIT
        raise RuntimeError(f"{ENGINE} returned {name}")
    plan = compiled.plan_back(result.plan)
    check_kb = KnowledgeBase(task, bind_checks(task))
    sim = Semantics(task).simulate(plan, lambda n, a, s: check_kb.holds(n, a, s))
    if sim.failure is not None:
        raise RuntimeError(f"{ENGINE} returned an infeasible plan: {sim.failure.message}")
    stats["time_first_s"] = round(elapsed, 6)
    stats["plans_found"] = 1
    stats["horizon"] = len(plan.actions)
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    dev = dev_dir()
    if dev is not None and str(dev) not in sys.path:
        sys.path.insert(0, str(dev))
    return run_peer(argv, "up-if", body)


if __name__ == "__main__":
    sys.exit(main())
