"""The sheet finder (dots/sheet.py) on marks inside the paper (a stain with its tide ring, a crease, a dark strip)
and on small labels, against the rendered truth (session 19's sweep: on main a stain 25 % darker on a scan left
17 % of the dots read and passed, a crease along a line gap 49 %, labels of 50 x 30 and 60 x 35 mm were refused)."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from braillecheck import scenes as SC
from braillecheck import synth as S
from braillecheck.dots.sheet import find_sheet
from braillecheck.options import DotOptions
from braillecheck.pipeline import Inspector

DPI = 150.0
PX_PER_MM = DPI / 25.4


@pytest.fixture(scope="module")
def scan(tmp_path_factory):
    """A 150 dpi scan of synth's default sheet (7 lines, the page filling the scan): (grey image 0-255, truth px)."""
    import cv2

    root = tmp_path_factory.mktemp("marks")
    info = S.render_scanner_sheet(root, "page", S.SheetSpec(pages_text=S.DEFAULT_TEXT), dpi=DPI, seed=101)
    img = cv2.imread(str(root / "page.png"), cv2.IMREAD_GRAYSCALE).astype(np.float32)
    return img, np.array([[d["x_px"], d["y_px"]] for d in info["dots"]])


def _stained(img, depth, radius_mm=25.0, centre=None):
    """A stain: the paper's albedo `depth` x 0.5 darker over a disc, with a tide ring `depth` darker at its rim."""
    h, w = img.shape
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    cx, cy = centre if centre is not None else (w / 2, h / 2)
    r = np.hypot(xx - cx, yy - cy) / (radius_mm * PX_PER_MM)
    f = np.where(r < 1, 1 - depth * (0.5 + 0.5 * np.exp(-((r - 0.97) / 0.04) ** 2)), 1.0)
    return np.clip(img * f, 0, 255)


def _creased(img, amp, off_mm, sigma_mm=0.6):
    """A crease along the page (a shading profile +-amp x a derivative of a Gaussian) `off_mm` below its middle."""
    h, w = img.shape
    d = (np.arange(h, dtype=np.float32)[:, None] - h / 2) / PX_PER_MM - off_mm
    return np.clip(img * (1 - amp * (d / sigma_mm) * np.exp(0.5 - 0.5 * (d / sigma_mm) ** 2)), 0, 255)


def _read(img, truth_px):
    """Inspect the scan; recall and precision of the placed dots against the truth (within 0.6 mm), the summary."""
    res = Inspector(dpi=DPI, dot_options=DotOptions(light="top")).inspect(np.round(img).astype(np.uint8), name="page")
    placed = res.dots[res.dots["line"] >= 0][["x_px", "y_px"]].to_numpy()
    near = cKDTree(placed).query(truth_px)[0] < 0.6 * PX_PER_MM
    hit = cKDTree(truth_px).query(placed)[0] < 0.6 * PX_PER_MM
    return near.mean(), hit.mean(), res.summary, ~near


@pytest.mark.parametrize("depth", [0.25, 0.35])
def test_a_stain_inside_a_scanned_page_is_not_taken_for_the_sheet(scan, depth):
    """The paper round the stain is a ring, not convex; the stain's disc is convex and holds dots: on main the disc was
    the sheet (share 0.15, 17 % recall, PASS). The paper round a mark of its own kind is the sheet."""
    img, truth = scan
    recall, precision, summary, _ = _read(_stained(img, depth), truth)
    assert recall >= 0.97 and precision >= 0.97, (recall, precision)
    assert summary["detection"]["sheet"]["share"] > 0.9


def test_a_crease_across_a_scanned_page_does_not_cut_it(scan):
    """A crease along a line gap, +-40 %: on main the even light's band left out its line and kept the larger half
    (49 % recall, PASS, nothing said). Now the whole page is searched; the dots lost lie within 3 mm of the crease
    (on its line of contrast: dots/not_braille.py's line rule, not the finder)."""
    img, truth = scan
    recall, precision, summary, missed = _read(_creased(img, 0.4, 5.0), truth)
    assert recall >= 0.9 and precision >= 0.97, (recall, precision)
    off_crease_mm = np.abs((truth[:, 1] - img.shape[0] / 2) / PX_PER_MM - 5.0)
    assert (off_crease_mm[missed] < 3.0).all(), off_crease_mm[missed]


