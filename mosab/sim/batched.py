"""Batched numba kernels compiled twice: split over numba's threads for large
batches, run on the calling thread for small ones.

With the ``workqueue`` threading layer (set in :mod:`mosab`, because OpenMP's
spinning threads fight torch's) every parallel launch costs ~0.1 ms, more than
a 16-env motion step takes on one thread: measured on 2 cores, world steps at 16
envs ran 17.6k env-steps/s split over 2 threads and 27.7k on one; at 64 envs
splitting wins (25.3k vs 22.9k).  The serial copy loops ``prange`` as ``range``,
so both give the same results (each env's output is written by one iteration).
"""
from __future__ import annotations

import functools
import types

from numba import get_num_threads, njit

from mosab import NUMBA_THREADING_LAYER

#: Batches of at least this many envs are split over the threads (a TBB launch is
#: ~25x cheaper than a work-queue one, so smaller batches pay for it).
PARALLEL_MIN_ENVS = 16 if NUMBA_THREADING_LAYER == "tbb" else 64


class BatchedKernel:
    """Calls the parallel or the serial compilation of one kernel; the batch size
    is the leading dimension of the kernel's first argument."""

    def __init__(self, fn):
        self.parallel = njit(parallel=True, cache=True)(fn)
        serial = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__, fn.__defaults__, fn.__closure__)
        serial.__qualname__ = f"{fn.__qualname__}__serial"  # its own cache file
        self.serial = njit(cache=True)(serial)
        self.py_func = fn
        functools.update_wrapper(self, fn)

    def __call__(self, *args, **kwargs):
        if args[0].shape[0] >= PARALLEL_MIN_ENVS and get_num_threads() > 1:
            return self.parallel(*args, **kwargs)
        return self.serial(*args, **kwargs)


def batched_kernel(fn) -> BatchedKernel:
    """Decorator for a kernel whose outer ``prange`` runs over envs (or envs x items)."""
    return BatchedKernel(fn)
