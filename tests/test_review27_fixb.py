"""Review 27's fixes (b). M3: the dots stage's paper level kept the 6 mm median wherever its Gaussian departed from
it by 2 % (dots.contrast._step_kept, for a shadow's hard edge), also on a scan's local texture and its ink marks: DSBI
M+2's refusal changed ("no neighbours at a dot pitch", "all but 12 of the 303 detections read as pits") and told a
flatbed scan to raise its light to 20-45 deg. M1: the report said a shadow's edge's withheld rows as a clipped edge's
("over the tolerance by less than a clipped edge's bias")."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from braillecheck.dots import contrast
from braillecheck.pipeline import _low_clause
from braillecheck.sanity import report_notes

PPM = 2.0  # the paper level's grid, px/mm (local_contrast works at ~2 px/mm)


def _levels(level: np.ndarray):
    k = int(round(6.0 * PPM)) | 1
    median = cv2.medianBlur(np.clip(level * 255, 0, 255).astype(np.uint8), k).astype(np.float32) / 255
    return median, cv2.GaussianBlur(median, (0, 0), k / 4)


def test_a_shadows_long_edge_keeps_the_median_an_ink_marks_border_does_not():
    """A straight step to 45 % of the light across a 100 mm level: the median kept beside it (shadow27's gain). An
    8 mm dark mark (35 % darker, as M+2's ink): the Gaussian level, as main (int27 took the median round it)."""
    shape = (200, 200)  # 100 x 100 mm
    edge = np.full(shape, 0.8, np.float32)
    edge[:, 110:] *= 0.45
    m, s = _levels(edge)
    out = contrast._step_kept(m, s, PPM)
    assert np.abs(out - m)[:, 104:116].max() < 1e-6 and np.abs(s - m)[:, 104:116].min() > 0.015
    mark = np.full(shape, 0.8, np.float32)
    cv2.circle(mark, (100, 100), 8, 0.52, -1)
    m, s = _levels(mark)
    assert np.abs(s - m).max() > 0.05  # (the Gaussian departs from the median round the mark)
    assert np.array_equal(contrast._step_kept(m, s, PPM), s)


def test_b_a_scans_refusal_gives_no_raise_the_light_advice():
    """A scanner's lamp is fixed: a refusal on a scan says nothing of raising the light."""
    low = {"too_low": True, "elevation_deg": 16.0, "shadow_mm": 1.9}
    assert "too low" in _low_clause({"low_light": low, "sheet": {}})
    assert _low_clause({"low_light": low, "sheet": {"scan": True}}) == ""


def test_c_dsbi_m2_refused_as_before_the_step(shared_datasets):
    """DSBI M+2 at 200 dpi (a clean flatbed scan, no shadow): refused as main does, the lattice's 10 % on its rows."""
    page = shared_datasets / "dsbi-train" / "Massage" / "M+2.jpg"
    if not page.is_file():
        pytest.skip("../shared/datasets/dsbi-train not present")
    from braillecheck.pipeline import InspectionFailed, Inspector

    with pytest.raises(InspectionFailed) as e:
        Inspector(dpi=200).inspect(str(page))
    msg = str(e.value)
    assert "the 67 dots do not form a braille lattice (only 10%" in msg
    assert "too low" not in msg and "20-45 deg" not in msg


def _summary(withheld: int, edge_rows: int, edge_dots: int) -> dict:
    return {"counts": {"withheld": withheld, "shadow_edge_withheld": edge_dots},
            "incomplete": {"causes": ["shadow_edge"], "shadow_edge_withheld": {"dots": edge_dots, "rows": edge_rows}}}


def test_d_a_shadow_edges_withheld_rows_have_a_note_of_their_own():
    """shadow_halfhard.png's counts (60 rows of 16 dots, all the edge's): said as the edge's, no clipped edge's note;
    with 10 rows more withheld, those 10 said as a clipped edge's."""
    notes = [t for k, t in report_notes(_summary(60, 60, 16)) if k == "withheld"]
    assert len(notes) == 1 and "60 measurement(s)" in notes[0] and "16 dot(s) a shadow's edge crosses" in notes[0]
    assert "clipped edge" not in notes[0]
    notes = [t for k, t in report_notes(_summary(70, 60, 16)) if k == "withheld"]
    assert len(notes) == 2 and "shadow's edge" in notes[0]
    assert notes[1].startswith("10 dot diameter(s) withheld: over the tolerance by less than a clipped edge's bias")
