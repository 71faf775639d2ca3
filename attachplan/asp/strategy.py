"""How the asp backend searches over horizons: the ingredients of issue 16, each switchable.

The user-facing option ``--threads`` lives in
:class:`~attachplan.solving.SolveOptions`; a :class:`Strategy` holds the
internal ingredients, so that ``experiments/bench_asp_horizon.py`` can run the
naive linear loop (:data:`NAIVE`, the behaviour before issue 16) against each
ingredient and the default (:data:`DEFAULT`) side by side in one process.
Every strategy returns the same plans; only the work done differs.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

from attachplan.asp.counting import PAIRS_S
from attachplan.asp.satisficing import Schedule


@dataclass(frozen=True)
class Strategy:
    eager_pure: bool = True
    """int, pure checks: evaluate, in one batch per grounded step, every pure
    instance the newly grounded program can rely on, and fix its atom by a
    program-level constraint (instead of one lazy clause per need in search)."""
    probe_pure: bool = True
    """int, pure checks: decide them before grounding (attachplan/asp/probe.py): per step, a
    probe part lists the instances the step can rely on, they are evaluated in one batch and
    the true ones added as facts, so gringo grounds the step as at ``pre`` (overrides
    ``eager_pure`` for those checks)."""
    lower_bound: bool = True
    """Start the horizon loop at the relaxed plan-length bound (bounds.py)
    instead of 0; the horizons below are proven empty without being solved."""
    earliest: bool = True
    """Add earliest-time constraints: an action cannot occur, a fluent cannot
    become true, before its relaxed level (bounds.py)."""
    symmetry: bool = False
    """Sequential plans: prove horizons empty with adjacent independent actions in a canonical order
    (symmetry.py), switched off at the first satisfiable horizon.  Off by default: measured, it adds
    10^5-10^6 clauses and no fewer conflicts (docs/asp-scaling.md §4)."""
    invariants: bool = True
    """Add the at-most-one groups that groups.py proves as constraints on every state (invariants.py)."""
    distance: bool = False
    """Goal-distance constraints from the transition graphs of the proven groups (distance.py): at
    horizon H a value whose distance to the goal exceeds the steps left cannot hold, and (sequential) the
    distances of variables no action changes together add up; horizons below the initial state's bound
    are refuted without solving.  Off by default: sound; measured, it moves elevators p01 under 60 s
    (IPC coverage 18/25 instead of 17/25) but costs 0.1-0.6 s on legged, where its bound is the relaxed
    one, and shortens the proofs near H* nowhere else (docs/asp-scaling.md §5)."""
    distance_parts: str = "latest,sum"
    """Which per-state distance constraints ``distance`` adds: ``latest`` (one value too far), ``sum`` (the
    additive one, sequential plans only); the bound at t = 0 is used either way."""
    project_params: bool = True
    """Drop the action parameters the state determines from the encoding (projection.py: legged's
    ``place ?l ?c ?m``, ?m the CM cell); the plans are the same.  Not combined with ``symmetry`` or
    ``distance``, which read the actions' top-level preconditions."""
    pairs: bool = True
    """Leave out of the encoding the ground actions whose precondition pairs the values of two state
    variables that are never true together (pairs.py: manipulation's arm ends, always on adjacent cells);
    the plans are the same."""
    counting_bound: bool = True
    """Sequential shortest plans, every check at pre: the operator-counting lower bound (counting.py: state
    equation, LM-cut landmarks and those of pairs of facts in an integer program, checks optimistic),
    computed beside the loop; the
    horizons below it are skipped, and a solve call proving one of them empty is stopped when it arrives.
    Not with a check at int or a post level: the bound then ignores that check and, measured on legged
    (1-7 against H* 11-25) and manipulation (grounding and the program: 10-30 s), does not pay."""
    counting_after: float = 1.0
    """Seconds the loop runs alone before the counting bound is computed (in a thread): importing SciPy alone
    takes most of a second, which the many tasks solved within one never pay."""
    counting_probe_s: float = 5.0
    """With one plan wanted, when the counting bound L refuted a horizon the loop had reached: at most this
    many seconds (and a tenth of the time left) of ``--satisficing``'s search at horizon L.  A feasible plan
    of L actions is then a shortest plan, and the loop stops (childsnack p01: L = H* = 21, which the loop's
    own search at 21 does not reach in 60 s).  A longer plan is clasp's first guess at the horizon of its
    length, as SymK's is.  0: no probe."""
    counting_pairs_s: float = PAIRS_S
    """Seconds the counting bound may spend on the landmarks of pairs of facts (h2.py; fridge p01: 70
    without, 120 = H* with them, in 0.15 s).  0: without them."""
    counting_wait: bool = False
    """Wait for the counting bound before the first horizon (tests and benchmarks of the bound itself)."""
    length_oracle: bool = True
    """Sequential shortest plans: run SymK's optimal search on the task with every check optimistic beside the
    horizon loop (oracle.py); its plan length is a lower bound on H*, so the horizons below it are skipped,
    and a solve call proving one of them empty is stopped when the bound arrives.  The plans are the same."""
    length_oracle_after: float = 2.0
    """Seconds the loop runs alone before the oracle starts.  SymK competes with the loop for this machine's
    two cores (legged p14, where its bound is useless: 2.2 s alone, 4.0 s with the oracle started after 1 s),
    so the many tasks the loop solves within seconds never pay for it (docs/asp-scaling.md)."""
    length_oracle_after_checked: float = 20.0
    """The same when a check is not at pre: the bound then ignores that check and can be far below H* (legged:
    1-7 against 11-25), where SymK only slows the loop (legged p18: 11.5 s with it after 2 s, under 10 s
    without); manipulation's is H*, and its long runs still get it (p16: horizons 18 and 19 skipped)."""
    length_oracle_hint: bool = True
    """With one plan wanted, at the horizon of SymK's plan length, clasp decides that plan's actions first
    (clasp's domain heuristic; backend.py, ``_Session.hint``).  Without checks the plan is feasible and clasp's
    first model; with checks clasp's propagation and the checks decide.  The plans are the same (it changes no
    rule); what it buys is the search at H*, which no bound shortens (docs/asp-scaling.md §4).  Not with more
    plans wanted: the enumeration was slower with it (transport p01, all plans)."""
    length_oracle_wait: bool = False
    """Wait for the oracle's answer before the first horizon (tests and benchmarks of the bound itself)."""
    clasp: tuple[str, ...] = ()
    """Extra clingo command-line options (configuration experiments).  ``--configuration=jumpy`` needs
    fewer conflicts in every emptiness proof measured but enumerates all plans at H* ~13x slower on
    legged p01, so it is not the default (docs/asp-scaling.md §4)."""
    clingo_stats: bool = False
    """Run clingo with ``--stats`` and keep its per-horizon figures in ``extra``."""
    planning_heuristic: str = ""
    """The shortest loop (not ``--satisficing``, whose heuristic is :attr:`Schedule.heuristic`): a variant
    of Rintanen's planning heuristic (attachplan/asp/planning_heuristic.py: ``first`` or ``random``) as
    clasp's decision heuristic; '' off.  It only orders decisions, so the plan sets are the same."""
    satisficing: Schedule = field(default_factory=Schedule)
    """``--satisficing``: the schedule of horizons, the solver heuristic and the plan's post-processing
    (attachplan/asp/satisficing.py; docs/satisficing.md)."""

    def with_(self, **changes: Any) -> Strategy:
        return replace(self, **changes)


DEFAULT = Strategy()
EAGER = DEFAULT.with_(probe_pure=False)
"""The default before the probe: pure int instances evaluated after each grounding call (docs/asp-scaling.md §2)."""
NAIVE = Strategy(eager_pure=False, probe_pure=False, lower_bound=False, earliest=False, symmetry=False,
                 invariants=False, distance=False, project_params=False,
                 pairs=False, length_oracle=False, counting_bound=False)
"""The linear loop from horizon 0 with lazily evaluated pure checks (before issue 16)."""
