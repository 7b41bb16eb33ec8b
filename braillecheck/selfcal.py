"""No calibration, no dpi (``--px-per-mm auto``): the scale and the sheet's plane from the braille lattice.

An uncalibrated photo is read as follows:

1. the scale: dots are detected at trial scales (px/mm, a factor 1.5 apart); at each, the
   detections' typical nearest-neighbour distance (px) over the standard's nominal dot pitch
   implies a scale; the trial whose implied scale agrees best with its own is taken, and the dots
   are detected once more at the implied scale;
2. the plane: the lattice is fitted to these dots (:func:`braillecheck.lattice.fit_oriented`,
   which follows curved and turned lines), and the homography taking the image's dots onto
   their sites of the standard's nominal lattice (RANSAC, 1 mm) is the sheet's plane: a flat
   sheet photographed at an angle is rectified by it; a curled one keeps its bow;
3. the image is warped onto that plane, and the pipeline goes on as for a scan.

Pitches measured on this plane are relative to the standard's nominal lattice: the reading and
the content are checked, absolute pitches are not measured (summary.json says so).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import BrailleCheckError, InspectionFailed
from .rectify import Rectifier

#: trial scales (px/mm) for the scale search: phone photos to fine scans
TRIAL_PX_PER_MM = (3.0, 4.5, 6.75, 10.0, 15.0, 22.5)
#: the least margin (mm) of the warped image around the lattice's dots
MARGIN_MM = 15.0

NOTE = ("--px-per-mm auto: no calibration and no scale given: the scale and the sheet's plane come from the "
        "standard's nominal pitches; absolute pitches were NOT measured (pitches and positions are relative to the "
        "nominal lattice; pitches and diameters are not checked against the standard, their status is "
        "not_measured); for measurements give --calibration, --dpi or --px-per-mm")


@dataclass
class LatticeRectifier(Rectifier):
    """The sheet's plane found from its lattice: plane mm (nominal lattice) <-> input pixels by a homography."""

    to_input: np.ndarray = field(default=None, repr=False)  # 3x3: plane mm -> input px

    def plane_to_input_px(self, xy_mm: np.ndarray) -> np.ndarray:
        return apply_homography(self.to_input, np.asarray(xy_mm, float).reshape(-1, 2))


def apply_homography(H: np.ndarray, xy: np.ndarray) -> np.ndarray:
    p = np.column_stack([xy, np.ones(len(xy))]) @ np.asarray(H, float).T
    return p[:, :2] / p[:, 2:3]


def _implied_scale(found, nominal_dot_pitch_mm: float) -> float | None:
    """The scale (px/mm) the detections' nearest-neighbour distances imply, or None."""
    from scipy.spatial import cKDTree

    xy = found[["x_rect_px", "y_rect_px"]].to_numpy()
    if len(xy) < 12:
        return None
    d, _ = cKDTree(xy).query(xy, k=2)
    d = d[:, 1]
    d = d[d > 0]
    # the mode of log distances: dots a dot pitch apart are the commonest neighbours
    logd = np.log(d)
    grid = np.linspace(logd.min(), logd.max(), 400)
    dens = np.exp(-0.5 * ((grid[:, None] - logd[None, :]) / 0.05) ** 2).sum(1)
    return float(np.exp(grid[int(np.argmax(dens))]) / nominal_dot_pitch_mm)


