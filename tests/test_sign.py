"""The light's sign on one-kind sheets (#15 item 3): reading-direction cues, and a given light the
template widths contradict."""

import numpy as np
import pandas as pd
import pytest

from braillecheck import synth as S
from braillecheck.braille import cell_dots, parse_brf
from braillecheck.dots.light import given_light_doubt, ink_or_steep_light, two_kinds_seen
from braillecheck.dots.sign import (
    WEAK_SCORE,
    cells_sign_note,
    face_evidence,
    light_name,
    mirror_cells,
    reading_cues,
    two_face_evidence,
)
from braillecheck.options import Mode


def _cells(brf: str) -> pd.DataFrame:
    page = parse_brf(brf)[0]
    rows = [(li, ci, d) for li, line in enumerate(page) for ci, c in enumerate(line) for d in cell_dots(c)]
    return pd.DataFrame(rows, columns=["line", "cell", "dot"])


def test_english_text_reads_as_printed_and_its_mirror_image_mirrored():
    """synth's English sample (120 cells): the left column and the lines' common start say 'as
    printed'; seen from the back (columns swapped, cells counted from the right) the same cues turn."""
    front = reading_cues(_cells(S.DEFAULT_TEXT))
    back = reading_cues(mirror_cells(_cells(S.DEFAULT_TEXT)))
    assert front["cells"] == back["cells"] == 120
    assert front["column_z"] > 2 and front["alignment"] > 0.3 and front["score"] >= WEAK_SCORE
    assert back["score"] == pytest.approx(-front["score"]) and back["score"] <= -WEAK_SCORE


def test_a_few_cells_say_nothing():
    assert abs(reading_cues(_cells("ABC\nDE"))["score"]) < WEAK_SCORE


def test_light_name_names_the_nearest_side_or_the_angle():
    assert light_name([0.02, -1.0]) == "top" and light_name([0.0, 1.0]) == "bottom"
    assert light_name([-1.0, 0.1]) == "left" and light_name([1.0, 0.0]) == "right"
    assert light_name([np.cos(np.radians(45)), np.sin(np.radians(45))]) == "45"


def _guessed(cells: pd.DataFrame) -> tuple[pd.DataFrame, dict]:
    dots = cells.assign(side="recto")
    info = {"light_sign": "weak", "light_vector": [0.0, 1.0],
            "warnings": ["the light's sign is a guess (one kind of dot ...)", "another warning"]}
    return dots, info


def test_mirrored_cells_replace_the_guess_warning_with_one_naming_the_other_light():
    """A one-kind sheet taken for bumps lit from the bottom whose cells read mirrored: the warning
    says so and names light=top (the light that makes them pits); the sign itself is left alone."""
    dots, info = _guessed(mirror_cells(_cells(S.DEFAULT_TEXT)))
    cues = face_evidence(dots, info)
    assert cues["reading"] == "mirrored" and cues["other_light"] == "top"
    assert info["light_sign"] == "weak" and info["light_vector"] == [0.0, 1.0]
    assert len(info["warnings"]) == 2 and info["warnings"][1] == "another warning"
    w = info["warnings"][0]
    assert w.startswith("the light's sign is a guess") and "read mirrored" in w and "side='verso'" in w
    assert "from top" in w


def test_cells_as_printed_keep_the_guess_and_still_name_the_verso():
    # a warning still: a sheet seen from its back and laid upside down reads as printed too
    dots, info = _guessed(_cells(S.DEFAULT_TEXT))
    assert face_evidence(dots, info)["reading"] == "as printed"
    assert "side='verso'" in info["warnings"][0] and "agrees" in info["warnings"][0]


def test_no_reading_where_the_sign_was_not_a_guess():
    dots, info = _guessed(_cells(S.DEFAULT_TEXT))
    info["light_sign"] = None
    assert face_evidence(dots, info) is None and "light_sign_reading" not in info


def _template(radius_px: float, h: int = 9) -> np.ndarray:
    """A bump's odd signature: bright towards -y, dark towards +y, of the given size."""
    yy, xx = np.mgrid[-h:h + 1, -h:h + 1].astype(float)
    return -yy * np.exp(-(xx ** 2 + yy ** 2) / (2 * radius_px ** 2))


