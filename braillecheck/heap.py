"""The C allocator told to keep the memory an inspection frees, for the next arrays (issue #17).

An inspection makes and frees hundreds of arrays of 0.1-30 MB (a 3 MP camera view: the (dots, rays, samples)
arrays of the ray fits, the image's contrast, masks and filtered copies). glibc's malloc gives each freed one back
to the kernel (an array over its mmap threshold is unmapped; the heap's top is trimmed once 2x that threshold is
free), and the next array of that size faults its pages in again, each zeroed by the kernel: ~20,000 minor page
faults in one inspection of the 3 MP view, ~80 MB zeroed. With the threshold fixed at :data:`MMAP_THRESHOLD_BYTES`
and the heap trimmed only past :data:`TRIM_THRESHOLD_BYTES` free, the arrays are taken from memory the process
already has (benchmarks/README.md, "Session 26, the camera view's speed"). The arithmetic is the same: only where
the arrays live moves, so every output is the same bit for bit. The cost: the process keeps the memory of its
largest inspection until it ends (its peak, which it reached anyway).
"""

from __future__ import annotations

import os
import sys

#: arrays up to this size are taken from the heap (glibc's own ceiling of its moving threshold, 64-bit: 32 MiB)
MMAP_THRESHOLD_BYTES = 32 * 1024 * 1024
#: the heap's top is given back to the kernel only when this much of it is free
TRIM_THRESHOLD_BYTES = 1024 * 1024 * 1024
#: glibc's mallopt parameters
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3

_done: dict = {}


def keep_freed() -> bool:
    """Set :data:`MMAP_THRESHOLD_BYTES` and :data:`TRIM_THRESHOLD_BYTES` in glibc's malloc, once per process.
    Returns whether they are set: not off Linux and glibc, nor where the environment sets malloc's parameters
    itself (a ``MALLOC_..._`` variable, ``GLIBC_TUNABLES`` with ``glibc.malloc``) or ``BRAILLECHECK_MALLOC=default``
    asks for glibc's defaults (to measure them); the results are the same either way."""
    if "set" in _done:
        return _done["set"]
    _done["set"] = False
    env = os.environ
    if (not sys.platform.startswith("linux") or env.get("BRAILLECHECK_MALLOC") == "default"
            or any(k.startswith("MALLOC_") and k.endswith("_") for k in env)
            or "glibc.malloc" in env.get("GLIBC_TUNABLES", "")):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None)
        if not hasattr(libc, "gnu_get_libc_version") or not hasattr(libc, "mallopt"):  # musl and others
            return False
        _done["set"] = bool(libc.mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)) and bool(
            libc.mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES))
    except (OSError, AttributeError):  # pragma: no cover - no C library to ask
        return False
    return _done["set"]
