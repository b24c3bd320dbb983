"""mosab: learning long-horizon exploration for multi-object search.

Subpackages: :mod:`mosab.sim` (the batched 2D world).  The command line is
:mod:`mosab.cli`; components are chosen by name through :mod:`mosab.registry`.
Importing ``mosab`` registers the gymnasium env ``mosab/MultiObjectSearch-v0``.
"""

import os as _os


def _numba_threading_layer() -> str:
    """numba's threading layer, chosen before numba loads (``NUMBA_THREADING_LAYER``
    set by the user wins).  OpenMP, numba's default, spins against torch's own OpenMP
    runtime on a few cores (a PPO update took minutes instead of seconds); its work
    queue does not spin but costs ~0.1 ms per parallel launch, more than a 16-env
    world step.  TBB (the ``tbb`` wheel) launches in ~4 us and does not spin against
    torch, so it is taken where its library loads."""
    requested = _os.environ.get("NUMBA_THREADING_LAYER")
    if requested not in (None, "tbb"):
        return requested
    loaded = _load_tbb()  # a requested tbb that cannot load: numba says so
    layer = requested or ("tbb" if loaded else "workqueue")
    _os.environ["NUMBA_THREADING_LAYER"] = layer
    return layer


def _load_tbb() -> bool:
    """Load libtbb into the process.  The wheel puts it in ``<env>/lib``, off the
    loader's path; numba's TBB pool then links against the copy already loaded."""
    import ctypes
    import sys

    for lib in ("libtbb.so.12", _os.path.join(sys.prefix, "lib", "libtbb.so.12")):
        try:
            ctypes.CDLL(lib, mode=ctypes.RTLD_GLOBAL)
            return True
        except OSError:
            continue
    return False


NUMBA_THREADING_LAYER = _numba_threading_layer()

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
