"""Uneven light on camera views (session 22's sweep): a window's fall-off across the sheet, a lamp's hot spot on a
one-sided and an interpoint sheet. Dots are not lost nor invented silently: the dim end of the sheet is searched
(dots.sheet._ramp), the weak dots in a clipped glare are no low-dot violations (worn.withhold_clipped), and a glare's
lost highlights are not taken for printed ink (dots.detect._said_print)."""

from __future__ import annotations

import numpy as np

from braillecheck import scenes as SC
from braillecheck.dots import sheet as SH
from braillecheck.errors import InspectionFailed


def _inspect(cond, seed=102):
    scene = SC.render_condition(cond, seed=seed)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    return scene, res, SC.evaluate(scene, res)


def test_ramp_is_no_edge_step_is():
    """A log brightness ramp of a light falling off 4:1 over 140 mm (its slope 3 times as steep at the dim end, over
    the hysteresis' weak share) is a ramp; a step of the paper's edge, however faint (0.15 in log), is not."""
    px_per_mm = 1.0
    x = np.arange(200, dtype=np.float32)
    t = np.clip((x - 30) / 140, 0, 1)
    ramp = np.log(1 - 0.75 * t)
    step = np.where(x < 100, 0.0, -0.15).astype(np.float32)
    for row, want_ramp in ((ramp, True), (step, False)):
        img = np.repeat(row[None].astype(np.float32), 60, 0)
        import cv2

        smooth = cv2.GaussianBlur(img, (0, 0), 1.0)
        gx = cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=3) / 8 * px_per_mm
        gy = cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=3) / 8 * px_per_mm
        grad = np.hypot(gx, gy)
        on = (grad[30] > SH.EDGE_PER_MM * SH.WEAK_EDGE_SHARE) & (grad[30] < SH.EDGE_PER_MM)
        assert on.any()  # (steep enough to be a weak edge)
        flat = SH._ramp(smooth, gx, gy, grad, px_per_mm)[30][on]
        assert flat.all() if want_ramp else not flat.any()


def test_window_fall_off_4_to_1_dim_end_read():
    """A window on one side, the light falling off 4:1 across the sheet: main cut the dim quarter out of the sheet
    (its log brightness ramp joined the paper's edge) and passed with 88 % of the dots read, no word; now all."""
    scene, res, ev = _inspect(SC.NOMINAL.replace(name="w4", gradient=4.0))
    assert ev["recall"] >= 0.99 and ev["precision"] >= 0.99
    assert ev["cells_ok"] == ev["n_cells"]


def test_hot_spot_weak_dots_no_low_dot_violations():
    """A lamp's hot spot 0.7 x the paper's white: the nominal dots in the clipped glare are weak (their lit half at
    white) and main read them as low dots (40 low_dot violations, FAIL); now they are read, their low_dot rows
    withheld, and the warning names the clipped highlights (seed 102: 4 clipped dots' diameters still read
    1.17-1.23 mm, violations: not this test's)."""
    scene, res, ev = _inspect(SC.NOMINAL.replace(name="l07", hotspot=0.7))
    assert ev["recall"] >= 0.99 and ev["precision"] >= 0.99
    assert not (res.violations["kind"] == "low_dot").any()
    low = res.measurements[res.measurements["kind"] == "low_dot"]
    if len(low):
        assert (low["status"] == "withheld").all()
        said = [w for w in res.summary["warnings"] if "weak dot" in w]
        assert len(said) == 1 and "clipped at the sensor's white" in said[0] and "worn" not in said[0]


def test_interpoint_hot_spot_not_taken_for_ink():
    """An interpoint sheet under a hot spot 0.7 x white: main refused it as 'printed ink ... darker than the paper'
    (the dots' shadows in the glare, their highlights clipped); where it is refused, the glare is named."""
    cond = SC.NOMINAL.replace(name="ipl7", interpoint=True, hotspot=0.7)
    scene = SC.render_condition(cond, seed=101)
    try:
        res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    except InspectionFailed as exc:
        assert "printed ink" not in str(exc) and "glare" in str(exc)
    else:
        ev = SC.evaluate(scene, res)
        assert ev["recall"] >= 0.95 and ev["precision"] >= 0.95
