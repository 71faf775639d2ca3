"""Formulas are normalised once (attachplan/normal.py): negation normal form, the same meaning, and the
compilers refuse anything else."""

from __future__ import annotations

import itertools
from pathlib import Path

import pytest
from conftest import HOP, IPC_DOMAINS, PDDL, ipc_files
from hypothesis import given, settings
from hypothesis import strategies as st

from attachplan import load_task
from attachplan import model as m
from attachplan.grounding import ground
from attachplan.normal import is_normal, nnf, require
from attachplan.semantics import Semantics
from attachplan.task import Task, effect_conditions

X = m.Var("?x")


def _a(name: str, *args: m.Term) -> m.Atom:
    return m.Atom(name, args)


def test_nnf_pushes_negation_to_the_literals() -> None:
    p, q, r = _a("p"), _a("q"), _a("r", X)
    f = m.Not(m.And((m.Imply(p, q), m.Forall((m.Typed("?x", ("t",)),), m.Or((r, m.Not(p)))))))
    # not((¬p ∨ q) ∧ ∀x (r(x) ∨ ¬p))  =  (p ∧ ¬q) ∨ ∃x (¬r(x) ∧ p)
    expected = m.Or((
        m.And((p, m.Not(q))),
        m.Exists((m.Typed("?x", ("t",)),), m.And((m.Not(r), p))),
    ))
    assert nnf(f) == expected and is_normal(expected) and not is_normal(f)
    assert nnf(expected) == expected  # idempotent
    assert nnf(m.Not(m.Not(m.Equals(X, m.Obj("a"))))) == m.Equals(X, m.Obj("a"))
    with pytest.raises(TypeError, match="negation normal form"):
        require(m.Not(m.And((p, q))))


ATOMS = [_a("p"), _a("q"), _a("r")]


def _formulas() -> st.SearchStrategy[m.Formula]:
    leaves = st.sampled_from(ATOMS)
    return st.recursive(
        leaves,
        lambda sub: st.one_of(
            sub.map(m.Not),
            st.tuples(sub, sub).map(lambda ab: m.Imply(*ab)),
            st.lists(sub, max_size=3).map(lambda xs: m.And(tuple(xs))),
            st.lists(sub, max_size=3).map(lambda xs: m.Or(tuple(xs))),
        ),
        max_leaves=12,
    )


def _hop_task() -> Task:
    return load_task(HOP / "domain.pddl", HOP / "p1.pddl")


@settings(max_examples=300, deadline=None)
@given(_formulas())
def test_nnf_keeps_the_meaning_in_every_state(f: m.Formula) -> None:
    """Over three 0-ary atoms every state is tried: the semantics gives f and nnf(f) the same value."""
    sem = Semantics(_TASK)
    g = nnf(f)
    assert is_normal(g)
    for bits in itertools.product((False, True), repeat=len(ATOMS)):
        state = frozenset((a.pred,) for a, bit in zip(ATOMS, bits) if bit)
        assert sem.holds(f, state, {}, lambda n, a, s: True) == sem.holds(g, state, {}, lambda n, a, s: True)


_TASK = _hop_task()


def _task_formulas(task: Task) -> list[m.Formula]:
    out: list[m.Formula] = [task.problem.goal, *task.domain.constraints]
    for action in task.actions.values():
        out.append(action.precondition)
        out.extend(effect_conditions(action.effects))
    return out


def _every_task() -> list[tuple[Path, Path]]:
    pairs = [(HOP / "domain.pddl", HOP / "p1.pddl")]
    for folder in ("legged", "manipulation"):
        pairs.append((PDDL / folder / "domain.pddl", PDDL / folder / "p01.pddl"))
    pairs += [ipc_files(d) for d in IPC_DOMAINS]
    return pairs


@pytest.mark.parametrize("domain,problem", _every_task(), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_every_task_is_normal(domain: Path, problem: Path) -> None:
    task = load_task(domain, problem)
    assert all(is_normal(f) for f in _task_formulas(task))
    assert task.info.actions == {a.name: a for a in task.domain.actions}


def test_a_compiler_refuses_a_formula_outside_the_normal_form(tmp_path: Path) -> None:
    import dataclasses

    task = _hop_task()
    hop = task.actions["hop"]
    bad = dataclasses.replace(hop, precondition=m.Not(m.Not(hop.precondition)))
    domain = dataclasses.replace(task.domain, actions=(bad, task.actions["toggle"]))
    info = dataclasses.replace(task.info, domain=domain, actions={"hop": bad, "toggle": task.actions["toggle"]})
    broken = dataclasses.replace(task, info=info)
    with pytest.raises(TypeError, match="negation normal form"):
        ground(broken)
