"""``python -m rfp_sim``: the ``rfp-sim`` command line."""

import sys

from rfp_sim.cli import entry_point

sys.exit(entry_point())