def test_a_given_light_whose_pits_have_the_wider_template_is_doubted():
    """Both kinds of dot, 100 strong ones each: the given light makes the wider dots pits, as the
    template-width cue says bumps are: warned, naming the other side; with the widths the other way
    round, or on a one-kind sheet (a borrowed template), or under auto, no warning."""
    wide, narrow = _template(4.0), _template(3.0)
    learned = {1: 100, -1: 100}
    doubt = given_light_doubt({1: narrow, -1: -wide}, learned, "bottom")
    assert doubt and "light=top" in doubt and "measured as given" in doubt
    assert given_light_doubt({1: narrow, -1: -wide}, learned, "90") and "270" in given_light_doubt(
        {1: narrow, -1: -wide}, learned, "90")
    assert given_light_doubt({1: wide, -1: -narrow}, learned, "bottom") is None
    assert given_light_doubt({1: narrow, -1: -wide}, {1: 100, -1: 0}, "bottom") is None
    assert given_light_doubt({1: narrow, -1: -wide}, learned, "auto") is None


def test_ink_dots_are_ink_even_motion_blurred_and_one_sided_shading_is_embossed():
    """Dark discs (ink), the same smeared 1 mm along one axis (motion blur: their edges line up on
    one axis, as an embossed sheet's shading does) and discs darkened on one side only (an embossed
    dot under a steep light: its slope away from the light). Only the last is not point-symmetric."""
    import cv2

    rng = np.random.default_rng(3)
    px_per_mm, r = 8.0, 6.0
    h = 14
    yy, xx = np.mgrid[-h:h + 1, -h:h + 1].astype(np.float32)
    disc = 0.3 * np.exp(-(xx ** 2 + yy ** 2) / (r ** 2 / 2))
    smeared = cv2.filter2D(disc, -1, np.ones((1, 9), np.float32) / 9)  # 9 px = 1.1 mm along x
    crescent = disc * np.clip(yy / r, 0, 1)  # dark on the side away from a light at -y only
    impulses = np.zeros((400, 400), np.float32)
    impulses[30:380:24, 30:380:20] = 1
    noise = rng.normal(0, 0.002, impulses.shape).astype(np.float32)
    modes, checks = [], []
    for kernel in (disc, smeared, crescent):
        info = {}
        modes.append(ink_or_steep_light(noise - cv2.filter2D(impulses, -1, kernel), px_per_mm, 1.5, info))
        checks.append(info["ink_check"])
    assert modes == [Mode.INK, Mode.INK, Mode.EMBOSSED], checks
    assert all(c["dots"] >= 200 for c in checks), checks
    assert checks[0]["asymmetry"] < 0.03 and checks[1]["asymmetry"] < 0.03 and checks[2]["asymmetry"] > 0.2, checks
    # turned to one sense the ink stays point-symmetric (noise and the darkest points' sub-pixel error have no
    # common odd pattern), and one kind of shading is as asymmetric as it lies: not two kinds
    assert checks[0]["aligned_asymmetry"] < 0.03 and checks[1]["aligned_asymmetry"] < 0.03, checks
    assert [two_kinds_seen(c) for c in checks] == [False, False, False], checks


def test_bumps_and_pits_under_a_steep_light_are_embossed_though_their_median_patch_is_point_symmetric():
    """An interpoint sheet under a steep light: half its dots darkened on the side away from the light (bumps),
    half on the side towards it (the other side's pits: a bump turned by 180 deg). As they lie the two kinds
    cancel in the median patch, which looks like ink's (capture_random seed 43, 54.5 deg: 0.048 on main, read as
    ink and refused); each turned to the principal odd pattern's sense first, it is as asymmetric as one kind's.
    The sheet is embossed, seen to have both kinds, and its embossed reading is not thrown back to ink for having
    as many dots of the other sign."""
    import cv2

    from braillecheck.dots.light import steep_light_failed
    from braillecheck.options import DotSettings

    rng = np.random.default_rng(4)
    px_per_mm, r, h = 8.0, 6.0, 14
    yy, xx = np.mgrid[-h:h + 1, -h:h + 1].astype(np.float32)
    disc = 0.3 * np.exp(-(xx ** 2 + yy ** 2) / (r ** 2 / 2))
    bump = disc * np.clip(yy / r, 0, 1)
    image = np.zeros((400, 400), np.float32)
    for kernel, col0 in ((bump, 30), (bump[::-1, ::-1], 50)):  # alternate columns of bumps and pits
        impulses = np.zeros_like(image)
        impulses[30:380:24, col0:380:40] = 1
        image -= cv2.filter2D(impulses, -1, kernel)
    info = {}
    mode = ink_or_steep_light(image + rng.normal(0, 0.002, image.shape).astype(np.float32), px_per_mm, 1.5, info)
    check = info["ink_check"]
    assert mode is Mode.EMBOSSED and check["dots"] >= 200, check
    # (this crescent about its sub-pixel darkest point, one kind alone: 0.11 as it lies)
    assert check["asymmetry"] < 0.03 and check["subpixel_asymmetry"] < 0.03, check
    assert check["aligned_asymmetry"] >= 0.1, check
    assert two_kinds_seen(check)
    settings = DotSettings.parse(None)
    assert not steep_light_failed({"ink_check": dict(check)}, np.array([-1.0, -2.0, 1.0]), settings)


