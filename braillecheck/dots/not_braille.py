"""Stage between the dots and the lattice: detections that are not braille, with the reason.

A paper edge, another sheet's edge or a crease under raking light is a long line of highlight and
shadow: the dot detector's local maxima along it make a row of detections spaced at about its
suppression window, closer to each other than any two braille dots (no standard has a dot pitch
under 1.8 mm). Such rows lie along the lattice's rows when the edge is parallel to the lines, and
some of their detections then land on lattice sites: they are taken out here, before the lattice.

A row: a connected chain of at least :data:`MIN_ROW_DOTS` detections of one side, each within
``ROW_SPACING_SHARE * min_pitch_mm`` of the next, that is straight (its spread across its own
axis under :data:`MAX_ROW_WIDTH_MM`) and at least :data:`MIN_ROW_LENGTH_MM` long.
"""

from __future__ import annotations

import numpy as np

from ..lazy_pandas import pd
from ..lazy_scipy import cKDTree, connected_components, coo_matrix
from .filters import median

#: detections closer than this share of the smallest dot pitch are neighbours on a row
ROW_SPACING_SHARE = 0.8
#: a row has at least this many detections
MIN_ROW_DOTS = 4
#: and is at least this long, mm
MIN_ROW_LENGTH_MM = 4.0
#: and this straight: the RMS distance of its detections from its axis, mm
MAX_ROW_WIDTH_MM = 0.35


def edge_rows(dots: pd.DataFrame, px_per_mm: float, min_pitch_mm: float) -> tuple[np.ndarray, list[dict]]:
    """Which detections form rows along an edge or a crease.

    Parameters
    ----------
    dots : pandas.DataFrame
        Detections with x_rect_px, y_rect_px (and side).
    px_per_mm : float
        Scale of the rectified image, pixels per mm.
    min_pitch_mm : float
        The smallest dot pitch of the standard, mm.

    Returns
    -------
    reject : numpy.ndarray
        (N,) bool: the detection is on such a row.
    rows : list of dict
        Each row: its detections' count, its ends (rectified pixels), its length (mm) and the reason.
    """
    n = len(dots)
    reject = np.zeros(n, bool)
    rows: list[dict] = []
    if n < MIN_ROW_DOTS:
        return reject, rows
    xy_mm = dots[["x_rect_px", "y_rect_px"]].to_numpy(float) / px_per_mm
    pairs = cKDTree(xy_mm).query_pairs(ROW_SPACING_SHARE * min_pitch_mm, output_type="ndarray")
    if "side" in dots and len(pairs):
        # one side's detections only: a bump and the other side's candidate on its shadow are close
        # by nature, and a column of such pairs would look like a row
        side = dots["side"].to_numpy()
        pairs = pairs[side[pairs[:, 0]] == side[pairs[:, 1]]]
    if len(pairs) == 0:
        return reject, rows
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    counts = np.bincount(label)
    for lab in np.nonzero(counts >= MIN_ROW_DOTS)[0]:
        idx = np.nonzero(label == lab)[0]
        p = xy_mm[idx] - xy_mm[idx].mean(axis=0)
        _, s, vt = np.linalg.svd(p, full_matrices=False)
        along = p @ vt[0]
        width_mm = float(np.sqrt(np.mean((p @ vt[1]) ** 2)))
        length_mm = float(np.ptp(along))
        if length_mm >= MIN_ROW_LENGTH_MM and width_mm <= MAX_ROW_WIDTH_MM:
            reject[idx] = True
            ends = xy_mm[idx][[int(np.argmin(along)), int(np.argmax(along))]] * px_per_mm
            rows.append({"dots": int(len(idx)), "from_rect_px": [round(float(v), 1) for v in ends[0]],
                         "to_rect_px": [round(float(v), 1) for v in ends[1]], "length_mm": round(length_mm, 1),
                         "reason": "a row of detections closer than any braille dots: an edge or a crease"})
    return reject, rows



