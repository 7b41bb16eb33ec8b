"""Check measurements against a standard profile: tolerance columns and violations."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .measure import COLUMNS
from .standards import Profile

_KIND_TOLERANCE = {
    "dot_horizontal": "dot_pitch_mm",
    "dot_vertical": "dot_pitch_mm",
    "cell": "cell_pitch_mm",
    "line": "line_pitch_mm",
    "dot_diameter": "dot_diameter_mm",
}


def apply_profile(measurements: pd.DataFrame, profile: Profile) -> pd.DataFrame:
    """Add nominal_mm, min_mm, max_mm and ok to every measurement."""
    m = measurements.copy()
    nominal = np.full(len(m), np.nan)
    lo = np.full(len(m), np.nan)
    hi = np.full(len(m), np.nan)
    for kind, q in _KIND_TOLERANCE.items():
        t = getattr(profile, q)
        sel = (m["kind"] == kind).to_numpy()
        nominal[sel], lo[sel], hi[sel] = t.nominal, t.min, t.max
    sel = (m["kind"] == "position").to_numpy()
    nominal[sel], lo[sel], hi[sel] = 0.0, 0.0, profile.max_position_deviation_mm
    m["nominal_mm"], m["min_mm"], m["max_mm"] = nominal, lo, hi
    v = m["value_mm"].to_numpy()
    m["ok"] = (v >= lo - 1e-9) & (v <= hi + 1e-9)
    return m[[c for c in m.columns if c not in COLUMNS] + COLUMNS]  # leading extras (e.g. side) kept


def violations(measurements: pd.DataFrame) -> pd.DataFrame:
    return measurements[~measurements["ok"].astype(bool)].reset_index(drop=True)
