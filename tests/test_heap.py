"""The allocator keeps the memory an inspection frees (braillecheck.heap, issue #17): a freed array's pages are
reused by the next array, not faulted in (and zeroed) again; the inspection sets it itself."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc only")

#: in a fresh process: inspect() (of an image with nothing on it: it fails, after its start), then the minor page
#: faults of a 16 MB array made again after one of that size was freed
CHILD = r"""
import resource, sys
import numpy as np
from braillecheck.pipeline import Inspector
try:
    Inspector(dpi=200.0).inspect(np.full((60, 60), 0.8))
except Exception:
    pass
from braillecheck import heap
a = np.ones(2_000_000); del a  # 16 MB, freed
f = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
b = np.ones(2_000_000)
print(heap._done.get("set"), resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f)
"""


def _child(**env):
    out = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=120,
                         env={**os.environ, **env}, check=True).stdout.split()
    return out[0], int(out[1])


def test_freed_arrays_are_reused():
    kept, faults = _child()
    assert kept == "True"
    # 16 MB is ~3900 pages of 4 kB (8 of 2 MB where the kernel gives huge pages): reused here, none faulted
    assert faults < 4


def test_defaults_fault_again():  # what the setting saves (and that it can be left off to measure)
    kept, faults = _child(BRAILLECHECK_MALLOC="default")
    assert kept == "False"
    assert faults >= 8  # (330-841 on the sessions' machine: glibc unmapped the freed array)
