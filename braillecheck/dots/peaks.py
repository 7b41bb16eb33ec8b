"""Local maxima of a filter response, their sub-pixel positions, and close pairs of detections."""

from __future__ import annotations

import cv2
import numpy as np

from ..errors import BrailleCheckError
from ..lazy_pandas import pd
from ..lazy_scipy import cKDTree
from .filters import parallel_threads

#: more dot candidates than this on one sheet: not a braille sheet
MAX_CANDIDATES = 200_000
#: :func:`signed_maxima` compares an image of at least this many pixels in two bands of rows on two threads
BAND_MIN_PIXELS = 500_000


def check_candidate_count(n: int) -> None:
    """Refuse a sheet with more than :data:`MAX_CANDIDATES` dot candidates."""
    if n > MAX_CANDIDATES:
        raise BrailleCheckError("more than 200,000 dot candidates: this does not look like a braille sheet")


def odd_window_px(size_px: float) -> int:
    """An odd window width of about `size_px` pixels, at least 3."""
    return max(3, int(size_px) | 1)


def local_maxima(values: np.ndarray, keep: np.ndarray, window_px: int) -> np.ndarray:
    """Pixels that are the strict maximum of their square window and where `keep` holds.

    Parameters
    ----------
    values : numpy.ndarray
        The image whose maxima are sought (float32).
    keep : numpy.ndarray
        Boolean mask of the pixels that may be maxima (e.g. above a noise threshold).
    window_px : int
        Odd width of the square window (cv2.dilate: O(1) per pixel).

    Returns
    -------
    numpy.ndarray
        (N, 2) integer x, y of the maxima, in row-major order.

    A pixel is a maximum when no pixel of its window is larger and none before it (in row-major
    order) is as large: of a plateau (equal values, as a filter's exact arithmetic gives on
    uniform paper or along a straight edge) at most its first pixel, not every one of them.
    """
    window_max = cv2.dilate(values, np.ones((window_px, window_px), np.uint8))
    flat = np.ravel(values)
    idx = np.flatnonzero(keep)  # (flat indices, then rows and columns: np.nonzero costs 15 times more)
    idx = idx[flat[idx] >= np.ravel(window_max)[idx]]
    idx = idx[~tied_before(flat, idx, values.shape, window_px)]
    ys, xs = np.divmod(idx, values.shape[1])
    return np.stack([xs, ys], 1)


