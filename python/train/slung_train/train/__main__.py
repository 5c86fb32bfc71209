"""`python -m slung_train.train`: see `slung_train.train.cli`."""

from slung_train.train.cli import main

main()
