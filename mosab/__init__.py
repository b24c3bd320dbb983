"""mosab: learning long-horizon exploration for multi-object search.

Subpackages: :mod:`mosab.sim` (the batched 2D world).  The command line is
:mod:`mosab.cli`; components are chosen by name through :mod:`mosab.registry`.
Importing ``mosab`` registers the gymnasium env ``mosab/MultiObjectSearch-v0``.
"""

import os as _os

# numba's default OpenMP threading layer and torch's own OpenMP runtime spin against
# each other on a few cores (a 4096-sample PPO update took minutes instead of
# seconds); numba's built-in work queue does not spin.  Set before numba loads.
_os.environ.setdefault("NUMBA_THREADING_LAYER", "workqueue")

__version__ = "0.1.0"

GYM_ENV_ID = "mosab/MultiObjectSearch-v0"


def _register_gym_env() -> None:
    """Register the gymnasium env by name, so that ``import mosab`` (or
    ``gym.make("mosab:mosab/MultiObjectSearch-v0")``, which imports ``mosab``) is
    enough.  The entry point is a string: the env's module (numba, the task)
    loads only at ``gym.make``."""
    import gymnasium as gym

    if GYM_ENV_ID not in gym.registry:  # re-registering an id makes gymnasium warn
        gym.register(id=GYM_ENV_ID, entry_point="mosab.task.gym_env:MultiObjectSearchGym")


_register_gym_env()
