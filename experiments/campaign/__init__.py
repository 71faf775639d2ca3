"""The experiment campaign: the grid of runs, the process runner, the result store (Dask: ``cluster``).

See experiments/README.md for the commands.
"""

from experiments.campaign.grid import METHODS, PROFILES, Method, Profile, RunSpec, build_grid, methods_for
from experiments.campaign.runner import Limits, execute, pending, run_all
from experiments.campaign.store import Store, atomic_write_text, read_jsonl

__all__ = [
    "METHODS", "PROFILES", "Method", "Profile", "RunSpec", "build_grid", "methods_for",
    "Limits", "execute", "pending", "run_all", "Store", "atomic_write_text", "read_jsonl",
]
