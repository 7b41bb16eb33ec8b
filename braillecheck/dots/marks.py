"""Marks on the sheet that are not dots: pen and pencil strokes, handwriting, a stain's tide ring.

A dot is a round bump of the dot's size, lit on the side towards the light and shaded on the other (a pit the
other way round); a stroke of a pen, a pencil or a stain's rim is long, thin and dark on both sides. The dot
detector's template (highlight beside shadow) also answers a dark line across the light: its shadow lobe on the
line, its highlight lobe on the bare paper beside it. Such detections lie along the strokes and make false dots,
a phantom line of them under a margin note, and pull the lattice's dots they join.

:func:`find_strokes` finds the strokes: connected dark pixels (contrast under :data:`STROKE_SIGMA` noise sigma, at
least :data:`STROKE_INSIDE_MM` inside the sheet) whose skeleton is at least :data:`STROKE_MIN_MM` long, whose mean
width (area over skeleton length) is under :data:`STROKE_MAX_WIDTH_MM` (a dot's shadow is a crescent under 2 mm long;
a row of shadows under a grazing light is broken by each next dot's highlight) and which are not straight (an edge,
a crease or a ruled line is the long-line rule's, :func:`~braillecheck.dots.not_braille.edge_lines`).
:func:`lit_excess` measures each detection's physical signature: the highlight of its lit half (its upper quartile,
0.2-0.9 of the nominal radius towards the light; away from it for a pit) above the paper just beyond its lit edge
(1.15-1.7 radii, the stroke's own pixels left out): a dot's highlight is brighter than the paper it stands on; the
bare paper beside a stroke is the paper. Detections on a stroke whose excess is under :data:`MARK_DOT_SHARE` of the
clean detections' are not taken for dots; those kept on a stroke are dots on a mark (``on_mark``: their diameters
and centres may be pulled, and their violations are withheld, :func:`withhold_on_marks`). Both are said
(``detection.marks`` and a warning: :func:`braillecheck.dots.detect._on_marks`). A dot whose lit half the ink
covers has no highlight left above the paper and is missed with the stroke's detections: the warning says that
dots under a mark may be missed.
"""

from __future__ import annotations

import numpy as np

from ..lazy_pandas import pd
from .filters import median

#: a stroke's pixels: contrast under -STROKE_SIGMA noise sigma
STROKE_SIGMA = 3.0
#: a stroke's skeleton is at least this long, mm (a dot's shadow crescent is under 2 mm, a column of three dots'
#: shadows under a 15 deg light is broken by the next dot's highlight; a printed letter is 2-3.5 mm)
STROKE_MIN_MM = 8.0
#: and its mean width (area over skeleton length) at most this, mm (a pen 0.3-1 mm, a tide ring's rim 1-2 mm)
STROKE_MAX_WIDTH_MM = 2.0
#: strokes are sought this far inside the sheet, mm (the contrast at the sheet's edge and the frame's is theirs)
STROKE_INSIDE_MM = 2.0
#: a stroke whose skeleton scatters less than this about its straight axis (RMS, mm) is an edge's, a crease's or a
#: ruled line's: the long-line rule's (dots.not_braille.edge_lines)
STROKE_STRAIGHT_MM = 0.35
#: detections within this much beyond a nominal dot radius of a stroke's pixels lie on it, mm
STROKE_REACH_MM = 0.3
#: a detection on a stroke is a dot where its lit excess is at least this share of the clean detections' median
MARK_DOT_SHARE = 0.25
#: the clean detections' excess is measured on at least this many (fewer: nothing is taken out)
MARK_MIN_REFERENCE = 20


