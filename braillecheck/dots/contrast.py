"""Stage 1 of dot detection: where the sheet is, and the local contrast against its paper."""

from __future__ import annotations

import cv2
import numpy as np
from scipy.ndimage import binary_fill_holes


def paper_mask(img: np.ndarray, valid: np.ndarray, px_per_mm: float, margin_mm: float = 2.5) -> np.ndarray:
    """The sheet itself: the largest connected region at paper brightness, holes filled, shrunk by a margin.

    Scanner lids, dark page edges and the table around a sheet are left out, so that their edges
    are not taken for dots. Stains inside the sheet are holes, and filled.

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
    factor = max(1, int(round(px_per_mm)))  # work at ~1 px/mm
    h, w = img.shape
    small = cv2.resize(np.where(valid, img, 0).astype(np.float32), (max(1, w // factor), max(1, h // factor)),
                       interpolation=cv2.INTER_AREA)
    small_valid = cv2.resize(valid.astype(np.float32), (small.shape[1], small.shape[0]),
                             interpolation=cv2.INTER_AREA) > 0.99
    if not small_valid.any():
        return valid
    level = float(np.median(small[small_valid]))
    smooth = cv2.medianBlur(np.clip(small / max(2 * level, 1e-6) * 255, 0, 255).astype(np.uint8), 5)
    paper = (np.abs(smooth.astype(np.float32) / 127.5 - 1.0) < 0.2) & small_valid
    n, labels, stats, _ = cv2.connectedComponentsWithStats(paper.astype(np.uint8), connectivity=8)
    if n <= 1:
        return valid
    biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    sheet = binary_fill_holes(labels == biggest)
    k = max(1, int(round(margin_mm * px_per_mm / factor)))
    # the image's own border counts as the sheet's edge: a sheet cut off by the image (a torn or
    # perforated edge a few pixels wide is lost in the downsampling) keeps the same margin
    sheet = cv2.erode(sheet.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * k + 1, 2 * k + 1)),
                      borderType=cv2.BORDER_CONSTANT, borderValue=0)
    full = cv2.resize(sheet, (w, h), interpolation=cv2.INTER_NEAREST).astype(bool)
    return valid & full


def local_contrast(img: np.ndarray, valid: np.ndarray, px_per_mm: float, window_mm: float = 6.0) -> np.ndarray:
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

    Returns
    -------
    numpy.ndarray
        float32 contrast of `img`'s shape, unitless.
    """
    work = img.copy()
    fill = float(np.median(img[valid])) if valid.any() else 0.5
    work[~valid] = fill
    factor = max(1, int(round(px_per_mm / 2.0)))  # work at ~2 px/mm
    small = cv2.resize(work, (max(1, work.shape[1] // factor), max(1, work.shape[0] // factor)),
                       interpolation=cv2.INTER_AREA)
    k = int(round(window_mm * px_per_mm / factor)) | 1
    k = max(3, min(k, 255))
    small8 = np.clip(small / max(fill * 2, 1e-6) * 255, 0, 255).astype(np.uint8)
    background8 = cv2.medianBlur(small8, k)
    background = background8.astype(np.float32) / 255 * max(fill * 2, 1e-6)
    background = cv2.GaussianBlur(background, (0, 0), k / 4)
    background = cv2.resize(background, (work.shape[1], work.shape[0]), interpolation=cv2.INTER_LINEAR)
    out = work / np.maximum(background, 1e-4) - 1.0
    out[~valid] = 0.0
    return out.astype(np.float32)
