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


def test_a_fine_camera_view_is_rectified_at_most_max_dot_px_across_a_dot():
    from braillecheck.camera import CameraModel
    from braillecheck.pipeline import MAX_DOT_PX, Inspector

    def camera(px_per_mm):  # looking straight down at the plane from 300 mm
        K = np.array([[px_per_mm * 300.0, 0, 319.5], [0, px_per_mm * 300.0, 239.5], [0, 0, 1]])
        return CameraModel(640, 480, K, np.zeros(5), np.zeros(3), np.array([0.0, 0.0, 300.0]))

    nominal_mm = 1.45  # marburg-medium's dot
    fine, _ = Inspector(calibration=camera(22.4)).rectifier_for(640, 480)
    assert abs(fine.px_per_mm - MAX_DOT_PX / nominal_mm) < 0.01
    assert fine.width_px < 640 * MAX_DOT_PX / nominal_mm / 22.4 + 2  # the grid itself is the coarser one
    own, _ = Inspector(calibration=camera(9.0)).rectifier_for(640, 480)
    assert abs(own.px_per_mm - 9.0) < 0.01
    given, _ = Inspector(calibration=camera(22.4), rectified_px_per_mm=20.0).rectifier_for(640, 480)
    assert given.px_per_mm == 20.0


def test_an_auto_scale_view_taken_at_an_angle_is_told_to_photograph_from_above():
    """A sweep: --px-per-mm auto on the nominal sheet 30 deg off straight above found its dots but no lattice and
    named no cause (15-25 deg read, 40 deg too, 50 not). The refusal now names the tilt and what to do."""
    import pytest

    from braillecheck import scenes as SC
    from braillecheck.errors import InspectionFailed
    from braillecheck.pipeline import Inspector

    sc = SC.render_condition(SC.NOMINAL.replace(tilt_deg=(30.0, 0.0), calibrated=False, share=0.6), seed=101)
    with pytest.raises(InspectionFailed, match="photograph the sheet from straight above, or calibrate the camera"):
        Inspector(px_per_mm="auto").inspect(sc.image, name="sheet")


def test_a_photo_turned_by_a_quarter_against_its_calibration_is_said_to_look_turned():
    """A sweep: a 1200x1600 photo (an app applied its EXIF rotation) against a 1600x1200 calibration was refused
    with good advice but no word that it looks turned."""
    import pytest

    from braillecheck.camera import CameraModel
    from braillecheck.errors import BrailleCheckError
    from braillecheck.pipeline import Inspector

    K = np.array([[2700.0, 0, 319.5], [0, 2700.0, 239.5], [0, 0, 1]])  # 9 px/mm at 300 mm
    ins = Inspector(calibration=CameraModel(640, 480, K, np.zeros(5), np.zeros(3), np.array([0.0, 0.0, 300.0])))
    with pytest.raises(BrailleCheckError, match="looks turned by 90 deg"):
        ins.rectifier_for(480, 640)
    with pytest.raises(BrailleCheckError) as other:
        ins.rectifier_for(500, 480)
    assert "turned" not in str(other.value)
