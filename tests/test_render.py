"""Plan pictures: render_plan on both robotics domains, and its errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from attachplan import load_task
from attachplan.attachments import bind_checks
from attachplan.errors import UsageError
from attachplan.model import Plan, PlanStep
from attachplan.plans import read_plan
from attachplan.render import find_renderer, render_plan

ROOT = Path(__file__).resolve().parent.parent
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
GIF_MAGIC = b"GIF8"


@pytest.mark.parametrize("domain", ["legged", "manipulation"])
def test_png_of_a_reference_plan(domain: str, tmp_path: Path) -> None:
    d = ROOT / "pddl" / domain
    task = load_task(d / "domain.pddl", d / "p01.pddl")
    out = tmp_path / "plan.png"
    render_plan(task, read_plan(d / "p01.plan"), bind_checks(task), out)
    data = out.read_bytes()
    assert data.startswith(PNG_MAGIC) and len(data) > 10_000


def test_gif_has_one_frame_per_state(tmp_path: Path) -> None:
    from PIL import Image

    d = ROOT / "pddl" / "legged"
    task = load_task(d / "domain.pddl", d / "p01.pddl")
    plan = read_plan(d / "p01.plan")
    out = tmp_path / "plan.gif"
    render_plan(task, plan, bind_checks(task), out)
    assert out.read_bytes().startswith(GIF_MAGIC)
    with Image.open(out) as img:
        assert img.n_frames == len(plan.steps) + 1


def test_infeasible_plan_is_refused(tmp_path: Path) -> None:
    d = ROOT / "pddl" / "legged"
    task = load_task(d / "domain.pddl", d / "p01.pddl")
    feet = sorted(a for a in task.fluent_init if a[0] == "leg-at")
    plan = Plan.sequential([PlanStep("lift", f[1:]) for f in feet[:2]])
    with pytest.raises(UsageError, match="not feasible"):
        render_plan(task, plan, bind_checks(task), tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()


def test_bad_suffix_is_refused(tmp_path: Path) -> None:
    d = ROOT / "pddl" / "legged"
    task = load_task(d / "domain.pddl", d / "p01.pddl")
    with pytest.raises(UsageError, match="must end in"):
        render_plan(task, read_plan(d / "p01.plan"), bind_checks(task), tmp_path / "x.txt")


def test_module_without_render_is_a_usage_error() -> None:
    d = ROOT / "tests" / "data" / "hop"
    task = load_task(d / "domain.pddl", d / "p1.pddl")
    with pytest.raises(UsageError, match="defines no render"):
        find_renderer(task, bind_checks(task))
