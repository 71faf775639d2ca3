"""Peer ``up-if``: unified-planning's ``InterpretedFunctionsPlanner`` against the search backend's REPL.

The intended comparison: the checks as UP ``InterpretedFunction``s (Python
callables UP evaluates on ground arguments) and UP's meta-engine
``InterpretedFunctionsPlanner`` (plan optimistically, validate, learn the
point values that failed, plan again) -- the same algorithm as attachplan's
``repl`` on the search backend.

unified-planning 1.3.0, the newest release on PyPI and the one this project
pins, has neither ``InterpretedFunction`` nor ``InterpretedFunctionsPlanner``
(they exist only on UP's development branch).  This runner therefore probes
for the API and, when it is absent, exits 12 ("skipped") with that reason; the
campaign's grid does the same probe up front and leaves the peer out with a
note.  No substitute is measured in its place: a hand-written
"interpreted-functions" loop would just be attachplan's own repl again.
"""

from __future__ import annotations

import sys
from typing import Any

from experiments.peers.common import PeerArgs, Skip, run_peer


def probe() -> str | None:
    """Why the peer cannot run (None: the API is there)."""
    try:
        import unified_planning
        import unified_planning.model as upm
    except ImportError:
        return "unified-planning is not installed"
    version = getattr(unified_planning, "__version__", "?")
    if not hasattr(upm, "InterpretedFunction"):
        return (f"unified-planning {version} has no InterpretedFunction / InterpretedFunctionsPlanner "
                "(only UP's development branch has them)")
    return (f"unified-planning {version} has InterpretedFunction, but this runner has not been written against "
            "that API yet")


def body(args: PeerArgs, stats: dict[str, Any]) -> int:
    reason = probe()
    raise Skip(reason or "unavailable")


def main(argv: list[str] | None = None) -> int:
    return run_peer(argv, "up-if", body)


if __name__ == "__main__":
    sys.exit(main())
