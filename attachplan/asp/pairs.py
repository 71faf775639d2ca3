"""Reachable pairs of two state variables: ground actions that need an unreachable pair are not encoded.

An at-most-one group with a single partition (attachplan/groups.py with no
fixed position, or an invariants.MultiGroup whose members all have an empty
key) is a state variable: its value in a state is its one true atom, or
``none``.  For two such variables A and B, the reachable pairs of values are
over-approximated by the reachability of the *abstraction* onto (A, B): an
action moves the pair as its effects on A and B say, wherever its
precondition's conjuncts on A and B match the pair and the rest of its
precondition holds in the delete relaxation (checks optimistic).  gringo
computes that fixpoint, with the relaxed program of attachplan/grounding.py
for the rest.

An action schema whose precondition requires an atom ``α`` of A and an atom
``β`` of B as top-level conjuncts then gets the static conjunct
``pair(α's arguments, β's arguments)``, whose facts are the reachable pairs.
No reachable state has a pair outside them, so no transition is lost, at any
level and in both plan modes: checks and ``always`` constraints only remove
transitions, and a ∀-step step reaches a state one of its serialisations
reaches.  The encoding only loses ground actions that can never apply.

Manipulation is the case: the arms' ends ``end1 ?p1`` and ``end2 ?p2``
(groups ``{end1, hands-free}`` and ``{end2, hands-free}``) are always on
adjacent cells, which the delete relaxation does not see, so gringo grounded
``carry`` for every pair of cells: p11 had 771 903 solver variables at
horizon 15, clasp's learnt lemmas averaged 32 622 literals, and the probe
evaluated 14 496 instances of each check.  With the pairs it grounds the 440
adjacent pairs (docs/asp-scaling.md, "Reachable pairs").

A pair of variables is not used when an action changes either under
``when``/``forall``, adds two values of one, or deletes two without adding
one (none of the bundled or IPC domains; the abstraction would need choice),
or when its reachable pairs are every pair of relaxed-reachable values
(nothing to prune: most IPC domains).
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass

import clingo

from attachplan import model as m
from attachplan.asp import invariants
from attachplan.asp.names import sanitize
from attachplan.grounding import BODY_SEP, RelaxedProgram, Scope, quote
from attachplan.groups import conjuncts, find_group, mentions
from attachplan.task import Task

NONE = "none"
"""The value of a variable with no true atom (not a relaxed-program predicate name: those are ``p_N``)."""
MAX_STATES = 200_000
"""A pair of variables whose abstraction could have more states than this is not computed (manipulation:
123 × 123 = 15 129)."""


@dataclass(frozen=True)
class Relation:
    """The reachable pairs of two member predicates, as a new static predicate."""

    name: str
    first: str
    second: str
    facts: frozenset[tuple[str, ...]]
    """``first``'s arguments followed by ``second``'s, for every reachable pair of true atoms."""


@dataclass(frozen=True)
class Pairing:
    original: Task
    task: Task
    """``original`` with the pair conjuncts and facts (``original`` where nothing is pruned)."""
    relations: tuple[Relation, ...]

    @classmethod
    def identity(cls, task: Task) -> Pairing:
        return cls(task, task, ())


def variables(task: Task) -> list[frozenset[str]]:
    """The single-partition at-most-one groups, as sets of member predicates."""
    out: list[frozenset[str]] = []
    for g in invariants.multi_groups(task):
        if all(x.key == () for x in g.members):
            out.append(frozenset(x.pred for x in g.members))
    for p in sorted(task.fluent_predicates):
        grp = find_group(task, p)
        if grp is not None and grp.fixed == () and grp.guard is None and not any(p in v for v in out):
            out.append(frozenset({p}))
    return out


def _values(task: Task, var: frozenset[str]) -> int:
    """An upper bound on the values of a variable: its members' ground atoms, and ``none``."""
    out = 1
    for p in var:
        n = 1
        for x in task.info.predicates[p].params:
            n *= len(task.objects_of(x.types))
        out += n
    return out