def test_a_dark_strip_across_a_scan_that_cuts_the_sheet_is_said(scan):
    """The safety net: a dark strip 8 mm wide across the page (tape) leaves the sheet in two, the lower part not
    searched; the finder says that the braille runs on past the sheet found, with what to try. A clean page: not."""
    img, truth = scan
    h, w = img.shape
    strip = img.copy()
    y = int(h / 2 + 12 * PX_PER_MM)
    strip[y:y + int(8 * PX_PER_MM)] *= 0.3
    ones = np.ones(img.shape, bool)
    cut = find_sheet(strip / 255.0, ones, PX_PER_MM)
    assert "the braille runs on past the sheet found" in cut.cut and "darker than the paper" in cut.cut
    assert cut.info()["cut"] == cut.cut
    assert not find_sheet(img / 255.0, ones, PX_PER_MM).cut
    assert not find_sheet(_stained(img, 0.35) / 255.0, ones, PX_PER_MM).cut


@pytest.mark.parametrize("size_mm", [(50.0, 30.0), (60.0, 35.0)])
def test_a_small_label_on_a_dark_table_is_found(monkeypatch, size_mm):
    """A pharma label (2 lines, 34 dots) at 10 px/mm on a dark table: on main refused as a view with no paper edge
    (regions under 1500 mm^2 between the edge bands were no sheet)."""
    monkeypatch.setattr(SC, "PAPER_SIZE_MM", size_mm)
    scene = SC.render_condition(SC.NOMINAL.replace(text=",EXIT #B\n,LIFT ,A", px_per_mm=10.0), seed=101)
    result = SC.inspector_for(scene).inspect(scene.image, name="label")
    ev = SC.evaluate(scene, result)
    assert ev["recall"] >= 0.97 and ev["precision"] >= 0.97, ev
    assert result.summary["detection"]["sheet"]["share"] < 0.2


def _stained_view(depth: float, at_edge: bool):
    """The nominal camera view (seed 101) with a 50 mm stain `depth` darker and its darker tide ring: centred on the
    text, or (`at_edge`) 15 mm inside the paper's right edge, on the paper only. Returns (scene, result)."""
    scene = SC.render_condition(SC.NOMINAL, seed=101)
    t = np.array([[d["x_px"], d["y_px"]] for d in scene.truth["dots"]])
    ppm = scene.truth["px_per_mm"]
    img = scene.image.astype(np.float32)
    h, w = img.shape
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    pm = scene.paper_mask if at_edge else np.ones((h, w), bool)
    cx = np.nonzero(scene.paper_mask.any(0))[0].max() - 15 * ppm if at_edge else t[:, 0].mean()
    r = np.hypot(xx - cx, yy - t[:, 1].mean()) / (25 * ppm)
    f = np.where((r < 1) & pm, 1 - depth * (0.5 + 0.5 * np.exp(-((r - 0.97) / 0.04) ** 2)), 1.0)
    scene.image = np.clip(img * f, 0, 255).round().astype(np.uint8)
    return scene, SC.inspector_for(scene).inspect(scene.image, name="stain")


def test_a_stain_in_a_camera_view_is_not_taken_for_the_sheet():
    """The nominal camera view with a 50 mm stain 20 % darker over the text: on main the stain's disc was the sheet
    (16 % recall, PASS)."""
    scene, result = _stained_view(0.2, at_edge=False)
    ev = SC.evaluate(scene, result)
    assert ev["recall"] >= 0.97 and ev["precision"] >= 0.97, ev


@pytest.mark.parametrize("depth", [0.15, 0.3])
def test_a_stain_at_the_sheets_edge_is_not_taken_for_the_sheet(depth):
    """Review 19's HIGH: a 50 mm stain whose centre lies 15 mm inside the paper's right edge (a bite out of the
    paper, not a hole in it) was taken for the sheet once regions from 300 mm^2 were candidates (a small label's):
    26 of 362 dots read, PASS. Main read 99-100 %."""
    scene, result = _stained_view(depth, at_edge=True)
    ev = SC.evaluate(scene, result)
    assert ev["recall"] >= 0.97 and ev["precision"] >= 0.97, ev
    assert result.summary["detection"]["sheet"]["share"] > 0.5, result.summary["detection"]["sheet"]
