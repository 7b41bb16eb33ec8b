"""The sheet's bent lattice: a smooth map from the plane onto the ideal lattice, and each line's geometry.

A dot's `position` deviation is measured from the lattice as it lies on this sheet: the ideal
lattice (the seed's pitches) taken through the smoothest map that fits the placed dots, chosen
from (simplest first) a similarity, a homography (a flat sheet seen at an angle), and a
homography followed by a polynomial of degree 2 or 3 (a curled page). The maps are fitted robustly
(Tukey's biweight after a Huber start), so a single shifted line, shifted cells or a displaced
dot stay deviations: a smooth map of the whole page cannot follow a step.

Per line (:func:`line_geometry`, in the sheet frame of the rigid lattice, mm): its offset from the
rigid lattice, its pitch to the next line, its skew (the rise from its first to its last dot) and
its bow (how far its middle lies from the chord through its ends), so a shifted, turned or bent
line is reported as such.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: a more complex map is taken only where it lowers the robust residual by this share and by
#: MIN_GAIN_MM: on a flat sheet measured with a calibrated camera the similarity stays
GAIN = 0.15
MIN_GAIN_MM = 0.004
#: Tukey's biweight cut-off (mm): residuals beyond it do not pull the map
TUKEY_MM = 0.35


@dataclass
class BentLattice:
    name: str
    uv: np.ndarray  # (N, 2) the dots mapped into lattice coordinates, mm
    deviation_mm: np.ndarray  # (N,) distance from their sites, mm
    scale_mm: float  # robust rms of the residuals, mm


def _poly_terms(x: np.ndarray, y: np.ndarray, degree: int) -> np.ndarray:
    return np.stack([x ** i * y ** (d - i) for d in range(degree + 1) for i in range(d + 1)], 1)


def _weighted_lstsq(A: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray:
    """np.linalg.lstsq(A * sqrt(w), b * sqrt(w)) by its normal equations (a few columns, normalised terms: their
    Gram matrix is well conditioned), lstsq itself where it is not. lstsq's SVD of a (1000, 10) matrix took 2.4 ms of
    CPU and 21 ms of wall on the loaded machine (OpenBLAS's threads); the normal equations 25 us (session 24)."""
    Aw = A * w[:, None]
    G = Aw.T @ A
    if np.linalg.cond(G) < 1e10:
        return np.linalg.solve(G, Aw.T @ b)
    sw = np.sqrt(w)
    return np.linalg.lstsq(A * sw[:, None], b * (sw[:, None] if b.ndim == 2 else sw), rcond=None)[0]


def _irls(A: np.ndarray, b: np.ndarray, iterations: int = 8) -> np.ndarray:
    """Robust linear least squares (b: (N, 2)); Huber weights first, then Tukey's biweight."""
    w = np.ones(len(A))
    sol = None
    for it in range(iterations):
        sol = _weighted_lstsq(A, b, w)
        r = np.hypot(*(A @ sol - b).T)
        if it < 3:
            c = max(1.5 * np.median(r), 0.02)
            w = np.where(r <= c, 1.0, c / np.maximum(r, 1e-12))
        else:
            w = np.clip(1 - (r / TUKEY_MM) ** 2, 0, None) ** 2
            if w.sum() < 0.3 * len(w):  # too few inliers for the biweight: keep Huber's
                c = max(1.5 * np.median(r), 0.02)
                w = np.where(r <= c, 1.0, c / np.maximum(r, 1e-12))
    return sol


def _homography(xy: np.ndarray, uv: np.ndarray) -> np.ndarray:
    import cv2

    H, _ = cv2.findHomography(xy, uv, 0)
    if H is None:
        raise np.linalg.LinAlgError("no homography")
    # a robust refinement: reweighted DLT through OpenCV's LM refinement on the inliers
    for _ in range(3):
        r = np.hypot(*(_apply_h(H, xy) - uv).T)
        keep = r < max(3 * np.median(r), TUKEY_MM)
        if keep.sum() < 8:
            break
        H2, _ = cv2.findHomography(xy[keep], uv[keep], 0)
        if H2 is None:
            break
        H = H2
    return H


def _apply_h(H: np.ndarray, xy: np.ndarray) -> np.ndarray:
    p = np.column_stack([xy, np.ones(len(xy))]) @ H.T
    return p[:, :2] / p[:, 2:3]


def _robust_scale(r: np.ndarray) -> float:
    return float(1.4826 * np.median(np.abs(r)) * np.sqrt(2)) if len(r) else 0.0


def fit_bent(xy_mm: np.ndarray, site_uv_mm: np.ndarray) -> BentLattice:
    """The smoothest map taking the placed dots onto their sites that fits them (see module doc).

    Parameters
    ----------
    xy_mm : numpy.ndarray
        (N, 2) placed dots on the plane, mm.
    site_uv_mm : numpy.ndarray
        (N, 2) their ideal sites in lattice coordinates, mm.

    Returns
    -------
    BentLattice
        The map's name (similarity, homography, homography+poly2, homography+poly3), the dots in
        lattice coordinates, their distances from their sites (mm) and the robust residual scale.
    """
    xy = np.asarray(xy_mm, float)
    uv = np.asarray(site_uv_mm, float)
    c = xy.mean(0)
    s = max(float(np.ptp(xy, 0).max()) / 2, 1.0)
    n = (xy - c) / s  # normalised for the polynomials
    fits = []
    # similarity (rotation, scale, shift): the rigid lattice's own freedom
    A = np.column_stack([n[:, 0], -n[:, 1], np.ones(len(n)), np.zeros(len(n))])
    B = np.column_stack([n[:, 1], n[:, 0], np.zeros(len(n)), np.ones(len(n))])
    M = np.concatenate([A, B])
    sol = _irls_scalar(M, np.concatenate([uv[:, 0], uv[:, 1]]))
    sim = np.column_stack([A @ sol, B @ sol])
    fits.append(("similarity", sim))
    hom = None
    if len(xy) >= 12:
        import cv2

        try:
            H = _homography(xy, uv)
            hom = _apply_h(H, xy)
            fits.append(("homography", hom))
        except (np.linalg.LinAlgError, cv2.error):  # a degenerate set (one line): no homography
            hom = None
    if hom is not None:
        for degree in (2, 3):
            if len(xy) < 4 * (degree + 1) * (degree + 2):
                break
            hn = (hom - hom.mean(0)) / max(float(np.ptp(hom, 0).max()) / 2, 1.0)
            T = _poly_terms(hn[:, 0], hn[:, 1], degree)
            corr = _irls(T, uv - hom)
            fits.append((f"homography+poly{degree}", hom + T @ corr))
    best_name, best_uv = fits[0]
    best_scale = _robust_scale(np.hypot(*(best_uv - uv).T))
    for name, m in fits[1:]:
        sc = _robust_scale(np.hypot(*(m - uv).T))
        if sc < best_scale * (1 - GAIN) and sc < best_scale - MIN_GAIN_MM:
            best_name, best_uv, best_scale = name, m, sc
    return BentLattice(best_name, best_uv, np.hypot(*(best_uv - uv).T), best_scale)


def _irls_scalar(A: np.ndarray, b: np.ndarray, iterations: int = 8) -> np.ndarray:
    """Robust linear least squares for stacked (u then v) equations, per-dot residual norms."""
    n = len(b) // 2
    w = np.ones(n)
    sol = None
    for it in range(iterations):
        sol = _weighted_lstsq(A, b, np.concatenate([w, w]))
        e = A @ sol - b
        r = np.hypot(e[:n], e[n:])
        if it < 3:
            c = max(1.5 * np.median(r), 0.02)
            w = np.where(r <= c, 1.0, c / np.maximum(r, 1e-12))
        else:
            w2 = np.clip(1 - (r / TUKEY_MM) ** 2, 0, None) ** 2
            w = w2 if w2.sum() >= 0.3 * n else w
    return sol


def line_geometry(sheet_xy_mm: np.ndarray, line, cell, slot, lattice) -> list[dict]:
    """Per line: where it lies and how it runs, in the rigid lattice's sheet frame (mm).

    Each line's dots, moved up by their row's offset (slot x dot pitch down), are fitted with a
    robust quadratic y(x). Returns a list of dicts: line, dots, offset_mm (the line's y at the
    middle of its span, less its rigid-lattice position: a shifted line shows here),
    pitch_to_next_mm (the distance to the next line's fit at the middle of both spans; None
    for the last line or a next line that is not the next index), skew_mm (the fit's rise from
    the first to the last dot), bow_mm (the middle's distance from the chord through the ends,
    positive: the middle lies further down the page), length_mm.
    """
    x, y = sheet_xy_mm[:, 0], sheet_xy_mm[:, 1] - np.asarray(slot) * lattice.dot_pitch_v_mm
    out, fits = [], {}
    for li in np.unique(line):
        sel = line == li
        xs, ys = x[sel], y[sel]
        x0, x1 = float(xs.min()), float(xs.max())
        L = x1 - x0
        xm = (x0 + x1) / 2
        deg = 2 if (L > 4 * lattice.cell_pitch_mm and sel.sum() >= 8) else (1 if L > lattice.dot_pitch_h_mm else 0)
        t = (xs - xm) / max(L / 2, 1e-9)
        coef = np.zeros(3)
        keep = np.ones(len(t), bool)
        for _ in range(3):  # robust: a displaced dot does not bend its line
            A = np.stack([t ** k for k in range(deg + 1)], 1)
            c, *_ = np.linalg.lstsq(A[keep], ys[keep], rcond=None)
            r = ys - A @ c
            keep = np.abs(r) <= max(3 * 1.4826 * np.median(np.abs(r)), 0.1)
        coef[:deg + 1] = c
        fits[int(li)] = (coef, xm, L)
        out.append({"line": int(li), "dots": int(sel.sum()), "length_mm": round(L, 3),
                    "offset_mm": round(float(coef[0] - li * lattice.line_pitch_mm), 4),
                    "skew_mm": round(float(2 * coef[1]), 4), "bow_mm": round(float(-coef[2]), 4),
                    "pitch_to_next_mm": None})

    def at(li, xq):
        coef, xm, L = fits[li]
        t = (xq - xm) / max(L / 2, 1e-9)
        return coef[0] + coef[1] * t + coef[2] * t * t

    for d in out:
        li = d["line"]
        if li + 1 in fits:
            xq = (fits[li][1] + fits[li + 1][1]) / 2
            d["pitch_to_next_mm"] = round(float(at(li + 1, xq) - at(li, xq)), 4)
    return out