def _required(action: m.Action, task: Task) -> list[m.Atom]:
    return [c for c in conjuncts(action.precondition) if isinstance(c, m.Atom) and c.pred in task.fluent_predicates]


def _candidates(task: Task, vars_: list[frozenset[str]]) -> set[tuple[int, int, str, str]]:
    """(i, j, p, q), i < j: an action requires an atom of p (in variable i only) and one of q (in j only),
    both with arguments."""
    owner = {p: i for i, var in enumerate(vars_) for p in var
             if sum(p in other for other in vars_) == 1}
    out: set[tuple[int, int, str, str]] = set()
    for action in task.domain.actions:
        for a, b in itertools.permutations(_required(action, task), 2):
            i, j = owner.get(a.pred), owner.get(b.pred)
            if i is not None and j is not None and i < j and a.args and b.args:
                out.add((i, j, a.pred, b.pred))
    return out


class _Abstraction:
    """The gringo rules of the abstraction onto a pair of variables (module docstring)."""

    def __init__(self, task: Task, program: RelaxedProgram):
        self.task = task
        self.program = program

    def value(self, atom: m.Atom, scope: Scope) -> str:
        return self.program.atom_text(atom.pred, [self.program.term(t, scope) for t in atom.args])

    def rules(self, head: str, var_a: frozenset[str], var_b: frozenset[str]) -> list[str] | None:
        """The rules of ``head``(A, B); None when an action's effects need a choice (the pair is refused)."""
        p = self.program
        rules: list[str] = []
        both = var_a | var_b
        init = []
        for var in (var_a, var_b):
            atoms = sorted(a for a in self.task.fluent_init if a[0] in var)
            if len(atoms) > 1:
                return None
            init.append(p.atom_text(atoms[0][0], [quote(x) for x in atoms[0][1:]]) if atoms else NONE)
        rules.append(f"{head}({init[0]},{init[1]}).")
        for action in self.task.domain.actions:
            if any(isinstance(e, (m.When, m.ForallEffect)) and mentions(e.effects, set(both)) for e in action.effects):
                return None
            scope, _, typing = p.bind(Scope({}), action.params)
            req = _required(action, self.task)
            ins: list[str] = []
            outs: list[list[tuple[str, list[str]]]] = []
            touched = False
            for k, var in enumerate((var_a, var_b)):
                mine = [a for a in req if a.pred in var]
                cur = self.value(mine[0], scope) if mine else f"X{k}"
                ins.append(cur)
                lits = [e for e in action.effects if isinstance(e, m.Literal) and e.atom.pred in var]
                adds = {e.atom for e in lits if e.positive}
                dels = {e.atom for e in lits if not e.positive}
                touched = touched or bool(mine or lits)
                if len(adds) > 1:
                    return None
                if adds:
                    outs.append([(self.value(next(iter(adds)), scope), [])])
                elif not dels:
                    outs.append([(cur, [])])
                elif len(dels) > 1:
                    return None
                else:
                    gone = next(iter(dels))
                    if mine and gone == mine[0]:
                        outs.append([(NONE, [])])
                    else:
                        v = self.value(gone, scope)
                        outs.append([(NONE, [f"{cur}={v}"]), (cur, [f"{cur}!={v}"])])
            if not touched:
                continue
            rest = [c for c in conjuncts(action.precondition)
                    if not (isinstance(c, m.Atom) and c.pred in both and c in req)]
            body = p.formula(m.And(tuple(rest)), True, scope)
            if body is None:
                continue
            for (out_a, cond_a), (out_b, cond_b) in itertools.product(*outs):
                parts = [f"{head}({ins[0]},{ins[1]})", *body, *typing, *cond_a, *cond_b]
                rules.append(f"{head}({out_a},{out_b}) :- {BODY_SEP.join(parts)}.")
        return rules