def bright_region(img: np.ndarray) -> np.ndarray:
    """Where the paper may be, before the scale is known: the largest region brighter than Otsu's
    threshold (at ~256 px across), holes filled, grown by 2 % of the image. All of the image when
    that region is under a tenth of it (a page filling the frame, or no contrast to the table).
    """
    import cv2
    from scipy.ndimage import binary_fill_holes

    h, w = img.shape[:2]
    f = max(1, int(max(h, w) // 256))
    small = cv2.resize(np.clip(img * 255, 0, 255).astype(np.uint8), (max(1, w // f), max(1, h // f)),
                       interpolation=cv2.INTER_AREA)
    _, bright = cv2.threshold(cv2.GaussianBlur(small, (5, 5), 0), 0, 1, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(bright, connectivity=8)
    if n <= 1:
        return np.ones((h, w), bool)
    biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    region = binary_fill_holes(labels == biggest)
    if region.mean() < 0.1 or region.mean() > 0.97:
        return np.ones((h, w), bool)
    k = max(1, int(0.02 * max(small.shape)))
    region = cv2.dilate(region.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * k + 1, 2 * k + 1)))
    return cv2.resize(region, (w, h), interpolation=cv2.INTER_NEAREST).astype(bool)


def detect_at_auto_scale(img: np.ndarray, dot_options, sides, nominal_dot_pitch_mm: float):
    """Detections at the scales their own spacing implies (module doc, step 1), best first.

    Yields (px_per_mm, found, info) with found's x/y_rect_px in input pixels: per trial scale, in
    the order of how well the implied scale agrees with the trial's, the dots detected again at
    the implied scale. The caller takes the first whose dots form a lattice (a wooden table's grain
    can look like dots at some scale).
    """
    from .dots import detect_dots
    from .dots.light import TOO_STEEP

    valid = bright_region(img)
    trials = []
    refused = None  # a trial's refusal that names its cause (a light too steep for two kinds: said, not lost)
    for s in TRIAL_PX_PER_MM:
        if min(img.shape[:2]) < 40 * s:  # the image would be under 40 mm across at this scale
            break
        try:
            found, info = detect_dots(img, valid, s, dot_options, sides=sides)
        except BrailleCheckError as exc:
            refused = refused or (exc if TOO_STEEP in str(exc) else None)
            continue
        implied = _implied_scale(found, nominal_dot_pitch_mm)
        if implied is not None:
            trials.append((abs(np.log(implied / s)), s, implied, found, info))
    if not trials:
        if refused is not None:  # (a review: interpoint at 70 deg was told 'no braille dots found at any scale')
            raise InspectionFailed(f"--px-per-mm auto: {refused}")
        raise InspectionFailed("--px-per-mm auto: no braille dots found at any scale from "
                               f"{TRIAL_PX_PER_MM[0]} to {TRIAL_PX_PER_MM[-1]} px/mm")
    done = []
    for _err, s, implied, found, info in sorted(trials, key=lambda t: t[0]):
        if any(abs(np.log(implied / d)) < 0.05 for d in done):
            continue  # the same scale again
        done.append(implied)
        if abs(np.log(implied / s)) > 0.05:
            try:
                found, info = detect_dots(img, valid, implied, dot_options, sides=sides)
            except BrailleCheckError:
                continue
            s = implied
        yield float(s), found, dict(info, auto_px_per_mm=float(s))


def lattice_plane(img: np.ndarray, found, px_per_mm: float, side: str, prior, dot_pitch_mm: float,
                  orientation="auto"):
    """The sheet's plane from its lattice (module doc, step 2).

    Parameters
    ----------
    img : numpy.ndarray
        The input image (float, [0, 1]).
    found : pandas.DataFrame
        Detections (x_rect_px, y_rect_px: input pixels; side).
    px_per_mm : float
        The scale the dots were detected at.
    side : str
        The side whose lattice defines the plane (recto, or verso: mirrored).
    prior : LatticePrior
        With the standard's nominal cell and line pitches.
    dot_pitch_mm : float
        The standard's nominal dot pitch.

    Returns
    -------
    rectifier : LatticeRectifier
        Plane mm are the nominal lattice's sheet frame (upright; x mirrored for a verso side).
    rectified : numpy.ndarray
        The image warped onto that plane at `px_per_mm`.
    valid : numpy.ndarray
    how : dict
        For summary.json: the homography, the turn found, the inlier share.
    """
    import cv2

    from .lattice import fit_oriented

    sel = found[found["side"] == side]
    px = sel[["x_rect_px", "y_rect_px"]].to_numpy()
    m = np.array([-1.0, 1.0]) if side == "verso" else np.array([1.0, 1.0])
    xy = (px + 0.5) / px_per_mm * m
    assign, fit, _, turned_deg, how = fit_oriented(xy, prior, orientation)
    ok = (assign["line"] >= 0).to_numpy()
    if ok.sum() < 8:
        raise InspectionFailed("--px-per-mm auto: too few dots on the lattice to find the sheet's plane")
    line, cell, dot = (assign.loc[ok, k].to_numpy() for k in ("line", "cell", "dot"))
    ideal = np.stack([cell * prior.nominal_cell_pitch_mm + (dot - 1) // 3 * dot_pitch_mm,
                      line * prior.nominal_line_pitch_mm + (dot - 1) % 3 * dot_pitch_mm], 1)
    H, inl = cv2.findHomography(px[ok], ideal * m, cv2.RANSAC, 1.0 * px_per_mm / px_per_mm, maxIters=4000)
    if H is None:
        raise InspectionFailed("--px-per-mm auto: no plane fits the lattice's dots")
    # the warped image: the view round the lattice's dots, within the input image. Not only the dots found
    # here with a margin: this search looked at the bright region only (bright_region), and a sheet under
    # uneven light has braille on its darker side too, which the pipeline's own finder and detector then
    # see (a new user's photo with a 2:1 light ramp lost a third of its cells, and passed). The dots' box
    # grown by its own size on each side (at least MARGIN_MM), as far as the view goes.
    h, w = img.shape[:2]
    corners = apply_homography(H, np.array([[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]], float))
    dots_mm = ideal * m
    grow = np.maximum(dots_mm.max(0) - dots_mm.min(0), MARGIN_MM)
    lo = np.maximum(dots_mm.min(0) - grow, corners.min(0))
    hi = np.minimum(dots_mm.max(0) + grow, corners.max(0))
    s = px_per_mm
    W, Hh = int(np.ceil((hi[0] - lo[0]) * s)), int(np.ceil((hi[1] - lo[1]) * s))
    if W < 8 or Hh < 8 or W * Hh > 80_000_000:
        raise InspectionFailed("--px-per-mm auto: the sheet's plane found from the lattice is degenerate")
    A = np.array([[s, 0, -lo[0] * s - 0.5], [0, s, -lo[1] * s - 0.5], [0, 0, 1.0]])  # plane mm -> warped px
    M = A @ H  # input px -> warped px
    rect = cv2.warpPerspective(img.astype(np.float32), M, (W, Hh), flags=cv2.INTER_CUBIC,
                               borderMode=cv2.BORDER_REPLICATE)
    valid = cv2.warpPerspective(np.ones((h, w), np.uint8), M, (W, Hh), flags=cv2.INTER_NEAREST,
                                borderMode=cv2.BORDER_CONSTANT, borderValue=0).astype(bool)
    r = LatticeRectifier(float(s), float(lo[0]), float(lo[1]), W, Hh, to_input=np.linalg.inv(H))
    info = {"homography_px_to_mm": H.tolist(), "turned_deg": turned_deg, "orientation_how": how,
            "inliers": float(np.mean(inl)) if inl is not None else None, "dots_on_lattice": int(ok.sum())}
    return r, rect, valid, info
