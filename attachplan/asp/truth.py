"""Fast reads of a clingo assignment's truth values, for callbacks that read thousands per call.

``Assignment.value`` and ``Assignment.is_true`` allocate a C result cell per call (1.25 us measured,
against 0.22 us for the C call with one reused cell); :func:`reader` calls clingo's C function
``clingo_assignment_truth_value`` directly through clingo's own cffi module when that is available,
and falls back to ``Assignment.value`` otherwise.  Used by the planning heuristic's ``decide`` and the
INT propagator's read of a step's state.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import clingo

_lib: Any
_ffi: Any
try:  # clingo's cffi module (clingo >= 5.5)
    from clingo._internal import _ffi, _lib
except ImportError:  # pragma: no cover - another clingo build
    _lib = _ffi = None

FREE, TRUE, FALSE = 0, 1, 2
"""Truth values as :func:`reader` returns them (clingo's ``clingo_truth_value_t``)."""


def reader(assignment: clingo.Assignment) -> Callable[[int], int]:
    """A fast truth-value function of a solver literal: FREE, TRUE or FALSE (see the module docstring)."""
    rep = getattr(assignment, "_rep", None)
    if _lib is not None and rep is not None:
        fun, cell = _lib.clingo_assignment_truth_value, _ffi.new("clingo_truth_value_t*")

        def raw(lit: int) -> int:
            fun(rep, lit, cell)
            return int(cell[0])
        return raw
    val = assignment.value
    return lambda lit: {None: FREE, True: TRUE, False: FALSE}[val(lit)]
