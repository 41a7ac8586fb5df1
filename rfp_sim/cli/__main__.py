import sys

from rfp_sim.cli import entry_point

sys.exit(entry_point())
