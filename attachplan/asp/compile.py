"""Compile a checked task to a lifted, incremental ASP program.

The program has the fixed parts of ``encoding.lp`` (frame axioms, action
choice, sequential/parallel step rules, the goal query) and a generated part:
instance facts (types, initial and static atoms, precomputed check facts),
emitted as clingo symbols through the one :class:`~attachplan.asp.names.NameMap`,
and lifted rules per action, goal and ``always`` constraint.

Formulas become rule bodies; ``or``, ``imply``, ``exists``, ``forall`` and
negated compound formulas introduce auxiliary atoms ``auxN(Vars,T)`` (one
predicate per occurrence, so no atom is defined in two program parts), and
every variable is bound by a ``type(K,V)`` guard, so every rule is safe.
Equality is a built-in comparison.  Conditional and universal effects become
``addby/delby`` rules conditioned on the ``when`` formulas in the old state.

Check atoms are ``chk(c(args))`` (pure, step-independent) and
``chks(c(args),T)`` (state-dependent, per state).  At ``pre`` the true needed
instances are facts; at the other levels the atoms are free choices over
``cdom``/``cdoms`` and, for ``int`` checks, ``need(X,T,Kind)`` atoms tell the
propagator when the plan relies on an instance (``p`` an action applied in
state T, ``g`` the goal in state T, ``a`` an ``always`` constraint in state T).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources

import clingo

from attachplan import model as m
from attachplan import precompute as service
from attachplan.asp.names import NameMap
from attachplan.attachments import KnowledgeBase
from attachplan.normal import require
from attachplan.solving import Level, SolveOptions
from attachplan.task import Task, effect_conditions, iter_subformulas

PARTS = ("base", "state", "step", "check")
PROBE_PARTS = ("pstep", "pstate")
"""Probe parts (only with :attr:`CompileConfig.probe_checks`): ``pstep(t)`` lists the pure
instances step t can rely on, grounded before ``step(t)``; ``pstate(t)`` those of ``state(t)``
and ``check(t)``, grounded after ``step(t)`` (attachplan/asp/probe.py)."""
PROBE_KIND = {"step": "p", "state": "s", "check": "s"}
"""Site part -> the kind argument of its ``pneed(X,t,K)`` atoms and ``probe_on(t,K)`` external."""


def encoding_text() -> str:
    """The fixed part of the encoding (package data ``encoding.lp``)."""
    return resources.files("attachplan.asp").joinpath("encoding.lp").read_text(encoding="utf-8")


@dataclass(frozen=True)
class CompileConfig:
    """What the compiled program depends on besides the task."""

    parallel: bool = False
    pre_true: Mapping[str, frozenset[tuple[str, ...]]] = field(default_factory=dict)
    """Checks integrated at ``pre`` -> their instances evaluated true."""
    need_checks: frozenset[str] = frozenset()
    """Checks (``int``) for which ``need`` atoms are generated."""
    probe_checks: frozenset[str] = frozenset()
    """Pure ``int`` checks decided before grounding (attachplan/asp/probe.py): no choice over
    ``chk(X)`` and no ``need`` atoms; instead the probe parts list, per step, the instances the
    step can rely on (``pneed(X,t,K)``), and the true ones are added as facts ``chk(X)`` before
    the step is grounded, so gringo drops the rules of the false ones, as at ``pre``."""
    idle_steps: bool = False
    """A step may have no action (the fact ``mode(idle)``): the satisficing mode's monotone horizons
    (attachplan/asp/satisficing.py)."""


@dataclass
class Program:
    """A compiled program: generated rules per part, base facts, and the name map."""

    names: NameMap
    facts: list[clingo.Symbol]
    rules: dict[str, list[str]]
    read_predicates: frozenset[str] = frozenset()
    probed: frozenset[str] = frozenset()
    """The checks decided by the probe parts (:attr:`CompileConfig.probe_checks`)."""

    def text(self) -> str:
        """The whole program as ASP text (fixed part, facts, generated rules)."""
        out = [encoding_text(), "", "% ---- generated: instance facts", "#program base."]
        out += [f"{s}." for s in self.facts]
        for part in PARTS:
            out.append(f"\n% ---- generated: {part}")
            out.append(f"#program {part}." if part == "base" else f"#program {part}(t).")
            out += self.rules[part]
        for part in PROBE_PARTS:
            if self.rules.get(part):
                out.append(f"\n% ---- generated: {part} (instances step t can rely on; probe_on(t,K) is released)")
                out.append(f"#program {part}(t).")
                out += self.rules[part]
        return "\n".join(out) + "\n"


@dataclass(frozen=True)
class _Var:
    asp: str
    types: tuple[str, ...]


Scope = Mapping[str, _Var]


@dataclass(frozen=True)
class _Site:
    """Where a formula is evaluated: which part, which state, which need kind."""

    part: str
    time: str
    kind: str
    action_term: str = ""
    """``a(P)`` for action preconditions and conditions; '' for goal and constraints."""
    action_params: frozenset[str] = frozenset()
    pre_ctx: tuple[tuple[str, ...], tuple[_Var, ...]] = ((), ())
    """Action sites: the check-free top-level conjuncts of the precondition (for probe rules)."""


class Compiler:
    """Builds a :class:`Program` for a task."""

    def __init__(self, task: Task, config: CompileConfig):
        self.task = task
        self.config = config
        self.names = NameMap()
        self.rules: dict[str, list[str]] = {p: [] for p in PARTS + PROBE_PARTS}
        self._seen: set[tuple[str, str]] = set()
        self._aux = 0
        self._vars = 0
        self._either: set[tuple[str, ...]] = set()
        self._ctx: list[tuple[list[str], list[_Var]]] = []
        """Literals under which the formula being compiled matters (sibling conditions)."""
        self._time = "t"
        self._register_names()

    # ---------------------------------------------------------------- names
    def _register_names(self) -> None:
        t = self.task
        for name in sorted(t.object_types):
            self.names.add(name)
        for name in sorted(set(t.objects_of_type) | {m.OBJECT}):
            self.names.add(name)
        for name in sorted(t.info.predicates):
            self.names.add(name)
        for name in sorted(t.checks):
            self.names.add(name)
        for name in sorted(t.actions):
            self.names.add(name)

    # ---------------------------------------------------------------- output helpers
    def emit(self, part: str, rule: str) -> None:
        if (part, rule) not in self._seen:
            self._seen.add((part, rule))
            self.rules[part].append(rule)

    def fresh_var(self, name: str) -> str:
        self._vars += 1
        base = "".join(ch if ch.isalnum() else "_" for ch in name.lstrip("?")).capitalize() or "V"
        return f"V{self._vars}_{base}"

    def fresh_aux(self) -> str:
        self._aux += 1
        return f"aux{self._aux}"

    def type_term(self, types: tuple[str, ...]) -> str:
        if len(types) == 1:
            return self.names.asp(types[0])
        key = tuple(sorted(set(types)))
        self._either.add(key)
        return "either(" + ",".join(self.names.asp(x) for x in key) + ")"

    def guard(self, v: _Var) -> str:
        return f"type({self.type_term(v.types)},{v.asp})"

    def bind(self, scope: Scope, params: tuple[m.Typed, ...]) -> tuple[dict[str, _Var], list[_Var]]:
        new = dict(scope)
        fresh: list[_Var] = []
        for p in params:
            v = _Var(self.fresh_var(p.name), p.types)
            new[p.name] = v
            fresh.append(v)
        return new, fresh

    def term(self, t: m.Term, scope: Scope) -> str:
        if isinstance(t, m.Var):
            return scope[t.name].asp
        return self.names.asp(t.name)

    def atom_term(self, pred: str, args: tuple[m.Term, ...], scope: Scope) -> str:
        name = self.names.asp(pred)
        if not args:
            return name
        return f"{name}({','.join(self.term(a, scope) for a in args)})"

    # ---------------------------------------------------------------- formulas
    def literal(self, a: m.Atom, scope: Scope, site: _Site) -> str:
        """The positive body literal of an atom evaluated at ``site``."""
        term = self.atom_term(a.pred, a.args, scope)
        if a.pred in self.task.checks:
            self.check_occurrence(a, scope, site)
            if self.task.checks[a.pred].state_dependent:
                return f"chks({term},{site.time})"
            return f"chk({term})"
        if a.pred in self.task.fluent_predicates:
            self.fluent_occurrence(a, scope, site)
            return f"holds({term},{site.time})"
        return f"static({term})"

    def body(self, f: m.Formula, scope: Scope, site: _Site, positive: bool = True) -> list[str]:
        """Body literals whose conjunction holds iff ``f`` (or ``not f``) holds at ``site``."""
        self._time = site.time
        if isinstance(f, m.Atom):
            lit = self.literal(f, scope, site)
            return [lit] if positive else [f"not {lit}"]
        if isinstance(f, m.Equals):
            op = "=" if positive else "!="
            return [f"{self.term(f.left, scope)}{op}{self.term(f.right, scope)}"]
        if isinstance(f, m.Not):
            require(f)  # the task's formulas are in negation normal form: not only above a literal
            return self.body(f.arg, scope, site, not positive)
        if isinstance(f, (m.And, m.Or)):
            conj = isinstance(f, m.And) == positive
            parts: list[list[str]] = []
            for i, g in enumerate(f.args):
                # a check atom inside g matters only if the siblings do not decide the junction alone
                pushed = 0
                for j, h in enumerate(f.args):
                    if j != i:
                        ctx = self.simple(h, scope, positive if conj else not positive)
                        if ctx is not None:
                            self._ctx.append(ctx)
                            pushed += 1
                parts.append(self.body(g, scope, site, positive))
                del self._ctx[len(self._ctx) - pushed :]
            if conj:
                return [lit for part in parts for lit in part]
            if not f.args:
                return ["#false"]
            return [self.aux(f, scope, site, parts)]
        if isinstance(f, (m.Exists, m.Forall)):
            existential = isinstance(f, m.Exists) == positive
            inner, fresh = self.bind(scope, f.params)
            guards = [self.guard(v) for v in fresh]
            if existential:
                return [self.aux(f, scope, site, [guards + self.body(f.body, inner, site, positive)])]
            counter = self.aux(f, scope, site, [guards + self.body(f.body, inner, site, not positive)])
            return [f"not {counter}"]
        raise TypeError(f"not a formula: {f!r}")

    def simple(self, f: m.Formula, scope: Scope, positive: bool) -> tuple[list[str], list[_Var]] | None:
        """Body literals of a check-free literal conjunction (for need contexts), else None."""
        if isinstance(f, m.Atom):
            if f.pred in self.task.checks:
                return None
            term = self.atom_term(f.pred, f.args, scope)
            lit = f"holds({term},{self._time})" if f.pred in self.task.fluent_predicates else f"static({term})"
            vs = [scope[t.name] for t in f.args if isinstance(t, m.Var)]
            return ([lit] if positive else [f"not {lit}"]), vs
        if isinstance(f, m.Equals):
            vs = [scope[t.name] for t in (f.left, f.right) if isinstance(t, m.Var)]
            op = "=" if positive else "!="
            return [f"{self.term(f.left, scope)}{op}{self.term(f.right, scope)}"], vs
        if isinstance(f, m.Not):
            return self.simple(f.arg, scope, not positive)
        if isinstance(f, (m.And, m.Or)) and (isinstance(f, m.And) == positive):
            lits: list[str] = []
            vs2: list[_Var] = []
            for g in f.args:
                sub = self.simple(g, scope, positive)
                if sub is None:
                    return None
                lits += sub[0]
                vs2 += sub[1]
            return lits, vs2
        return None

    def aux(self, f: m.Formula, scope: Scope, site: _Site, bodies: list[list[str]]) -> str:
        """A new atom ``auxN(FreeVars,T)`` defined by one rule per body."""
        free = [scope[v] for v in sorted(free_vars(f)) if v in scope]
        name = self.fresh_aux()
        static = self.is_static(f)
        args = [v.asp for v in free] + ([] if static else [site.time])
        head = f"{name}({','.join(args)})" if args else name
        guards = [self.guard(v) for v in free]
        for b in bodies:
            self.emit("base" if static else site.part, rule(head, guards + b))
        return head

    def is_static(self, f: m.Formula) -> bool:
        """Whether ``f`` mentions neither fluents nor checks (its aux atom needs no time)."""
        from attachplan.task import iter_subformulas

        return not any(
            isinstance(g, m.Atom) and (g.pred in self.task.checks or g.pred in self.task.fluent_predicates)
            for g in iter_subformulas(f)
        )

    # ---------------------------------------------------------------- occurrences
    def check_occurrence(self, a: m.Atom, scope: Scope, site: _Site) -> None:
        """Domain and need rules for a check atom of a non-pre check."""
        if a.pred in self.config.pre_true:
            return
        term = self.atom_term(a.pred, a.args, scope)
        vars_ = [scope[t.name] for t in a.args if isinstance(t, m.Var)]
        if a.pred in self.config.probe_checks:
            self.probe_occurrence(term, vars_, site)
            return
        sd = self.task.checks[a.pred].state_dependent
        # the instance exists where the static part of its context holds (a smaller choice domain)
        static_ctx = [(lits, vs) for lits, vs in self._ctx if all(_is_static_literal(x) for x in lits)]
        dom_vars = _unique(vars_ + [v for _, vs in static_ctx for v in vs])
        dom_body = [self.guard(v) for v in dom_vars] + [x for lits, _ in static_ctx for x in lits]
        self.emit("base", rule(f"cdoms({term})" if sd else f"cdom({term})", dom_body))
        if a.pred not in self.config.need_checks:
            return
        body: list[str] = []
        context = [lit for lits, _ in self._ctx for lit in lits]
        all_vars = vars_ + [v for _, vs in self._ctx for v in vs]
        if site.action_term:
            body.append(f"occurs({site.action_term},t)")
            local = [v for v in all_vars if v.asp not in site.action_params]
        else:
            if site.kind == "g":
                body.append("query(t)")
            local = all_vars
        body += [self.guard(v) for v in _unique(local)] + context
        self.emit(site.part, rule(f"need({term},{site.time},{site.kind})", body))

    def probe_occurrence(self, term: str, vars_: list[_Var], site: _Site) -> None:
        """A probe rule: the instance ``term`` may be relied on at ``site`` (decided before grounding).

        Its body is the need rule's context and the precondition's check-free
        conjuncts, without the action occurrence (not grounded yet when the
        probe is): a superset of where a need atom could be grounded, over
        atoms of states already grounded.
        """
        kind = PROBE_KIND[site.part]
        part = "pstep" if kind == "p" else "pstate"
        context = [lit for lits, _ in self._ctx for lit in lits] + list(site.pre_ctx[0])
        all_vars = vars_ + [v for _, vs in self._ctx for v in vs] + list(site.pre_ctx[1])
        self.emit(part, f"#external probe_on(t,{kind}).")
        body = [f"probe_on(t,{kind})"] + [self.guard(v) for v in _unique(all_vars)] + context
        body.append(f"not decided({term})")  # decided(X): a fact once X is evaluated (at an earlier step)
        self.emit(part, rule(f"pneed({term},t,{kind})", body))

    def fluent_occurrence(self, a: m.Atom, scope: Scope, site: _Site) -> None:
        """For parallel plans: the action at ``site`` reads this fluent atom."""
        if not (self.config.parallel and site.action_term):
            return
        term = self.atom_term(a.pred, a.args, scope)
        vars_ = [scope[t.name] for t in a.args if isinstance(t, m.Var)]
        local = [v for v in _unique(vars_) if v.asp not in site.action_params]
        body = [f"occurs({site.action_term},t)"] + [self.guard(v) for v in local]
        self.emit("step", rule(f"reads({site.action_term},{term},t)", body))

    # ---------------------------------------------------------------- program parts
    def compile(self) -> Program:
        facts = self.facts()
        for action in self.task.domain.actions:
            self.action(action)
        self.goal()
        self.constraints()
        reads = self.parallel_reads()
        if self.config.need_checks:
            self.emit("base", "#show need/3.")
        if self.config.probe_checks:
            self.emit("base", "#show pneed/3.")  # the probe's observer hears of them as they are grounded
        facts += self.either_facts()
        return Program(self.names, facts, self.rules, reads, self.config.probe_checks)

    def facts(self) -> list[clingo.Symbol]:
        t, n = self.task, self.names
        mode = clingo.Function("par" if self.config.parallel else "seq")
        out: list[clingo.Symbol] = [clingo.Function("mode", [mode])]
        if self.config.idle_steps:
            out.append(clingo.Function("mode", [clingo.Function("idle")]))
        for type_name in sorted(t.objects_of_type):
            for obj in t.objects_of_type[type_name]:
                out.append(clingo.Function("type", [n.const(type_name), n.const(obj)]))
        for obj in sorted(t.object_types):
            out.append(clingo.Function("type", [n.const(m.OBJECT), n.const(obj)]))
        for atom in sorted(t.fluent_init):
            out.append(clingo.Function("init", [n.term(atom[0], atom[1:])]))
        for atom in sorted(t.static_facts):
            out.append(clingo.Function("static", [n.term(atom[0], atom[1:])]))
        for check, instances in sorted(self.config.pre_true.items()):
            for args in sorted(instances):
                out.append(clingo.Function("chk", [n.term(check, args)]))
        return list(dict.fromkeys(out))

    def either_facts(self) -> list[clingo.Symbol]:
        out: list[clingo.Symbol] = []
        for key in sorted(self._either):
            term = clingo.Function("either", [self.names.const(x) for x in key])
            for obj in self.task.objects_of(key):
                out.append(clingo.Function("type", [term, self.names.const(obj)]))
        return out

    def action(self, action: m.Action) -> None:
        scope, params = self.bind({}, action.params)
        name = self.names.asp(action.name)
        aterm = name if not params else f"{name}({','.join(v.asp for v in params)})"
        pre_ctx = self.precondition_context(action, scope)
        site = _Site("step", "t-1", "p", aterm, frozenset(v.asp for v in params), pre_ctx)
        guards = [self.guard(v) for v in params]
        self.emit("step", rule(f"poss({aterm},t)", guards + self.body(action.precondition, scope, site)))
        self.effects(action.effects, scope, site, [f"occurs({aterm},t)"])

    def precondition_context(self, action: m.Action, scope: Scope) -> tuple[tuple[str, ...], tuple[_Var, ...]]:
        """The check-free top-level conjuncts of a precondition in state t-1 (only for probe rules)."""
        if not self.config.probe_checks:
            return (), ()
        pre = action.precondition
        conjuncts = pre.args if isinstance(pre, m.And) else (pre,)
        lits: list[str] = []
        vs: list[_Var] = []
        self._time = "t-1"
        for c in conjuncts:
            sub = self.simple(c, scope, True)
            if sub is not None:
                lits += sub[0]
                vs += sub[1]
        return tuple(lits), tuple(vs)

    def effects(self, effects: tuple[m.Effect, ...], scope: Scope, site: _Site, cond: list[str]) -> None:
        for e in effects:
            if isinstance(e, m.Literal):
                term = self.atom_term(e.atom.pred, e.atom.args, scope)
                if self.config.parallel:  # interference constraints need to know which action
                    head = "addby" if e.positive else "delby"
                    self.emit("step", rule(f"{head}({term},{site.action_term},t)", cond))
                else:
                    self.emit("step", rule(f"{'add' if e.positive else 'del'}({term},t)", cond))
            elif isinstance(e, m.When):
                self.effects(e.effects, scope, site, cond + self.body(e.condition, scope, site))
            elif isinstance(e, m.ForallEffect):
                inner, fresh = self.bind(scope, e.params)
                self.effects(e.effects, inner, site, cond + [self.guard(v) for v in fresh])
            # Increase: costs are computed by the shared semantics from the plan.

    def goal(self) -> None:
        site = _Site("check", "t", "g")
        self.emit("check", rule("goal(t)", self.body(self.task.problem.goal, {}, site)))

    def constraints(self) -> None:
        site = _Site("state", "t", "a")
        for c in self.task.domain.constraints:
            head = f"{self.fresh_aux()}(t)"
            self.emit("state", rule(head, self.body(c, {}, site)))
            self.emit("state", f":- not {head}.")

    def parallel_reads(self) -> frozenset[str]:
        """Parallel plans: an action with a state-dependent check reads all its read atoms."""
        preds: set[str] = set()
        for decl in self.task.checks.values():
            preds |= set(decl.reads or ())
        if not self.config.parallel:
            return frozenset(preds)
        for action in self.task.domain.actions:
            used = _state_checks(action, self.task)
            if not used:
                continue
            scope, params = self.bind({}, action.params)
            name = self.names.asp(action.name)
            aterm = name if not params else f"{name}({','.join(v.asp for v in params)})"
            for p in sorted({r for c in used for r in (self.task.checks[c].reads or ())}):
                self.emit("step", rule(f"readsp({aterm},{self.names.asp(p)},t)", [f"occurs({aterm},t)"]))
        for p in sorted(preds):
            arity = len(self.task.info.predicates[p].params)
            vs = ",".join(f"X{i}" for i in range(arity))
            term = self.names.asp(p) + (f"({vs})" if arity else "")
            for head in ("addby", "delby"):
                self.emit("step", f":- {head}({term},A,t), readsp(B,{self.names.asp(p)},t), A != B.")
        return frozenset(preds)


def _is_static_literal(lit: str) -> bool:
    """Whether a body literal built by :meth:`Compiler.simple` reads no state."""
    return "holds(" not in lit and "chk" not in lit


def rule(head: str, body: list[str]) -> str:
    body = list(dict.fromkeys(body))
    return f"{head} :- {', '.join(body)}." if body else f"{head}."


def _unique(vs: list[_Var]) -> list[_Var]:
    return list(dict.fromkeys(vs))


def free_vars(f: m.Formula) -> set[str]:
    """Names of the variables free in ``f``."""
    if isinstance(f, m.Atom):
        return {t.name for t in f.args if isinstance(t, m.Var)}
    if isinstance(f, m.Equals):
        return {t.name for t in (f.left, f.right) if isinstance(t, m.Var)}
    if isinstance(f, m.Not):
        return free_vars(f.arg)
    if isinstance(f, (m.And, m.Or)):
        out: set[str] = set()
        for g in f.args:
            out |= free_vars(g)
        return out
    if isinstance(f, m.Imply):
        return free_vars(f.left) | free_vars(f.right)
    if isinstance(f, (m.Exists, m.Forall)):
        return free_vars(f.body) - {p.name for p in f.params}
    raise TypeError(f"not a formula: {f!r}")


def _state_checks(action: m.Action, task: Task) -> set[str]:

    found: set[str] = set()
    for f in (action.precondition, *effect_conditions(action.effects)):
        for g in iter_subformulas(f):
            if isinstance(g, m.Atom) and g.pred in task.checks and task.checks[g.pred].state_dependent:
                found.add(g.pred)
    return found


def compile_program(task: Task, config: CompileConfig) -> Program:
    return Compiler(task, config).compile()


def precompute(task: Task, kb: KnowledgeBase, options: SolveOptions) -> dict[str, frozenset[tuple[str, ...]]]:
    """Evaluate every ``pre`` instance through K (attachplan.precompute); the true ones per check."""
    return service.precompute(task, kb, options.levels(Level.PRE), options.pre_scope).true


def config_for(
    task: Task,
    options: SolveOptions,
    pre_true: Mapping[str, frozenset[tuple[str, ...]]],
    probe_checks: frozenset[str] = frozenset(),
    idle_steps: bool = False,
) -> CompileConfig:
    """The configuration for ``options``; ``probe_checks``: pure int checks decided before grounding."""
    return CompileConfig(
        parallel=options.parallel,
        idle_steps=idle_steps,
        pre_true=dict(pre_true),
        need_checks=frozenset(options.levels(Level.INT)) - probe_checks,
        probe_checks=probe_checks,
    )


def compile_text(task: Task, kb: KnowledgeBase, options: SolveOptions) -> str:
    """The ASP program of ``attachplan compile --to asp`` (pre checks precomputed through K)."""
    pre_true = precompute(task, kb, options)
    program = compile_program(task, config_for(task, options, pre_true))
    modes = ", ".join(f"{c}={lv}" for c, lv in sorted(options.modes.items())) or "none"
    header = [
        f"% attachplan ASP program for domain {task.domain.name}, problem {task.problem.name}",
        f"% check levels: {modes}; {'parallel' if options.parallel else 'sequential'} plans",
        "% ground base and state(0), then step(t), state(t), check(t) for t = 1, 2, ...; assign query(t).",
    ]
    return "\n".join(header) + "\n" + program.text()
