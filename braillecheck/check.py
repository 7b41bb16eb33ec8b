"""Check measurements against a standard profile: tolerance columns and violations."""

from __future__ import annotations

import numpy as np

from .lazy_pandas import pd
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


#: Kinds with an upper limit only (the lower limit 0 is no tolerance limit).
ONE_SIDED = ("position",)


def decide(measurements: pd.DataFrame) -> np.ndarray:
    """Status of every measurement in the spirit of ISO 14253-1: 'violation' outside its
    tolerance, 'uncertain' inside it by less than its expanded uncertainty
    (`uncertainty_mm`), 'ok' otherwise. A measurement without an uncertainty is 'ok' or
    'violation' by its value alone."""
    m = measurements
    v = m["value_mm"].to_numpy(dtype=float)
    lo = m["min_mm"].to_numpy(dtype=float)
    hi = m["max_mm"].to_numpy(dtype=float)
    U = m["uncertainty_mm"].to_numpy(dtype=float) if "uncertainty_mm" in m.columns else np.zeros(len(m))
    U = np.where(np.isfinite(U), U, 0.0)
    margin = hi - v
    two = ~m["kind"].isin(ONE_SIDED).to_numpy()
    margin = np.where(two, np.minimum(margin, v - lo), margin)
    ok = m["ok"].to_numpy(dtype=bool)
    return np.where(~ok, "violation", np.where(margin < U, "uncertain", "ok"))


#: kinds whose violation must be proven beyond the measurement's uncertainty (:func:`unresolved_diameters`)
PROVEN_KINDS = ("dot_diameter",)


def unresolved_diameters(measurements: pd.DataFrame) -> tuple[pd.DataFrame, int]:
    """Dot diameters outside their tolerance by no more than their expanded uncertainty get status
    ``uncertain`` (ok NA) instead of ``violation``: ISO 14253-1 proves non-conformance only where the value
    lies outside the tolerance by more than U, so these are in the uncertainty zone, as a value inside the
    tolerance by less than U is (:func:`decide`'s ``uncertain``, ok True). Such a row is counted in
    ``counts.uncertain`` and shown in measurements.csv, but not in violations.csv.

    A dot's base edge is where its shading meets the paper's, and how far out it reads depends on the
    light, the blur and the resolution (``DIAMETER_METHOD_MM``, the blur's correction); U says how far
    that reading may be off. On rendered clean sheets the diameters that read outside 1.3-1.6 mm did so by
    0.000-0.111 mm with U 0.065-0.165 (capture_random tuning seeds 3, 5, 25, 39, 46, 55, 57, 65: a pit's weak
    far wall under a steep light, blur at 5 px/mm; benchmarks/README.md, "Session 15, missed dots and false
    diameters"); a dot really out (the matrix's 0.9 mm dot, 0.4 mm under) is still a violation. Pitches are
    decided by their value (their U is a tenth of their tolerance band). Rows already ``withheld`` or
    ``not_measured`` are kept. Returns (measurements, the number of rows made uncertain here).
    """
    if not len(measurements) or "uncertainty_mm" not in measurements.columns:
        return measurements, 0
    m = measurements
    v = m["value_mm"].to_numpy(dtype=float)
    excess = np.maximum(m["min_mm"].to_numpy(dtype=float) - v, v - m["max_mm"].to_numpy(dtype=float))
    U = m["uncertainty_mm"].to_numpy(dtype=float)
    held = (m["kind"].isin(PROVEN_KINDS).to_numpy() & (m["status"] == "violation").to_numpy()
            & np.isfinite(U) & (excess > 0) & (excess <= U))
    if not held.any():
        return m, 0
    m = m.copy()
    m.loc[held, "status"] = "uncertain"
    m["ok"] = m["ok"].astype("boolean")
    m.loc[held, "ok"] = pd.NA  # neither proven in nor out (a script filtering on ok == False counts none)
    return m, int(held.sum())


def withhold_on_print(measurements: pd.DataFrame, dots: pd.DataFrame) -> tuple[pd.DataFrame, int]:
    """Dot diameter violations of dots whose base edge printed ink crosses (`dots`' ``print_edge``, dots.detect):
    status ``withheld`` (the stroke's dark edge is read as the dot's, or hides it: the measurement cannot tell;
    the detection's warning says so and what to try). Returns (measurements, the rows withheld)."""
    on = dots.loc[dots["print_edge"].to_numpy(dtype=bool), "dot_id"]
    if not len(on) or not len(measurements):
        return measurements, 0
    held = ((measurements["kind"] == "dot_diameter").to_numpy() & measurements["id_a"].isin(set(on.tolist())).to_numpy()
            & (measurements["status"] == "violation").to_numpy())
    return withheld(measurements, held)


def withheld(measurements: pd.DataFrame, held: np.ndarray) -> tuple[pd.DataFrame, int]:
    """`measurements` with the rows `held` (a boolean mask) status ``withheld`` and ok NA (neither in nor out: the
    measurement cannot tell). Returns (measurements, the rows withheld); the same frame where none is."""
    if not held.any():
        return measurements, 0
    m = measurements.copy()
    m.loc[held, "status"] = "withheld"
    m["ok"] = m["ok"].astype("boolean")
    m.loc[held, "ok"] = pd.NA
    return m, int(held.sum())


#: kinds whose value is an absolute size: not measured without a known scale (--px-per-mm auto)
ABSOLUTE_KINDS = ("dot_horizontal", "dot_vertical", "cell", "line", "dot_diameter")


def violations(measurements: pd.DataFrame) -> pd.DataFrame:
    """The rows out of tolerance, except those whose status is ``not_measured`` (an absolute
    size under --px-per-mm auto, where the scale is the standard's nominal one), ``withheld`` (a
    diameter over the tolerance by less than a clipped edge's bias: dots.clipped.withhold_large) or
    ``uncertain`` (a diameter outside by less than its U: :func:`unresolved_diameters`)."""
    bad = ~measurements["ok"].fillna(True).astype(bool)  # NA: not measured, withheld, not proven
    if "status" in measurements.columns:
        bad &= ~measurements["status"].isin(["not_measured", "withheld", "uncertain"])
    return measurements[bad].reset_index(drop=True)
