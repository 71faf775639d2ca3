"""Checks of the hand-made 'feat' test domain (known answers in tests/test_asp.py)."""

from attachplan import State, World, check


@check
def door_open(world: World, a: str, b: str) -> bool:
    """Every door is open except r0 -> r3 (one way)."""
    return not (a == "r0" and b == "r3")


@check
def heavy(world: World, b: str) -> bool:
    """Ball b1 is too heavy to pick."""
    return b == "b1"


@check
def lit(world: World, *, state: State) -> bool:
    """The robot's room is painted."""
    return any(("painted", r) in state for (r,) in state.atoms("at"))


@check
def calm(world: World, *, state: State) -> bool:
    """Holding ball b2 is never allowed."""
    return ("b2",) not in state.atoms("holding")
