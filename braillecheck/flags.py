"""The library's parameter names as the command line's flags, for messages a CLI user reads.

The library says ``light=top`` (the keyword of :class:`~braillecheck.options.DotOptions`); the
command line says ``--light top``. :func:`as_flags` rewrites a message; :func:`summary_as_flags`
the messages of a summary (``notes``, ``warnings``, ``reason``, ...) that the CLI writes into
summary.json and the report shows.
"""

from __future__ import annotations

import re

#: the library's parameter names (Inspector, DotOptions, calibrate) and the flags that set them
FLAGS = {"calibration": "--calibration", "dpi": "--dpi", "px_per_mm": "--px-per-mm", "standard": "--standard",
         "side": "--side", "expect": "--expect", "page": "--page", "orientation": "--orientation",
         "light": "--light", "threshold": "--threshold", "detector": "--detector", "min_dot_mm": "--min-dot-mm",
         "min_strength": "--min-strength", "board": "--board", "square_mm": "--square",
         "radial_terms": "--radial", "reference": "--reference"}
#: library settings that are a flag of their own on the command line
FLAG_VALUES = {"mode='ink'": "--ink", "mode='embossed'": "--embossed", "shared_light=False": "--no-shared-light",
               "weighted_centroid=True": "--weighted-centroid"}
#: the keys of a summary whose strings (or lists of strings) are messages
MESSAGE_KEYS = ("notes", "warnings", "note", "reason", "why", "message")

_PARAM = re.compile(r"\b(" + "|".join(FLAGS) + r")=('([^']*)'|[^\s,;:)]*)")


def as_flags(message: str) -> str:
    """A library message with every ``name=value`` of a known parameter written as ``--flag value``."""
    for lib, flag in FLAG_VALUES.items():
        message = message.replace(lib, flag)
    # "calibration=" alone (no value) is the flag alone
    return _PARAM.sub(lambda m: f"{FLAGS[m.group(1)]} {m.group(3) if m.group(3) is not None else m.group(2)}".rstrip(),
                      message)


def summary_as_flags(obj):
    """`obj` (a summary, or any part of one) with the messages under :data:`MESSAGE_KEYS` as flags, in place."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            if k in MESSAGE_KEYS and isinstance(v, str):
                obj[k] = as_flags(v)
            elif k in MESSAGE_KEYS and isinstance(v, list):
                obj[k] = [as_flags(x) if isinstance(x, str) else summary_as_flags(x) for x in v]
            else:
                summary_as_flags(v)
    elif isinstance(obj, list):
        for v in obj:
            summary_as_flags(v)
    return obj
