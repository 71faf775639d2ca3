"""The forward-search backend: attachplan's own lazy search and the unified-planning bridge.

:mod:`attachplan.search.lazy` is the search over the grounded problem
(:class:`~attachplan.search.lazy.LazySearch`); ``backend``, ``up_compile``
and ``engine`` wrap it and the unified-planning engines.
"""
