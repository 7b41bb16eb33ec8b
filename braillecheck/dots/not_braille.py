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
import pandas as pd
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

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

