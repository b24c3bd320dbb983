"""mosab: learning long-horizon exploration for multi-object search.

Subpackages: :mod:`mosab.sim` (the batched 2D world).  The command line is
:mod:`mosab.cli`; components are chosen by name through :mod:`mosab.registry`.
"""

import os as _os

# numba's default OpenMP threading layer and torch's own OpenMP runtime spin against
# each other on a few cores (a 4096-sample PPO update took minutes instead of
# seconds); numba's built-in work queue does not spin.  Set before numba loads.
_os.environ.setdefault("NUMBA_THREADING_LAYER", "workqueue")

__version__ = "0.1.0"
