"""What both instance generators share: writing a found plan and re-validating it.

Both go through attachplan's own plan formatter and validator, so a generated
``pNN.plan`` is exactly what ``attachplan solve`` would print and what
``attachplan validate`` accepts.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from attachplan import KnowledgeBase, load_task
from attachplan.attachments import bind_checks
from attachplan.model import Plan, PlanStep
from attachplan.plans import format_plan
from attachplan.validate import validate_plan

Step = Sequence[str]
"""A ground action as ``(name, arg, ...)``."""


def as_plan(steps: Sequence[Step]) -> Plan:
    return Plan.sequential([PlanStep(s[0], tuple(s[1:])) for s in steps])


def write_plan(path: Path, steps: Sequence[Step]) -> None:
    """Write a unit-cost sequential plan in IPC form."""
    path.write_text(format_plan(as_plan(steps), float(len(steps)), general=False))


def validate(domain: Path, problem: Path, steps: Sequence[Step]) -> str | None:
    """None if the plan is feasible with the real checks, else the first failure's message."""
    task = load_task(domain, problem)
    report = validate_plan(task, as_plan(steps), KnowledgeBase(task, bind_checks(task)))
    return None if report.failure is None else report.failure.message