def test_a_steep_light_reading_whose_dots_come_out_of_the_other_sign_falls_back_to_ink():
    """Under a light 70 deg high the embossed reading takes the bumps' shaded lobes for the sheet's
    dots (all of the minority sign): the sheet is read as ink, as before the check."""
    from braillecheck.dots.light import steep_light_failed
    from braillecheck.options import DotSettings

    settings = DotSettings.parse(None)
    info = {"ink_check": {"read_as": "embossed (steep light)"}, "light": "auto", "light_vector": [0, -1]}
    assert not steep_light_failed(dict(info, ink_check=dict(info["ink_check"])), np.array([1.0, 2.0, -1.0]), settings)
    assert steep_light_failed(info, np.array([-1.0, -2.0, 1.0]), settings)
    assert info["ink_check"]["read_as"].startswith("ink") and "light" not in info and "light_vector" not in info
    ink = {"ink_check": {"read_as": "ink"}}
    assert not steep_light_failed(ink, np.array([-1.0, -2.0]), settings)


def _rendered_dot(pit: bool, light_azimuth_deg: float, elevation_deg: float, px_per_mm: float = 8.0,
                  ss: int = 6) -> np.ndarray:
    """synth's relative radiance of one nominal dot (1.45 mm, 0.45 mm high) on a 6 mm patch, minus the paper's."""
    import cv2

    n = int(6.0 * px_per_mm) | 1
    c = (np.arange(n * ss) + 0.5) / ss / px_per_mm - n / px_per_mm / 2
    x, y = np.meshgrid(c, c)
    az, el = np.radians(light_azimuth_deg), np.radians(elevation_deg)
    light = (np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.sin(el))
    v = S._shade_dot(x, y, 0.0, 0.0, 0.725, 0.45, light, 0.3, pit).reshape(n, ss, n, ss).mean(axis=(1, 3))
    return cv2.GaussianBlur(v, (0, 0), 0.55) - 1.0


def test_the_rendered_back_face_is_not_the_front_lit_from_the_other_side_but_under_a_steep_light():
    """#15 item 3: under Lambert shading a pit lit from one side is a bump lit from the other; only
    occlusion differs. synth renders it (a bump's cast shadow on the paper, a pit's rim shading its
    own floor): at 35 deg the two images differ by 39 % of the dot's signal, at 60 deg (no shadow
    beyond the attached one on a rim 64 deg steep) by under 1 %. Real scans differ far less (DSBI:
    benchmarks/README.md, session 9), which is why no cue of this kind decides the sign."""
    def gap(elevation_deg):
        bump, pit = _rendered_dot(False, 180.0, elevation_deg), _rendered_dot(True, 0.0, elevation_deg)
        return np.linalg.norm(bump - pit) / np.linalg.norm(bump)

    assert gap(35.0) > 0.3 and gap(15.0) > 0.6
    assert gap(60.0) < 0.02
    # and a bump lit from the same side as the pit is its opposite, not its equal
    assert np.linalg.norm(_rendered_dot(False, 0.0, 35.0) + _rendered_dot(True, 0.0, 35.0)) < np.linalg.norm(
        _rendered_dot(True, 0.0, 35.0))


