"""Peer planners run side by side with attachplan in the same campaign.

Each peer is a runner script ``python -m experiments.peers.<module> DOMAIN
PROBLEM --plans 1|all --max-plans N --timeout S --stats FILE`` that writes a
docs/statistics.md-shaped statistics file (the fields it can measure) and exits like
``attachplan solve`` (0 solved, 10 unsolvable, 11 limit, 12 skipped: the peer
is not installed or cannot run this instance, with the reason on stderr).

======== ===================================================== ==================
peer     what                                                  compared with
======== ===================================================== ==================
hexlite  HEX encoding of legged locomotion; external atoms call asp INT (the
         domains/legged.py (the paper's dlvhex approach)       paper's INT was
                                                               dlvhex)
up-if    unified-planning's InterpretedFunctionsPlanner, the   search REPL
         checks as InterpretedFunctions (pure checks only)
fd-oracle Fast Downward (first) / SymK (all) on ``attachplan    search INT, asp INT
         compile --to pddl --mode pre`` output; precomputation
         excluded (pure checks only)
======== ===================================================== ==================

Install the optional peers with (hexlite pins an old clingo; ``--no-deps``
keeps clingo 5.8)::

    pip install --no-deps hexlite==1.4.1 ply
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from experiments.campaign.grid import RunSpec
    from experiments.campaign.runner import Limits

INSTALL_HINT = "pip install --no-deps hexlite==1.4.1 ply"


@dataclass(frozen=True)
class Peer:
    """A peer planner: its runner module and what it is compared with."""

    name: str
    module: str
    compare_to: str
    """Comma-separated ``method/backend`` of the attachplan runs it is compared with."""
    requires: tuple[str, ...] = ()
    """Python modules the peer needs (missing: the peer is skipped with a message)."""
    domains: tuple[str, ...] | None = None
    """Domains the peer has an encoding for (None: any)."""
    pure_only: bool = False
    """Whether the peer cannot express state-dependent checks."""
    probe: str | None = None
    """``module:function`` returning why the peer cannot run at all (None: it can)."""
    wall_factor: float = 1.0
    """Wall-clock allowance in time limits: fd-oracle gets one limit for compiling and one for planning."""

    def missing(self) -> list[str]:
        return [m for m in self.requires if importlib.util.find_spec(m) is None]

    def probe_reason(self) -> str | None:
        if self.probe is None:
            return None
        module, _, func = self.probe.partition(":")
        reason: str | None = getattr(importlib.import_module(module), func)()
        return reason

    def unsupported(self, domain: str, kinds: Mapping[str, bool]) -> str | None:
        """Why the peer cannot run on a domain (None: it can)."""
        gone = self.missing()
        if gone:
            return f"not installed (missing {', '.join(gone)}; install with: {INSTALL_HINT})"
        why = self.probe_reason()
        if why:
            return why
        if self.domains is not None and domain not in self.domains:
            return f"it has an encoding only for {', '.join(self.domains)}"
        if self.pure_only and any(kinds.values()):
            dep = ", ".join(sorted(c for c, d in kinds.items() if d))
            return f"it cannot express state-dependent checks ({dep})"
        return None

    def command(self, spec: RunSpec, limits: Limits, stats_path: Path) -> list[str]:
        cmd = [sys.executable, "-m", self.module, spec.domain_file, spec.problem_file,
               "--plans", "all" if spec.plan_mode == "all" else "1", "--max-plans", str(limits.max_plans),
               "--timeout", f"{limits.timeout_s:g}", "--stats", str(stats_path)]
        return cmd


PEERS: dict[str, Peer] = {
    "hexlite": Peer("hexlite", "experiments.peers.hexlite_peer", "int/asp", requires=("hexlite", "dlvhex"),
                    domains=("legged",)),
    "up-if": Peer("up-if", "experiments.peers.up_if", "repl/search", requires=("unified_planning",),
                  probe="experiments.peers.up_if:probe"),
    "fd-oracle": Peer("fd-oracle", "experiments.peers.fd_oracle", "int/search,int/asp",
                      requires=("up_fast_downward", "up_symk"), pure_only=True, wall_factor=2.0),
}
