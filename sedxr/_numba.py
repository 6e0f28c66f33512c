"""Numba policy in one place: every kernel module takes its decorators from here.

``cache=True`` keeps compiled kernels between sessions (numba checks only the file of the
cached kernel itself, not those of the kernels it calls: after editing one kernel module,
delete the caches, ``find sedxr -name "*.nb[ic]" -delete``, before timing or testing the
change locally; a fresh checkout has none); ``fastmath`` stays off
because the analytical solver is checked to 1e-10 against a high-precision
reference and the DEM is checked for bitwise restart.  ``parallel`` kernels use
at most ``SEDXR_NUM_THREADS`` threads (default: all cores); inside dask worker
threads call :func:`single_threaded` to avoid oversubscribing the cores.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from typing import Any

import numba

__all__ = ["njit", "pnjit", "prange", "single_threaded"]

prange = numba.prange


def njit(*args: Any, **kwargs: Any) -> Any:
    kwargs.setdefault("cache", True)
    kwargs.setdefault("fastmath", False)
    kwargs.setdefault("nogil", True)
    return numba.njit(*args, **kwargs)


def pnjit(*args: Any, **kwargs: Any) -> Any:
    """Like :func:`njit` with ``parallel=True``."""
    kwargs.setdefault("parallel", True)
    return njit(*args, **kwargs)


if "SEDXR_NUM_THREADS" in os.environ:
    numba.set_num_threads(int(os.environ["SEDXR_NUM_THREADS"]))


@contextlib.contextmanager
def single_threaded() -> Iterator[None]:
    """Run numba parallel kernels on one thread inside the block (for dask worker threads)."""
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(old)