def test_a_one_kind_sheet_inspected_for_its_verso_reads_its_dots_as_pits():
    """--side verso on a sheet with one kind of dot (a one-sided sheet seen from its back): the user says
    it shows pits, so the majority kind is the other side's pits (it was read as bumps and nothing was
    found on the verso), at the true positions; the guess is said."""
    import copy

    from braillecheck import scenes as SC
    from braillecheck.pipeline import Inspector

    scene = SC.render_condition(SC.condition_by_name("back_face"), seed=7)
    res = Inspector(calibration=scene.camera_model(), side="verso").inspect(scene.image)
    scored = copy.copy(res)
    scored.dots = res.dots.assign(side="verso")  # the truth's side: one side inspected has no side column
    e = SC.evaluate(scene, scored)
    assert e["tp"] == e["n_true"] == len(res.dots), e
    assert np.sqrt(np.mean(np.square(e["resid"]))) < 0.015
    warnings = res.summary["detection"]["warnings"]
    assert any("taken for the other side's pits" in w for w in warnings), warnings


def test_a_pits_only_sheet_under_a_steep_light_is_read_as_its_pits_not_thrown_back_to_ink():
    """A one-sided sheet seen from its back (--side verso) under a light 58 deg high: its pits' dark
    side dominates, the ink check reads it as embossed under a steep light, and its dots come out as
    pits, as the user said. They were judged against the bumps' sign, taken for "the other sign",
    and the sheet was read as ink: "no verso dots found" (benchmarks/capture_random.py, seeds 5, 19
    and 28 of 1-40). Now every dot is found where it is."""
    import copy

    from braillecheck import scenes as SC
    from braillecheck.dots.light import steep_light_failed
    from braillecheck.options import DotSettings
    from braillecheck.pipeline import Inspector

    settings = DotSettings.parse(None)
    info = {"ink_check": {"read_as": "embossed (steep light)"}}
    assert not steep_light_failed(dict(info, ink_check=dict(info["ink_check"])), np.array([-1.0, -2.0, 1.0]),
                                  settings, majority_are_pits=True)
    assert steep_light_failed(dict(info, ink_check=dict(info["ink_check"])), np.array([1.0, 2.0, -1.0]),
                              settings, majority_are_pits=True)
    cond = SC.condition_by_name("back_face").replace(name="back_face_steep", width_px=1200, height_px=900,
                                                       share=0.9, light_elevation_deg=58.0, light_azimuth_deg=250.0)
    scene = SC.render_condition(cond, seed=5)
    res = Inspector(calibration=scene.camera_model(), side="verso").inspect(scene.image)
    assert res.summary["detection"]["mode"] == "embossed", res.summary["detection"].get("ink_check")
    scored = copy.copy(res)
    scored.dots = res.dots.assign(side="verso")
    e = SC.evaluate(scene, scored)
    assert e["recall"] >= 0.995 and e["precision"] >= 0.995, e
    assert np.sqrt(np.mean(np.square(e["resid"]))) < 0.02


def _two_faces(recto: pd.DataFrame, verso: pd.DataFrame, ratio: float) -> tuple[pd.DataFrame, dict]:
    dots = pd.concat([recto.assign(side="recto"), verso.assign(side="verso")], ignore_index=True)
    info = {"light": "auto (90 deg in the image; sign: the wider template is the bumps' (2.78 px against 2.78 px RMS "
                     "radius))", "light_vector": [0.0, 1.0], "sign_cue": {"ratio": ratio},
            "warnings": ["another warning"]}
    return dots, info


