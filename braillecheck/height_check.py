"""Height measurements against a profile: dot_height rows, the percentile rule, shapes.

Kinds added to measurements.csv when a sheet has heights:

* ``dot_height``: one row per dot on the lattice, its height over the local paper in mm,
  against the profile's per-dot ``dot_height_mm`` limits;
* ``dot_height_pN``: one row per percentile rule of the profile (EN ISO 17351: at most 5 %
  of the readings below 0.12 mm and at most 1 % below 0.10 mm). "At most q of n readings
  below t" is the same as "the reading of rank floor(q n) (0-based, ascending) is at least
  t", so the row's value_mm is that reading and min_mm is t;
* ``dot_shape``: a burst dot (any profile), or a flat-topped one where the profile asks
  for domed dots (``dot_shape: domed``); value_mm is the dot's height.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .measure import COLUMNS

HEIGHT_KINDS = ("dot_height", "dot_shape")


def percentile_reading(heights: np.ndarray, share: float) -> float:
    """The reading of rank floor(share * n) (0-based) of the sorted heights."""
    h = np.sort(np.asarray(heights, float)[np.isfinite(heights)])
    if h.size == 0:
        return float("nan")
    return float(h[min(int(np.floor(share * h.size)), h.size - 1)])


def height_rows(dots: pd.DataFrame, profile) -> pd.DataFrame:
    """Measurement rows (COLUMNS) for the heights and shapes of assigned dots."""
    d = dots[(dots["line"] >= 0) & np.isfinite(dots["height_mm"])]
    tol = getattr(profile, "dot_height_mm", None)
    nom, lo, hi = (tol.nominal, tol.min, tol.max) if tol is not None else (np.nan, np.nan, np.nan)
    rows = []
    for r in d.itertuples(index=False):
        v = float(r.height_mm)
        ok = True if tol is None else bool(lo - 1e-9 <= v <= hi + 1e-9)
        rows.append(("dot_height", int(r.line), int(r.cell), int(r.dot), int(r.dot), int(r.dot_id), int(r.dot_id),
                     v, nom, lo, hi, ok))
    for rule in getattr(profile, "dot_height_percentiles", []) or []:
        share = rule["percent"] / 100.0
        v = percentile_reading(d["height_mm"].to_numpy(), share)
        rows.append((f"dot_height_p{rule['percent']:g}", -1, -1, -1, -1, -1, -1, v, np.nan, rule["min"], np.inf,
                     bool(np.isfinite(v) and v >= rule["min"] - 1e-9)))
    want_domed = getattr(profile, "dot_shape", "") == "domed"
    if "shape" in d:
        for r in d.itertuples(index=False):
            if r.shape == "burst" or (want_domed and r.shape == "flat"):
                rows.append(("dot_shape", int(r.line), int(r.cell), int(r.dot), int(r.dot), int(r.dot_id),
                             int(r.dot_id), float(r.height_mm), np.nan, np.nan, np.nan, False))
    return pd.DataFrame(rows, columns=COLUMNS)


def add_height_rows(result, profile) -> None:
    """Append height rows to an InspectionResult and update its violations and summary."""
    from .check import violations as select

    rows = height_rows(result.dots, profile)
    m = result.measurements
    if "side" in m.columns:
        rows.insert(0, "side", "recto")
    result.measurements = pd.concat([m, rows], ignore_index=True) if len(rows) else m
    result.violations = select(result.measurements)
    s = result.summary
    s["pass"] = bool(len(result.violations) == 0)
    s["counts"]["measurements"] = int(len(result.measurements))
    s["counts"]["violations"] = int(len(result.violations))
    by = s["counts"]["violations_by_kind"]
    for k in sorted(set(rows["kind"])):
        by[k] = int((result.violations["kind"] == k).sum())
    h = result.dots["height_mm"].to_numpy(float)
    on = (result.dots["line"] >= 0).to_numpy() & np.isfinite(h)
    tol = getattr(profile, "dot_height_mm", None)
    rules = getattr(profile, "dot_height_percentiles", []) or []
    limit = max([tol.min if tol is not None else 0.0] + [r["min"] for r in rules])
    # listed: every dot below the limit, also those off the lattice (line -1, no measurement row)
    low = result.dots[np.isfinite(h) & (h < limit)]
    s["height"] = {
        "n": int(on.sum()),
        "median_mm": float(np.median(h[on])) if on.any() else None,
        "min_mm": float(h[on].min()) if on.any() else None,
        "max_mm": float(h[on].max()) if on.any() else None,
        "limits": ({"nominal_mm": tol.nominal, "min_mm": tol.min, "max_mm": (None if not np.isfinite(tol.max)
                    else tol.max), "source": tol.source} if tol is not None else None),
        "percentile_rules": rules,
        "low_limit_mm": limit,
        # every dot below the profile's lowest height limit, by line / cell / dot
        "low_dots": [{"dot_id": int(r.dot_id), "line": int(r.line), "cell": int(r.cell), "dot": int(r.dot),
                      "height_mm": round(float(r.height_mm), 4)} for r in low.itertuples(index=False)],
        "shapes": ({k: int(v) for k, v in result.dots.loc[on, "shape"].value_counts().items()}
                   if "shape" in result.dots else {}),
    }
