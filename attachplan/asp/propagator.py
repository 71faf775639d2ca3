"""The ``int`` level on clingo: a propagator that evaluates check instances lazily.

The compiled program makes every ``int`` check atom a free choice and marks,
with ``need(X,T,Kind)`` atoms, when a plan relies on instance ``X`` in state
``T``.  The propagator fixes each needed atom to its real value (evaluated
through the knowledge base K):

- **pure** check ``chk(X)``: when a ``need`` atom of X becomes true, X is
  evaluated and, for every ``need`` literal ``n`` of X, the clause
  ``¬n ∨ ±chk(X)`` is added (locked).  Instances already in K are fixed in
  ``init`` with unit clauses, at decision level 0, where they cost nothing —
  the unit-nogood backjump trap of docs/architecture.md#library-notes is avoided by giving run-time
  clauses the ``need`` literal as context.
- **state-dependent** check ``chks(X,T)``: once the read state S at T is
  known and X is needed at T, X is evaluated on S and the clause "read state at T is S
  → chks(X,T) has its value" is added.  A failure is step-independent: the
  same clause is added for every step T' of the horizon, and again for new
  steps in later solves.  With exactly-one/at-most-one groups (see
  :mod:`attachplan.groups`) the clause only needs the group's true atom
  (short nogoods).  S is known when every read atom ``holds(F,T)`` (F of a
  ``:reads`` predicate) is assigned, except that an at-most-one group's
  partition is known as soon as one of its atoms is true (the others are
  false in every model) or its guard is false (so are all its atoms): the
  propagator watches only the true literals of group atoms, and the false
  ones of guards, which spares it the callbacks for the many group atoms set
  false (legged: 96 % of the watched changes).  When the check refuted the state
  (:mod:`attachplan.refutation`), the clause of a false value names only the
  refutation's atoms: "those atoms true (and its absent ones false) at T →
  ¬chks(X,T)", which covers every state containing them.

``check`` (on total assignments) re-runs both rules over every assigned
atom, as a safety net; on a correct run it adds nothing.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import clingo

from attachplan import model as m
from attachplan.asp.names import NameMap
from attachplan.asp.truth import TRUE, reader
from attachplan.attachments import CheckKey, KnowledgeBase, StateKey
from attachplan.errors import AttachplanError
from attachplan.groups import Group
from attachplan.refutation import Nogood

ClauseShortener = Callable[[frozenset[m.GroundAtom], Mapping[m.GroundAtom, int]], list[int]]
"""(true read atoms S, read atom -> literal at T) -> the literals of 'state at T is S'."""


@dataclass
class _Pure:
    name: str
    args: tuple[str, ...]
    chk: int | None
    """Solver literal of chk(X); None if the atom does not exist (it is false)."""
    needs: list[int] = field(default_factory=list)
    early: bool = False
    """Some need atom may be true before search (a fact, or the goal's query)."""


@dataclass
class _StateCheck:
    name: str
    args: tuple[str, ...]
    term: clingo.Symbol
    chks: dict[int, int] = field(default_factory=dict)
    """T -> solver literal of chks(X,T)."""
    needs: dict[int, list[int]] = field(default_factory=dict)
    """T -> need literals."""


@dataclass
class _Group:
    """The state-dependent checks sharing one ``:reads`` set, and their read atoms per step."""

    reads: frozenset[str]
    checks: list[_StateCheck] = field(default_factory=list)
    atoms: dict[int, dict[m.GroundAtom, int]] = field(default_factory=dict)
    """T -> read atom -> solver literal."""
    unassigned: dict[int, int] = field(default_factory=dict)
    """T -> read atoms and group partitions not known at level 0 (the start of every thread's counters)."""
    index: int = 0


_Partition = tuple[int, int, str, tuple[str, ...]]
"""(index of the _Group, T, predicate, fixed arguments): one at-most-one partition at one step."""


@dataclass
class _Thread:
    """What one solver thread has seen and added (clingo: one propagator state per ``thread_id``).

    Clauses added through a thread's ``PropagateControl`` belong to that
    thread's solver, so each thread remembers its own evaluations-turned-clauses.
    """

    unassigned: list[dict[int, int]] = field(default_factory=list)
    """Per group (its index), T -> read atoms and partitions not yet known in this thread's assignment."""
    hits: dict[_Partition, int] = field(default_factory=dict)
    """Partition -> its atoms true plus its guard false (known iff > 0), in this thread's assignment."""
    queue: deque[list[int]] = field(default_factory=deque)
    done_pure: set[int] = field(default_factory=set)
    done_state: set[tuple[int, int, frozenset[m.GroundAtom]]] = field(default_factory=set)
    failed_states: dict[tuple[str, tuple[str, ...], Nogood], None] = field(default_factory=dict)
    """(check, args, nogood) of every false state-dependent value whose clause was added at every step
    (a dict used as an insertion-ordered set: the clauses reach clasp in the same order whatever
    Python's hash seed, so runs are reproducible)."""

    def copy(self) -> _Thread:
        return _Thread(
            [dict(u) for u in self.unassigned], dict(self.hits), deque(self.queue), set(self.done_pure),
            set(self.done_state), dict(self.failed_states),
        )


class CheckPropagator(clingo.Propagator, clingo.Observer):
    """Lazy evaluation of ``int`` checks with clauses fixing their atoms."""

    def __init__(
        self,
        kb: KnowledgeBase,
        names: NameMap,
        checks: frozenset[str],
        shorten: Callable[[frozenset[str]], ClauseShortener] | None = None,
        partitions: Mapping[str, Group] | None = None,
    ):
        self.kb = kb
        self.names = names
        self.checks = checks
        self.shorten = shorten
        self.partitions: Mapping[str, Group] = partitions or {}
        """The proven at-most-one groups (attachplan.groups) by predicate: when read states are known."""
        self.error: AttachplanError | None = None
        self.clauses = 0
        self.horizon = 0
        self.pending: list[tuple[clingo.Symbol, int]] = []
        self.records: dict[clingo.Symbol, _Pure | _StateCheck | None] = {}
        """Program-level records (program atoms; 0 = fact) of every need atom grounded so far."""
        self.needed: set[clingo.Symbol] = set()
        """Check instances some grounded need atom mentions (the current control)."""
        self._pure_atoms: list[tuple[clingo.Symbol, int]] | None = None
        """(instance, program literal) of every pure int check atom, read once after base is grounded."""
        self.resolved: dict[clingo.Symbol, bool] = {}
        """Pure instances fixed in the program by :meth:`resolve_pure` (the current control)."""
        self.seconds: dict[str, float] = {"init": 0.0, "propagate": 0.0, "check": 0.0}
        self.calls: dict[str, int] = {"init": 0, "propagate": 0, "check": 0}
        self.changes = 0
        """Watched literals passed to ``propagate`` so far (what the watches cost in callbacks)."""
        self._local = threading.local()
        """``th``: the :class:`_Thread` of the solver thread running the current callback."""
        self._kb_lock = threading.Lock()
        self._reset()

    @property
    def th(self) -> _Thread:
        return self._local.th

    def _enter(self, thread_id: int) -> None:
        self._local.th = self.threads[thread_id]

    def timing(self) -> dict[str, float]:
        """Seconds spent in and calls of the callbacks so far (for the profile)."""
        out = {f"{k}_s": round(v, 4) for k, v in self.seconds.items()}
        out.update({f"{k}_calls": float(v) for k, v in self.calls.items()})
        out["propagate_changes"] = float(self.changes)
        return out

    def _timed(self, what: str, started: float) -> None:
        self.seconds[what] += time.perf_counter() - started
        self.calls[what] += 1

    def reset_program(self) -> None:
        """Forget the program-level records (a new control is being built)."""
        self.pending.clear()
        self.records.clear()
        self.resolved.clear()
        self.needed.clear()
        self._pure_atoms = None

    def unneeded_false(self, ctl: clingo.Control) -> list[int]:
        """Assumptions for one solve call: every pure int atom no grounded ``need`` atom mentions is false.

        A check atom that no need atom of the grounded program mentions cannot
        matter to any plan of this horizon (the compiled program grounds a need
        atom wherever a rule relies on the atom), so fixing it is sound; left
        free, clasp would decide each one for every model it enumerates (tens
        of thousands of choices per plan on legged).  As assumptions, they
        hold for this solve call only: a later horizon that needs the
        instance evaluates it.
        """
        if self._pure_atoms is None:
            pure = {self.names.asp(c) for c in self.checks if self.kb.task.checks[c].reads is None}
            self._pure_atoms = []
            for atom in ctl.symbolic_atoms.by_signature("chk", 1):
                x = atom.symbol.arguments[0]
                if x.name in pure and atom.literal != 0:
                    self._pure_atoms.append((x, atom.literal))
        needed = self.needed
        return [-lit for x, lit in self._pure_atoms if x not in needed]

    def resolve_pure(self, ctl: clingo.Control) -> int:
        """Eager int for pure checks: fix, at the program level, every newly grounded pure instance.

        Called after each grounding call, before solving.  Every pure ``int``
        instance that a ``need`` atom grounded since the last call can rely on
        is evaluated — the misses of one check in one ``.batch`` call when the
        check has one (:meth:`KnowledgeBase.evaluate_many`) — and its atom
        ``chk(X)`` is fixed by a constraint of the program (``:- chk(X).`` or
        ``:- not chk(X).``).  A pure value does not depend on the step, so an
        instance is evaluated once per control: its need atoms at later steps
        are dropped.  Instances whose ``chk`` atom does not exist stay lazy
        (the propagator handles them).  Returns the number of constraints added.
        """
        todo: dict[clingo.Symbol, tuple[CheckKey, int]] = {}
        rest: list[tuple[clingo.Symbol, int]] = []
        sa = ctl.symbolic_atoms
        for item in self.pending:
            x = item[0].arguments[0]
            if x in self.resolved or x in todo:
                continue
            name, args = self.names.decode(x)
            if name not in self.checks or self.kb.task.checks[name].reads is not None:
                rest.append(item)
                continue
            chk = _program_literal(sa[clingo.Function("chk", [x])])
            if chk is None or chk == 0:
                rest.append(item)
                continue
            todo[x] = (self.kb.key(name, args), chk)
        self.pending = rest
        if not todo:
            return 0
        items = list(todo.items())
        values = self.kb.evaluate_many([key for _, (key, _) in items])
        with ctl.backend() as backend:
            for (x, (_, chk)), value in zip(items, values):
                backend.add_rule([], [-chk] if value else [chk])
                self.resolved[x] = value
        self.clauses += len(items)
        return len(items)

    def _reset(self) -> None:
        self.pure_by_need: dict[int, list[_Pure]] = {}
        self.pure: list[_Pure] = []
        self.groups: dict[frozenset[str], _Group] = {}
        self.state_by_need: dict[int, list[tuple[_StateCheck, _Group, int]]] = {}
        self.read_events: dict[int, list[tuple[_Group, int, _Partition | None]]] = {}
        """Watched solver literal -> what its becoming true makes known: (group, T, None) a read
        atom at T, (group, T, partition) one hit of that partition."""
        self.threads: list[_Thread] = [_Thread()]
        self._local.th = self.threads[0]

    # ---------------------------------------------------------------- init
    def output_atom(self, symbol: clingo.Symbol, atom: int) -> None:
        """Observer callback: a ``need`` atom was grounded (``atom`` 0: a fact)."""
        if symbol.name == "need":
            self.pending.append((symbol, atom))
            self.needed.add(symbol.arguments[0])

    def _index_pending(self, init: clingo.PropagateInit) -> None:
        """Program-level records of the need atoms grounded since the last solve."""
        sa = init.symbolic_atoms
        goal_kind = clingo.Function("g")
        for sym, atom in self.pending:
            x, t_sym, kind = sym.arguments
            rec = self.records.get(x)
            if rec is None and x not in self.records:
                name, args = self.names.decode(x)
                if name not in self.checks:
                    self.records[x] = None
                    continue
                if self.kb.task.checks[name].reads is None:
                    c = sa[clingo.Function("chk", [x])]
                    rec = _Pure(name, args, _program_literal(c))
                else:
                    rec = _StateCheck(name, args, x)
                self.records[x] = rec
            if rec is None:
                continue
            if isinstance(rec, _Pure):
                rec.needs.append(atom)
                if not rec.early and (atom == 0 or kind == goal_kind):
                    rec.early = True
            else:
                t = t_sym.number
                rec.needs.setdefault(t, []).append(atom)
                if t not in rec.chks:
                    c = sa[clingo.Function("chks", [x, t_sym])]
                    rec.chks[t] = _program_literal(c) or 0
        self.pending.clear()

    def init(self, init: clingo.PropagateInit) -> None:
        started = time.perf_counter()
        try:
            self._init(init)
        finally:
            self._timed("init", started)

    def _init(self, init: clingo.PropagateInit) -> None:
        self._reset()
        self._index_pending(init)
        true_lit = self._true_literal(init)

        def solver(prog: int) -> int:
            return true_lit if prog == 0 else init.solver_literal(prog)

        for rec in self.records.values():
            if rec is None:
                continue
            if isinstance(rec, _Pure):
                p = _Pure(rec.name, rec.args, None if rec.chk is None else solver(rec.chk), early=rec.early)
                p.needs = [solver(n) for n in rec.needs]
                self.pure.append(p)
            else:
                sc = _StateCheck(rec.name, rec.args, rec.term)
                sc.needs = {t: [solver(n) for n in ns] for t, ns in rec.needs.items()}
                sc.chks = {t: solver(c) for t, c in rec.chks.items() if c != 0}
                reads = frozenset(self.kb.task.checks[rec.name].reads or ())
                self.groups.setdefault(reads, _Group(reads)).checks.append(sc)
        for p in self.pure:
            for n in p.needs:
                self.pure_by_need.setdefault(n, []).append(p)
                init.add_watch(n)
        self._init_groups(init)
        self._init_fixed(init)
        base = self.th
        self.threads = [base] + [base.copy() for _ in range(init.number_of_threads - 1)]

    @staticmethod
    def _true_literal(init: clingo.PropagateInit) -> int:
        """A solver literal that is always true (for need atoms that are facts)."""
        lit = init.add_literal()
        init.add_clause([lit])
        return lit

    def _init_groups(self, init: clingo.PropagateInit) -> None:
        if not self.groups:
            return
        preds = {p for g in self.groups.values() for p in g.reads}
        horizon = 0
        hits: dict[_Partition, int] = {}
        for atom in init.symbolic_atoms.by_signature("holds", 2):
            f, t_sym = atom.symbol.arguments
            name = self.names.pddl(f.name)
            if name not in preds:
                continue
            if atom.literal == 0 and not atom.is_fact:
                continue  # simplified away as false (clingo keeps the symbol with literal 0)
            ground = (name, *(self.names.pddl(a.name) for a in f.arguments))
            lit = init.solver_literal(atom.literal)
            t = t_sym.number
            horizon = max(horizon, t)
            for g in self.groups.values():
                if name in g.reads:
                    g.atoms.setdefault(t, {})[ground] = lit
        self.horizon = horizon
        for i, g in enumerate(self.groups.values()):
            g.index = i
            steps = {t for s in g.checks for t in s.needs} | set(g.atoms)
            for t in steps:
                g.unassigned[t] = self._index_reads(g, t, init.assignment, hits)
            for s in g.checks:
                for t, lits in s.needs.items():
                    for n in lits:
                        self.state_by_need.setdefault(n, []).append((s, g, t))
                        init.add_watch(n)
        for lit in self.read_events:
            init.add_watch(lit)
        self.th.unassigned = [dict(g.unassigned) for g in self.groups.values()]
        self.th.hits = hits

    def _index_reads(self, g: _Group, t: int, ass: clingo.Assignment, hits: dict[_Partition, int]) -> int:
        """Index the read atoms of ``g`` at ``t`` (their events, the partitions' hits); the number not known."""
        atoms = g.atoms.get(t, {})
        unknown = 0
        members: dict[_Partition, list[int]] = {}
        for a, lit in atoms.items():
            grp = self.partitions.get(a[0])
            if grp is not None:
                members.setdefault((g.index, t, a[0], grp.partition(a)), []).append(lit)
            elif not ass.is_fixed(lit):
                unknown += 1
                for x in (lit, -lit):
                    self.read_events.setdefault(x, []).append((g, t, None))
        for key, lits in members.items():
            grp = self.partitions[key[2]]
            resolving = list(lits)
            count = 1 if all(ass.is_false(x) for x in lits) else 0
            if grp.guard is not None and grp.guard in g.reads:
                guard = atoms.get((grp.guard, *key[3]))
                if guard is None:
                    count += 1  # no guard atom at t: it is false, and so are the partition's atoms
                else:
                    resolving.append(-guard)
            for x in resolving:
                if ass.is_true(x):
                    count += 1
                elif not ass.is_fixed(x):
                    self.read_events.setdefault(x, []).append((g, t, key))
            hits[key] = count
            if count == 0:
                unknown += 1
        return unknown

    def _init_fixed(self, init: clingo.PropagateInit) -> None:
        """Early evaluation: known instances, and needs already true at level 0."""
        ass = init.assignment
        for p in self.pure:
            key = self.kb.key(p.name, p.args)
            value = self.kb.known(key)
            if value is None and p.early and any(ass.is_true(n) for n in p.needs):
                value = self._evaluate(key)
            if value is None:
                continue
            if p.chk is None:
                if value:
                    for n in p.needs:
                        self._add_init(init, [-n])
            else:
                self._add_init(init, [p.chk if value else -p.chk])
            self.th.done_pure.add(id(p))  # fixed for this whole solve call
        # remembered failures of state-dependent checks: forbid their read state at every step
        for key, value in list(self.kb.results.items()):
            if isinstance(key, StateKey) and key.name in self.checks and not value:
                self.th.failed_states[(key.name, key.args, self.kb.nogood(key, False))] = None
        for g in self.groups.values():
            for s in g.checks:
                for name, args, nogood in self.th.failed_states:
                    if (name, args) == (s.name, s.args):
                        for t in s.needs:
                            clause = self._state_clause(g, s, t, nogood, False)
                            if clause is not None:
                                self._add_init(init, clause)
            for t, count in g.unassigned.items():
                if count == 0:
                    for s in g.checks:
                        if any(ass.is_true(n) for n in s.needs.get(t, ())):
                            key = self.kb.key(s.name, s.args, self._read_state(g, t, ass))
                            value = self._evaluate(key)
                            clause = None if value is None else self._state_clause(
                                g, s, t, self.kb.nogood(key, value), value)
                            if clause is not None:
                                self._add_init(init, clause)

    def _add_init(self, init: clingo.PropagateInit, clause: list[int]) -> None:
        self.clauses += 1
        init.add_clause(clause)

    # ---------------------------------------------------------------- search
    def propagate(self, control: clingo.PropagateControl, changes: Sequence[int]) -> None:
        started = time.perf_counter()
        self._enter(control.thread_id)
        try:
            self._propagate(control, changes)
        finally:
            self._timed("propagate", started)

    def _propagate(self, control: clingo.PropagateControl, changes: Sequence[int]) -> None:
        ass = control.assignment
        complete: list[tuple[_Group, int]] = []
        unassigned, hits = self.th.unassigned, self.th.hits
        self.changes += len(changes)
        for lit in changes:  # counters first, so that an early return leaves them consistent
            for g, t, key in self.read_events.get(lit, ()):
                if key is not None:
                    hits[key] += 1
                    if hits[key] != 1:
                        continue
                counts = unassigned[g.index]
                counts[t] -= 1
                if counts[t] == 0:
                    complete.append((g, t))
        if self.th.queue and not self._flush(control):
            return
        for lit in changes:
            for p in self.pure_by_need.get(lit, ()):
                if not self._fix_pure(control, p):
                    return
            for s, g, t in self.state_by_need.get(lit, ()):
                if unassigned[g.index].get(t, 0) == 0 and not self._fix_state(control, g, s, t, ass):
                    return
        for g, t in complete:
            for s in g.checks:
                if any(ass.is_true(n) for n in s.needs.get(t, ())) and not self._fix_state(control, g, s, t, ass):
                    return

    def undo(self, thread_id: int, assignment: clingo.Assignment, changes: Sequence[int]) -> None:
        th = self.threads[thread_id]
        unassigned, hits = th.unassigned, th.hits
        for lit in changes:
            for g, t, key in self.read_events.get(lit, ()):
                if key is not None:
                    hits[key] -= 1
                    if hits[key] != 0:
                        continue
                unassigned[g.index][t] += 1

    def check(self, control: clingo.PropagateControl) -> None:
        started = time.perf_counter()
        self._enter(control.thread_id)
        try:
            self._check(control)
        finally:
            self._timed("check", started)

    def _check(self, control: clingo.PropagateControl) -> None:
        ass = control.assignment
        if self.th.queue and not self._flush(control):
            return
        for p in self.pure:
            if any(ass.is_true(n) for n in p.needs) and not self._fix_pure(control, p):
                return
        for g in self.groups.values():
            for s in g.checks:
                for t, lits in s.needs.items():
                    if any(ass.is_true(n) for n in lits) and not self._fix_state(control, g, s, t, ass):
                        return

    def _flush(self, control: clingo.PropagateControl) -> bool:
        """Add the queued clauses; False (and the rest kept) on a conflict.

        Every clause is a permanent fact about real check values, so a clause
        not added because an earlier one conflicted stays queued for the next
        call instead of being lost.
        """
        queue = self.th.queue
        while queue:
            clause = queue.popleft()
            self.clauses += 1
            if not control.add_clause(clause, lock=True):
                return False
        return control.propagate()

    def _fix_pure(self, control: clingo.PropagateControl, p: _Pure) -> bool:
        th = self.th
        if id(p) not in th.done_pure:
            th.done_pure.add(id(p))
            value = self._evaluate(self.kb.key(p.name, p.args))
            if value is None:
                th.queue.append([])
            else:
                for n in p.needs:
                    if p.chk is None:
                        if value:
                            th.queue.append([-n])
                        # an absent chk atom is false: nothing to fix when the value is false
                    else:
                        th.queue.append([-n, p.chk if value else -p.chk])
        return self._flush(control)

    def _fix_state(
        self, control: clingo.PropagateControl, g: _Group, s: _StateCheck, t: int, ass: clingo.Assignment
    ) -> bool:
        state = self._read_state(g, t, ass)
        mark = (id(s), t, state)
        th = self.th
        if mark not in th.done_state:
            th.done_state.add(mark)
            key = self.kb.key(s.name, s.args, state)
            value = self._evaluate(key)
            if value is None:
                th.queue.append([])
                return self._flush(control)
            nogood = self.kb.nogood(key, value)
            steps = [t]
            if not value and (s.name, s.args, nogood) not in th.failed_states:
                th.failed_states[(s.name, s.args, nogood)] = None
                steps = [t] + [u for u in s.needs if u != t]
            for u in steps:
                clause = self._state_clause(g, s, u, nogood, value)
                if clause is not None:
                    th.queue.append(clause)
        return self._flush(control)

    # ---------------------------------------------------------------- helpers
    def _read_state(self, g: _Group, t: int, ass: clingo.Assignment) -> frozenset[m.GroundAtom]:
        value = reader(ass)
        return frozenset(a for a, lit in g.atoms.get(t, {}).items() if value(lit) == TRUE)

    def _state_clause(self, g: _Group, s: _StateCheck, t: int, nogood: Nogood, value: bool) -> list[int] | None:
        """'read state at t is covered by ``nogood`` → chks(X,t) = value' as a clause; None if vacuous."""
        same = nogood.literals(g.atoms.get(t, {}), None if self.shorten is None else self.shorten(g.reads))
        if same is None:
            return None  # no covered state can occur at t
        chk = s.chks.get(t)
        if chk is None:
            return None  # no chks atom at t: the compiled program never relies on the instance there
        return [-lit for lit in same] + [chk if value else -chk]

    def _evaluate(self, key: CheckKey) -> bool | None:
        """The value of an instance through K; None (and the error kept) if the check failed."""
        if self.error is not None:
            return None
        try:
            with self._kb_lock:  # solver threads share K; one evaluation of an instance, counted once
                return self.kb.evaluate(key)
        except AttachplanError as exc:
            self.error = exc
            return None


def _program_literal(atom: clingo.SymbolicAtom | None) -> int | None:
    """The program literal of a symbolic atom, None if the atom is false.

    clingo keeps the symbols of atoms it simplified away as false, with
    literal 0 — and ``solver_literal(0)`` is the *true* literal, so literal 0
    must never be used as is.
    """
    if atom is None or (atom.literal == 0 and not atom.is_fact):
        return None
    return atom.literal
