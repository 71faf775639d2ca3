"""Why is there no plan? (``attachplan explain``, ``solve --explain``; docs/cli.md#explain).

Three questions, each answered by a sound test:

1. **Is the classical part solvable?**  First the delete relaxation with
   every check optimistic (grounding): a goal atom no relaxed plan reaches
   is named.  Then attachplan's lazy search with every check optimistic
   (level ``filt``), up to the horizon bound.  If either fails, no check is
   to blame.
2. **Which check instances cut every relaxed plan?**  Every pure check
   instance the problem can need is evaluated; the relaxed problem is then
   taken with those real values (state-dependent checks stay optimistic).
   If its goal is unreachable, a small set of false instances whose being
   true would make it reachable again is found by deletion (delta
   debugging over the false instances: each set kept is still a culprit, and
   no single instance of the result can be dropped).
3. **For post-checking runs**, the learned constraints and the checks that
   failed candidates most often (from the run's own statistics).

The relaxation ignores delete effects except that a negative literal holds
only once its atom can be false (false at first, or deleted by an operator
the relaxation can apply); check literals are read with the real values of
the false instances, anywhere in a precondition, condition or goal.  A
culprit set is sound (those instances really are false and really do cut
the relaxation) though not always the only explanation.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from attachplan import model as m
from attachplan.attachments import KnowledgeBase
from attachplan.grounding import GAnd, GCheck, GFormula, GLit, Grounding, GroundOperator, ground
from attachplan.levels import Level
from attachplan.search.lazy import LazySearch
from attachplan.solving import Deadline, Status
from attachplan.task import Task

Instance = tuple[str, tuple[str, ...]]



@dataclass
class Explanation:
    classical: str
    """``unreachable`` (not even the relaxation reaches the goal), ``unsolvable`` (no classical plan up to
    the bound), ``solvable``, or ``unknown`` (the search hit its limit)."""
    unreachable_goals: list[str] = field(default_factory=list)
    classical_plan_length: int | None = None
    relaxed_with_checks: bool | None = None
    """Whether the relaxed goal is reachable with the pure checks' real values (None: not asked)."""
    culprits: list[Instance] = field(default_factory=list)
    false_instances: int = 0
    post: dict[str, Any] = field(default_factory=dict)

    def as_json(self) -> dict[str, Any]:
        return {
            "classical": self.classical,
            "unreachable_goals": self.unreachable_goals,
            "classical_plan_length": self.classical_plan_length,
            "relaxed_reachable_with_checks": self.relaxed_with_checks,
            "culprits": [_fmt(i) for i in self.culprits],
            "false_instances": self.false_instances,
            **({"post": self.post} if self.post else {}),
        }

    def text(self) -> str:
        lines = []
        if self.classical == "unreachable":
            lines.append("the classical part has no plan: even with every check true and delete effects ignored, "
                         "the goal needs " + ", ".join(self.unreachable_goals[:10]) + ", which nothing reaches")
        elif self.classical == "unsolvable":
            lines.append("the classical part has no plan within the horizon bound, even with every check true: "
                         "no check is to blame")
        elif self.classical == "unknown":
            lines.append("whether the classical part has a plan is unknown: the search hit the limit")
        else:
            lines.append(f"the classical part has a plan (of length {self.classical_plan_length}) if every check "
                         "is true")
            if self.relaxed_with_checks is False:
                lines.append(f"with the pure checks' real values ({self.false_instances} instance(s) false) not "
                             f"even the relaxed problem reaches the goal; these {len(self.culprits)} false "
                             "instance(s) cut every relaxed plan:")
                lines += ["  " + _fmt(i) for i in self.culprits[:20]]
                if len(self.culprits) > 20:
                    lines.append(f"  ... and {len(self.culprits) - 20} more")
            elif self.relaxed_with_checks:
                lines.append("the relaxed problem still reaches the goal with the pure checks' real values: the "
                             "cause lies in the order of actions, delete effects or state-dependent checks")
        if self.post:
            learned = self.post.get("learned_constraints")
            causes = self.post.get("infeasible_by_cause") or {}
            if learned is not None:
                lines.append(f"the run learned {learned} constraint(s)")
            if causes:
                top = sorted(causes.items(), key=lambda kv: -kv[1])
                lines.append("infeasible candidates by cause: " + ", ".join(f"{c} {n}" for c, n in top))
        return "\n".join(lines)


def _fmt(instance: Instance) -> str:
    return "(" + " ".join((instance[0], *instance[1])) + ")"


