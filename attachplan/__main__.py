"""``python -m attachplan``: the command line."""

from attachplan.cli import run

run()
