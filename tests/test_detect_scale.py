"""The detection copy: its scale, its box around the sheet, and the mapping of its pixels back."""

import numpy as np

from braillecheck.dots.detect import DETECT_PX_PER_MM, detection_factor, sheet_box
from braillecheck.dots.filters import shrink


def test_detection_copy_is_at_the_detection_scale():
    for px_per_mm in (5.0, 7.87, 9.0, 11.28, 16.0, 22.6):
        assert np.isclose(px_per_mm / detection_factor(px_per_mm), min(px_per_mm, DETECT_PX_PER_MM))


def test_a_blob_keeps_its_place_through_a_non_integer_shrink():
    # a Gaussian blob at a known sub-pixel place; its centroid in the copy, mapped back with
    # x * factor + (factor - 1) / 2, lands where it was
    yy, xx = np.mgrid[0:300, 0:400].astype(np.float64)
    cx, cy = 201.3, 147.8
    img = np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2 * 6.0 ** 2)).astype(np.float32)
    for factor in (1.41, 2.0, 2.825):
        small = shrink(img, factor).astype(np.float64)
        sy, sx = np.mgrid[0:small.shape[0], 0:small.shape[1]]
        x = (small * sx).sum() / small.sum() * factor + (factor - 1) / 2
        y = (small * sy).sum() / small.sum() * factor + (factor - 1) / 2
        assert abs(x - cx) < 0.05 and abs(y - cy) < 0.05, (factor, x, y)


def test_sheet_box_holds_the_sheet_with_its_margin():
    sheet = np.zeros((500, 700), bool)
    sheet[120:380, 95:610] = True
    y0, y1, x0, x1 = sheet_box(sheet, 30.0, 4)
    assert y0 % 4 == 0 and x0 % 4 == 0
    assert y0 <= 90 and x0 <= 65 and y1 >= 410 and x1 >= 640
    assert y0 > 80 and x0 > 55 and y1 <= 411 and x1 <= 641  # not much more than the margin
    assert sheet[y0:y1, x0:x1].sum() == sheet.sum()
    # at the frame's edge the box stops there; no sheet: the whole frame
    sheet[:, 650:] = True
    assert sheet_box(sheet, 30.0, 1)[3] == 700
    assert sheet_box(np.zeros((50, 60), bool), 5.0, 1) == (0, 50, 0, 60)
