"""pandas for the pipeline's modules, imported on the first use of one of its names (issue #17).

The processing of a sheet first builds a table at the end of its dots stage (``dots.detect.dot_table``): until
then it is OpenCV and numpy. ``from .lazy_pandas import pd`` in the modules an inspection imports lets the
command import pandas in its preload thread (``lazy_scipy.preload``) beside the processing's first part,
instead of on the main thread before the processing can start. ``pd.DataFrame`` and every other name is
pandas' own object (looked up in pandas the first time, kept after): the same tables, dtypes and behaviour.
The Python API gets DataFrames as before; ``import braillecheck.pipeline`` no longer imports pandas, the first
inspection does."""

from __future__ import annotations

import importlib


class _Pandas:
    """Stands for the ``pandas`` module: an attribute is pandas' own, imported on the first one asked for (a
    module that another thread is importing is waited for by Python's import lock)."""

    def __getattr__(self, name: str):
        value = getattr(importlib.import_module("pandas"), name)
        if not name.startswith("__"):
            setattr(self, name, value)  # the next lookup is an attribute's, not a call
        return value

    def __repr__(self) -> str:
        return "<pandas, imported on first use (braillecheck.lazy_pandas)>"


#: ``pd.DataFrame``, ``pd.NA``, ``pd.concat``, ... : pandas' own names
pd = _Pandas()
