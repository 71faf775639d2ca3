"""The ASP backend: PDDL with checks compiled to a lifted clingo program.

:mod:`attachplan.asp.names` is the two-way name map, :mod:`attachplan.asp.compile`
builds the program (fixed parts in ``encoding.lp``, generated rules and
instance facts), :mod:`attachplan.asp.propagator` is the ``int`` level and
:mod:`attachplan.asp.backend` runs the levels (docs/levels.md) over the horizon.
"""
