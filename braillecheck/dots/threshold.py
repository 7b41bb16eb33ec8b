"""The original method's detector: threshold a dot-ness map, label connected components, take centroids."""

from __future__ import annotations

import cv2
import numpy as np

from ..lazy_scipy import map_coordinates, settled
from ..options import Threshold
from .filters import noise_sigma, odd_responses, shrink
from .peaks import check_candidate_count, drop_side_lobes


def threshold_mask(score: np.ndarray, valid: np.ndarray, threshold: Threshold, px_per_mm: float):
    """Dot pixels of the dot-ness map `score` by Otsu's or an adaptive threshold.

    Both stay at least 5 noise sigmas above the paper. Returns a bool mask, or None for a fixed
    grey level (that applies to the image itself, see :func:`threshold_candidates`).
    """
    if threshold.method == "otsu":
        settled()  # (scikit-image imports scipy's modules in its own order: not beside the preload's imports)
        from skimage.filters import threshold_otsu  # here: the threshold detector only (an import of 0.1 s)

        values = score[valid]
        values = values[values > 0]
        if values.size < 10 or not float(values.max() - values.min()) > 1e-6:  # nothing to split (a blank image)
            return np.zeros_like(valid)
        level = max(threshold_otsu(values), 5 * noise_sigma(score))
        return (score > level) & valid
    if threshold.method == "adaptive":
        block = int(px_per_mm * 4) | 1
        local = cv2.GaussianBlur(score, (block, block), 0)
        return (score > local + 5 * noise_sigma(score)) & valid
    return None


def components(mask: np.ndarray, score: np.ndarray, px_per_mm: float, min_dot_mm: float, weighted: bool) -> np.ndarray:
    """Centroids and areas of the connected components (8-connectivity) of `mask`.

    Components under half the area of a `min_dot_mm` disc are dropped. `weighted`: centroids
    weighted by the positive part of `score`. Returns (N, 3) x, y (pixels), area (pixels).
    """
    settled()  # (scikit-image imports scipy's modules in its own order: not beside the preload's imports)
    from skimage.measure import label, regionprops  # here: the threshold detector only
    from skimage.morphology import remove_small_objects

    min_area_px = np.pi * (min_dot_mm / 2) ** 2 * px_per_mm**2 * 0.5
    mask = remove_small_objects(mask, max_size=max(1, int(min_area_px)))
    props = regionprops(label(mask, connectivity=2), intensity_image=np.clip(score, 0, None))
    out = []
    for p in props:
        cy, cx = p.centroid_weighted if weighted else p.centroid
        out.append((cx, cy, p.area))
    return np.array(out, dtype=np.float64).reshape(-1, 3)


def threshold_candidates(image: np.ndarray, contrast: np.ndarray, valid: np.ndarray, factor: int, px_per_mm: float,
                         settings, ink: bool, light_unit=None, responses=None):
    """Dot centres of the threshold detector at the detection scale.

    Parameters
    ----------
    image : numpy.ndarray
        The rectified image at full resolution (a fixed threshold applies to its grey levels).
    contrast, valid : numpy.ndarray
        Local contrast and sheet mask at the detection scale (`image` reduced by `factor`).
    px_per_mm : float
        The detection scale, pixels per mm.
    settings : DotSettings
        The threshold, minimum dot size, nominal diameter and centroid weighting.
    ink : bool
        Ink dots (dark) rather than embossed ones.
    light_unit, responses : optional
        For embossed dots: the light's unit vector and the odd filter's x, y responses (if at hand).

    Returns
    -------
    centres_px : numpy.ndarray
        (N, 2) detection-scale pixels.
    response : numpy.ndarray or None
        (N,) signed odd-filter response (embossed), None for ink or when nothing was found.
    n_candidates : int
        Components found, before side lobes are dropped.
    """
    radius_px = settings.nominal_diameter_mm / 2 * px_per_mm
    odd = None
    if ink:
        score = -contrast
    else:
        if responses is None:
            responses = odd_responses(contrast, radius_px)
        odd = responses[0] * light_unit[0] + responses[1] * light_unit[1]
        score = np.abs(cv2.GaussianBlur(contrast, (0, 0), radius_px / 3))
    score = np.where(valid, score, 0).astype(np.float32)
    mask = threshold_mask(score, valid, settings.threshold, px_per_mm)
    if mask is None:  # fixed grey-level threshold of the original method
        level = settings.threshold.level
        mask = ((shrink(image, factor) < level) if ink else (np.abs(contrast) > level)) & valid
    if not ink:
        # both crescents of an embossed dot: close the gap so the dot is found as a whole
        k = max(3, int(radius_px) | 1)
        mask = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_CLOSE,
                                cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))).astype(bool)
    found = components(mask, score, px_per_mm, settings.min_dot_mm, settings.weighted_centroid)
    check_candidate_count(len(found))
    centres = found[:, :2]
    if odd is None or not len(centres):
        return centres, None, len(found)
    response = map_coordinates(odd, [centres[:, 1], centres[:, 0]], order=1)
    centres, response = drop_side_lobes(centres, response, light_unit, radius_px)
    return centres, response, len(found)
