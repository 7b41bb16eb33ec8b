"""The print's measures on a detection copy whose sheet is part of the frame: the contrast's noise computed once for
the straight lines and both measures, the work done in the dark pixels' box, the same values as on the whole frame
(session 21, issue #17)."""

import numpy as np
import pandas as pd


def _framed():
    """test_print's dots and 60 % strokes, on a sheet in the middle of a larger frame (the contrast 0 off it)."""
    from test_print import _dots_and_strokes

    inner, _, ppm = _dots_and_strokes(True)
    h, w = inner.shape
    contrast = np.zeros((h + 200, w + 300), np.float32)
    sheet = np.zeros(contrast.shape, bool)
    contrast[120:120 + h, 170:170 + w] = inner
    sheet[120:120 + h, 170:170 + w] = True
    return contrast, sheet, ppm


def _whole_frame_unlit(contrast, sheet, ppm, light, radius_mm, xy):
    """dark_unlit as session 20 computed it, on the whole frame (the reference)."""
    import cv2

    from braillecheck.dots import not_braille as NB

    values = contrast[sheet]
    sigma = 1.4826 * float(np.median(np.abs(values - np.median(values)))) + 1e-9
    dark = (contrast < -NB.LINE_SIGMA * sigma) & sheet
    bright = (contrast > NB.LINE_SIGMA * sigma).astype(np.uint8)
    n = max(1, int(round((radius_mm + NB.PRINT_REACH_MM) * ppm)))
    kernel = np.zeros((2 * n + 1, 2 * n + 1), np.uint8)
    cv2.line(kernel, (int(round(n - n * light[0])), int(round(n - n * light[1]))),
             (int(round(n + n * light[0])), int(round(n + n * light[1]))), 1, 3)
    unlit = dark & (cv2.dilate(bright, kernel) == 0)
    own = np.zeros(dark.shape, np.uint8)
    for x, y in np.round(xy).astype(int):
        cv2.circle(own, (int(x), int(y)), int(round((radius_mm + NB.UNLIT_OWN_MM) * ppm)), 1, -1)
    unlit &= own == 0
    _, lab, st, _ = cv2.connectedComponentsWithStats(dark.astype(np.uint8), connectivity=8)
    long_enough = np.maximum(st[:, cv2.CC_STAT_WIDTH], st[:, cv2.CC_STAT_HEIGHT]) >= NB.UNLIT_MIN_EXTENT_MM * ppm
    long_enough[0] = False
    unlit &= long_enough[lab]
    k = int(np.count_nonzero(unlit))
    lit = contrast[bright.view(bool)]
    return (k / int(sheet.sum()), float(np.percentile(contrast[unlit], NB.UNLIT_PERCENTILE)),
            float(np.percentile(lit, 100 - NB.UNLIT_PERCENTILE)))


def test_the_print_measures_take_the_noise_once_and_give_the_whole_frames_values(monkeypatch):
    from braillecheck.dots import not_braille as NB

    contrast, sheet, ppm = _framed()
    light = np.array([0.0, -1.0])
    xy = np.array([(170 + 8 * ppm + 48 * c, 120 + 8 * ppm) for c in range(12)], float)
    dots = pd.DataFrame({"x_rect_px": xy[:, 0], "y_rect_px": xy[:, 1]})
    reference = _whole_frame_unlit(contrast, sheet, ppm, light, 0.72, xy)
    assert reference[0] > 2 * NB.UNLIT_SHARE  # (the strokes are there to be found)
    sigma = NB.sheet_sigma(contrast, sheet)
    calls = []
    real = NB.median
    monkeypatch.setattr(NB, "median", lambda v: calls.append(v.size) or real(v))
    given = NB.dark_unlit(contrast, sheet, ppm, light, 0.72, dots, ppm, sigma)
    share = NB.dark_off_dots(dots, contrast, sheet, ppm, ppm, 0.72, sigma)
    NB.straight_lines(contrast, sheet, ppm, sigma)
    assert calls == []  # no full-sheet median with the noise given
    assert given == reference  # the dark pixels' box: the whole frame's values, to the bit
    assert NB.dark_unlit(contrast, sheet, ppm, light, 0.72, dots, ppm) == given
    assert NB.dark_off_dots(dots, contrast, sheet, ppm, ppm, 0.72) == share > 0
    assert len(calls) == 4  # (each computing it itself: two medians each)