# ---------------------------------------------------------------- the relaxed test


@dataclass
class _Relaxed:
    """A delete-relaxed state: atoms that can be true, and initial atoms that can become false."""

    init: frozenset[m.GroundAtom]
    true: set[m.GroundAtom]
    deleted: set[m.GroundAtom]
    false: frozenset[Instance]

    def holds(self, f: GFormula) -> bool:
        if isinstance(f, GLit):
            if f.positive:
                return f.atom in self.true
            return f.atom not in self.init or f.atom in self.deleted
        if isinstance(f, GCheck):
            return not (f.positive and (f.name, f.args) in self.false)
        if isinstance(f, GAnd):
            return all(self.holds(g) for g in f.args)
        return any(self.holds(g) for g in f.args)


def relaxed_reachable(task: Task, g: Grounding, false: frozenset[Instance]) -> bool:
    """Whether the delete relaxation reaches the goal when the instances in ``false`` are false."""
    ops: list[GroundOperator] = [
        op for op in g.operators
        if not any(c.positive and (c.name, c.args) in false for c in op.pre_checks)
    ]
    init = task.fluent_init
    r = _Relaxed(init, set(init), set(), false)
    changed = True
    while changed:
        changed = False
        for op in ops:
            if not op.pre_pos <= r.true or not all(a not in init or a in r.deleted for a in op.pre_neg):
                continue
            if not all(r.holds(x) for x in op.pre_rest):
                continue
            for e in op.effects:
                news = not e.adds <= r.true or not (e.dels & init) <= r.deleted
                if news and r.holds(e.condition):
                    r.true |= e.adds
                    r.deleted |= e.dels & init
                    changed = True
    return r.holds(g.goal)


def culprits(task: Task, g: Grounding, false: Iterable[Instance]) -> list[Instance]:
    """A small set of false instances that alone cut every relaxed plan (delta debugging by deletion)."""
    kept = sorted(false)
    chunk = max(1, len(kept) // 2)
    while True:
        i = 0
        removed_any = False
        while i < len(kept):
            trial = kept[:i] + kept[i + chunk:]
            if not relaxed_reachable(task, g, frozenset(trial)):
                kept = trial  # still a culprit without this chunk
                removed_any = True
            else:
                i += chunk
        if chunk == 1 and not removed_any:
            return kept
        chunk = max(1, chunk // 2)


# ---------------------------------------------------------------- the questions


def explain(task: Task, kb: KnowledgeBase, max_horizon: int, seconds: float | None = 60.0,
            post: dict[str, Any] | None = None) -> Explanation:
    """Answer the three questions of the module doc for ``task`` (K is read and filled)."""
    g = ground(task)
    out = Explanation(classical="solvable", post=dict(post or {}))
    if not g.goal_reachable:
        out.classical = "unreachable"
        out.unreachable_goals = sorted(
            "(" + " ".join(a) + ")" for a in _goal_atoms(task.problem.goal)
            if a[0] in task.fluent_predicates and a not in g.reachable_atoms)
        return out
    optimistic = {c: Level.FILT for c in task.checks}
    search = LazySearch(task, kb, g, optimistic, Deadline(seconds))
    first = search.first_plan(optimal=False, max_length=max_horizon)
    if first.status is Status.LIMIT:
        out.classical = "unknown"
        return out
    if first.status is not Status.SOLVED:
        out.classical = "unsolvable"
        return out
    out.classical_plan_length = len(first.plans[0])
    pure = [c for c, d in task.checks.items() if not d.state_dependent]
    keys = [kb.key(c, args) for c in pure for args in sorted(g.check_instances.get(c, ()))]
    values = kb.evaluate_many(keys) if keys else []
    false = frozenset((k[0], k[1]) for k, v in zip(keys, values) if not v)
    out.false_instances = len(false)
    out.relaxed_with_checks = relaxed_reachable(task, g, false)
    if not out.relaxed_with_checks:
        out.culprits = culprits(task, g, false)
    return out


def _goal_atoms(f: m.Formula) -> list[m.GroundAtom]:
    """The ground atoms a goal needs true in every case: those of its top-level conjunction."""
    if isinstance(f, m.And):
        return [x for a in f.args for x in _goal_atoms(a)]
    if isinstance(f, m.Atom) and all(isinstance(t, m.Obj) for t in f.args):
        return [(f.pred, *(t.name for t in f.args))]
    return []
