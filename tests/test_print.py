"""Printed ink under and beside the embossing (a pharma carton's text and rules): the renderer's print, the
dots beside printed rules kept, the print said, and the diameters it may pull withheld (session 19)."""

import functools

import numpy as np
import pandas as pd

from braillecheck import scenes as SC


@functools.lru_cache(maxsize=None)
def _inspected(**kw):
    scene = SC.render_condition(SC.NOMINAL.replace(name="print", **kw), seed=3)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    return scene, res, SC.evaluate(scene, res)


def test_the_renderer_prints_dark_strokes_and_leaves_the_rest_of_the_scene_as_it_was():
    # (an 800 x 600 frame, the sheet at the nominal share: the same checks pixel by pixel, a quarter of the pixels;
    # the strokes 6.9 % of the paper at either size, #17)
    small = dict(name="n", noise=0.0, width_px=800, height_px=600)
    plain = SC.render_condition(SC.NOMINAL.replace(**small), seed=2)
    printed = SC.render_condition(SC.NOMINAL.replace(**small, print_contrast=0.3), seed=2)
    diff = printed.image.astype(float) - plain.image.astype(float)
    assert plain.truth["dots"] == printed.truth["dots"]
    assert diff.max() <= 1  # ink only darkens
    paper = plain.image[plain.paper_mask].astype(float)
    dark = diff[plain.paper_mask] < -0.15 * np.median(paper)
    assert 0.03 < dark.mean() < 0.4  # strokes, not the whole sheet
    from scipy.ndimage import distance_transform_edt

    off = distance_transform_edt(~plain.paper_mask) > 3  # (the optics' blur reaches 2 px over the paper's edge)
    assert (diff[off] == 0).all()


def test_dots_beside_a_printed_rule_are_not_taken_for_an_edge():
    # main: every dot within 1.2 mm of a printed rule was taken out as "on a long straight line of contrast"
    from braillecheck.dots.not_braille import edge_lines

    ppm = 8.0
    h, w = 320, 960  # 40 x 120 mm
    contrast = np.random.default_rng(4).normal(0, 0.01, (h, w)).astype(np.float32)
    yy, xx = np.mgrid[0:h, 0:w]
    cells = [(8 + c * 6.0 + dx, 10 + line * 10 + dy) for line in range(3) for c in range(18)
             for dx in (0, 2.5) for dy in (0, 2.5, 5.0) if (c + line + int(dx) + int(dy)) % 3]
    for x, y in cells:  # dipoles: highlight towards the light (up), shadow away
        r2 = (xx - x * ppm) ** 2 + (yy - y * ppm) ** 2
        disc = r2 < (0.72 * ppm) ** 2
        contrast[disc & (yy < y * ppm)] += 0.3
        contrast[disc & (yy >= y * ppm)] -= 0.3
    # a printed rule 0.3 mm wide, 0.8 mm under each line's bottom row of dots, at 0.3 of the paper
    for line in range(3):
        contrast[np.abs(yy / ppm - (10 + line * 10 + 5.8)) < 0.15] -= 0.3
    xy = np.array(cells) * ppm
    reject, _ = edge_lines(pd.DataFrame({"x_rect_px": xy[:, 0], "y_rect_px": xy[:, 1]}), contrast,
                           np.ones((h, w), bool), ppm, ppm)
    assert not reject.any()


def test_a_sheet_with_printed_text_and_rules_is_read_whole_and_the_print_is_said():
    # 3 lines of text at 15 % contrast with a rule under each: main read 90.1 % of the dots (the rules and baselines
    # took out the dots along them) and said nothing of the print
    scene, res, ev = _inspected(print_contrast=0.15, print_lines=3)
    assert ev["recall"] == 1.0 and ev["precision"] == 1.0 and ev["violations"] == 0
    said = res.summary["detection"].get("print")
    assert said and said["dots_on_print"] > 0
    assert any("printed ink" in w and "sample" in w for w in res.summary["warnings"])


