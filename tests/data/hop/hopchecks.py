"""Checks of the hand-made 'hop' test domain (known answers, see tests)."""

from attachplan import State, World, check


@check
def can_hop(world: World, a: str, b: str) -> bool:
    """Hops from c1 to c2 are forbidden (a 'broken bridge')."""
    return not (a == "c1" and b == "c2")


@check
def safe(world: World, *, state: State) -> bool:
    """Never stand on an odd cell while the flag is up."""
    cells = [c for (c,) in state.atoms("at")]
    return not (("flag",) in state and any(world.value("pos", c) % 2 == 1 for c in cells))
