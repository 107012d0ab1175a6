"""``python -m ridecharge.analysis.schemes``: the ``ridecharge schemes`` command."""

import sys

from ridecharge.analysis.schemes import main_schemes

sys.exit(main_schemes())
