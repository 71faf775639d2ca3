"""``python -m attachplan``: the command line."""

import sys

from attachplan.cli import main

sys.exit(main())
