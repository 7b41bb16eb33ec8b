"""Finding the sheet (dots/sheet.py), rows of detections that are not braille (dots/not_braille.py) and
why a sheet yields no braille (dots/diagnose.py), against known ground truth."""

import cv2
import numpy as np
import pandas as pd
import pytest

from braillecheck.dots.diagnose import explain_failure
from braillecheck.dots.not_braille import edge_rows
from braillecheck.dots.sheet import find_sheet

PX_PER_MM = 4.0


def _view(share, background, gradient=1.0, place="centre", hotspot=0.0, seed=0, paper=0.92):
    """A 300 x 225 mm view at 4 px/mm with a 150 x 110 mm-scaled sheet of the given share; returns
    (image, true sheet mask). The sheet carries dot-like speckle and a dark stain; the light falls
    off `gradient`:1 across the view."""
    rng = np.random.default_rng(seed)
    h, w = 900, 1200
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    sw, sh = int(w * np.sqrt(share * 150 / 110 * h / w)), 0
    sh = int(round(share * w * h / max(sw, 1)))
    sw, sh = min(sw, w), min(sh, h)
    x0 = {"centre": (w - sw) // 2, "corner": 0, "cut": w - sw}[place]
    y0 = {"centre": (h - sh) // 2, "corner": 0, "cut": (h - sh) // 2}[place]
    truth = np.zeros((h, w), bool)
    truth[y0:y0 + sh, x0:x0 + sw] = True
    table = {"dark": 0.08, "light": 0.78, "wood": 0.42, "white": 0.93}[background]
    albedo = np.full((h, w), table, np.float32)
    if background == "wood":
        albedo += 0.07 * np.sin(2 * np.pi * (yy + 4 * np.sin(xx / 140)) / (3.2 * PX_PER_MM))
    albedo[truth] = paper
    # braille-like speckle on the sheet: highlight and shadow pairs
    for _ in range(600):
        cx, cy = rng.integers(x0 + 40, x0 + sw - 40), rng.integers(y0 + 40, y0 + sh - 40)
        albedo[cy - 3:cy, cx - 3:cx + 3] *= 1.15
        albedo[cy:cy + 3, cx - 3:cx + 3] *= 0.6
    cx, cy = x0 + sw // 3, y0 + sh // 3  # a stain, 12 mm across
    albedo[(xx - cx) ** 2 + (yy - cy) ** 2 < 24 ** 2] *= 0.75
    light = 1.0 - (1 - 1 / gradient) * xx / w
    light += hotspot * np.exp(-((xx - 0.4 * w) ** 2 + (yy - 0.4 * h) ** 2) / (2 * 250.0 ** 2))
    img = np.clip(albedo * light * 0.9 + rng.normal(0, 0.01, (h, w)), 0, 1).astype(np.float32)
    return img, truth


@pytest.mark.parametrize("share,background,gradient,place,hotspot", [
    (0.25, "dark", 1.0, "centre", 0.0),
    (0.33, "dark", 2.0, "centre", 0.0),
    (0.5, "light", 1.0, "corner", 0.0),
    (0.6, "wood", 2.0, "centre", 0.3),
    (1.0, "dark", 2.0, "centre", 0.0),
])
def test_the_sheet_is_found_wherever_it_lies_and_however_it_is_lit(share, background, gradient, place, hotspot):
    img, truth = _view(share, background, gradient, place, hotspot)
    sheet = find_sheet(img, np.ones_like(truth), PX_PER_MM, margin_mm=0.0)
    assert sheet.found
    inter = (sheet.mask & truth).sum()
    iou = inter / (sheet.mask | truth).sum()
    assert iou > 0.92, iou  # the edge found within about 2 mm, inside (the margin is 2.5 mm)
    assert abs(sheet.share - truth.mean()) < 0.03
    # shrunk by the margin: inside the true sheet, 2.5 mm clear of its edge
    shrunk = find_sheet(img, np.ones_like(truth), PX_PER_MM).mask
    assert (shrunk & ~truth).sum() < 0.002 * truth.sum()


@pytest.mark.parametrize("share,background,paper,place,gradient", [
    (0.25, "light", 0.66, "cut", 1.9),  # grey paper on a lighter table, cut by the frame (capture_random seed 39)
    (0.5, "white", 0.66, "corner", 1.0),  # grey paper in the corner of a white desk
    (0.3, "white", 0.80, "centre", 1.5),  # pink paper amid a white desk
])
def test_the_sheet_is_found_on_a_table_lighter_than_the_paper(share, background, paper, place, gradient):
    # the sheet is not the brightest region: it is told by its shape (the table around it, or beside
    # it in an L or a U, is not convex) and its dots (a plain table has none)
    img, truth = _view(share, background, gradient, place, paper=paper)
    sheet = find_sheet(img, np.ones_like(truth), PX_PER_MM, margin_mm=0.0)
    iou = (sheet.mask & truth).sum() / (sheet.mask | truth).sum()
    assert sheet.found and iou > 0.92, (iou, sheet.info())
    assert sheet.paper_level < sheet.background_level  # (the paper is darker than the table, as rendered)


@pytest.mark.parametrize("paper,grain_share,grain_mm,gradient", [
    (0.66, 0.10, 3.2, 1.9), (0.55, 0.10, 3.2, 1.9),
    # fainter grains, whose detail only just crosses the detail threshold (session 16's review: a 6 % grain,
    # IoU 0.96 -> 0; the detail's share, 0.33 of the sheet's, let it through, as a shadow over dense braille)
    (0.66, 0.06, 3.2, 1.9), (0.55, 0.08, 2.0, 1.0), (0.66, 0.075, 5.0, 1.9),
])
def test_a_lighter_grained_desk_is_not_taken_for_the_sheet(paper, grain_share, grain_mm, gradient):
    """A grey sheet cut by the frame on a white desk with a grain (10 % 3.2 mm apart, lit 1.9:1: a review): the
    desk, brighter and full of detail, replaced the sheet by the rule meant for a shadow's bite (IoU 0.00;
    end to end, 1103 grain detections that formed no lattice)."""
    img, truth = _view(0.25, "white", gradient, "cut", paper=paper)
    yy, xx = np.mgrid[0:img.shape[0], 0:img.shape[1]].astype(np.float32)
    grain = 1 + grain_share * np.sin(2 * np.pi * (yy + 4 * np.sin(xx / 140)) / (grain_mm * PX_PER_MM))
    img = np.where(truth, img, np.clip(img * grain, 0, 1)).astype(np.float32)
    sheet = find_sheet(img, np.ones_like(truth), PX_PER_MM, margin_mm=0.0)
    iou = (sheet.mask & truth).sum() / (sheet.mask | truth).sum()
    assert sheet.found and iou > 0.92, (iou, sheet.info())


@pytest.mark.parametrize("cover", ["shadow", "shadow over dense braille", "weight"])
def test_a_shadow_or_a_weight_across_the_sheets_edge_is_not_the_sheet(cover):
    """A soft shadow (light x 0.35) or a dark weight 50 mm across, over the sheet's right edge: the lit paper
    has a bite out of it (not convex) and the shadow is convex; the shadow was taken for the sheet (a review:
    IoU 0.07-0.10, 54 of 271 dots read, PASS, no word). The lit paper with its dots is the sheet."""
    img, truth = _view(0.5, "dark")
    yy, xx = np.mgrid[0:img.shape[0], 0:img.shape[1]]
    x1 = int(np.nonzero(truth.any(axis=0))[0].max())
    disc = np.hypot(xx - x1, yy - img.shape[0] / 2) < 50 * PX_PER_MM
    if cover == "shadow over dense braille":  # 1500 more dots under the shadow: 3.5x the lit paper's detail
        rng = np.random.default_rng(5)
        ys, xs = np.nonzero(disc & truth)
        for i in rng.integers(len(ys), size=1500):
            cy, cx = ys[i], xs[i]
            if 40 < cy < img.shape[0] - 40 and cx < x1 - 40:
                img[cy - 3:cy, cx - 3:cx + 3] *= 1.15
                img[cy:cy + 3, cx - 3:cx + 3] *= 0.6
    if cover.startswith("shadow"):
        light = cv2.GaussianBlur(np.where(disc & truth, 0.35, 1.0).astype(np.float32), (0, 0), 2 * PX_PER_MM)
        img = img * light
    else:
        img = np.where(disc, 0.15, img).astype(np.float32)
    sheet = find_sheet(img, np.ones_like(truth), PX_PER_MM, margin_mm=0.0)
    lit = truth & ~disc
    assert sheet.found and (sheet.mask & lit).sum() > 0.9 * lit.sum(), sheet.info()
    assert sheet.paper_level > 0.6, sheet.info()


@pytest.mark.parametrize("cover", ["hand's shadow", "hand's deep shadow", "stand's shadow band",
                                   "stand's wide shadow band", "glare line", "bright glare line",
                                   "the lamp's own shadow"])
def test_a_shadow_or_a_glare_across_the_sheet_does_not_cut_it(cover):
    """A shadow's or a glare's edge across the middle of the sheet is a brightness step the finder takes for an
    edge: the paper split in two or three and one part kept (a sweep: half the nominal sheet's dots not searched,
    PASS, no word). The same paper beyond it, with the paper's detail, is joined: the whole sheet is found. A
    shadow of the lamp itself leaves the dots' shading fainter there, not the paper's detail: not joined, but
    said (the finder cannot tell it from a grained desk)."""
    img, truth = _view(0.5, "dark")
    h, w = img.shape
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    across = (xx - 0.5 * w) * 0.8 + (yy - 0.5 * h) * 0.6  # a line across the sheet, px from it
    if cover.startswith("hand's"):  # light x 0.6 (x 0.45) beyond a soft edge (3 mm): the penumbra's band wider than
        # the closing bridges, filled from the parts' hull
        img = img * (1 - (0.55 if "deep" in cover else 0.4) / (1 + np.exp(-across / (3 * PX_PER_MM))))
    elif cover.startswith("stand's"):  # 25 or 40 mm wide (a region of its own, joined before the far lit part), x 0.6
        half_mm = 20.0 if "wide" in cover else 12.5
        img = img * (1 - 0.4 / (1 + np.exp(np.minimum((np.abs(across) - half_mm * PX_PER_MM) / (1.5 * PX_PER_MM), 50))))
    elif cover.endswith("glare line"):  # a lamp's reflection 3 mm wide, not clipped (the bright one 5 mm wide and up
        # to 27 % over the paper: past the even light's +-20 % band, which must not cut the joined sheet along it)
        amp, width_mm = (0.2, 5.0) if cover.startswith("bright") else (0.12, 3.0)
        img = np.clip(img + amp * np.exp(-(across / (width_mm * PX_PER_MM)) ** 2), 0, 1)
    else:  # the lamp's own shadow: the dots' shading x 0.3 there, and the light x 0.6
        shade = 1 / (1 + np.exp(-across / (3 * PX_PER_MM)))
        base = cv2.GaussianBlur(img, (0, 0), 3 * PX_PER_MM)
        img = (base + (img - base) * (1 - 0.7 * shade)) * (1 - 0.4 * shade)
    img, truth, valid = _camera_view(img, truth)
    sheet = find_sheet(img, valid, PX_PER_MM, margin_mm=0.0)
    iou = (sheet.mask & truth).sum() / (sheet.mask | truth).sum()
    if cover == "the lamp's own shadow":
        assert sheet.parts == 1 and "shadow" in sheet.beside and "not searched" in sheet.beside, sheet.info()
    else:  # (a glare line's flanks, no steeper than EDGE_PER_MM, are a ramp of the light: no edge, one part)
        parts = 1 if cover.endswith("glare line") else 2
        assert sheet.found and iou > 0.9 and sheet.parts >= parts and not sheet.beside, (iou, sheet.info())


def test_a_grained_desk_beside_a_cut_sheet_is_neither_joined_nor_said():
    """A sheet cut by the frame on three sides and a wood desk along the fourth make one rectangle, the desk 0.8
    (log) darker with a grain that stands out of the 5-mm median nearly everywhere: not the paper's detail, and
    denser than it, so not the lamp's own shadow either (that fades the dots: sparser detail): no sheet joined, no
    word (the finder benchmark's desk_4 and random_40 were said before the density test)."""
    img, truth = _view(0.5, "dark")
    h, w = img.shape
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    desk = xx < 0.3 * w
    wood = 0.42 + 0.07 * np.sin(2 * np.pi * (yy + 4 * np.sin(xx / 140)) / (3.2 * PX_PER_MM))
    rng = np.random.default_rng(2)
    paper = np.full((h, w), 0.92, np.float32)
    for _ in range(1500):  # the braille's speckle as in _view
        cx, cy = rng.integers(int(0.3 * w) + 40, w - 40), rng.integers(40, h - 40)
        paper[cy - 3:cy, cx - 3:cx + 3] *= 1.15
        paper[cy:cy + 3, cx - 3:cx + 3] *= 0.6
    img = np.clip(np.where(desk, wood, paper) * 0.9 + rng.normal(0, 0.01, (h, w)), 0, 1).astype(np.float32)
    truth = ~desk
    img, truth, valid = _camera_view(img, truth)
    sheet = find_sheet(img, valid, PX_PER_MM, margin_mm=0.0)
    iou = (sheet.mask & truth).sum() / (sheet.mask | truth).sum()
    assert sheet.parts == 1 and not sheet.beside and iou > 0.9, (iou, sheet.info())


@pytest.mark.parametrize("gap_mm,table", [(3, "dark"), (10, "dark"), (20, "dark"), (10, "wood")])
def test_two_sheets_side_by_side_are_not_joined(gap_mm, table):
    """Two sheets with dots side by side on a table, `gap_mm` apart: both carry the paper's detail and are
    sheet-shaped together, but what lies between them is the table (a gap darker than both, with no dots, or the
    table's own region): one sheet is found, not both (a review: joined at 3-20 mm, 724 dots, 230 violations)."""
    img, truth = _view(0.3, table, place="corner")
    h, w = img.shape
    cols = np.flatnonzero(truth.any(axis=0))
    x1 = int(cols.max()) + 1
    dx = x1 + int(gap_mm * PX_PER_MM)
    width = min(x1, w - dx)
    img[:, dx:dx + width] = img[:, :width]
    other = np.zeros_like(truth)
    other[:, dx:dx + width] = truth[:, :width]
    img, truth, valid = _camera_view(img, truth)
    other = np.pad(other, ((40, 0), (40, 0)))
    sheet = find_sheet(img, valid, PX_PER_MM, margin_mm=0.0)
    one = max((sheet.mask & truth).sum() / truth.sum(), (sheet.mask & other).sum() / other.sum())
    both = min((sheet.mask & truth).sum() / truth.sum(), (sheet.mask & other).sum() / other.sum())
    assert sheet.parts == 1 and one > 0.9 and both < 0.1, (one, both, sheet.info())


def test_a_view_without_paper_has_no_sheet_and_the_message_says_so():
    yy, xx = np.mgrid[0:400, 0:500]
    # a floor of 12 mm tiles: edges everywhere, no smooth region of sheet size
    img = np.where(((yy // 48) + (xx // 48)) % 2 == 0, 0.7, 0.3).astype(np.float32)
    sheet = find_sheet(img, np.ones(img.shape, bool), PX_PER_MM)
    assert not sheet.found and sheet.mask.all()
    msg = explain_failure({"sheet": sheet.info()}, None, (1.8, 3.4))
    assert msg.startswith("no sheet found")
    # a scale given as a number: the view's size at it is said (a new user: a 200 dpi page given --px-per-mm 60
    # was told only how to photograph a sheet)
    msg = explain_failure({"sheet": sheet.info(), "scale_given": ["px_per_mm", 60.0], "view_mm": [28.3, 38.7]},
                          None, (1.8, 3.4))
    assert "at px_per_mm=60 the image is 28 x 39 mm: if the sheet is not that size, check px_per_mm" in msg, msg


def test_an_over_exposed_view_is_named_with_the_advice_for_its_kind():
    """A quarter or more of the view at the sensor's white: over-exposed, whatever the sheet finder then says;
    a camera is told to lower the exposure, a scanner its brightness (review 17b: a scan was told to photograph
    it again)."""
    for scan, advice in ((False, "lower the exposure"), (True, "lower the scanner's brightness")):
        sheet = {"found": True, "share": 1.0, "solidity": 1.0, "paper_level": 0.99, "background_level": None,
                 **({"scan": True} if scan else {})}
        msg = explain_failure({"white_share": 0.55, "sheet": sheet}, None, (1.8, 3.4))
        assert msg.startswith("over-exposed: 55 % of the view is at the sensor's white") and advice in msg, msg
    assert not explain_failure({"white_share": 0.2, "sheet": {"found": True, "scan": True}}, None, (1.8, 3.4))


def test_flat_light_and_a_wrong_scale_are_named():
    flat = explain_failure({"sheet": {"found": True}, "mode": "embossed",
                            "light_evidence": {"peaks": 900, "coherence": 0.02}}, None, (1.8, 3.4))
    assert "no raking light" in flat and "low angle" in flat
    # few highlight-beside-shadow spots: a blank sheet as likely as flat light, so both are named
    few = explain_failure({"sheet": {"found": True}, "mode": "embossed",
                           "light_evidence": {"peaks": 3, "coherence": 0.9}}, None, (1.8, 3.4))
    assert few.startswith("no dots, too few, or no raking light: only 3 spots") and "low angle" in few, few
    assert "fewer dots is too small" in few, few
    raking = {"sheet": {"found": True}, "mode": "embossed", "light_evidence": {"peaks": 900, "coherence": 0.9}}
    g = np.mgrid[0:10, 0:10].reshape(2, -1).T.astype(float)
    assert explain_failure(raking, g * 2.5, (1.8, 3.4)) == ""  # a dot-pitch grid: no cause to name
    assert "scale far off" in explain_failure(raking, g * 0.8, (1.8, 3.4))  # dots 0.8 mm apart: dpi wrong
    assert "scale far off" in explain_failure(raking, g * 6.0, (1.8, 3.4))


def test_a_camera_view_whose_sheet_fills_it_names_the_missing_sheet_edge():
    raking = {"mode": "embossed", "light_evidence": {"peaks": 900, "coherence": 0.9}}
    sheet = {"found": True, "share": 0.9999, "solidity": 0.99, "paper_level": 0.6, "background_level": None}
    g = np.mgrid[0:10, 0:10].reshape(2, -1).T.astype(float) * 2.5
    assert explain_failure({**raking, "sheet": sheet}, g, (1.8, 3.4)).startswith("no sheet found: no edge")
    # a scanned page fills its view: no cause to name
    assert explain_failure({**raking, "sheet": {**sheet, "scan": True}}, g, (1.8, 3.4)) == ""


def test_a_region_that_is_no_sheet_of_paper_is_named_before_the_light():
    raking = {"mode": "embossed", "light_evidence": {"peaks": 900, "coherence": 0.02}}
    board = explain_failure({**raking, "sheet": {"found": True, "solidity": 0.55, "paper_level": 0.34,
                                                 "background_level": 0.71}}, None, (1.8, 3.4))
    assert board.startswith("no braille sheet") and "55 %" in board and "darker" in board, board
    page = explain_failure({**raking, "sheet": {"found": True, "solidity": 0.97, "paper_level": 0.8,
                                                "background_level": 0.3}}, None, (1.8, 3.4))
    assert page.startswith("no raking light"), page  # a page-shaped bright sheet: the light is named


def test_a_real_checkerboard_photo_is_not_called_unlit_braille(shared_datasets):
    from braillecheck.errors import BrailleCheckError
    from braillecheck.pipeline import Inspector

    photo = shared_datasets / "opencv-left" / "left01.jpg"
    if not photo.is_file():
        pytest.skip("../shared/datasets/opencv-left not present")
    with pytest.raises(BrailleCheckError) as exc:
        Inspector(px_per_mm=3.0).inspect(photo)
    # (its squares are too small for a sheet, or the region found is none: either is named, not the light)
    msg = str(exc.value)
    assert ("no braille sheet" in msg or "no sheet found" in msg) and "no raking light" not in msg, msg


def test_a_real_checkerboard_photo_is_refused_as_the_calibrations_board(shared_datasets, tmp_path):
    """left01.jpg of OpenCV's samples inspected with a calibration that names its 9x6 board (a new user, session 17):
    at 1.3 px/mm its squares' edges gave too few long lines to look for the board, and the message said to light
    the sheet from one side. A sheet with no lattice is now looked at for the board (5-20 ms, on failure only)."""
    from braillecheck.calibration import calibrate
    from braillecheck.errors import InspectionFailed
    from braillecheck.pipeline import Inspector

    folder = shared_datasets / "opencv-left"
    if not folder.is_dir():
        pytest.skip("../shared/datasets/opencv-left not present")
    views = [folder / f"left0{i}.jpg" for i in range(2, 7)]  # five views: the camera need not be good, only named
    cal = calibrate(views, (9, 6), 25.0, reference=folder / "left01.jpg")
    cal.camera.save(tmp_path / "left.yaml")
    with pytest.raises(InspectionFailed, match=r"a view of the calibration's checkerboard \(9x6 inner corners"):
        Inspector(calibration=tmp_path / "left.yaml").inspect(folder / "left01.jpg")


def test_a_row_of_too_close_detections_is_not_braille_and_braille_is_kept():
    ppm = 10.0
    # a braille line: two cells, every dot, at 2.5 mm and 6 mm pitches
    cells = [(c * 6.0 + dx, 10 + dy) for c in range(8) for dx in (0, 2.5) for dy in (0, 2.5, 5.0)]
    edge = [(x, 30.0 + 0.02 * x) for x in np.arange(0, 40, 1.4)]  # an edge: detections 1.4 mm apart
    xy = np.array(cells + edge) * ppm
    dots = pd.DataFrame({"x_rect_px": xy[:, 0], "y_rect_px": xy[:, 1]})
    reject, rows = edge_rows(dots, ppm, min_pitch_mm=2.0)
    assert not reject[:len(cells)].any()
    assert reject[len(cells):].all() and len(rows) == 1 and rows[0]["dots"] == len(edge)


def test_a_sheet_cut_by_the_frame_reaches_the_frame_and_stays_clear_of_its_own_edge():
    view, truth0 = _view(0.5, "dark", place="corner")  # the paper runs past the top and left of the frame
    # a camera view rectified: the frame's data end inside the rectified grid (10 mm without data)
    pad = 40
    img = np.pad(view, ((pad, 0), (pad, 0)))
    truth = np.pad(truth0, ((pad, 0), (pad, 0)))
    valid = np.pad(np.ones_like(truth0), ((pad, 0), (pad, 0)))
    sheet = find_sheet(img, valid, PX_PER_MM)  # 2.5 mm margin
    rows, cols = np.nonzero(truth)
    sh, sw = rows.max() + 1, cols.max() + 1
    mid_y, mid_x = (pad + sh) // 2, (pad + sw) // 2
    # the frame is no paper edge: the sheet is kept up to it (a dot there whose template fits is a dot) ...
    assert sheet.mask[mid_y, pad:pad + 4].all() and sheet.mask[pad:pad + 4, mid_x].all()
    # ... while the paper's own edges keep the margin
    margin_px = int(2.0 * PX_PER_MM)
    assert not sheet.mask[mid_y, sw - margin_px:].any() and not sheet.mask[sh - margin_px:, mid_x].any()
    assert (sheet.mask & ~truth).sum() == 0
    # a scan (every pixel carries data) keeps the margin at its border: the scanner's bed, lid and rim
    scan = find_sheet(view, np.ones_like(truth0), PX_PER_MM).mask
    assert not scan[truth0.shape[0] // 3, :margin_px].any()


def test_dots_shadowed_by_a_low_light_next_to_the_frame_keep_their_sheet():
    # capture_random seed 692 (a 15 deg light, the sheet cut by the frame): a dot and its shadow, 1.5 x 3 mm and
    # half the paper's brightness, 1-3 mm from the frame's edge, were taken for a strip of table there, and the
    # margin cut a hole of 5 mm round each: 5 dots lost
    view, truth0 = _view(0.5, "dark", place="corner")
    img, truth, valid = _camera_view(view, truth0)
    pad = 40
    rows, cols = np.nonzero(truth)
    spots = [(pad + 4 + int(1.0 * PX_PER_MM * k), int(y)) for k, y in ((0, 300), (1, 420), (2, 540))]
    for x, y in spots:  # the light from the right: the lit half towards it, the shadow running into the frame
        img[y - 3:y + 3, x:x + 3] *= 1.4
        img[y - 3:y + 3, max(pad, x - 12):x] *= 0.45
    sheet = find_sheet(img, valid, PX_PER_MM).mask
    for x, y in spots:
        assert sheet[y - 4:y + 5, x - 4:x + 5].all(), (x, y)
    # the paper's own edges still keep the margin
    margin_px = int(2.0 * PX_PER_MM)
    assert not sheet[(pad + rows.max()) // 2, cols.max() + 1 - margin_px:].any()


def test_a_row_of_dots_whose_shadows_join_under_a_grazing_light_is_not_an_edge():
    # capture_random seeds 357, 363 (a 16-20 deg light on a sheet curled away from it): along the light each
    # dot's shadow, 3-4 mm long, reaches the next dot, and a row of 9 was taken for a straight line of contrast
    from braillecheck.dots.not_braille import edge_lines

    ppm = 8.0
    h, w = 240, 480  # 30 x 60 mm
    contrast = np.random.default_rng(5).normal(0, 0.01, (h, w)).astype(np.float32)
    yy, xx = np.mgrid[0:h, 0:w]
    xs = [6 + c * 6.0 + dx for c in range(8) for dx in (0, 2.5)]  # dots 3 and 6 of 8 cells, 45 mm
    for x in xs:  # the light from the left: the lit half, then the shadow 3.5 mm long behind the dot
        near = np.abs(yy / ppm - 25.0) < 0.7
        contrast[near & (np.abs(xx / ppm - (x - 0.35)) < 0.35)] += 0.4
        contrast[near & (xx / ppm >= x) & (xx / ppm < x + 3.5)] -= 0.3
    # and another sheet's edge under it: its thin shadow, tilted 30 deg to the light
    on = np.abs((yy / ppm - 2.0) - np.tan(np.radians(30)) * (xx / ppm - 5.0)) < 0.1
    contrast[on & (xx / ppm > 5) & (xx / ppm < 40)] -= 0.4
    xy = np.array([(x, 25.0) for x in xs] + [(10.0, 2.0 + np.tan(np.radians(30)) * 5.0 - 0.5),
                                              (30.0, 2.0 + np.tan(np.radians(30)) * 25.0 + 0.4)]) * ppm
    reject, lines = edge_lines(pd.DataFrame({"x_rect_px": xy[:, 0], "y_rect_px": xy[:, 1]}), contrast,
                               np.ones((h, w), bool), ppm, ppm)
    assert not reject[:len(xs)].any()
    assert reject[len(xs):].all() and lines


def test_detections_on_a_long_straight_line_are_not_braille_however_far_apart():
    from braillecheck.dots.not_braille import edge_lines

    ppm = 8.0
    h, w = 480, 960  # 60 x 120 mm
    rng = np.random.default_rng(3)
    contrast = rng.normal(0, 0.01, (h, w)).astype(np.float32)
    yy, xx = np.mgrid[0:h, 0:w]
    # braille: rows of dipole dots (highlight above, shadow below), 2.5 mm apart in cells 6 mm apart
    cells = [(8 + c * 6.0 + dx, 10 + line * 10 + dy) for line in range(3) for c in range(15)
             for dx in (0, 2.5) for dy in (0, 2.5, 5.0) if (c + line + int(dx) + int(dy)) % 3]
    for x, y in cells:
        r2 = (xx - x * ppm) ** 2 + (yy - y * ppm) ** 2
        disc = r2 < (0.72 * ppm) ** 2
        contrast[disc & (yy < y * ppm)] += 0.3
        contrast[disc & (yy >= y * ppm)] -= 0.3
    # another sheet's edge: a thin shadow line across the view, 1.5 px wide, slightly tilted
    line_y = 48.0 + 0.02 * (xx / ppm - 60)
    contrast[np.abs(yy / ppm - line_y) < 0.1] -= 0.4
    on_edge = [(x, 48.0 + 0.02 * (x - 60) - 0.6) for x in (9.0, 31.0, 40.5, 77.0, 101.0)]  # 9-36 mm apart
    xy = np.array(cells + on_edge) * ppm
    dots = pd.DataFrame({"x_rect_px": xy[:, 0], "y_rect_px": xy[:, 1]})
    reject, lines = edge_lines(dots, contrast, np.ones((h, w), bool), ppm, ppm)
    assert not reject[:len(cells)].any()
    assert reject[len(cells):].all() and lines and all(ln["length_mm"] >= 20 for ln in lines)


def test_long_runs_found_on_a_coarse_copy_are_the_whole_masks_long_components():
    """not_braille._on_long_runs labels the mask only inside the boxes of a coarser copy's long components:
    the same pixels as labelling the whole mask (random blobs, chains that touch only diagonally, a long
    thin line, components at the borders; a mask with none of them)."""
    import cv2

    from braillecheck.dots.not_braille import _on_long_runs

    rng = np.random.default_rng(17)
    for trial in range(12):
        h, w = rng.integers(50, 400, 2)
        mask = (cv2.GaussianBlur(rng.random((h, w)).astype(np.float32), (0, 0), 1.5) > 0.56).astype(np.uint8) * 255
        if trial % 3 == 0:  # a diagonal staircase (8-connected only) and a thin line to the border
            k = np.arange(min(h, w) - 1)
            mask[k, k] = 255
            mask[h // 2, w // 3:] = 255
        min_px = float(rng.uniform(8, 60))
        _, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        long_enough = np.hypot(stats[:, cv2.CC_STAT_WIDTH], stats[:, cv2.CC_STAT_HEIGHT]) >= min_px
        long_enough[0] = False
        expected = long_enough[labels]
        got = _on_long_runs(mask, min_px)
        if not expected.any():
            assert got is None
        else:
            assert got is not None and np.array_equal(got, expected), trial
    assert _on_long_runs(np.zeros((64, 64), np.uint8), 10.0) is None


def _camera_view(img, truth, pad=40):
    """`img` (grey or colour) and `truth` as a rectified camera view: `pad` px without data at the top and left."""
    widths = ((pad, 0), (pad, 0)) + (((0, 0),) if img.ndim == 3 else ())
    return (np.pad(img, widths).astype(np.float32), np.pad(truth, ((pad, 0), (pad, 0))),
            np.pad(np.ones_like(truth), ((pad, 0), (pad, 0))))


def _in_colour(img, truth, paper_rgb, seed=1):
    """The grey view in colour (BGR): the paper of `paper_rgb`'s colour (scaled to the grey's luminance), the desk
    neutral, the sensor's noise per channel."""
    rgb = np.asarray(paper_rgb, np.float32)
    unit = rgb / float(rgb @ np.array([0.299, 0.587, 0.114], np.float32))
    chroma = np.where(truth[..., None], unit[::-1], np.float32(1.0))
    noise = np.random.default_rng(seed).normal(0, 0.01, img.shape + (3,))
    return np.clip(img[..., None] * chroma + noise, 0, 1).astype(np.float32)


@pytest.mark.parametrize("tint,paper,place", [
    ((1.0, 0.96, 0.84), 0.91, "centre"),  # cream on a white desk: a 2 % step of brightness
    ((1.0, 0.98, 0.88), 0.93, "corner"),  # ivory: as bright as the desk, only its colour differs
])
def test_paper_as_bright_as_the_desk_is_found_by_its_colour_and_in_grey_the_finder_says_it_is_unsure(tint, paper,
                                                                                                      place):
    grey, truth0 = _view(0.35, "white", 1.6, place, paper=paper)
    img, truth, valid = _camera_view(grey, truth0)
    colour = _camera_view(_in_colour(grey, truth0, tint), truth0)[0]
    sheet = find_sheet(img, valid, PX_PER_MM, margin_mm=0.0, colour=colour)
    iou = (sheet.mask & truth).sum() / (sheet.mask | truth).sum()
    assert sheet.found and sheet.colour and iou > 0.92 and not sheet.warning, (iou, sheet.info())
    # the same view in grey: no edge to find; the whole view is searched, and a warning says so and what to do
    alone = find_sheet(img, valid, PX_PER_MM, margin_mm=0.0)
    assert alone.share > 0.98 and "unsure" in alone.warning and "colour" in alone.warning, alone.info()
    # a scan's grid (every pixel carries data) keeps to the brightness: the colour is not used there
    assert not find_sheet(grey, np.ones_like(truth0), PX_PER_MM, colour=_in_colour(grey, truth0, tint)).colour


def test_paper_that_fills_the_camera_view_is_kept_whole_and_the_warning_says_it_may_be_right():
    img, truth, valid = _camera_view(*_view(1.0, "white", 1.6, "centre", paper=0.91))
    sheet = find_sheet(img, valid, PX_PER_MM, margin_mm=0.0)
    assert sheet.share > 0.98 and "right if the paper fills the view" in sheet.warning, sheet.info()


def test_a_calibration_of_the_wrong_square_is_named_not_only_the_paper():
    # session 21's new user: --square 25 for a 12 mm board, and inspect blamed "no sheet found: no edge of the paper"
    fills = {"found": True, "share": 1.0, "solidity": 1.0, "paper_level": 0.8, "background_level": None, "scan": False}
    calibrated = {"view_mm": [420.0, 310.0], "square_mm": 25.0}
    yy, xx = np.mgrid[0:6, 0:10]
    far = np.stack([xx.ravel(), yy.ravel()], 1) * 5.2  # the dots at 2.08 times their pitch
    msg = explain_failure({"sheet": fills, "calibration_view": calibrated}, far, (1.8, 3.4))
    assert msg.startswith("no sheet found") and "scale far off" in msg and "squares of 25 mm" in msg, msg
    # (the detections' spacing not telling: the view's size at the calibration's scale is said)
    msg = explain_failure({"sheet": fills, "calibration_view": calibrated}, None, (1.8, 3.4))
    assert "at the calibration's scale (its board's squares 25 mm) the view is 420 x 310 mm" in msg, msg
    assert "--square" in msg
