"""slung: n quadrotors carrying a payload on rigid links, as a vectorized RL environment.

The environment is Rust (the extension module `slung.slung`, built from crates/python by
maturin); this package re-exports it, so ``import slung; slung.VecEnv(...)`` is the API.
Type stubs: ``slung/slung.pyi``. The training tools are the sibling package ``slung_train``,
installed by the same wheel (``pip install .`` at the repository root).
"""

from .slung import *  # noqa: F401,F403  (VecEnv, Snapshot)
from .slung import __version__  # noqa: F401
