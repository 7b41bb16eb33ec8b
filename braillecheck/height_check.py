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

HEIGHT_KINDS = ("dot_height", "dot_shape")  # and dot_height_pN, one per percentile rule


def _is_height_kind(kinds: pd.Series) -> pd.Series:
    return kinds.isin(HEIGHT_KINDS) | kinds.str.startswith("dot_height_p")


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


HEIGHT_NOT_MEASURED = "dot height not measured"


def height_limits(tol) -> dict:
    """A profile's dot height tolerance as summary.json's ``height.limits`` (mm; max None when open)."""
    return {"nominal_mm": tol.nominal, "min_mm": tol.min, "max_mm": tol.max if np.isfinite(tol.max) else None,
            "source": tol.source}


def height_not_measured_note(profile) -> str:
    """The note of a sheet inspected from one image under a standard with a height tolerance: what one image
    cannot measure, and how to measure it."""
    t = profile.dot_height_mm
    span = (f"about {t.nominal:g} mm" if not t.min > 0 else
            f"{t.min:g}-{t.max:g} mm" if np.isfinite(t.max) else f"at least {t.min:g} mm")
    return (f"{HEIGHT_NOT_MEASURED}: {profile.name} asks for dots {span} high; one image measures positions and "
            "diameters, not heights: a low dot read as a dot is not flagged (only sites left empty whose weak "
            "shading is read on the lattice are reported as low dots), and a sheet embossed low throughout is not told "
            "from a nominal one. To measure heights, photograph the sheet under three or more lights (braillecheck "
            "inspect --lights; README, \"Dot height from several lights\")")


def add_height_rows(result, profile) -> None:
    """Append height rows to an InspectionResult and update its violations, findings and
    summary. A height has no expanded uncertainty yet (``uncertainty_mm`` is empty), so its
    status is ok or violation by its value alone."""
    from .check import decide
    from .check import violations as select

    rows = height_rows(result.dots, profile)
    rows["uncertainty_mm"] = np.nan
    rows["status"] = decide(rows) if len(rows) else pd.Series(dtype=object)
    m = result.measurements
    if "side" in m.columns:
        rows.insert(0, "side", "recto")
    result.measurements = pd.concat([m, rows], ignore_index=True) if len(rows) else m
    result.violations = select(result.measurements)
    s = result.summary
    s["pass"] = bool(len(result.violations) == 0) and not s.get("incomplete")  # (lattice sites not read: not passed)
    s["verdict"] = "fail" if len(result.violations) else "incomplete" if s.get("incomplete") else "pass"
    s["counts"]["measurements"] = int(len(result.measurements))
    s["counts"]["violations"] = int(len(result.violations))
    by = s["counts"]["violations_by_kind"]
    for k in sorted(set(rows["kind"])):
        by[k] = int((result.violations["kind"] == k).sum())
    result.findings = height_findings(result)
    s["counts"]["findings"] = int(len(result.findings))
    h = result.dots["height_mm"].to_numpy(float)
    on = (result.dots["line"] >= 0).to_numpy() & np.isfinite(h)
    tol = getattr(profile, "dot_height_mm", None)
    rules = getattr(profile, "dot_height_percentiles", []) or []
    limit = max([tol.min if tol is not None else 0.0] + [r["min"] for r in rules])
    # listed: every dot below the limit, also those off the lattice (line -1, no measurement row)
    low = result.dots[np.isfinite(h) & (h < limit)]
    s["notes"] = [n for n in s.get("notes", []) if not str(n).startswith(HEIGHT_NOT_MEASURED)]
    s["height"] = {
        "measured": True,
        "n": int(on.sum()),
        "median_mm": float(np.median(h[on])) if on.any() else None,
        "min_mm": float(h[on].min()) if on.any() else None,
        "max_mm": float(h[on].max()) if on.any() else None,
        "limits": height_limits(tol) if tol is not None else None,
        "percentile_rules": rules,
        "low_limit_mm": limit,
        # every dot below the profile's lowest height limit, by line / cell / dot
        "low_dots": [{"dot_id": int(r.dot_id), "line": int(r.line), "cell": int(r.cell), "dot": int(r.dot),
                      "height_mm": round(float(r.height_mm), 4)} for r in low.itertuples(index=False)],
        "shapes": ({k: int(v) for k, v in result.dots.loc[on, "shape"].value_counts().items()}
                   if "shape" in result.dots else {}),
    }


def height_findings(result) -> pd.DataFrame:
    """The sheet's findings (the inspection's own, or :func:`braillecheck.findings.find_findings`
    on the geometric violations when it has none) followed by one finding per height violation: a low or high dot, a
    percentile rule not met, a burst or flat dot."""
    from .findings import COLUMNS as FCOLS
    from .findings import find_findings

    v = result.violations
    hk = _is_height_kind(v["kind"]) if len(v) else pd.Series(False, index=v.index)
    # the geometric findings are the inspection's own (the height rows add no geometric violation)
    found = result.findings
    if found is None:
        found, _ = find_findings(result.dots, result.measurements, v[~hk], result.summary)
    dots = result.dots.set_index("dot_id")
    rows = []
    for r in v[hk].itertuples(index=False):
        row = dict.fromkeys(FCOLS, np.nan)
        row.update(side=getattr(r, "side", "recto"), line=0, cell=0, cell_last=0, dot=0, violations=1,
                   value_mm=float(r.value_mm), dot_ids="")
        if r.id_a >= 0 and r.id_a in dots.index:
            d = dots.loc[r.id_a]
            row.update(line=int(r.line) + 1, cell=int(r.cell) + 1, cell_last=int(r.cell) + 1, dot=int(r.dot_a),
                       x_mm=float(d["x_mm"]), y_mm=float(d["y_mm"]), x0_mm=float(d["x_mm"]), y0_mm=float(d["y_mm"]),
                       x1_mm=float(d["x_mm"]), y1_mm=float(d["y_mm"]), dot_ids=str(int(r.id_a)))
        where = f"line {int(r.line) + 1}, cell {int(r.cell) + 1}, dot {int(r.dot_a)}"
        if r.kind == "dot_height":
            low = r.value_mm < r.min_mm
            row.update(cause="low_dot" if low else "high_dot", nominal_mm=float(r.nominal_mm),
                       size_mm=float(r.value_mm - r.nominal_mm),
                       description=f"dot {'too low' if low else 'too high'}: {where}, {r.value_mm:.3f} mm high "
                                   f"(tolerance {r.min_mm:.2f}-{r.max_mm:.2f} mm)")
        elif r.kind == "dot_shape":
            shape = dots.loc[r.id_a, "shape"] if r.id_a in dots.index else "odd"
            row.update(cause=f"{shape}_dot", description=f"{shape} dot: {where}, {r.value_mm:.3f} mm high")
        else:  # a percentile rule over the whole sheet
            pct = r.kind[len("dot_height_p"):]
            row.update(cause="height_rule", nominal_mm=float(r.min_mm),
                       description=f"too many low dots: the {pct} % reading is {r.value_mm:.3f} mm, below "
                                   f"{r.min_mm:.2f} mm (at most {pct} % of the dots may be lower)")
        rows.append(row)
    if not rows:
        return found
    extra = pd.DataFrame(rows, columns=FCOLS)
    extra["finding"] = np.arange(len(found) + 1, len(found) + len(extra) + 1)
    for c in ("line", "cell", "cell_last", "dot", "violations"):
        extra[c] = extra[c].astype(int)
    return pd.concat([found, extra], ignore_index=True)[FCOLS] if len(found) else extra[FCOLS]