def tied_before(flat: np.ndarray, idx: np.ndarray, shape: tuple, window_px: int) -> np.ndarray:
    """Which of the pixels `idx` (flat indices into an image of `shape`, its values `flat`) have a
    pixel of the same value before them in row-major order within their square window.

    Applied to the pixels that equal their window's maximum (or minimum), it breaks the ties of a
    plateau: its first pixel in row-major order stays the extremum, the others do not.
    """
    height, width = shape
    r = window_px // 2
    dy, dx = np.mgrid[-r:1, -r:r + 1]
    before = (dy < 0) | (dx < 0)
    dy, dx = dy[before], dx[before]
    ys, xs = np.divmod(idx, width)
    tied = np.zeros(len(idx), bool)
    chunk = max(1, (1 << 20) // max(1, len(dy)))
    for a in range(0, len(idx), chunk):
        y = ys[a:a + chunk, None] + dy
        x = xs[a:a + chunk, None] + dx
        inside = (y >= 0) & (x >= 0) & (x < width)  # (y < height: dy <= 0)
        neighbour = flat[np.where(inside, y * width + x, 0)]
        tied[a:a + chunk] = (inside & (neighbour == flat[idx[a:a + chunk], None])).any(axis=1)
    return tied


def signed_maxima(response: np.ndarray, mask, window_px: int) -> np.ndarray:
    """Maxima of `response` and of `-response` (each sign on its own: a faint bump beside a strong pit
    is a maximum of its own sign only) within `mask`, as float64 x, y (N, 2): positives first.

    Strict, as :func:`local_maxima`: of a plateau of equal responses only its first pixel in
    row-major order. `mask` is a boolean image, or a function of flat pixel indices (sorted) that
    says which of them are within it: it is then asked at the extrema only (the same maxima, without
    the mask's image where it costs more passes than the extrema's comparisons).
    """
    # the maxima of -response are the minima of response: an erosion instead of negating the image
    window = np.ones((window_px, window_px), np.uint8)
    flat = np.ravel(response)
    if callable(mask):
        height = response.shape[0]
        if response.size >= BAND_MIN_PIXELS and height >= 4 * window_px and parallel_threads() >= 2:
            # the top and bottom halves of the rows on two threads (numpy's comparisons run on one), each with
            # the window's reach of the other's rows: the same extrema, in the same order
            from ..background import Background

            job = Background(_extrema, response, height // 2, height, window)
            try:
                top = _extrema(response, 0, height // 2, window)
            finally:
                bottom = job.result()
            pos, neg = np.concatenate([top[0], bottom[0]]), np.concatenate([top[1], bottom[1]])
        else:
            pos, neg = _extrema(response, 0, height, window)
        pos, neg = pos[mask(pos)], neg[mask(neg)]
    else:  # compared at the mask's pixels only
        idx = np.flatnonzero(mask)
        value = flat[idx]
        pos, neg = idx[value > 0], idx[value < 0]
        pos = pos[flat[pos] >= np.ravel(cv2.dilate(response, window))[pos]]
        neg = neg[flat[neg] <= np.ravel(cv2.erode(response, window))[neg]]
    both = np.concatenate([pos, neg])
    both = both[~tied_before(flat, both, response.shape, window_px)]
    ys, xs = np.divmod(both, response.shape[1])
    return np.stack([xs, ys], 1).astype(np.float64)


def _extrema(response: np.ndarray, r0: int, r1: int, window: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The flat indices (into `response`) of the positive maxima and the negative minima of `response` over
    `window` in its rows r0:r1 (equal to the window's extreme: ties are broken by the caller), row-major.

    The rows are filtered with the window's reach of rows beyond them: the dilation and erosion (exact) are
    the whole image's there."""
    reach = window.shape[0] // 2
    a0, a1 = max(0, r0 - reach), min(response.shape[0], r1 + reach)
    part = response[a0:a1]
    own = slice(r0 - a0, r1 - a0)
    rows = response[r0:r1]
    pos = np.greater_equal(rows, cv2.dilate(part, window)[own])
    pos &= rows > 0
    neg = np.less_equal(rows, cv2.erode(part, window)[own])
    neg &= rows < 0
    start = r0 * response.shape[1]
    return np.flatnonzero(pos) + start, np.flatnonzero(neg) + start


def subpixel_peaks(response: np.ndarray, seeds_px: np.ndarray, seed_response: np.ndarray) -> np.ndarray:
    """Sub-pixel extrema of `response` near integer seeds.

    A 2-D quadratic (with its cross term) fitted to the 3 x 3 neighbourhood of each seed by least
    squares; its extremum, at most half a pixel from the seed along each axis. (Parabolas along x
    and y separately miss the cross term: under light from a diagonal the peak is an ellipse turned
    against the pixel grid, and their extremum lies off its top.) Maxima for seeds of positive
    `seed_response`, minima otherwise; where the quadratic has no maximum (a saddle, a ridge) the
    axis-wise parabolas are used. Returns float64 x, y (N, 2), pixels.
    """
    h, w = response.shape
    x = np.clip(seeds_px[:, 0].astype(int), 1, w - 2)
    y = np.clip(seeds_px[:, 1].astype(int), 1, h - 2)
    sign = np.where(seed_response >= 0, 1.0, -1.0)
    # the 3 x 3 values v[dy + 1, dx + 1], sign-corrected so that every extremum is a maximum
    v = np.stack([response[y + dy, x + dx] for dy in (-1, 0, 1) for dx in (-1, 0, 1)], 1).astype(np.float64)
    v *= sign[:, None]
    centre = v[:, 4]
    left, right, up, down = v[:, 3], v[:, 5], v[:, 1], v[:, 7]
    # least squares of v ~ c + gx dx + gy dy + hxx dx^2 / 2 + hyy dy^2 / 2 + hxy dx dy on the 3 x 3 grid
    gx = (v[:, [2, 5, 8]].sum(1) - v[:, [0, 3, 6]].sum(1)) / 6
    gy = (v[:, [6, 7, 8]].sum(1) - v[:, [0, 1, 2]].sum(1)) / 6
    hxx = (v[:, [0, 3, 6]].sum(1) + v[:, [2, 5, 8]].sum(1) - 2 * v[:, [1, 4, 7]].sum(1)) / 3
    hyy = (v[:, [0, 1, 2]].sum(1) + v[:, [6, 7, 8]].sum(1) - 2 * v[:, [3, 4, 5]].sum(1)) / 3
    hxy = (v[:, 8] + v[:, 0] - v[:, 2] - v[:, 6]) / 4
    det = hxx * hyy - hxy * hxy
    peak = (hxx < -1e-12) & (det > 1e-12 * np.maximum(hxx * hxx, 1e-30))
    safe = np.where(peak, det, 1.0)
    dx2 = -(hyy * gx - hxy * gy) / safe
    dy2 = -(hxx * gy - hxy * gx) / safe
    # the axis-wise parabolas where the quadratic has no maximum
    curv_x = left - 2 * centre + right
    curv_y = up - 2 * centre + down
    dx1 = 0.5 * (left - right) / np.where(curv_x < -1e-12, curv_x, -np.inf)
    dy1 = 0.5 * (up - down) / np.where(curv_y < -1e-12, curv_y, -np.inf)
    dx = np.clip(np.where(peak, dx2, dx1), -0.5, 0.5)
    dy = np.clip(np.where(peak, dy2, dy1), -0.5, 0.5)
    return np.stack([x + dx, y + dy], 1).astype(np.float64)


def weaker_of_close_pairs(points: np.ndarray, strength: np.ndarray, reach_px: float, accept=None,
                          max_ratio: float | None = None, greedy: bool = False) -> np.ndarray:
    """Which detections lose to a stronger one close by.

    Parameters
    ----------
    points : numpy.ndarray
        (N, 2) positions, pixels.
    strength : numpy.ndarray
        (N,) strength of each detection (larger wins; a tie goes to the first of the pair).
    reach_px : float
        Pairs closer than this are compared.
    accept : callable, optional
        ``accept(pairs) -> bool mask`` selecting which of the (M, 2) index pairs count.
    max_ratio : float, optional
        The weaker loses only when weaker than this share of the stronger.
    greedy : bool
        Pairs are taken in turn and a pair with a detection already dropped is skipped (one dot
        seen twice keeps one detection); otherwise every pair counts.

    Returns
    -------
    numpy.ndarray
        (N,) bool, True for the detections to drop.
    """
    drop = np.zeros(len(points), bool)
    if len(points) < 2:
        return drop
    pairs = cKDTree(points).query_pairs(reach_px, output_type="ndarray")
    if len(pairs) and accept is not None:
        pairs = pairs[accept(pairs)]
    for a, b in pairs:
        if greedy and (drop[a] or drop[b]):
            continue
        strong, weak = (a, b) if strength[a] >= strength[b] else (b, a)
        if max_ratio is None or strength[weak] < max_ratio * strength[strong]:
            drop[weak] = True
    return drop


#: the odd filter's side lobes: within this many dot radii of their dot on the light axis, and
#: weaker than this share of its response
SIDE_LOBE_REACH = 2.6
SIDE_LOBE_RATIO = 0.75


def drop_side_lobes(points: np.ndarray, response: np.ndarray, light_unit, radius_px: float):
    """Drop weak responses of the opposite sign that sit on a strong one's light axis.

    The odd matched filter answers a bump with a main lobe and two opposite-sign side lobes
    about 1.5 radii away along the light axis (and a pit likewise). Returns (points, response)
    without them.
    """
    def on_light_axis(pairs):
        a, b = pairs[:, 0], pairs[:, 1]
        d = points[b] - points[a]
        along = np.abs(d @ light_unit) / (np.hypot(d[:, 0], d[:, 1]) + 1e-9)
        return (np.sign(response[a]) != np.sign(response[b])) & (along >= 0.8)

    drop = weaker_of_close_pairs(points, np.abs(response), radius_px * SIDE_LOBE_REACH, on_light_axis,
                                 max_ratio=SIDE_LOBE_RATIO)
    return points[~drop], response[~drop]


def merge_close(dots: pd.DataFrame, dist_px: float) -> pd.DataFrame:
    """Two detections of one side closer than `dist_px` are one dot: keep the stronger.

    A bump and a pit are two dots however close they look: on interpoint sheets a pit lies about
    1.1 mm from its nearest bump, and a pit's fitted centre is pulled a few tenths of a millimetre
    towards a bump beside it. `dots` needs x_rect_px, y_rect_px, side and response.
    """
    side = dots["side"].to_numpy()
    drop = weaker_of_close_pairs(dots[["x_rect_px", "y_rect_px"]].to_numpy(), np.abs(dots["response"].to_numpy()),
                                 dist_px, lambda pairs: side[pairs[:, 0]] == side[pairs[:, 1]], greedy=True)
    return dots[~drop] if drop.any() else dots
