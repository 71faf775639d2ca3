"""pyproject.toml lists every subpackage (the bundled folders force an explicit list)."""

from __future__ import annotations

import tomllib
from conftest import ROOT


def test_every_subpackage_is_listed() -> None:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    found = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for p in (ROOT / "attachplan").rglob("__init__.py")
        if "__pycache__" not in p.parts
    }
    assert found <= listed, f"add to [tool.setuptools] packages: {sorted(found - listed)}"
    mapped = config["package-dir"]
    rest = listed - found
    assert set(mapped) <= rest  # the rest are the bundled folders, mapped from the checkout's top level ...
    for package in rest - set(mapped):  # ... and their folders with importable names (else setuptools warns)
        parent, _, name = package.rpartition(".")
        assert parent in mapped and (ROOT / mapped[parent] / name).is_dir(), package
    for parent, folder in mapped.items():
        importable = {f"{parent}.{d.name}" for d in (ROOT / folder).iterdir() if d.is_dir() and d.name.isidentifier()
                      and d.name != "__pycache__"}
        assert importable <= listed, f"add to [tool.setuptools] packages: {sorted(importable - listed)}"
    for package, folder in config["package-dir"].items():
        assert (ROOT / folder).is_dir(), f"{package} maps to a missing folder {folder}"
