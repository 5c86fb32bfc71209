"""`python -m slung_train.pointmass`: see `slung_train.pointmass.cli`."""

import sys

from slung_train.pointmass.cli import main

sys.exit(0 if main() else 1)
