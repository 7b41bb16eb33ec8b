"""Lattice stage 1: the dot pitch and the rotation of the lines, from neighbouring dots."""

from __future__ import annotations

import numpy as np

from ..errors import InspectionFailed
from ..geometry import rotation_2d
from ..lazy_scipy import cKDTree
from .density import kde_mode

#: nearest-neighbour distances past this factor of their lower quartile are diagonal neighbours (sqrt(2) pitches;
#: the split halfway in ratio, 2 ** 0.25)
DIAGONAL_SPLIT = 2 ** 0.25


def neighbour_pitch_and_rotation(xy_mm: np.ndarray, dot_pitch_range_mm: tuple):
    """The typical nearest-neighbour distance and the lines' rotation.

    Parameters
    ----------
    xy_mm : numpy.ndarray
        (N, 2) dot centres on the plane, mm.
    dot_pitch_range_mm : tuple
        (lo, hi) range of dot pitches searched, mm.

    Returns
    -------
    pitch_mm : float
        Median nearest-neighbour distance within the range (0.8 lo - 1.2 hi); of those within
        :data:`DIAGONAL_SPLIT` of their lower quartile where the median lies beyond it.
    rotation_rad : float
        Direction of the lines: the 4-fold circular mean of the directions to neighbours at about
        one pitch, refined to the angle of the sharpest rows (:func:`sharpest_rows`).
    pairs : tuple of numpy.ndarray
        (i, j) index arrays of the neighbour pairs at about one pitch.
    """
    n = len(xy_mm)
    dist, idx = cKDTree(xy_mm).query(xy_mm, k=min(9, n))
    lo, hi = dot_pitch_range_mm
    nearest = dist[:, 1]
    nearest = nearest[(nearest >= lo * 0.8) & (nearest <= hi * 1.2)]
    if len(nearest) < 3:
        raise InspectionFailed("the dots do not form a braille lattice (no neighbours at a dot pitch of "
                               f"{lo}-{hi} mm)")
    pitch_mm = float(np.median(nearest))
    low = float(np.percentile(nearest, 25))
    if pitch_mm > DIAGONAL_SPLIT * low:
        # half the dots' nearest neighbour is a diagonal one, sqrt(2) pitches away (a label of few dots, its cells
        # O, 9, ;: 'ROOM/;9,' was read at 45 deg, "do not form a braille lattice", and refused as lit flat): the
        # pitch is the straight neighbours', and the diagonal pairs are left out of the lines' direction (their
        # 4-fold directions cancel the straight ones')
        pitch_mm = float(np.median(nearest[nearest <= DIAGONAL_SPLIT * low]))
    i_idx = np.repeat(np.arange(n), dist.shape[1] - 1)
    j_idx = idx[:, 1:].ravel()
    d = dist[:, 1:].ravel()
    near = (d > 0.75 * pitch_mm) & (d < 1.3 * pitch_mm) & (j_idx < n)
    vec = xy_mm[j_idx[near]] - xy_mm[i_idx[near]]
    angle = np.arctan2(vec[:, 1], vec[:, 0])
    rotation_rad = float(np.angle(np.exp(4j * angle).sum()) / 4)
    # Refine over long baselines: the angle at which the dots' y coordinates pile up into the
    # sharpest rows. Neighbour directions alone are short baselines (one dot pitch), biased by
    # pixel-quantised centres: on a 200 dpi scan a 0.8 deg skew is 0.3 px per dot pitch.
    rotation_rad = sharpest_rows(xy_mm, rotation_rad)
    return pitch_mm, rotation_rad, (i_idx[near], j_idx[near])


def sharpest_rows(xy_mm: np.ndarray, start_rad: float, span_deg: float = 2.0, bin_mm: float = 0.1) -> float:
    """The rotation (radians) within `span_deg` of `start_rad` whose rows are sharpest.

    Sharpness: the sum of squares of a histogram of the rotated y coordinates (`bin_mm` bins,
    shifted by half a bin), searched at 0.1, 0.02 and 0.005 deg steps.
    """
    x, y = np.asarray(xy_mm[:, 0], dtype=np.float64), np.asarray(xy_mm[:, 1], dtype=np.float64)

    def sharpness(grid):
        # every angle at once, each row as one angle alone: v = -sin(t) x + cos(t) y (the sines and
        # cosines of the scalars, as one angle took them), its histogram from v's minimum, summed
        # over pairs of bins; the squares are integers, so their sums are exact in any order
        sin = np.array([np.sin(t) for t in grid])
        cos = np.array([np.cos(t) for t in grid])
        v = -sin[:, None] * x[None, :] + cos[:, None] * y[None, :]
        b = ((v - v.min(1, keepdims=True)) / bin_mm).astype(int)
        width = int(b.max()) + 2
        h = np.bincount((b + width * np.arange(len(grid))[:, None]).ravel(), minlength=width * len(grid))
        h = h.reshape(len(grid), width)
        pairs = (h[:, :-1] + h[:, 1:]).astype(float)
        pairs[np.arange(width - 1)[None, :] >= b.max(1)[:, None]] = 0  # a row's own bins only
        return (pairs ** 2).sum(1)

    best = start_rad
    for step in (0.1, 0.02, 0.005):
        grid = best + np.radians(np.arange(-span_deg, span_deg + 1e-9, step)) if step == 0.1 else \
            best + np.radians(np.arange(-5 * step * 1.0, 5 * step + 1e-9, step) * 1.0)
        best = float(grid[int(np.argmax(sharpness(grid)))])
    return best


def to_lattice_axes(xy_mm: np.ndarray, rotation_rad: float) -> np.ndarray:
    """Plane points turned by -rotation: u along the lines, v across them (mm)."""
    return xy_mm @ rotation_2d(rotation_rad)


def dot_pitches(uv_mm: np.ndarray, pairs, neighbour_pitch_mm: float, dot_pitch_range_mm: tuple):
    """The dot pitch across (along the lines) and down (across them), mm.

    The mode, not the median, of the neighbour pairs' offsets along each axis: neighbours across
    the gap between cells (cell pitch - dot pitch) and stray detections would pull a median.
    Either falls back to `neighbour_pitch_mm` with fewer than 2 pairs.
    """
    i, j = pairs
    du = uv_mm[j, 0] - uv_mm[i, 0]
    dv = uv_mm[j, 1] - uv_mm[i, 1]
    across = np.abs(dv) < 0.3 * neighbour_pitch_mm
    down = np.abs(du) < 0.3 * neighbour_pitch_mm
    lo, hi = dot_pitch_range_mm
    pitch_h = (kde_mode(np.abs(du[across]), np.ones(int(across.sum())), lo, hi, bandwidth=0.05)
               if across.sum() >= 2 else None) or neighbour_pitch_mm
    pitch_v = (kde_mode(np.abs(dv[down]), np.ones(int(down.sum())), lo, hi, bandwidth=0.05)
               if down.sum() >= 2 else None) or neighbour_pitch_mm
    return pitch_h, pitch_v
