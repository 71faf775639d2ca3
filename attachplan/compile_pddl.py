"""``attachplan compile --to pddl``: pure checks at ``pre`` as classical PDDL.

Every check becomes a static predicate of the same name and parameters; its
check atoms stay where they are (preconditions, ``when`` conditions, goal), so
the domain is the original one with the ``:attachments`` section turned into
predicate declarations, and numeric functions that only fed the checks
(not action costs) are dropped, with their values.  The problem's ``:init`` gains the precomputed *true*
instances: each instance the grounded problem can need
(:func:`attachplan.grounding.ground`'s ``check_instances``), or, with
``pre_scope="all"``, the full cartesian product over the parameter types —
evaluated in one :meth:`KnowledgeBase.evaluate_many` call (so ``.batch``
forms are used).  Instances not listed can never matter to a plan and are
left false, as the closed-world assumption reads them.  Any classical
planner can then solve the result, and its plans are feasible plans of the
original task.

State-dependent checks (``:reads``) and ``(:constraints (always ...))`` have
no classical-PDDL counterpart and are refused with a :class:`UsageError`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from attachplan import model as m
from attachplan.attachments import KnowledgeBase
from attachplan.errors import UsageError
from attachplan.precompute import precompute
from attachplan.printer import domain_text, problem_text
from attachplan.task import Task, iter_effects

ATTACHMENTS_REQUIREMENT = ":attachments"


@dataclass(frozen=True)
class CompiledPDDL:
    """The classical domain and problem, and how many instances became facts."""

    domain: m.Domain
    problem: m.Problem
    evaluated: dict[str, int]
    """check -> number of instances evaluated."""
    true_facts: dict[str, int]
    """check -> number of instances that are true (facts in :init)."""

    @property
    def domain_text(self) -> str:
        return domain_text(self.domain)

    @property
    def problem_text(self) -> str:
        return problem_text(self.problem)


def _cost_functions(domain: m.Domain) -> frozenset[str]:
    """Functions that action costs use; the others only fed the checks and are dropped."""
    out = {m.TOTAL_COST}
    for a in domain.actions:
        for e in iter_effects(a.effects):
            if isinstance(e, m.Increase) and isinstance(e.amount, m.FuncTerm):
                out.add(e.amount.name)
    return frozenset(out)


def refuse_unsupported(task: Task) -> None:
    """UsageError if the task has state-dependent checks or state constraints."""
    dependent = [c for c, d in task.checks.items() if d.state_dependent]
    if dependent:
        names = ", ".join(f"'{c}' (:reads {' '.join(task.checks[c].reads or ())})" for c in dependent)
        raise UsageError(
            f"cannot compile to classical PDDL: check {names} is state-dependent and cannot be precomputed; "
            f"plan with `attachplan solve --mode {dependent[0]}=int` (or =repl) instead"
        )
    if task.domain.constraints:
        raise UsageError(
            "cannot compile to classical PDDL: the domain has (:constraints (always ...)), which classical "
            "planners do not read; plan with `attachplan solve` instead"
        )


def compile_pddl(task: Task, kb: KnowledgeBase, pre_scope: str = "needed") -> CompiledPDDL:
    """The classical domain and problem of a task whose checks are all pure (see module docstring)."""
    refuse_unsupported(task)
    done = precompute(task, kb, task.checks, pre_scope)
    wanted = done.instances
    facts = tuple(m.Atom(c, tuple(m.Obj(a) for a in args)) for c in sorted(wanted) for args in wanted[c]
                  if args in done.true[c])
    domain = task.domain
    costs = _cost_functions(domain)
    classical_domain = replace(
        domain,
        requirements=tuple(r for r in domain.requirements if r != ATTACHMENTS_REQUIREMENT),
        predicates=domain.predicates + tuple(m.PredicateDecl(c.name, c.params) for c in domain.checks),
        functions=tuple(f for f in domain.functions if f.name in costs),
        checks=(),
    )
    problem = task.problem
    classical_problem = replace(
        problem,
        requirements=tuple(r for r in problem.requirements if r != ATTACHMENTS_REQUIREMENT),
        init=problem.init + facts,
        init_values=tuple(v for v in problem.init_values if v.term.name in costs),
    )
    return CompiledPDDL(
        classical_domain,
        classical_problem,
        evaluated={c: len(v) for c, v in wanted.items()},
        true_facts={c: sum(1 for f in facts if f.pred == c) for c in wanted},
    )