def find_strokes(contrast: np.ndarray, sheet: np.ndarray, px_per_mm: float):
    """The long thin dark strokes of `contrast` (on `sheet`, at `px_per_mm`): (mask bool, list of dict: each
    stroke's length_mm, width_mm and centre in `contrast`'s pixels), or (None, []) where there are none."""
    import cv2

    values = contrast[sheet]
    if values.size < 100:
        return None, []
    sigma = 1.4826 * float(median(np.abs(values - median(values)))) + 1e-9
    # (inside the sheet by STROKE_INSIDE_MM: the contrast at the sheet's or the frame's edge is the edge's)
    k = 2 * int(round(STROKE_INSIDE_MM * px_per_mm)) + 1
    inside = cv2.erode(sheet.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    dark = ((contrast < -STROKE_SIGMA * sigma) & (inside > 0)).astype(np.uint8)
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(dark, connectivity=8)
    extent = np.hypot(stats[:, cv2.CC_STAT_WIDTH], stats[:, cv2.CC_STAT_HEIGHT]) / px_per_mm
    cand = [k for k in range(1, n) if extent[k] >= STROKE_MIN_MM]
    if not cand:
        return None, []
    from skimage.morphology import skeletonize

    mask = np.zeros(dark.shape, bool)
    strokes = []
    for k in cand:
        x, y, w, h = (int(stats[k, i]) for i in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP, cv2.CC_STAT_WIDTH,
                                                   cv2.CC_STAT_HEIGHT))
        comp = labels[y:y + h, x:x + w] == k
        # (closed over a pixel first: a stroke's anti-aliased edge leaves pinholes the skeleton would loop round)
        closed = cv2.morphologyEx(comp.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8)).astype(bool)
        skeleton = skeletonize(closed)
        length_mm = float(np.count_nonzero(skeleton)) / px_per_mm
        width_mm = float(np.count_nonzero(comp)) / px_per_mm ** 2 / max(length_mm, 1e-9)
        # a straight one is an edge, a crease or a ruled line: not_braille.edge_lines' (which keeps the dots that
        # stand out of its profile)
        p = np.argwhere(skeleton).astype(float)
        p -= p.mean(axis=0)
        bend_mm = float(np.sqrt(np.linalg.svd(p, compute_uv=False)[-1] ** 2 / len(p))) / px_per_mm if len(p) > 2 else 0
        if length_mm >= STROKE_MIN_MM and width_mm <= STROKE_MAX_WIDTH_MM and bend_mm > STROKE_STRAIGHT_MM:
            mask[y:y + h, x:x + w] |= comp
            strokes.append({"length_mm": round(length_mm, 1), "width_mm": round(width_mm, 2),
                            "bend_mm": round(bend_mm, 2), "centre_px": [round(float(v), 1) for v in centroids[k]]})
    return (mask if strokes else None), strokes


def near_strokes(mask: np.ndarray, xy_px: np.ndarray, px_per_mm: float, radius_mm: float) -> np.ndarray:
    """Which points `xy_px` (pixels of `mask`, at `px_per_mm`) lie within radius_mm + STROKE_REACH_MM of it."""
    import cv2

    if mask is None or not len(xy_px):
        return np.zeros(len(xy_px), bool)
    dist = cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, 3)
    ij = np.round(xy_px).astype(int)
    ij[:, 0] = np.clip(ij[:, 0], 0, mask.shape[1] - 1)
    ij[:, 1] = np.clip(ij[:, 1], 0, mask.shape[0] - 1)
    return dist[ij[:, 1], ij[:, 0]] <= (radius_mm + STROKE_REACH_MM) * px_per_mm


def lit_excess(contrast: np.ndarray, xy_px: np.ndarray, pit: np.ndarray, light_unit, px_per_mm: float,
               radius_mm: float, off_paper=None) -> np.ndarray:
    """Each detection's highlight above the paper beyond its lit edge (`contrast` at `px_per_mm`, the
    detections' pixels `xy_px`; `pit`: lit away from the light): the lit half's upper quartile (0.2-0.9 radii,
    within 60 deg of the lit direction) less the median of the paper 1.15-1.7 radii out within 40 deg of it.
    `off_paper`: a function of full-resolution (X, Y) arrays, True where they lie on a stroke: such points are
    no paper (another stroke of a note 3 mm away, upstream, made the bare paper between look lit); where over
    two thirds of them are, the paper's level is the contrast's own zero."""
    from .filters import sample

    n = len(xy_px)
    if n == 0:
        return np.zeros(0)
    base = np.arctan2(light_unit[1], light_unit[0])
    r = radius_mm * px_per_mm

    def ring(r0, r1, half_deg):
        ang = np.radians(np.arange(-half_deg, half_deg + 1e-9, 10.0))
        rad = np.linspace(r0 * r, r1 * r, max(3, int(round((r1 - r0) * r / 0.7)) + 1))
        aa, rr = np.meshgrid(ang, rad)
        return aa.ravel(), rr.ravel()

    out = []
    for (a, rr) in (ring(0.2, 0.9, 60), ring(1.15, 1.7, 40)):
        th = base + np.where(pit, np.pi, 0.0)[:, None] + a[None]
        X = xy_px[:, 0, None] + rr[None] * np.cos(th)
        Y = xy_px[:, 1, None] + rr[None] * np.sin(th)
        out.append(sample(contrast, X, Y, replicate=True))
        if off_paper is not None and len(out) == 2:
            paper = ~off_paper(X, Y)
            ring_vals = np.where(paper, out[1], np.nan)
            level = np.nanmedian(np.where(paper.sum(axis=1, keepdims=True) * 3 >= paper.shape[1], ring_vals, 0.0),
                                 axis=1)
            return np.percentile(out[0], 75, axis=1) - level
    return np.percentile(out[0], 75, axis=1) - np.median(out[1], axis=1)


