"""Checks of the 'lamp' test domain (known answers in tests/test_asp.py)."""

from attachplan import World, check


@check
def bright(world: World, c: str) -> bool:
    """Cells c1 and c3 are bright."""
    return c in ("c1", "c3")


@check
def cursed(world: World, c: str) -> bool:
    """Nobody may stand on c2."""
    return c == "c2"
