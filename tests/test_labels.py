"""Small labels and signs (6-40 dots) on smooth card: ink or embossed decided from their few dots (session 20);
bilevel (1-bit) scans refused. Each against the render's truth; each failed on the code before (a label of under 40
dots whose contrast looked like ink was read as ink with no word, a 1-bit scan was read)."""

import cv2
import numpy as np
import pytest
from PIL import Image
from scipy.spatial import cKDTree

from braillecheck import synth as S
from braillecheck.dots import DotOptions
from braillecheck.dots.light import ink_or_steep_light
from braillecheck.errors import BrailleCheckError
from braillecheck.pipeline import Inspector

DPI = 300
ADA = dict(dot_pitch_mm=2.4, cell_pitch_mm=6.85, line_pitch_mm=10.1, dot_diameter_mm=1.55, dot_height_mm=0.75)


def _label(tmp_path, text, **kw):
    """A 300 dpi scan of a label on smooth card (texture 0.005, as a carton's or a sign's plate)."""
    spec = S.SheetSpec(pages_text=text, rotation_deg=0.7, paper_texture=0.005, diameter_jitter_mm=0.01, **kw)
    truth = S.render_scanner_sheet(tmp_path, "label", spec, dpi=DPI, seed=0)
    return tmp_path / "label.png", truth


def _scored(res, truth):
    """Recall of the truth's dots among the dots placed on the lattice (0.6 mm), and the true diameters' median."""
    placed = res.dots[res.dots["line"] >= 0]
    txy = np.array([[d["x_px"], d["y_px"]] for d in truth["dots"]])
    found = cKDTree(placed[["x_px", "y_px"]].to_numpy()).query(txy)[0] <= 0.6 * DPI / 25.4
    return found.mean(), float(np.median([d["diameter_mm"] for d in truth["dots"]]))


@pytest.mark.parametrize("text", ["ASPIRIN\n#E)MG\n", "=\n"])  # 38 dots; one full cell
def test_a_small_embossed_label_on_smooth_card_is_read_embossed(tmp_path, text):
    # read as ink before (the 3x contrast rule, and the ink check needed 40 dark points): diameters of the shaded
    # walls, 1.53 against 1.45, and no word
    path, truth = _label(tmp_path, text)
    res = Inspector(px_per_mm=DPI / 25.4).inspect(path)
    det = res.summary["detection"]
    assert det["mode"] == "embossed", det.get("ink_check")
    recall, true_d = _scored(res, truth)
    assert recall == 1.0
    diam = res.measurements.query("kind == 'dot_diameter'")["value_mm"]
    assert abs(diam.median() - true_d) < 0.04


@pytest.mark.parametrize("text", ["ASPIRIN\n#E)MG\n", "=\n"])
def test_a_small_ink_label_stays_ink_with_no_doubt(tmp_path, text):
    path, truth = _label(tmp_path, text, ink=True)
    res = Inspector(px_per_mm=DPI / 25.4).inspect(path)
    det = res.summary["detection"]
    assert det["mode"] == "ink" and "unsure" not in det["ink_check"]
    assert _scored(res, truth)[0] == 1.0
    assert not any("ink or embossed" in w for w in res.summary["warnings"])


def test_an_ada_sign_with_the_light_given_is_read_embossed(tmp_path):
    # ADA 2010 sign, 39 dots of 1.55 mm: before, ink even with light top (1.34-1.36 mm, 39 false diameters, FAIL)
    path, truth = _label(tmp_path, ",ROOM #BJD\n,EXIT\n", **ADA)
    res = Inspector(px_per_mm=DPI / 25.4, standard="ada-2010", dot_options=DotOptions(light="top")).inspect(path)
    assert res.summary["detection"]["mode"] == "embossed"
    recall, true_d = _scored(res, truth)
    assert recall == 1.0
    diam = res.measurements.query("kind == 'dot_diameter'")["value_mm"]
    assert abs(diam.median() - true_d) < 0.08
    assert res.summary["pass"]


def test_too_few_dark_marks_to_tell_ink_from_embossed_are_said():
    # four dark blobs whose contrast looks like ink: the check cannot measure, and says what to give
    contrast = np.zeros((200, 200), np.float32)
    yy, xx = np.mgrid[0:200, 0:200]
    for cx, cy in ((60, 60), (60, 80), (120, 60), (120, 140)):
        contrast -= 0.2 * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2 * 3.0 ** 2))
    info = {}
    ink_or_steep_light(contrast + np.random.default_rng(0).normal(0, 0.002, contrast.shape).astype(np.float32),
                       8.0, 1.45, info)
    assert "--embossed or --ink" in info["ink_check"]["unsure"] and "4 dark marks" in info["ink_check"]["unsure"]


@pytest.mark.parametrize("how", ["otsu_g4", "dither", "otsu_jpeg"])
def test_a_bilevel_scan_is_refused(tmp_path, how):
    # an Otsu-thresholded G4 TIFF read 11 of 362 dots and passed; a dithered one 152 false diameters; saved as JPEG
    # (review 20: 34 grey levels round black and white) a clean sheet FAILed with 274-417 violations
    path, _ = _label(tmp_path, ",BRAILLE\n")
    g = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if how == "otsu_jpeg":
        g = cv2.threshold(g, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)[1]
        cv2.imwrite(str(tmp_path / "b.tif"), cv2.imdecode(cv2.imencode(".jpg", g, [cv2.IMWRITE_JPEG_QUALITY, 90])[1],
                                                          cv2.IMREAD_GRAYSCALE))
    elif how == "otsu_g4":
        g = cv2.threshold(g, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)[1]
        Image.fromarray(g).convert("1").save(tmp_path / "b.tif", compression="group4")
    else:
        Image.fromarray(g).convert("1").save(tmp_path / "b.tif")  # Floyd-Steinberg
    with pytest.raises(BrailleCheckError, match="bilevel image .*scan in greyscale"):
        Inspector(px_per_mm=DPI / 25.4).inspect(tmp_path / "b.tif")


# BRF '101': dots 2 / 356 / 2, no top-row dot; ';9,': 56 / 35 / 6, and half the label's dots have a diagonal nearest
# neighbour (O, 9: on main its lattice was taken at 45 deg and the label refused as "lit flat")
@pytest.mark.parametrize("text", ["ROOM\n101\n", "101\nROOM\n", "ROOM\n;9,\n"])
def test_a_line_with_no_top_row_dots_is_placed_on_the_line_pitch(tmp_path, text):
    # session 21's new user: the second line, its rows one dot pitch below the top row, was placed one row low (the
    # comb's Lp + Dp scored as high as Lp over two lines): dots renumbered 1 / 245 / 1, false line pitches 12.5 mm
    path, truth = _label(tmp_path, text)
    res = Inspector(px_per_mm=DPI / 25.4).inspect(path)
    placed = res.dots[res.dots["line"] >= 0]
    txy = np.array([[d["x_px"], d["y_px"]] for d in truth["dots"]])
    dist, i = cKDTree(placed[["x_px", "y_px"]].to_numpy()).query(txy)
    assert (dist <= 0.6 * DPI / 25.4).all()
    got = placed.iloc[i]
    want = [(d["line"], d["cell"], d["dot"]) for d in truth["dots"]]
    assert list(zip(got["line"], got["cell"], got["dot"])) == want
    lines = res.measurements.query("kind == 'line'")["value_mm"]
    assert len(lines) and (abs(lines - 10.0) < 0.2).all()
    assert res.summary["pass"]