def not_dots_on_strokes(dots: pd.DataFrame, mask, small_origin, factor: float, contrast: np.ndarray,
                        px_per_mm: float, radius_mm: float, light_unit) -> tuple[np.ndarray, np.ndarray, dict]:
    """Which detections (`dots`: x_rect_px, y_rect_px, response at full resolution) lie on a stroke (`mask`, the
    detection copy's pixels, its (x0, y0) `small_origin` in full-resolution pixels, `factor` coarser) and which
    of those are no dot (their lit excess under MARK_DOT_SHARE of the clean detections'): (reject, on_mark, info)."""
    n = len(dots)
    xy = dots[["x_rect_px", "y_rect_px"]].to_numpy(float)
    small = (xy - np.asarray(small_origin, float) - (factor - 1) / 2) / factor
    near = near_strokes(mask, small, px_per_mm / factor, radius_mm)
    reject = np.zeros(n, bool)
    info = {"detections_on_strokes": int(near.sum())}
    if not near.any() or light_unit is None or (~near).sum() < MARK_MIN_REFERENCE:
        return reject, near, info
    pit = dots["response"].to_numpy() < 0
    import cv2

    wide = cv2.dilate(mask.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)

    def off_paper(X, Y):
        i = np.clip(np.round((Y - small_origin[1] - (factor - 1) / 2) / factor).astype(int), 0, mask.shape[0] - 1)
        j = np.clip(np.round((X - small_origin[0] - (factor - 1) / 2) / factor).astype(int), 0, mask.shape[1] - 1)
        return wide[i, j]

    excess = lit_excess(contrast, xy, pit, light_unit, px_per_mm, radius_mm, off_paper)
    reference = float(np.median(excess[~near]))
    if reference <= 0:
        return reject, near, info
    reject = near & (excess < MARK_DOT_SHARE * reference)
    info.update(reference_excess=round(reference, 3), not_dots=int(reject.sum()))
    return reject, near & ~reject, info


#: the measurements of a dot on a mark that are withheld where out of tolerance: its size and every distance from
#: its centre (a stroke across its base edge pulls both; the content check's missing and extra dots are kept)
WITHHELD_KINDS = ("dot_horizontal", "dot_vertical", "cell", "line", "dot_diameter", "position")


def withhold_on_marks(measurements: pd.DataFrame, dots: pd.DataFrame) -> tuple[pd.DataFrame, int]:
    """Violations (:data:`WITHHELD_KINDS`) of a dot on a mark (`dots`' ``on_mark``, :func:`not_dots_on_strokes`):
    status ``withheld``, not a verdict (the stroke's dark edge is read as the dot's; the marks' warning says so
    and what to try). Returns (measurements, the rows withheld)."""
    on = set(dots.loc[dots["on_mark"].to_numpy(dtype=bool), "dot_id"].tolist())
    if not on or not len(measurements):
        return measurements, 0
    held = (measurements["kind"].isin(WITHHELD_KINDS).to_numpy() & (measurements["status"] == "violation").to_numpy()
            & (measurements["id_a"].isin(on).to_numpy() | measurements["id_b"].isin(on).to_numpy()))
    if not held.any():
        return measurements, 0
    m = measurements.copy()
    m.loc[held, "status"] = "withheld"
    m["ok"] = m["ok"].astype("boolean")
    m.loc[held, "ok"] = pd.NA
    return m, int(held.sum())
