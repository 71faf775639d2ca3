"""``attachplan examples``: list, locate or copy the bundled example domains."""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import Any

from attachplan import errors
from attachplan.cli.common import _command_parser, _err
from attachplan.errors import UsageError

ROBOT_MODULE = "robot_models"
"""The bundled module that loads Pinocchio and the robot models (the ``robots`` extra)."""


def _needs_robots(name: str) -> bool:
    """Whether a check module of example ``name`` is built on :data:`ROBOT_MODULE` (the ``robots`` extra)."""
    from attachplan.bundled import DOMAINS_DIR, PDDL_DIR

    modules = set(re.findall(r':python\s+"([\w.]+):', (PDDL_DIR / name / "domain.pddl").read_text()))
    for module in modules:
        source = DOMAINS_DIR / f"{module.replace('.', '/')}.py"
        if module == ROBOT_MODULE or (source.is_file() and re.search(
                rf"^\s*(from|import)\s+{ROBOT_MODULE}\b", source.read_text(), flags=re.M)):
            return True
    return False


def cmd_examples(args: argparse.Namespace) -> int:
    import shutil

    from attachplan.bundled import PDDL_DIR, example_domains, install_hint

    names = example_domains()
    if args.name is None:
        if args.copy is not None:
            raise UsageError("examples --copy needs the NAME of an example (attachplan examples lists them)")
        width = max((len(n) for n in names), default=0)
        for name in names:
            instances = sorted((PDDL_DIR / name).glob("p*.pddl"))
            needs = f"  (needs the robots extra: {install_hint('robots')})" if _needs_robots(name) else ""
            print(f"{name:{width}}  {len(instances):3} instances  {PDDL_DIR / name}{needs}")
        return errors.EXIT_OK
    if args.name not in names:
        raise UsageError(f"no bundled example '{args.name}' (examples: {', '.join(names) or 'none'})")
    source = PDDL_DIR / args.name
    if args.copy is None:
        print(source)
        return errors.EXIT_OK
    target = Path(args.copy) / args.name
    if target.exists():
        raise UsageError(f"{target} already exists; choose another directory or remove it")
    try:
        shutil.copytree(source, target)
    except OSError as exc:
        raise UsageError(f"cannot copy to {target}: {exc.strerror or exc}") from None
    _err(f"attachplan: copied {args.name} to {target}; try: attachplan solve {target / 'domain.pddl'} "
         f"{target / 'p01.pddl'}")
    return errors.EXIT_OK


def add_parser(sub: Any) -> None:
    """The ``examples`` command's arguments."""
    e = _command_parser(
        sub, "examples", cmd_examples,
        help="list, locate or copy the bundled example domains",
        description="The robotics domains that ship with attachplan (PDDL files, instances with their "
        "generator-proven shortest plans; their check modules are found automatically). Without NAME: list "
        "them; with NAME: print its folder; with --copy DIR: copy the folder to DIR/NAME to run or edit.",
        epilog="example: attachplan examples legged --copy . && attachplan solve legged/domain.pddl "
        "legged/p01.pddl\nexit codes: 0 done, 2 unknown example or the target exists",
    )
    e.add_argument("name", metavar="NAME", nargs="?", default=None, help="an example's name (default: list all)")
    e.add_argument("--copy", metavar="DIR", default=None, help="copy the example's folder into DIR (default: no copy)")
