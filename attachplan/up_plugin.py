"""Make ``attachplan-lazy`` known to unified-planning by name after ``import attachplan``.

unified-planning builds each environment's engine factory from the module-level
table ``unified_planning.engines.factory.DEFAULT_ENGINES`` (name -> module,
class; engines whose module cannot be imported are skipped).  :func:`install`
adds attachplan's lazy search to that table — without importing
unified-planning, which costs about a second: if the factory module is not
imported yet, a one-shot import hook adds the entry right after it is.  A
factory that already exists (UP imported and used before attachplan) gets the
engine directly.  The engine is not put on UP's preference list, so it is
used only when asked for by name::

    import attachplan
    from unified_planning.shortcuts import OneshotPlanner
    with OneshotPlanner(name="attachplan-lazy") as planner: ...

(on a problem made by :func:`attachplan.search.up_compile.compile_task`; see
:mod:`attachplan.search.engine`).
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import sys
from collections.abc import Sequence
from types import ModuleType
from typing import Any

ENGINE_NAME = "attachplan-lazy"
ENGINE_MODULE = "attachplan.search.engine"
ENGINE_CLASS = "AttachplanLazy"

_FACTORY = "unified_planning.engines.factory"


def _declare(factory: ModuleType) -> None:
    table = getattr(factory, "DEFAULT_ENGINES", None)
    if isinstance(table, dict):
        table.setdefault(ENGINE_NAME, (ENGINE_MODULE, ENGINE_CLASS))


class _AfterFactoryImport(importlib.abc.MetaPathFinder):
    """Finds nothing itself: wraps the real loader of UP's factory module to declare the engine."""

    def find_spec(self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None) -> Any:
        if fullname != _FACTORY:
            return None
        sys.meta_path.remove(self)
        spec = importlib.machinery.PathFinder.find_spec(fullname, path)
        if spec is None or spec.loader is None:
            return spec
        loader = spec.loader
        original = loader.exec_module

        def exec_module(module: ModuleType) -> None:
            original(module)
            _declare(module)

        loader.exec_module = exec_module  # type: ignore[method-assign]
        return spec


def install() -> None:
    """Declare ``attachplan-lazy`` to unified-planning (idempotent, never imports UP itself)."""
    factory = sys.modules.get(_FACTORY)
    if factory is None:
        if not any(isinstance(f, _AfterFactoryImport) for f in sys.meta_path):
            sys.meta_path.insert(0, _AfterFactoryImport())
        return
    _declare(factory)
    environment = sys.modules.get("unified_planning.environment")
    env = getattr(environment, "GLOBAL_ENVIRONMENT", None) if environment is not None else None
    factory = getattr(env, "_factory", None) if env is not None else None
    if factory is not None and ENGINE_NAME not in factory.engines:
        factory.add_engine(ENGINE_NAME, ENGINE_MODULE, ENGINE_CLASS)
