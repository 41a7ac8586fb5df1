"""``python -m rfp_sim``: the ``rfp-sim`` command line."""

import sys

from rfp_sim.cli import main

sys.exit(main())
