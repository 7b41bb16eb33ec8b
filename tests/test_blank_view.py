"""A uniform image is refused as blank (or over-exposed) before any search, on every path: on a camera view the
rectification's float rounding (1e-7) over a uniform frame was read by the detector as 500-1000 "dots", refused after
5-7 s of CPU as "do not form a braille lattice" with no word of a blank image (the --dpi path said it)."""

import numpy as np
import pytest

from braillecheck.camera import CameraModel
from braillecheck.errors import InspectionFailed
from braillecheck.pipeline import Inspector


def _camera():
    # 640 x 480 with lens distortion (the rectification remaps: the float rounding the detector saw), 300 mm away
    K = np.array([[700.0, 0.0, 321.0], [0.0, 700.0, 238.0], [0.0, 0.0, 1.0]])
    return CameraModel(640, 480, K, np.array([-0.2, 0.08, 0.001, -0.001, 0.0]), np.array([0.02, -0.01, 0.0]),
                       np.array([-20.0, -15.0, 300.0]))


@pytest.mark.parametrize("level, said", [(40, "the image is blank"), (200, "the image is blank"),
                                         (255, "over-exposed: 100 % of the view")])
def test_a_uniform_camera_view_is_refused_as_blank_before_the_search(level, said, monkeypatch):
    import braillecheck.pipeline as pipeline

    def no_search(*args, **kwargs):
        raise AssertionError("the dots were searched for on a uniform image")

    monkeypatch.setattr(pipeline, "detect_dots", no_search)
    with pytest.raises(InspectionFailed) as exc:
        Inspector(calibration=_camera()).inspect(np.full((480, 640), level, np.uint8), "blank")
    assert "blank: no recto dots found on the sheet" in str(exc.value) and said in str(exc.value), str(exc.value)


def test_a_view_with_one_dot_of_contrast_is_no_blank_image():
    """The test is of the whole range: one small dark spot (3 % under the paper) or a 1 % step is no blank image;
    half a grey level's spread is."""
    from braillecheck.pipeline import _blank_refusal

    img = np.full((480, 640), 200 / 255, np.float32)
    assert _blank_refusal(img, scan=False).startswith("the image is blank")
    img[240:243, 320:323] = 194 / 255
    assert _blank_refusal(img, scan=False) == ""
    img = np.full((480, 640), 0.5, np.float32)
    img[:, 320:] += 0.01
    assert _blank_refusal(img, scan=True) == ""
    img = np.full((480, 640), 1.0, np.float32)
    assert _blank_refusal(img, scan=True).startswith("over-exposed") and "scanner" in _blank_refusal(img, scan=True)
