"""The bundled photo cropped through a cell column and in the gap between two lines (new user 25: both PASSed, the
cut cell's dots at the frame's edge neither read nor seen cut). The truth is the whole photo's own dots (362 of 362
read, their image pixels), the crop's place and the standard's dot radius."""
from pathlib import Path

import cv2
import numpy as np
import pytest

from braillecheck.dots import DotOptions
from braillecheck.pipeline import Inspector

PHOTO = Path(__file__).parents[1] / "sample_data" / "sheet-clean.jpg"


def _inspect(path):
    return Inspector(px_per_mm="auto", dot_options=DotOptions(light="top")).inspect(path)


@pytest.fixture(scope="module")
def whole():
    res = _inspect(PHOTO)
    assert len(res.dots) == 362 and "edge_cut" not in res.summary["detection"]  # (every dot read, nothing cut)
    return res


def test_a_photo_cropped_through_a_cell_column_sees_the_cut_dots(whole, tmp_path):
    x_cut = 1200  # (through cell 18's first column on lines 3-5, from 1)
    img = cv2.imread(str(PHOTO))
    cv2.imwrite(str(tmp_path / "cut.png"), img[:, :x_cut])
    res = _inspect(tmp_path / "cut.png")
    d = whole.dots
    a, b = d.iloc[0], d.iloc[-1]  # (the image's scale from two far dots: their pixels against their mm)
    px_per_mm = np.hypot(a.x_px - b.x_px, a.y_px - b.y_px) / np.hypot(a.x_mm - b.x_mm, a.y_mm - b.y_mm)
    r_px = Inspector(px_per_mm="auto").profile.dot_diameter_mm.nominal / 2 * px_per_mm
    # the lines with a dot whose disc the frame's edge cuts through (a part of it in the image): seen cut
    part_in = d[(d["x_px"] - r_px < x_cut) & (d["x_px"] + r_px >= x_cut)]
    beyond = d[d["x_px"] + r_px >= x_cut]  # (and every line with a dot not whole in the image)
    cut = res.summary["detection"]["edge_cut"]["recto"]
    assert set(part_in["line"]) == {2, 3, 4}  # (the truth as new user 25 saw it: lines 3-5 from 1)
    assert set(cut["lines"]) == set(part_in["line"])
    assert set(beyond["line"]) <= set(cut["lines"]) | set(cut["may_continue"])
    assert cut["edges"] == ["right"]
    assert res.summary["verdict"] == "incomplete" and "edge" in res.summary["incomplete"]["causes"]
    said = [w for w in res.summary["warnings"] if "runs to the image's edge" in w]
    assert len(said) == 1 and "lines 3-5 run on beyond it" in said[0]


def test_a_photo_cropped_in_the_gap_after_a_line_says_more_may_follow(whole, tmp_path):
    d = whole.dots
    y_cut = int(round((d[d["line"] == 4]["y_px"].max() + d[d["line"] == 5]["y_px"].min()) / 2))  # (745 px)
    img = cv2.imread(str(PHOTO))
    cv2.imwrite(str(tmp_path / "gap.png"), img[:y_cut])
    res = _inspect(tmp_path / "gap.png")
    assert len(res.dots) == int((d["line"] <= 4).sum())  # (lines 1-5 whole in the frame, every dot read)
    cut = res.summary["detection"]["edge_cut"]["recto"]
    assert cut["lines"] == [] and not cut["before"] and not cut["after"]  # (no cut dot can show in a gap)
    assert [(f["at"], f["edge"], f["line"]) for f in cut["may_follow"]] == [("after", "bottom", 4)]
    assert res.summary["verdict"] == "pass"  # (the text may end there: a warning, as a side's "may continue")
    said = [w for w in res.summary["warnings"] if "runs to the image's edge" in w]
    assert len(said) == 1
    assert "the last line read (line 5)" in said[0] and "more lines may lie beyond it" in said[0]
    assert "photograph the whole sheet" in said[0]
    from braillecheck.batch import _edge_lines  # (the PASS line says it too, not only summary.json and the warning)

    assert "more lines may lie after the last line, beyond the image's bottom edge" in _edge_lines(res.summary)