def restrict(task: Task) -> Pairing:
    """The task with every pruning pair conjunct (module docstring); the task itself if there is none."""
    vars_ = variables(task)
    wanted = _candidates(task, vars_)
    program = RelaxedProgram(task)
    abstraction = _Abstraction(task, program)
    heads: dict[tuple[int, int], str] = {}
    rules: list[str] = []
    for i, j in sorted({(i, j) for i, j, _, _ in wanted}):
        if _values(task, vars_[i]) * _values(task, vars_[j]) > MAX_STATES:
            continue
        found = abstraction.rules(f"pair_{i}_{j}", vars_[i], vars_[j])
        if found is not None:
            heads[(i, j)] = f"pair_{i}_{j}"
            rules += found
    if not heads:
        return Pairing.identity(task)
    ctl = clingo.Control(["--warn=none"])
    ctl.add("base", [], program.text() + "\n".join(rules) + "\n")
    ctl.ground([("base", [])])
    ids = {v: k for k, v in program.pred_ids.items()}

    def atom(sym: clingo.Symbol) -> m.GroundAtom | None:
        if sym.type is not clingo.SymbolType.Function or sym.name not in ids:
            return None
        return (ids[sym.name], *(a.string for a in sym.arguments))

    def reached(pred: str) -> int:
        """How many atoms of ``pred`` the delete relaxation reaches."""
        sig = (program.pred(pred), len(task.info.predicates[pred].params))
        return sum(1 for _ in ctl.symbolic_atoms.by_signature(*sig))

    pairs: dict[tuple[str, str], set[tuple[str, ...]]] = {}
    for head in heads.values():
        for sa in ctl.symbolic_atoms.by_signature(head, 2):
            a, b = (atom(x) for x in sa.symbol.arguments)
            if a is not None and b is not None:
                pairs.setdefault((a[0], b[0]), set()).add(a[1:] + b[1:])
    taken = {sanitize(x) for x in (*task.info.predicates, *task.info.functions, *task.checks, *task.actions,
                                   *task.object_types, *task.info.ancestors)}
    relations: list[Relation] = []
    for i, j, p, q in sorted(wanted):
        facts = pairs.get((p, q), set())
        if (i, j) not in heads or len(facts) >= reached(p) * reached(q):
            continue  # not computed, or every pair of reachable atoms: nothing to prune
        name = _fresh(f"reachable-pair-{p}-{q}", taken)
        relations.append(Relation(name, p, q, frozenset(facts)))
    if not relations:
        return Pairing.identity(task)
    return Pairing(task, _rewrite(task, relations), tuple(relations))


def _fresh(base: str, taken: set[str]) -> str:
    """``base``, or ``base-k`` for the first k whose ASP identifier is not ``taken`` yet (then it is)."""
    name = base
    for k in itertools.count(1):
        if sanitize(name) not in taken:
            break
        name = f"{base}-{k}"
    taken.add(sanitize(name))
    return name


def _rewrite(task: Task, relations: list[Relation]) -> Task:
    preds = task.info.predicates
    decls = [m.PredicateDecl(r.name, tuple(dataclasses.replace(x, name=f"?a{k}") for k, x in
                                           enumerate(preds[r.first].params + preds[r.second].params)))
             for r in relations]
    actions: list[m.Action] = []
    for action in task.domain.actions:
        req = _required(action, task)
        extra: list[m.Formula] = []
        for r in relations:
            extra += [m.Atom(r.name, a.args + b.args) for a in req if a.pred == r.first
                      for b in req if b.pred == r.second]
        if extra:
            action = dataclasses.replace(action, precondition=m.And((action.precondition, *extra)))
        actions.append(action)
    domain = dataclasses.replace(task.domain, actions=tuple(actions), predicates=task.domain.predicates + tuple(decls))
    info = dataclasses.replace(task.info, domain=domain, actions={a.name: a for a in actions},
                               predicates={**preds, **{d.name: d for d in decls}})
    init = task.init | {(r.name, *f) for r in relations for f in r.facts}
    return dataclasses.replace(task, info=info, init=init)
