"""`python -m slung_plan`: see `slung_plan.cli`."""

import sys

from slung_plan.cli import main

sys.exit(main())
