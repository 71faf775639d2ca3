"""What a run's record says about how it ended: finished, stopped by a limit, counted.

One place for these facts: the tables, the plots and the censoring ladders
(:mod:`experiments.campaign.schedule`) all classify records through here.
"""

from __future__ import annotations

from typing import Any

from experiments.campaign.store import Record

LIMIT_OUTCOMES = ("timeout", "memout", "censored")
"""Runs stopped by a limit; ``censored`` runs were not started because their ladder
(same domain, method, backend and plan mode, easier instances) hit the limit twice
in a row, and count as stopped by it."""
FINISHED = ("solved", "unsolvable")


def stats_of(rec: Record) -> dict[str, Any]:
    s = rec.get("stats")
    return s if isinstance(s, dict) else {}


def partial_all(rec: Record) -> bool:
    """An all-plans run that exited 0 but only because the time limit ended its enumeration.

    docs/cli.md gives exit 11 only for a limit *before the first plan*; a backend
    that is stopped later returns the plans it has.  Such a run has not found
    every plan: it counts as stopped by the limit.
    """
    if rec.get("plan_mode") != "all" or rec.get("outcome") != "solved":
        return False
    t = stats_of(rec).get("time_total_s")
    limit = rec.get("limits", {}).get("timeout_s")
    return isinstance(t, (int, float)) and isinstance(limit, (int, float)) and t >= 0.98 * limit


def limited(rec: Record) -> bool:
    """Whether a limit (time or memory) stopped the run."""
    return rec.get("outcome") in LIMIT_OUTCOMES or partial_all(rec)


def finished(rec: Record) -> bool:
    """Whether the run ran to completion (solved or proven unsolvable, not cut by a limit)."""
    return rec.get("outcome") in FINISHED and not partial_all(rec)


def counted(rec: Record) -> bool:
    """Whether the run enters averages: it finished or was stopped by a limit."""
    return rec.get("outcome") in FINISHED or limited(rec)