#: an unbroken straight line of contrast of one sign at least this long is a paper edge or a crease (no
#: braille mark is: a row of dots breaks between them, at least 1 mm at every standard's dot pitch, and
#: where a grazing light's shadows bridge that paper the next dot's highlight breaks the shadow)
MIN_LINE_MM = 20.0
#: gaps in such a line up to this are bridged (noise), mm
LINE_GAP_MM = 0.3
#: the line's pixels: |contrast| over this many times the contrast's noise
LINE_SIGMA = 4.0
#: detections this close to such a line are on it (the odd filter peaks up to a dot radius beside it), mm
LINE_REACH_MM = 1.2
#: unless a dot stands out of the line's own profile there: what is left of the contrast round the detection
#: (LINE_PATCH_MM along the line each way, to LINE_REACH_MM + LINE_PATCH_MM across it) once the line's median
#: cross-section is taken away has an RMS at least this share of the detections' off the lines (a dot beside a
#: printed rule, under it or on a text's baseline: capture print conditions lost every dot within 1.2 mm of one;
#: what an edge or a crease makes of a detection is the line's profile itself, noise once it is taken away)
LINE_DOT_SHARE = 0.5
LINE_PATCH_MM = 0.9
#: the line's cross-section round a detection is the contrast's median along this much of it each way, mm
LINE_SPAN_MM = 2.5
#: the least number of detections off the lines that the dots' RMS is measured on; with fewer (squared paper, a
#: 5 mm grid: every dot within reach of a line, 13 of 362 read, PASS) it is the detections' own median RMS, at
#: least LINE_FLOOR_SIGMA times the contrast's noise (a clean 300 dpi page's dots: 11-13 times; an edge's or a
#: crease's detections are the line's profile, noise once it is taken away)
LINE_MIN_REFERENCE = 5
LINE_FLOOR_SIGMA = 8.0


def edge_lines(dots: pd.DataFrame, contrast: np.ndarray, sheet: np.ndarray, contrast_px_per_mm: float,
               px_per_mm: float, segments=False) -> tuple[np.ndarray, list[dict]]:
    """Which detections lie on a long straight line of contrast: an edge or a crease, however sparse.

    A paper's edge inside the sheet region (another sheet's edge under it, a fold) is a thin line
    of shadow or highlight; the dot detector finds maxima along it at random places, too far apart
    for :func:`edge_rows`. The line itself is found in the image (:func:`straight_lines`).

    Parameters
    ----------
    dots : pandas.DataFrame
        Detections with x_rect_px, y_rect_px (rectified pixels at `px_per_mm`).
    contrast, sheet : numpy.ndarray
        Local contrast and the sheet mask, at `contrast_px_per_mm`.
    contrast_px_per_mm, px_per_mm : float
        Scales of `contrast` and of the detections' coordinates, pixels per mm.
    segments : numpy.ndarray or None, optional
        :func:`straight_lines` of `contrast` and `sheet` if already at hand (found while the dots were
        being detected); `contrast` and `sheet` are then not read.

    Returns
    -------
    reject : numpy.ndarray
        (N,) bool: the detection is on such a line.
    lines : list of dict
        Each line holding detections: its ends (rectified pixels at `px_per_mm`), length (mm),
        detections on it, and the reason.
    """
    n = len(dots)
    reject = np.zeros(n, bool)
    lines: list[dict] = []
    if n == 0:
        return reject, lines
    found = straight_lines(contrast, sheet, contrast_px_per_mm) if segments is False else segments
    if found is None:
        return reject, lines
    s = contrast_px_per_mm
    xy_mm = dots[["x_rect_px", "y_rect_px"]].to_numpy(float) / px_per_mm
    # detection-scale pixel centres -> mm on the same grid as the detections (see detect.py)
    factor = px_per_mm / s
    segs = np.asarray(found, float).reshape(-1, 4)
    ends = [((np.array([x0, y0]) * factor + (factor - 1) / 2) / px_per_mm,
             (np.array([x1, y1]) * factor + (factor - 1) / 2) / px_per_mm) for x0, y0, x1, y1 in segs]
    near_any = np.zeros(n, bool)
    for a, b in ends:
        near_any |= _near(xy_mm, a, b)
    kept_by_dot = 0
    few = (~near_any).sum() < LINE_MIN_REFERENCE
    floor = None
    if few and n < 2 * LINE_MIN_REFERENCE:  # (nothing to compare with at all: a blank view's stray, taken out)
        contrast_for_dots = None
    else:
        contrast_for_dots = contrast
    if few and contrast_for_dots is not None:  # (squared paper: every detection near a line, none to compare)
        values = contrast[sheet] if sheet is not None and sheet.shape == contrast.shape and sheet.any() else contrast
        floor = LINE_FLOOR_SIGMA * 1.4826 * float(median(np.abs(values - median(values))))
    # the reference RMS depends on the segment only by its direction: measured once per degree of it (an
    # over-exposed 300 dpi scan's clipped paper gave ~800 segments, each measuring the ~360 reference dots again:
    # 200 s of a 260 s run at a load of 45; sweep 21)
    references: dict = {}
    for x0, y0, x1, y1 in segs:
        a = (np.array([x0, y0]) * factor + (factor - 1) / 2) / px_per_mm
        b = (np.array([x1, y1]) * factor + (factor - 1) / 2) / px_per_mm
        along, across, u, length_mm = _line_frame(xy_mm, a, b)
        on = (across <= LINE_REACH_MM) & (along >= -LINE_REACH_MM) & (along <= length_mm + LINE_REACH_MM)
        if on.any() and contrast_for_dots is not None:
            key = int(round(np.degrees(np.arctan2(u[1], u[0])))) % 180
            if key not in references:
                if not few:
                    references[key] = float(np.median(_dot_rms(contrast, xy_mm[~near_any], u, px_per_mm, factor)))
                else:  # the detections' own median, no less than a dot well out of the noise
                    references[key] = max(float(np.median(_dot_rms(contrast, xy_mm, u, px_per_mm, factor))), floor)
            reference = references[key]
            dot = _dot_rms(contrast, xy_mm[on], u, px_per_mm, factor, a) >= LINE_DOT_SHARE * reference
            kept_by_dot += int(dot.sum())
            on[np.flatnonzero(on)[dot]] = False
        if on.any():
            reject |= on
            lines.append({"dots": int(on.sum()), "from_rect_px": [round(float(v), 1) for v in a * px_per_mm],
                          "to_rect_px": [round(float(v), 1) for v in b * px_per_mm], "length_mm": round(length_mm, 1),
                          "reason": "on a long straight line of contrast: an edge or a crease"})
    if kept_by_dot and lines is not None:
        lines.append({"dots": 0, "kept": kept_by_dot, "reason": "beside a long straight line of contrast (a printed "
                      "rule, a text's baseline) but a dot stands out of the line's own profile: kept"})
    return reject, lines