def test_both_faces_cells_turn_a_tied_sign_where_both_read_mirrored():
    """An interpoint sheet whose two templates are as wide (a steep light: the width cue a coin flip). Read with
    the sign the wrong way round, each side's dots are the other face's text seen through the paper: the recto
    reads as the back page mirrored, the verso as the front mirrored, and the two scores add up to a turn
    (capture_random seed 72, 59 deg: recto -2.8, verso -1.0; read with its sides swapped, recall 0, on main).
    Read the right way round both read as printed; a template wider by 2 % or more is left to decide."""
    front, back = _cells(S.DEFAULT_TEXT), _cells(S.DEFAULT_BACK_TEXT)
    dots, info = _two_faces(mirror_cells(back), mirror_cells(front), 1.0)
    cue = two_face_evidence(dots, info)
    assert cue["turn"] and cue["cells_say"] == "turned round" and cue["score"] <= -WEAK_SCORE, cue
    assert info["light_sign_cells"] is cue
    cells_sign_note(info, cue, "top", turned=True)
    assert info["light_sign"] == "cells" and info["light_sign_cells"]["turned"]
    assert info["warnings"][0] == "another warning" and "light=top" in info["warnings"][1], info["warnings"]
    dots, info = _two_faces(front, back, 1.0 / 1.01)
    cue = two_face_evidence(dots, info)
    assert not cue["turn"] and cue["cells_say"] == "as guessed" and cue["score"] >= WEAK_SCORE, cue
    for ratio in (1.03, 1 / 1.03):  # the width cue decides
        assert two_face_evidence(*_two_faces(mirror_cells(back), mirror_cells(front), ratio)) is None
    dots, info = _two_faces(mirror_cells(back), mirror_cells(front), 1.0)  # a given light: not the width cue's
    info["light"] = "given (top), axis measured at 270.3 deg in the image"
    assert two_face_evidence(dots, info) is None
    dots, info = _two_faces(mirror_cells(front), mirror_cells(back), 1.0)
    cue = two_face_evidence(dots[dots["side"] == "recto"], info)  # one face read: said, not acted on
    assert not cue["turn"] and cue["cells_say"] == "undecided" and cue["score"] <= -WEAK_SCORE, cue
    dots, info = _two_faces(_cells("ABC\nDE"), _cells("FG\nH"), 1.0)  # a few cells tell nothing: still a guess
    cue = two_face_evidence(dots, info)
    cells_sign_note(info, cue, "bottom", turned=False)
    assert cue["cells_say"] == "undecided" and info["light_sign"] == "weak", cue
    assert info["warnings"][-1].startswith("the light's sign is a guess"), info["warnings"]
    note = info["warnings"][-1]
    face_evidence(dots, info)  # (the pipeline's next step) does not take it for a one-kind sheet (review 17b)
    assert info["warnings"][-1] == note and not any("one kind of dot" in w for w in info["warnings"]), info


@pytest.mark.parametrize("seed,turned", [(11, False), (12, True)])
def test_an_interpoint_sheet_under_a_steep_light_reads_both_sides(seed, turned):
    """Interpoint under a light 58 deg high (capture_random's seeds 43, 72, 243, 263, 269 were refused: "the N dots
    do not form a braille lattice ... no verso dots found"): it looks like ink by its contrast, the ink check sees
    two kinds, both templates are learned (a steep light's pit is the bump turned by 180 deg, not its negative)
    and, as wide, leave the sign to both faces' cells. Both sides are read where they are: on seed 11 as the
    templates guessed, on seed 12 after the cells turned the guess round (the sheet inspected again)."""
    from braillecheck import scenes as SC
    from braillecheck.pipeline import Inspector

    cond = SC.condition_by_name("interpoint").replace(name="interpoint_steep", width_px=1400, height_px=1050,
                                                      share=0.9, light_elevation_deg=58.0, light_azimuth_deg=200.0)
    scene = SC.render_condition(cond, seed=seed)
    res = Inspector(calibration=scene.camera_model(), side="both").inspect(scene.image)
    det = res.summary["detection"]
    assert det["mode"] == "embossed" and two_kinds_seen(det["ink_check"]), det.get("ink_check")
    assert det["light_sign"] == "cells", (det.get("light"), det.get("sign_cue"))
    assert det["light_sign_cells"]["turned"] is turned, det["light_sign_cells"]
    e = SC.evaluate(scene, res)
    assert e["recall"] >= 0.995 and e["precision"] >= 0.995, e
    assert np.sqrt(np.mean(np.square(e["resid"]))) < 0.02


