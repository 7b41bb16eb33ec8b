"""Is an image given a scale (``--dpi`` / ``--px-per-mm N``) a flat scan? A camera photo read as one.

A scan has one scale over the whole sheet. A camera's photo has not: seen at an angle, the lattice's
rows converge (perspective: the scale changes linearly across the sheet), and a lens's distortion
changes it with the distance from the image's centre; either changes the pitches along the lines and
across them alike. A printer's variation changes one of them: a hand brailler's carriage steps a line's
cells unevenly (DSBI's real scans: the cell pitch 2 % shorter at one side of a page, its line pitch as
at the other), a paper feed stretches the lines down the sheet.

The check: every pair of neighbouring cells on a line (the same dot, one cell apart) gives a local
cell pitch, every pair of neighbouring lines (the same cell and dot) a local line pitch; the log of
each is fitted (least squares) on the pair's position on the sheet (x, y: perspective) and its
squared distance from the image's centre (lens distortion). A term that changes both pitches the
same way, each by `FLAT_CHANGE_PCT` or more over the sheet's dots and by `FLAT_T_MIN` standard
errors or more, is said.
"""

from __future__ import annotations

import numpy as np

#: the least change of a pitch over the sheet (%, end to end of the dots) that is said: a flat scan's
#: cell and line pitches change by under 0.3 % (DSBI's real scans, the rendered scans; benchmarks/README.md,
#: "Session 23, calibration U, --dpi on a photo"); 1 % changes a 6 mm cell pitch by 0.06 mm across the sheet
FLAT_CHANGE_PCT = 1.0
#: ... and its least significance (the term over its standard error)
FLAT_T_MIN = 5.0
#: fewest neighbour pairs of a kind for a fit
MIN_PAIRS = 30


def _pairs(dots, step: str, same: tuple[str, ...]):
    """(midpoints (n, 2) plane mm, midpoints (n, 2) input px, lengths mm) of the pairs one `step` apart with
    the same `same` columns."""
    key = ["side", *same, step] if "side" in dots.columns else [*same, step]
    a = dots[key + ["plane_x_mm", "plane_y_mm", "x_px", "y_px"]].copy()
    b = a.copy()
    b[step] = b[step] - 1
    m = a.merge(b, on=key, suffixes=("", "_n"))
    p0 = m[["plane_x_mm", "plane_y_mm"]].to_numpy(float)
    p1 = m[["plane_x_mm_n", "plane_y_mm_n"]].to_numpy(float)
    q = (m[["x_px", "y_px"]].to_numpy(float) + m[["x_px_n", "y_px_n"]].to_numpy(float)) / 2
    return (p0 + p1) / 2, q, np.linalg.norm(p1 - p0, axis=1)


def _fit(mid_mm, mid_px, length_mm, size_px, terms):
    """Per term (x, y, r2): (its change of the pitch over the dots, %, its t value)."""
    w, h = size_px
    c = np.array([(w - 1) / 2, (h - 1) / 2])
    r2 = np.sum((mid_px - c) ** 2, axis=1) / float(np.sum(c ** 2))
    xy = mid_mm - np.median(mid_mm, axis=0)
    cols = {"x": xy[:, 0], "y": xy[:, 1], "r2": r2}
    A = np.column_stack([np.ones(len(length_mm))] + [cols[t] for t in terms])
    y = np.log(length_mm)
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    res = y - A @ coef
    dof = max(1, len(y) - A.shape[1])
    # a robust scale of the residuals (a misread pair is not noise)
    s = 1.4826 * float(np.median(np.abs(res - np.median(res))))
    s = max(s, 1e-9)
    cov = s * s * np.linalg.pinv(A.T @ A) * len(y) / dof
    out = {}
    for i, t in enumerate(terms, 1):  # signed: the change from the term's least value to its largest
        out[t] = (100.0 * float(np.expm1(coef[i] * float(np.ptp(cols[t])))), abs(coef[i]) / float(np.sqrt(cov[i, i])))
    return out


def flat_scan_check(dots, size_px: tuple[int, int], scale_option: str) -> dict:
    """Does the lattice's pitch change across the sheet as a camera's photo's does? ``{"flat": bool, "changes":
    {term: {pitch: pct}}, "warning": str or None}`` (``flat`` None where too few pairs were found).

    A term is said where it changes the cell pitch and the line pitch alike: the same sign, each by
    `FLAT_CHANGE_PCT` or more and `FLAT_T_MIN` standard errors (a view's scale changes both directions at once;
    a hand brailler's carriage or a paper feed changes one: DSBI's real scans)."""
    fits = {}
    for kind, step, same in (("cell pitch", "cell", ("line", "dot")), ("line pitch", "line", ("cell", "dot"))):
        mid_mm, mid_px, length = _pairs(dots, step, same)
        good = np.isfinite(length) & (length > 0)
        if good.sum() < MIN_PAIRS:
            return {"flat": None, "changes": {}, "warning": None}
        fits[kind] = _fit(mid_mm[good], mid_px[good], length[good], size_px, ("x", "y", "r2"))
    found: dict = {}
    for term in ("x", "y", "r2"):
        (a, ta), (b, tb) = fits["cell pitch"][term], fits["line pitch"][term]
        if a * b > 0 and min(abs(a), abs(b)) >= FLAT_CHANGE_PCT and min(ta, tb) >= FLAT_T_MIN:
            found[term] = {"cell pitch": round(a, 2), "line pitch": round(b, 2)}
    if not found:
        return {"flat": True, "changes": {}, "warning": None}
    persp = "x" in found or "y" in found
    lens = "r2" in found
    # (a steep view's perspective is not linear: it leaves a part with the distance from the centre too)
    how = ("the lattice's rows converge (perspective" + (", perhaps with lens distortion)" if lens else ")")
           if persp else "the pitch changes with the distance from the image's centre (lens distortion)")
    most = {k: max(abs(v[k]) for v in found.values()) for k in ("cell pitch", "line pitch")}
    said = "; ".join(f"the {kind} by {pct:.1f} %" for kind, pct in most.items())
    warning = (f"not a flat scan? The pitch changes across the sheet ({said} from one end of the dots to the "
               f"other): {how}, as in a camera's photo, but {scale_option} reads the image as a flat scan, one scale "
               f"all over, so the pitches are measured wrong by as much. For a photo calibrate the camera "
               f"(braillecheck calibrate) and give calibration= (or px_per_mm='auto' to read it without "
               f"measuring); for a scan, lay the sheet flat on the glass")
    return {"flat": False, "changes": found, "warning": warning}
