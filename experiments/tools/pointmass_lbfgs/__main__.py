"""`python -m pointmass_lbfgs`: see `pointmass_lbfgs.cli`."""

import sys

from pointmass_lbfgs.cli import main

sys.exit(0 if main() else 1)