def test_a_steep_light_reading_that_keeps_too_few_of_the_dark_marks_falls_back_to_ink():
    """Under a light 65-80 deg high the dots show no highlight and the matched detector keeps few of them, all of
    the sheet's kind (nominal sheet, 70 deg: 27 of 362, read and passed at 7.5 % recall on main): the embossed
    reading must keep 90 % as many dots of the sheet's kind as the ink check found dark marks."""
    from braillecheck.dots.light import STEEP_KEPT_SHARE, steep_light_failed
    from braillecheck.options import DotSettings

    settings = DotSettings.parse(None)
    marks = 100
    check = {"read_as": "embossed (steep light)", "dots": marks}
    kept = np.ones(int(STEEP_KEPT_SHARE * marks))
    assert not steep_light_failed({"ink_check": dict(check)}, kept, settings)
    info = {"ink_check": dict(check), "light": "auto", "light_vector": [0, -1]}
    assert steep_light_failed(info, kept[:-1], settings)
    assert "too steep" in info["ink_check"]["read_as"] and "light" not in info, info
    assert steep_light_failed({"ink_check": dict(check)}, -kept[:-1], settings, majority_are_pits=True)
    assert not steep_light_failed({"ink_check": dict(check)}, -kept, settings, majority_are_pits=True)
    # read, but short of the marks (a 62-64 deg light: 91-98 % of the dots, passed with no word, review 18): warned
    from braillecheck.dots.light import STEEP_WARN_SHARE

    short = {"ink_check": dict(check)}
    assert not steep_light_failed(short, kept, settings)
    assert any("10 of the sheet's 100 dark marks were not read" in w and "too steep" in w
               for w in short.get("warnings", [])), short
    whole = {"ink_check": dict(check)}
    assert not steep_light_failed(whole, np.ones(int(np.ceil(STEEP_WARN_SHARE * marks))), settings)
    assert not whole.get("warnings"), whole


@pytest.mark.parametrize("face,elevation_deg,seed", [("front", 70.0, 3), ("back", 75.0, 4)])
def test_a_one_kind_sheet_under_a_light_too_steep_for_its_highlight_is_read_by_its_dark_marks(face, elevation_deg,
                                                                                              seed):
    """A one-kind sheet lit from 70-75 deg above the paper: its walls turned to the light gain nothing over the
    paper (sin(e + a) - sin(e) <= 0 for 40 deg walls), the shaded ones still darken. On main the nominal sheet read
    at 7.5 % recall and passed, or was refused as "scale far off". It is read as ink by the shaded walls, with a
    warning that says the light is too steep; a sheet seen from its back (side='verso') keeps its pits' side."""
    from braillecheck import scenes as SC
    from braillecheck.pipeline import Inspector

    cond = SC.condition_by_name("nominal").replace(name="steep", width_px=1200, height_px=900, share=0.9, face=face,
                                                   light_elevation_deg=elevation_deg, light_azimuth_deg=30.0)
    scene = SC.render_condition(cond, seed=seed)
    side = "verso" if face == "back" else "recto"
    res = Inspector(calibration=scene.camera_model(), side=side).inspect(scene.image)
    det = res.summary["detection"]
    assert det["mode"] == "ink" and "too steep" in det["ink_check"]["read_as"], det.get("ink_check")
    assert any("too steep" in w and "lower the light" in w for w in res.summary["warnings"]), res.summary["warnings"]
    assert set(res.dots["side"]) == {side} if "side" in res.dots else res.summary["side"] == side
    e = SC.evaluate(scene, res)
    assert e["recall"] >= 0.995 and e["precision"] >= 0.995, e
    assert np.sqrt(np.mean(np.square(e["resid"]))) < 0.015 and e["violations"] == 0, e


def test_interpoint_under_a_light_too_steep_for_its_highlight_is_refused_with_what_to_do():
    """Interpoint lit from 70 deg above the paper: read on main at 0-7 % recall with 31-51 false violations, or
    refused as "the 56 dots do not form a braille lattice". Without a highlight the matched detector misses most
    dots, and as ink a bump's dark mark and a pit's are the same: refused, saying the light is too steep and to
    lower it. (The 58 deg sheet above reads both sides.)"""
    from braillecheck import scenes as SC
    from braillecheck.errors import InspectionFailed
    from braillecheck.pipeline import Inspector

    cond = SC.condition_by_name("interpoint").replace(name="interpoint_too_steep", width_px=1200, height_px=900,
                                                      share=0.9, light_elevation_deg=70.0, light_azimuth_deg=200.0)
    scene = SC.render_condition(cond, seed=11)
    with pytest.raises(InspectionFailed, match="too steep.*lower the light"):
        Inspector(calibration=scene.camera_model(), side="both").inspect(scene.image)
