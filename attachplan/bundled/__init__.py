"""Where the bundled robotics domains are: their PDDL files and check modules.

In a checkout they are the top-level ``pddl/`` and ``domains/`` folders; a
wheel (``pip install .``) carries copies as ``attachplan/bundled/pddl`` and
``attachplan/bundled/domains`` (pyproject.toml maps them there), so a
non-editable install finds them without a generic top-level name such as
``domains`` in site-packages.  ``attachplan examples`` lists and copies them.
"""

from __future__ import annotations

from pathlib import Path

_HERE = Path(__file__).resolve().parent
_CHECKOUT = _HERE.parent.parent


def _locate(name: str) -> Path:
    packaged = _HERE / name
    return packaged if packaged.is_dir() else _CHECKOUT / name


DOMAINS_DIR = _locate("domains")
"""The bundled check modules (searched after the domain file's own directory)."""

PDDL_DIR = _locate("pddl")
"""The bundled domains and instances: ``PDDL_DIR/<domain>/domain.pddl``, ``pNN.pddl``, ``pNN.plan``."""


def example_domains() -> list[str]:
    """Names of the bundled example domains (folders with a domain.pddl)."""
    if not PDDL_DIR.is_dir():
        return []
    return sorted(p.name for p in PDDL_DIR.iterdir() if (p / "domain.pddl").is_file())


def from_checkout() -> bool:
    """Whether attachplan runs from a source checkout (editable install or the tree itself)."""
    return not (_HERE / "pddl").is_dir() and (_CHECKOUT / "pyproject.toml").is_file()


def install_hint(extra: str) -> str:
    """The command that installs an optional extra, for the way attachplan was installed."""
    if from_checkout():
        return f'pip install -e "{_CHECKOUT}[{extra}]"'
    return f'pip install "attachplan[{extra}]"'