def test_diameters_of_dots_with_print_across_their_edge_are_withheld_not_violations():
    # text at 30 % contrast across every line: main 27 false dot_diameter violations, nothing said of the print
    scene, res, ev = _inspected(print_contrast=0.3)
    assert ev["recall"] >= 0.995
    assert not (res.violations["kind"] == "dot_diameter").any() if len(res.violations) else True
    withheld = res.measurements[res.measurements["status"] == "withheld"]
    assert len(withheld) and (withheld["kind"] == "dot_diameter").all()
    assert res.summary["detection"]["print"]["withheld"] == len(withheld)
    from braillecheck.sanity import report_notes

    notes = [text for kind, text in report_notes(res.summary) if kind == "withheld"]
    assert len(notes) == 1 and "printed ink" in notes[0]  # the QA report says why, not a clipped edge


def test_a_sheet_without_print_says_none():
    scene, res, ev = _inspected(print_contrast=0.0)
    assert "print" not in res.summary["detection"]
    assert not any("printed ink" in w for w in res.summary.get("warnings", []))


def test_braille_on_squared_paper_is_read_whole(tmp_path):
    # session 20's sweep: a 5 mm grid of 0.2 mm lines 15 % darker (squared paper) on a scan put every dot within
    # reach of a line and none off them to compare a dot's profile with: 13 of 362 dots read, PASS
    import cv2

    from braillecheck import synth as S
    from braillecheck.pipeline import Inspector

    t = S.render_scanner_sheet(tmp_path, "sheet", S.SheetSpec(pages_text=S.DEFAULT_TEXT, rotation_deg=0.0), dpi=300,
                               seed=0)
    g = cv2.imread(str(tmp_path / t["file"]), cv2.IMREAD_GRAYSCALE).astype(np.float32)
    ppm = 300 / 25.4
    yy, xx = np.mgrid[0:g.shape[0], 0:g.shape[1]] / ppm
    grid = (np.abs((yy - 3.0) % 5.0) < 0.2) | (np.abs((xx - 3.0) % 5.0) < 0.2)
    ink = cv2.GaussianBlur(np.where(grid, 0.85, 1.0).astype(np.float32), (0, 0), 0.6)
    res = Inspector(dpi=300).inspect(np.clip(g * ink, 0, 255).astype(np.uint8), name="sheet")
    truth = np.array([[d["x_px"], d["y_px"]] for d in t["dots"]])
    from scipy.spatial import cKDTree

    dist, _ = cKDTree(res.dots[["x_px", "y_px"]].to_numpy()).query(truth)
    assert (dist < 0.3 * ppm).mean() > 0.97, (dist < 0.3 * ppm).mean()

def _dots_and_strokes(strokes: bool, seed: int = 4):
    """A detection-copy contrast (8 px/mm) of raking-lit bumps (light from the top: highlight above, shadow below),
    with or without dark strokes of print at 0.6 between the lines."""
    ppm = 8.0
    h, w = 320, 960
    contrast = np.random.default_rng(seed).normal(0, 0.01, (h, w)).astype(np.float32)
    yy, xx = np.mgrid[0:h, 0:w]
    for line in range(3):
        for c in range(18):
            for dy in (0, 2.5, 5.0):
                x, y = 8 + c * 6.0, 8 + line * 11 + dy
                disc = (xx - x * ppm) ** 2 + (yy - y * ppm) ** 2 < (0.72 * ppm) ** 2
                contrast[disc & (yy < y * ppm)] += 0.3
                contrast[disc & (yy >= y * ppm)] -= 0.3
    if strokes:  # letters' strokes 0.3 mm wide, 2 mm tall, between the lines
        for line in range(3):
            for k in range(60):
                x0 = 4 + k * 1.9
                contrast[(np.abs(xx / ppm - x0) < 0.15) & (np.abs(yy / ppm - (16.0 + line * 11)) < 1.0)] -= 0.6
    return contrast, np.ones((h, w), bool), ppm