def _line_frame(xy_mm: np.ndarray, a: np.ndarray, b: np.ndarray):
    """The points `xy_mm` in the frame of the segment a-b: (along from a, |across|, the unit direction, its length)."""
    d = b - a
    length = float(np.hypot(*d))
    u = d / length
    rel = xy_mm - a
    return rel @ u, np.abs(rel @ np.array([-u[1], u[0]])), u, length


def _near(xy_mm: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    along, across, _, length = _line_frame(xy_mm, a, b)
    return (across <= LINE_REACH_MM + LINE_PATCH_MM) & (along >= -LINE_REACH_MM) & (along <= length + LINE_REACH_MM)


def _dot_rms(contrast: np.ndarray, xy_mm: np.ndarray, u: np.ndarray, px_per_mm: float, factor: float,
             a: np.ndarray | None = None) -> np.ndarray:
    """The RMS of what a line along `u` leaves of the contrast round each detection: a patch LINE_SPAN_MM
    along the line each way and to LINE_REACH_MM + LINE_PATCH_MM across it, less its median along the line
    at each offset across (the line's own cross-section there: a dot fills under half the span), over the
    central LINE_PATCH_MM each way. With `a`, each patch is centred on the detection's foot on the line
    through `a`, else on the detection."""
    from .filters import sample

    step = factor / px_per_mm
    k = px_per_mm / factor
    nrm = np.array([-u[1], u[0]])
    t = np.arange(-LINE_SPAN_MM, LINE_SPAN_MM + 1e-9, step)
    v = np.arange(-(LINE_REACH_MM + LINE_PATCH_MM), LINE_REACH_MM + LINE_PATCH_MM + 1e-9, step)
    tt, vv = np.meshgrid(t, v)
    centre = xy_mm if a is None else a[None] + ((xy_mm - a) @ u)[:, None] * u[None]
    c = (centre * px_per_mm - (factor - 1) / 2) / factor  # the contrast's (detection-scale) pixels
    X = c[:, 0, None, None] + (tt[None] * u[0] + vv[None] * nrm[0]) * k
    Y = c[:, 1, None, None] + (tt[None] * u[1] + vv[None] * nrm[1]) * k
    vals = sample(contrast, X, Y, replicate=True)
    rest = vals - np.median(vals, axis=2, keepdims=True)
    mid = np.abs(t) <= LINE_PATCH_MM
    return np.sqrt(np.mean(rest[:, :, mid] ** 2, axis=(1, 2)))


#: printed ink (a carton's text and rules) is dark paper away from the dots: the share of the sheet darker than
#: LINE_SIGMA times the contrast's noise and further than PRINT_REACH_MM beyond a nominal dot radius from every
#: detection (a dot's own shadow lies within it down to a 15 deg light), from which the sheet is said to carry print
PRINT_REACH_MM = 2.0
PRINT_SHARE = 0.008


def sheet_sigma(contrast: np.ndarray, sheet: np.ndarray) -> float | None:
    """The contrast's noise on the sheet (`sheet`'s pixels of `contrast`): 1.4826 times their median absolute
    deviation, plus 1e-9; None under 100 pixels. What :func:`straight_lines`, :func:`dark_off_dots` and
    :func:`dark_unlit` threshold at :data:`LINE_SIGMA` times: on the same detection copy they take it computed
    once (``sigma``; the same float as each computing it, two full-sheet medians each, issue #17)."""
    values = contrast[sheet]
    if values.size < 100:
        return None
    return 1.4826 * float(median(np.abs(values - median(values)))) + 1e-9


def _box(mask: np.ndarray, margin_px: int = 0) -> tuple[slice, slice, slice, slice] | None:
    """`mask`'s (uint8) bounding box as (rows, columns) slices, and the same box grown by `margin_px` each way within
    the array as (rows, columns) slices; None where `mask` is empty. The dark pixels' work in :func:`dark_off_dots`
    and :func:`dark_unlit` is done in it: the same pixels as on the whole frame, whose sheet may be a part of it."""
    import cv2

    x, y, w, h = cv2.boundingRect(mask)
    if w == 0 or h == 0:
        return None
    y0, x0 = max(0, y - margin_px), max(0, x - margin_px)
    y1, x1 = min(mask.shape[0], y + h + margin_px), min(mask.shape[1], x + w + margin_px)
    return slice(y, y + h), slice(x, x + w), slice(y0, y1), slice(x0, x1)


def dark_off_dots(dots: pd.DataFrame, contrast: np.ndarray, sheet: np.ndarray, contrast_px_per_mm: float,
                  px_per_mm: float, radius_mm: float, sigma: float | None = None) -> float:
    """The share of the sheet (`sheet`, at `contrast_px_per_mm`) that is dark (:data:`LINE_SIGMA`) further than
    radius_mm + PRINT_REACH_MM from every detection (`dots`' x_rect_px, y_rect_px at `px_per_mm`): printed ink,
    stains, marks that are not dots (0 on an empty sheet). `sigma`: :func:`sheet_sigma` of `contrast` and `sheet`,
    if already computed."""
    import cv2

    n_sheet = int(np.count_nonzero(sheet))
    if n_sheet < 100:
        return 0.0
    if sigma is None:
        sigma = sheet_sigma(contrast, sheet)
    dark = ((contrast < -LINE_SIGMA * sigma) & sheet).view(np.uint8)
    box = _box(dark)
    if box is None:
        return 0.0
    rows, cols = box[:2]
    dark = dark[rows, cols]  # (the detections' circles drawn in the dark pixels' box only)
    factor = px_per_mm / contrast_px_per_mm
    xy = (dots[["x_rect_px", "y_rect_px"]].to_numpy(float) - (factor - 1) / 2) / factor
    near = np.zeros_like(dark)
    r = int(round((radius_mm + PRINT_REACH_MM) * contrast_px_per_mm))
    for x, y in np.round(xy).astype(int):
        cv2.circle(near, (int(x) - cols.start, int(y) - rows.start), r, 1, -1)
    return float(np.count_nonzero(dark & (near == 0))) / n_sheet


#: printed ink is dark paper without a highlight beside it: a dot's shading (a bump's shaded half and cast shadow, a
#: pit's near wall) lies along the light's axis within a nominal radius and PRINT_REACH_MM of its lit facet, either
#: way (bumps and pits), where a letter's stroke has only bare paper. Measured on the detection copy (rendered: clean
#: sheets 0-0.001 of the sheet, a 15 deg light and interpoint included; 15-60 % print 0.05-0.09, whatever the
#: detections on its strokes; 60 % print of 3.5 mm letters, whose paper between the strokes reads bright: 0.0067);
#: said from UNLIT_SHARE (4 times the clean sheets')
UNLIT_SHARE = 0.004
#: a dark mark counts as print only where it runs this far (mm; its box's longer side): a letter of 2 mm text, a rule;
#: not recycled paper's flecks, 0.2-1.0 mm (sweep 20: a scan with 2 flecks per cm^2 refused as heavy print)
UNLIT_MIN_EXTENT_MM = 1.3
#: a dark pixel within this much beyond a nominal radius of a detection is its own shading (mm)
UNLIT_OWN_MM = 0.5
#: the ink's contrast: this percentile of the contrast of those pixels (rendered 15 % print: -0.14, 30 %: -0.29,
#: 60 %: -0.57 to -0.60; the strokes' blurred edges pull the median in)
UNLIT_PERCENTILE = 10.0


def dark_unlit(contrast: np.ndarray, sheet: np.ndarray, contrast_px_per_mm: float, light_unit,
               radius_mm: float, dots=None, px_per_mm: float | None = None,
               sigma: float | None = None, white: np.ndarray | None = None) -> tuple[float, float, float]:
    """Printed ink told by what a dot has and ink has not, a highlight: the share of the sheet (`sheet`, at
    `contrast_px_per_mm`) that is dark (:data:`LINE_SIGMA`) with no bright pixel (the same sigma) within
    radius_mm + PRINT_REACH_MM along the light's axis (`light_unit`, either way), the contrast of those
    pixels (:data:`UNLIT_PERCENTILE`; 0 where there are none), and the bright pixels' (the dots' highlights: their
    100 - UNLIT_PERCENTILE percentile). Needs no detection: false detections on the
    strokes do not hide the print from it (as they do from :func:`dark_off_dots`). `sigma`: :func:`sheet_sigma` of
    `contrast` and `sheet`, if already computed. `white`: where the image is at the sensor's white (same grid): a
    dot's highlight on paper clipped there is no brighter than the paper (a lamp's hot spot, over-exposure) and only
    its shadow is seen, so a clipped pixel counts as a highlight (a sweep: an interpoint sheet under a hot spot 0.7 x
    the paper's white was refused as printed ink 37 % darker, the pits' and the bumps' shadows in the glare).

    The highlights' spread, the detections' own shading and the marks' extents are worked out in the dark pixels'
    bounding box (the highlights within the spread's reach of it): the same pixels as on the whole frame."""
    import cv2

    n_sheet = int(np.count_nonzero(sheet))
    if n_sheet < 100 or light_unit is None:
        return 0.0, 0.0, 0.0
    if sigma is None:
        sigma = sheet_sigma(contrast, sheet)
    dark = (contrast < -LINE_SIGMA * sigma) & sheet
    bright = contrast > LINE_SIGMA * sigma
    bright = (bright | white if white is not None else bright).view(np.uint8)
    n = max(1, int(round((radius_mm + PRINT_REACH_MM) * contrast_px_per_mm)))
    # the dark pixels' box, and it grown by the highlights' spread (every highlight that reaches a dark pixel)
    box = _box(dark.view(np.uint8), n)
    k, ink = 0, 0.0
    if box is not None:
        rows, cols, grown_rows, grown_cols = box
        dark = dark[rows, cols]
        inner = (slice(rows.start - grown_rows.start, rows.stop - grown_rows.start),
                 slice(cols.start - grown_cols.start, cols.stop - grown_cols.start))
        # the highlights spread along the light's axis (a line kernel; a pixel either side across it)
        kernel = np.zeros((2 * n + 1, 2 * n + 1), np.uint8)
        ux, uy = float(light_unit[0]), float(light_unit[1])
        cv2.line(kernel, (int(round(n - n * ux)), int(round(n - n * uy))),
                 (int(round(n + n * ux)), int(round(n + n * uy))), 1, 3)
        unlit = dark & (cv2.dilate(bright[grown_rows, grown_cols], kernel)[inner] == 0)
        if dots is not None and len(dots):
            # nor within a dot's own shading of a detection (under a steep light a dot's highlight may stay in the
            # noise while its shaded half is deep: capture matrix elevation_60, 0.9 % of the sheet without this)
            factor = px_per_mm / contrast_px_per_mm
            xy = (dots[["x_rect_px", "y_rect_px"]].to_numpy(float) - (factor - 1) / 2) / factor
            own = np.zeros(dark.shape, np.uint8)
            r = int(round((radius_mm + UNLIT_OWN_MM) * contrast_px_per_mm))
            for x, y in np.round(xy).astype(int):
                cv2.circle(own, (int(x) - cols.start, int(y) - rows.start), r, 1, -1)
            unlit &= own == 0
        if unlit.any():  # only marks longer than a fleck: recycled paper's specks are no print (sweep 20: refused)
            n_c, lab, st, _ = cv2.connectedComponentsWithStats(np.ascontiguousarray(dark).view(np.uint8),
                                                               connectivity=8)
            extent_px = np.maximum(st[:, cv2.CC_STAT_WIDTH], st[:, cv2.CC_STAT_HEIGHT])
            long_enough = extent_px >= UNLIT_MIN_EXTENT_MM * contrast_px_per_mm
            long_enough[0] = False
            unlit &= long_enough[lab]
        k = int(np.count_nonzero(unlit))
        ink = float(np.percentile(contrast[rows, cols][unlit], UNLIT_PERCENTILE)) if k else 0.0
    lit = contrast[bright.view(bool)]
    return k / n_sheet, ink, float(np.percentile(lit, 100 - UNLIT_PERCENTILE)) if lit.size else 0.0


#: a dot's base edge is crossed by print where its flanks across the light (60-120 deg off it each way, where
#: neither its highlight, its shadow nor a neighbour's shadow lie), PRINT_RING_MM beyond its nominal radius, are
#: darker than the sheet's clean dots' there: the darkest quarter's mean under the dots' upper quartile of it less
#: PRINT_EDGE_CONTRAST, or 5 times its 75-95 % spread (the nominal sheet: -0.024 to 0 clean, noise x4 -0.042 to
#: -0.015; 15 % print on 3 lines: down to -0.135)
PRINT_RING_MM = (0.15, 0.6)
PRINT_EDGE_CONTRAST = 0.06


def print_on_edges(dots: pd.DataFrame, contrast: np.ndarray, px_per_mm: float, radius_mm: float,
                   light_unit) -> np.ndarray:
    """Which dots (`dots`' x_rect_px, y_rect_px on `contrast`, full resolution) have print across their base
    edge (:data:`PRINT_RING_MM`): their diameter and centre may be pulled by it."""
    from .filters import sample

    n = len(dots)
    if n < 10 or light_unit is None:
        return np.zeros(n, bool)
    base = np.arctan2(light_unit[1], light_unit[0])
    ang = np.concatenate([base + np.radians(np.arange(60, 121, 10)), base - np.radians(np.arange(60, 121, 10))])
    rad = np.arange(radius_mm + PRINT_RING_MM[0], radius_mm + PRINT_RING_MM[1] + 1e-9, 0.5 / px_per_mm) * px_per_mm
    aa, rr = np.meshgrid(ang, rad)
    xy = dots[["x_rect_px", "y_rect_px"]].to_numpy(float)
    X = xy[:, 0, None, None] + (rr * np.cos(aa))[None]
    Y = xy[:, 1, None, None] + (rr * np.sin(aa))[None]
    vals = np.sort(sample(contrast, X, Y, replicate=True).reshape(n, -1), axis=1)
    low = vals[:, : max(1, vals.shape[1] // 4)].mean(axis=1)
    # the clean dots' level: the upper quarter's (print may cross most dots' flanks on a carton)
    clean, top = np.percentile(low, [75, 95])
    return low < clean - max(PRINT_EDGE_CONTRAST, 5 * (top - clean))


#: the components that can hold a line are first sought on a copy of the line pixels this many times
#: coarser (each pixel the maximum of its block), see :func:`_on_long_runs`
_COARSE_BLOCK = 4


def straight_lines(contrast: np.ndarray, sheet: np.ndarray, contrast_px_per_mm: float, sigma: float | None = None):
    """The long straight lines of contrast in the image: cv2.HoughLinesP segments (M, 1, 4), or None.

    The pixels whose contrast stands out of the noise (:data:`LINE_SIGMA`), and the straight runs
    of them at least :data:`MIN_LINE_MM` long with no gap over :data:`LINE_GAP_MM` (probabilistic
    Hough transform), each sign of the contrast on its own. Needs only the image: it can run while the
    dots are detected. `sigma`: :func:`sheet_sigma` of `contrast` and `sheet`, if already computed.
    """
    if sigma is None:
        sigma = sheet_sigma(contrast, sheet)
    if sigma is None:
        return None
    # each sign on its own: an edge's shadow, or its highlight, runs unbroken along its length (a crease's
    # two facets are a line of each), while a row of dots along a grazing light is a chain of highlight,
    # shadow, highlight...: the shadows bridge the paper between the dots (under a 15 deg light on a sheet
    # curled away from it, 3-4 mm long: capture_random seeds 357, 363 lost a row of 9 dots to it), the
    # next dot's lit side still breaks each shadow
    found = [_straight_lines_of(mask & sheet, contrast_px_per_mm)
             for mask in (contrast > LINE_SIGMA * sigma, contrast < -LINE_SIGMA * sigma)]
    found = [f for f in found if f is not None]
    return np.concatenate(found) if found else None


def _straight_lines_of(line_pixels: np.ndarray, contrast_px_per_mm: float):
    """:func:`straight_lines` of one sign's pixels (`line_pixels`, bool, already within the sheet)."""
    import cv2

    s = contrast_px_per_mm
    binary = line_pixels.astype(np.uint8) * 255
    # a pixel thicker: the transform follows a line along one pixel row, which a thin line slightly
    # turned against the grid leaves every few pixels
    binary = cv2.dilate(binary, np.ones((3, 3), np.uint8))
    # only pixels of connected runs that can hold such a line (their extent at least MIN_LINE_MM, gaps
    # up to LINE_GAP_MM bridged) go to the transform, whose cost grows with the pixels: a page of
    # dots is mostly small blobs
    gap_px = max(1, int(round(LINE_GAP_MM * s)))
    bridged = cv2.dilate(binary, np.ones((2 * gap_px + 1, 2 * gap_px + 1), np.uint8))
    on_long = _on_long_runs(bridged, MIN_LINE_MM * s)
    if on_long is None:
        return None
    binary = cv2.bitwise_and(binary, binary, mask=on_long.view(np.uint8))
    return cv2.HoughLinesP(binary, 1, np.pi / 720, threshold=int(round(MIN_LINE_MM / 2 * s)),
                           minLineLength=int(round(MIN_LINE_MM * s)), maxLineGap=max(1, int(round(LINE_GAP_MM * s))))


def _on_long_runs(mask: np.ndarray, min_extent_px: float) -> np.ndarray | None:
    """The pixels of `mask` (uint8) whose 8-connected component's bounding box has a diagonal of at
    least `min_extent_px`; None where there are none.

    The components are labelled on a copy :data:`_COARSE_BLOCK` times coarser first (each pixel the
    maximum of its block): a component of the mask lies within one of the copy's, whose box holds
    its box, so only the copy's components that long can hold one, and the mask is labelled inside
    their boxes only (a component cut by such a box is shorter there than it is, and is found whole
    in its own copy component's box): the same pixels as labelling the whole mask, at a fraction of
    its cost on a page of small blobs.
    """
    import cv2

    q = _COARSE_BLOCK
    coarse = np.ascontiguousarray(cv2.dilate(mask, np.ones((q, q), np.uint8), anchor=(0, 0))[::q, ::q])
    _, _, stats, _ = cv2.connectedComponentsWithStats(coarse, connectivity=8)
    extent = np.hypot(stats[:, cv2.CC_STAT_WIDTH] * q, stats[:, cv2.CC_STAT_HEIGHT] * q)
    candidates = np.flatnonzero(extent >= min_extent_px)
    candidates = candidates[candidates > 0]  # (0: the background)
    on_long = None
    for c in candidates:
        x0, y0 = stats[c, cv2.CC_STAT_LEFT] * q, stats[c, cv2.CC_STAT_TOP] * q
        box = (slice(y0, y0 + stats[c, cv2.CC_STAT_HEIGHT] * q), slice(x0, x0 + stats[c, cv2.CC_STAT_WIDTH] * q))
        _, labels, box_stats, _ = cv2.connectedComponentsWithStats(np.ascontiguousarray(mask[box]), connectivity=8)
        long_enough = np.hypot(box_stats[:, cv2.CC_STAT_WIDTH], box_stats[:, cv2.CC_STAT_HEIGHT]) >= min_extent_px
        long_enough[0] = False
        if long_enough.any():
            if on_long is None:
                on_long = np.zeros(mask.shape, bool)
            on_long[box] |= long_enough[labels]
    return on_long
