"""Checks of the 'lamps' test domain; each false value comes with a refutation (docs/api.md#refutations)."""

from attachplan import Refuted, State, World, check


@check
def wired(world: World, lamp: str, switch: str) -> bool | Refuted:
    """Lamp l3 is wired to no switch (its lamp alone decides: args=(0,)); l4 only to s2 (both arguments matter)."""
    if lamp == "l3":
        return Refuted(args=(0,))
    return not (lamp == "l4" and switch == "s1")


@check
def power_ok(world: World, *, state: State) -> bool | Refuted:
    """l1 and l2 together overload the circuit, whatever else burns."""
    if ("on", "l1") in state and ("on", "l2") in state:
        return Refuted(atoms=[("on", "l1"), ("on", "l2")])
    return True
