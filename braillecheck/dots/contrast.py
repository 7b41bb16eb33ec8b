"""Stage 1 of dot detection: where the sheet is, and the local contrast against its paper."""

from __future__ import annotations

import cv2
import numpy as np

from .filters import median


def paper_mask(img: np.ndarray, valid: np.ndarray, px_per_mm: float, margin_mm: float = 2.5) -> np.ndarray:
    """The sheet itself (:func:`~braillecheck.dots.sheet.find_sheet`), shrunk by a margin.

    Parameters
    ----------
    img : numpy.ndarray
        Rectified grey image, float in [0, 1].
    valid : numpy.ndarray
        Boolean mask of the pixels that carry image data.
    px_per_mm : float
        Scale of `img`, pixels per mm.
    margin_mm : float
        The sheet region is eroded by this much (the image border counts as the sheet's edge).

    Returns
    -------
    numpy.ndarray
        Boolean mask of `img`'s shape: `valid` and on the sheet. `valid` itself when no paper is seen.
    """
    from .sheet import find_sheet

    return find_sheet(img, valid, px_per_mm, margin_mm).mask


def local_contrast(img: np.ndarray, valid: np.ndarray, px_per_mm: float, window_mm: float = 6.0,
                   steps: bool = True) -> np.ndarray:
    """Relative deviation from the local paper level: ``img / background - 1`` (0 on paper).

    Parameters
    ----------
    img : numpy.ndarray
        Rectified grey image, float in [0, 1].
    valid : numpy.ndarray
        Boolean mask of the sheet (:func:`paper_mask`); 0 is returned outside it.
    px_per_mm : float
        Scale of `img`, pixels per mm.
    window_mm : float
        Width of the median window that estimates the paper level (dots cover well under
        half of any such window).
    steps : bool
        Keep a hard step of the light (a shadow's edge, :func:`_step_kept`) in the paper level; False on a scan.

    Returns
    -------
    numpy.ndarray
        float32 contrast of `img`'s shape, unitless.
    """
    whole = bool(valid.all())
    work = img if whole else img.copy()
    fill = float(median(img if whole else img[valid])) if valid.any() else 0.5
    if not whole:
        work[~valid] = fill
    factor = max(1, int(round(px_per_mm / 2.0)))  # work at ~2 px/mm
    size = (max(1, work.shape[1] // factor), max(1, work.shape[0] // factor))
    small = cv2.resize(work, size, interpolation=cv2.INTER_AREA)
    # (a mask of ones averages to 1 within rounding: no need to shrink it)
    small_valid = (np.ones(small.shape[:2], bool) if whole
                   else cv2.resize(valid.astype(np.float32), size, interpolation=cv2.INTER_AREA) > 0.99)
    if small_valid.any() and not small_valid.all():
        # off the sheet, the paper level is carried on from the nearest sheet pixel (not the sheet's
        # median: under uneven light that would bend the level near the sheet's edge and the
        # frame's, and the dots there would sit on a slope)
        from scipy.ndimage import distance_transform_edt

        nearest = distance_transform_edt(~small_valid, return_distances=False, return_indices=True)
        small = small[nearest[0], nearest[1]]
    k = int(round(window_mm * px_per_mm / factor)) | 1
    k = max(3, min(k, 255))
    small8 = np.clip(small / max(fill * 2, 1e-6) * 255, 0, 255).astype(np.uint8)
    background8 = cv2.medianBlur(small8, k)
    background = background8.astype(np.float32) / 255 * max(fill * 2, 1e-6)
    smooth = cv2.GaussianBlur(background, (0, 0), k / 4)
    # (`steps` False on a scan: the scanner's lamp moves with its sensor, no shadow's edge falls across the page, and
    # at a wrong --dpi a page's ink marks read as steps: DSBI M+5 at --dpi 600 lost its lattice, refused not FAILed)
    background = _step_kept(background, smooth, px_per_mm / factor) if steps else smooth
    background = cv2.resize(background, (work.shape[1], work.shape[0]), interpolation=cv2.INTER_LINEAR)
    # work / max(background, 1e-4) - 1, in place (the same operations, without the temporaries)
    np.maximum(background, 1e-4, out=background)
    in_place = not whole and work.dtype == np.result_type(work, background)
    out = np.divide(work, background, out=work if in_place else None)
    out -= 1.0
    if not whole:
        out[~valid] = 0.0
    return out.astype(np.float32, copy=False)


#: where the smoothed paper level departs from the median's by more than this share of it, the light steps (a
#: shadow's hard edge): the median, which keeps a step, is taken there (fully at twice the share)
STEP_SHARE = 0.02
#: ... and only where the departure holds a step of the light as a shadow's edge is (:func:`_hard_step`) running this
#: far at least (mm): a hand's, a phone's shadow crosses two lines of braille and more; a printed mark's or a stain's
#: border is shorter (review 27 M3: DSBI M+2's ink marks, 5-18 mm at the scales the dots stage tries; the median taken
#: there changed its dots and its refusal)
STEP_MIN_LENGTH_MM = 20.0


def _step_kept(median_level: np.ndarray, smooth_level: np.ndarray, px_per_mm: float) -> np.ndarray:
    """The paper level: `smooth_level` (the median's Gaussian) where the light is smooth, the median itself where
    the light steps (session 27: a shadow's hard edge across the text). The Gaussian spreads a step over its sigma
    (1.5 mm), and beside the edge the paper was divided by a level half-way between the lit and the shaded one: on
    the lit side the paper read as bright and the dots' shadows faded, on the shaded side the paper read dark and
    the dots' highlights were lost (8 of 362 dots along an edge at 45 % of the light). A median keeps a straight
    step where it is; a smooth gradient (vignetting, the lamp's fall-off) is the same in both."""
    share = np.abs(smooth_level / np.maximum(median_level, 1e-4) - 1.0)
    w = np.clip(share / STEP_SHARE - 1.0, 0.0, 1.0)
    if not w.any():
        return smooth_level
    # only where the departure holds a shadow's edge (review 27 M3: a scan's local texture departs by 2 % too, on 3.4 %
    # of DSBI M+1's grid, and the median taken there changed M+2's dots and its refusal)
    n, lab = cv2.connectedComponents((w > 0).view(np.uint8), connectivity=8)
    keep = np.zeros(n, bool)
    keep[np.unique(lab[_hard_step(median_level, px_per_mm)])] = True
    keep[0] = False
    w = np.where(keep[lab], w, 0.0).astype(np.float32)
    if not w.any():
        return smooth_level
    # the step's reach: the median where the smooth level departs from it anywhere within a millimetre
    w = cv2.dilate(w, np.ones((3, 3), np.uint8), iterations=max(1, int(round(px_per_mm))))
    return (smooth_level + w * (median_level - smooth_level)).astype(np.float32)


def _hard_step(level: np.ndarray, px_per_mm: float) -> np.ndarray:
    """Where `level` (a paper level at `px_per_mm`) steps as a shadow's edge does, by the criteria of
    :func:`~braillecheck.unread.light_steps` (its EDGE_* constants): to under EDGE_RATIO of the light (not under
    EDGE_LIGHT_LEFT) across EDGE_WIDE_MM along x or y (not EDGE_HARD_SHARE: a 3 mm half-shadow's ramp, which unread
    leaves to the dots, is read better on the median too: hidden_area.py's shadow draw 11, 2 dots lost), running
    :data:`STEP_MIN_LENGTH_MM` at least (unread's EDGE_MIN_LENGTH_MM, 3 mm, says a shadow's edge the lattice's
    sites meet; here the paper level of the whole view is changed). A boolean mask of `level`'s shape."""
    from ..unread import EDGE_LIGHT_LEFT, EDGE_RATIO, EDGE_WIDE_MM

    log = np.log(np.maximum(level, 1 / 255))

    def across(span_mm):  # the level's least ratio across span_mm along x or y (1 where it is not seen whole)
        s = max(1, int(round(span_mm / 2 * px_per_mm)))
        ratio = np.ones(level.shape, np.float32)
        if level.shape[0] > 2 * s:
            ratio[s:-s] = np.exp(-np.abs(log[2 * s:] - log[:-2 * s]))
        if level.shape[1] > 2 * s:
            ratio[:, s:-s] = np.minimum(ratio[:, s:-s], np.exp(-np.abs(log[:, 2 * s:] - log[:, :-2 * s])))
        return ratio

    wide = across(EDGE_WIDE_MM)
    step = (wide < EDGE_RATIO) & (wide >= EDGE_LIGHT_LEFT)
    if not step.any():
        return step
    n, lab, stats, _ = cv2.connectedComponentsWithStats(step.view(np.uint8), connectivity=8)
    long_ = np.hypot(stats[:, cv2.CC_STAT_WIDTH], stats[:, cv2.CC_STAT_HEIGHT]) >= STEP_MIN_LENGTH_MM * px_per_mm
    long_[0] = False
    return long_[lab]