def test_print_is_told_from_the_dots_by_its_missing_highlight():
    # session 20: 60 % print's strokes carried false detections, which hid them from dark_off_dots (said on 3 of 32
    # rendered 60 % scenes); a stroke has no highlight beside it along the light, a dot's shading has
    from braillecheck.dots.not_braille import UNLIT_SHARE, dark_unlit

    contrast, sheet, ppm = _dots_and_strokes(False)
    share, ink, lit = dark_unlit(contrast, sheet, ppm, np.array([0.0, -1.0]), 0.72)
    assert share < UNLIT_SHARE / 4 and 0.25 < lit < 0.35
    contrast, sheet, ppm = _dots_and_strokes(True)
    share, ink, lit = dark_unlit(contrast, sheet, ppm, np.array([0.0, -1.0]), 0.72)
    assert share > 2 * UNLIT_SHARE and -0.65 < ink < -0.5


def test_heavy_print_is_refused_with_the_print_named_and_what_to_try():
    # 60 % text beside the braille lines under a 50 deg light: main read it at 31 % recall with 157 false violations
    # and said nothing of the print (its strokes' false detections hid it)
    import pytest

    from braillecheck.errors import InspectionFailed

    scene = SC.render_condition(SC.NOMINAL.replace(name="print", print_contrast=0.6, print_size_mm=2.0,
                                                   print_place="beside", light_elevation_deg=50.0), seed=3)
    with pytest.raises(InspectionFailed) as exc:
        SC.inspector_for(scene).inspect(scene.image, name="sheet")
    msg = str(exc.value)
    assert "printed ink" in msg and "not inspected" in msg and "25-35 deg" in msg
    assert exc.value.detection["print"]["heavy"] and exc.value.detection["print"]["ink_contrast"] > 0.5


def test_a_steep_lights_deep_shading_under_a_faint_highlight_is_the_dots_own_not_print():
    # under a 60 deg light a dot's highlight may stay in the noise while its shaded half is deep: without the
    # detections' own shading left out, capture matrix elevation_60 (a clean sheet) was refused as heavy print
    import pandas as pd

    from braillecheck.dots.not_braille import UNLIT_SHARE, dark_unlit

    ppm = 8.0
    h, w = 320, 960
    contrast = np.random.default_rng(5).normal(0, 0.01, (h, w)).astype(np.float32)
    yy, xx = np.mgrid[0:h, 0:w]
    centres = [(8 + c * 6.0, 8 + line * 11 + dy) for line in range(3) for c in range(18) for dy in (0, 2.5, 5.0)]
    for x, y in centres:
        disc = (xx - x * ppm) ** 2 + (yy - y * ppm) ** 2 < (0.72 * ppm) ** 2
        contrast[disc & (yy < y * ppm)] += 0.02  # the highlight in the noise (4 sigma: 0.04)
        contrast[disc & (yy >= y * ppm)] -= 0.3
    sheet = np.ones((h, w), bool)
    alone, _, _ = dark_unlit(contrast, sheet, ppm, np.array([0.0, -1.0]), 0.72)
    xy = np.array(centres) * ppm
    dots = pd.DataFrame({"x_rect_px": xy[:, 0], "y_rect_px": xy[:, 1]})
    with_dots, _, _ = dark_unlit(contrast, sheet, ppm, np.array([0.0, -1.0]), 0.72, dots, ppm)
    assert alone > UNLIT_SHARE and with_dots < UNLIT_SHARE / 4


def test_a_clean_interpoint_sheet_under_a_low_light_is_not_refused_as_heavy_print():
    # capture_random's tuning seed 183 (interpoint, an 18 deg light, no print) was refused as heavy print: the dots'
    # own shadows were dark without a highlight beside them (0.4 % of the sheet, 72 % dark). Under 20 deg it is said,
    # not refused
    from braillecheck.pipeline import heavy_print_refusal

    info = {"print": {"heavy": True, "ink_contrast": 0.72, "highlight_contrast": 0.44, "unlit_share": 0.004},
            "low_light": {"elevation_deg": 18.1}}
    assert heavy_print_refusal(info) is None and "18 deg" in info["print"]["heavy_not_refused"]
    info = {"print": {"heavy": True, "ink_contrast": 0.72, "highlight_contrast": 0.44, "unlit_share": 0.004},
            "low_light": {"elevation_deg": 35.0}}
    assert heavy_print_refusal(info).startswith("printed ink under or beside the braille 72 % darker")
