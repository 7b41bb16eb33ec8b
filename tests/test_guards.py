"""Nothing fails silently after the lattice (session 19): detections left off the lattice (8-dot braille's fourth
row), a short label on a bottle (too few dots for the surface fit at 40), the job's dots hidden inside the photo
(not "outside the view"), a part of the text the sheet finder left out. Each against the render's truth; each
failed on the code before."""

import numpy as np
import pytest
import yaml

from braillecheck import scenes as SC
from braillecheck import synth as S

LABEL = ",EXIT #B\n,LIFT ,A"  # 2 lines, 34 dots


def _eight_dot(dots, dot_pitch_mm=2.5, line_pitch_mm=12.5):
    """The scene's dots re-laid at a line pitch for 8-dot braille, with dots 7 / 8 under dots 3 / 6 in every other
    cell that has them (sweep19's 8-dot sheet)."""
    out = []
    for d in dots:
        row = (d["dot"] - 1) % 3
        out.append(dict(d, y_mm=d["line"] * line_pitch_mm + row * dot_pitch_mm))
    for d in list(out):
        if d["dot"] in (3, 6) and (d["cell"] + d["line"]) % 2 == 0:
            out.append(dict(d, dot=7 if d["dot"] == 3 else 8, y_mm=d["y_mm"] + dot_pitch_mm))
    return out


def test_an_8_dot_sheet_says_its_fourth_row_is_not_inspected(monkeypatch, tmp_path):
    # an 8-dot sheet against a profile with its line pitch passed with 12.6 % of its dots (every dot 7 and 8) off the
    # lattice, nothing checked on them and nothing said
    orig = SC.sheet_truth_dots
    monkeypatch.setattr(SC, "sheet_truth_dots", lambda cond, rng: (lambda d, e: (_eight_dot(d), e))(*orig(cond, rng)))
    monkeypatch.setattr(SC, "PAPER_SIZE_MM", (110.0, 70.0))
    text = ",EIGHT DOT BRL\n,DOTS #GH UND\n,LINE #ABE\n,BRAILLE TEST"
    scene = SC.render_condition(SC.NOMINAL.replace(text=text, px_per_mm=8.0), seed=101)
    n78 = sum(d["dot"] > 6 for d in scene.truth["dots"])
    assert n78 >= 10
    prof = yaml.safe_load(open(SC.__file__.replace("scenes.py", "profiles/marburg-medium.yaml")))
    prof.update(name="marburg-8dot", line_pitch_mm=dict(nominal=12.5, min=12.3, max=12.7))
    (tmp_path / "p.yaml").write_text(yaml.safe_dump(prof))
    res = SC.inspector_for(scene, standard=str(tmp_path / "p.yaml")).inspect(scene.image, name="sheet")
    off = int((res.dots["line"] < 0).sum())
    assert n78 - 2 <= off <= n78 + 2, (off, n78)  # the fourth row, and only it, is off the lattice
    said = [w for w in res.summary["warnings"] if "off the braille's lattice" in w]
    assert len(said) == 1 and "8-dot braille is not supported" in said[0], res.summary["warnings"]


def test_a_clean_sheet_says_nothing_of_the_lattice():
    scene = SC.render_condition(SC.NOMINAL.replace(text=LABEL, px_per_mm=8.0), seed=101)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    assert not [w for w in res.summary["warnings"] if "lattice" in w or "scatter" in w or "left out" in w
                or "hold no dots" in w], \
        res.summary["warnings"]


@pytest.mark.parametrize("radius_mm", [80.0, 35.0])
def test_a_short_label_on_a_bottle_is_unrolled_or_warned(monkeypatch, radius_mm):
    # 34 dots on a cylinder: at 80 mm the dots' positions were 0.072 mm off (rms) and passed, at 35 mm 12 false
    # violations; the surface was not fitted under 40 dots and nothing was said
    monkeypatch.setattr(SC, "PAPER_SIZE_MM", (100.0, 60.0))
    scene = SC.render_condition(SC.NOMINAL.replace(text=LABEL, px_per_mm=8.0, curl_radius_mm=radius_mm), seed=101)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    ev = SC.evaluate(scene, res)
    rms = float(np.sqrt(np.mean(np.square(ev["resid"]))))
    surface = res.summary["surface"]["recto"]
    if surface["found"]:  # unrolled: on the paper's true positions, its radius right, and said
        assert rms < 0.03 and ev["violations"] == 0, (rms, ev["violations"])
        assert abs(surface["radius_mm"] - radius_mm) < 0.15 * radius_mm, surface
        assert any("the sheet is curled" in w for w in res.summary["warnings"])
    else:  # or warned
        assert any("does not lie flat" in w for w in res.summary["warnings"]), res.summary["warnings"]
    if radius_mm == 80.0:
        assert surface["found"], surface  # (this one unrolls)


def _finger(scene, grey=170.0):
    """A finger (18 mm wide, soft shading) over the middle of the text: the image and the mask it covers."""
    ppm = scene.truth["px_per_mm"]
    t = np.array([[d["x_px"], d["y_px"]] for d in scene.truth["dots"]])
    cx, cy = (t.min(0) + t.max(0)) / 2
    h, w = scene.image.shape
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    ang = np.radians(35)
    u = (xx - cx) * np.cos(ang) + (yy - cy) * np.sin(ang)
    v = -(xx - cx) * np.sin(ang) + (yy - cy) * np.cos(ang)
    m = ((np.abs(v) < 9 * ppm) & (u > 0)) | (np.hypot(u, v) < 9 * ppm)
    img = np.where(m, grey * (1 - 0.3 * (v / (9 * ppm)) ** 2), scene.image).astype(np.uint8)
    return img, m


@pytest.fixture(scope="module")
def fingered():
    scene = SC.render_condition(SC.NOMINAL.replace(px_per_mm=8.0), seed=101)
    img, m = _finger(scene)
    hidden = [d for d in scene.truth["dots"] if m[int(round(d["y_px"])), int(round(d["x_px"]))]]
    return scene, img, hidden


def test_dots_hidden_by_a_finger_are_said_hidden_not_outside_the_photo(fingered, tmp_path):
    # with --expect the job's dots under a finger were said to "lie outside the inspected view ...: photograph the
    # whole sheet": the sheet was photographed whole
    scene, img, hidden = fingered
    (tmp_path / "job.brf").write_text(S.DEFAULT_TEXT)
    res = SC.inspector_for(scene, expect=tmp_path / "job.brf").inspect(img, name="sheet")
    out = res.summary["content"]["outside_view"]
    assert out["beyond_image"] == 0 and out["beyond_paper"] == 0, out
    assert len(hidden) <= out["inside_paper"] == out["dots"] <= len(hidden) * 1.5, (out, len(hidden))
    said = [w for w in res.summary["warnings"] if "were not inspected" in w]
    assert len(said) == 1 and "inside the photographed paper" in said[0] and "photograph the whole" not in said[0]


def test_a_finger_over_the_text_is_said_without_expect(fingered):
    # without --expect the dots under it were simply not there: a PASS, nothing said
    scene, img, hidden = fingered
    res = SC.inspector_for(scene).inspect(img, name="sheet")
    area = res.summary["detection"].get("hidden_in_text_mm2", 0.0)
    assert area > 0.5 * len(hidden) * 2.5 * 2.5, (area, len(hidden))  # at least half a dot pitch square per dot
    assert any("left out of the sheet found" in w for w in res.summary["warnings"]), res.summary["warnings"]


def _disc(scene, radius_mm=12.0):
    """A disc over the middle of the text (its mask) and the true dots it covers."""
    ppm = scene.truth["px_per_mm"]
    t = np.array([[d["x_px"], d["y_px"]] for d in scene.truth["dots"]])
    cx, cy = (t.min(0) + t.max(0)) / 2
    h, w = scene.image.shape
    yy, xx = np.mgrid[0:h, 0:w]
    m = np.hypot(xx - cx, yy - cy) < radius_mm * ppm
    return m, [d for d in scene.truth["dots"] if m[int(round(d["y_px"])), int(round(d["x_px"]))]]


@pytest.mark.parametrize("what", ["coin", "stain"])
def test_a_coin_wholly_inside_the_text_is_said_and_a_stain_the_dots_show_through_is_not(what):
    # a coin lying inside the braille's extent was taken into the sheet by the finder's hole filling: its 21 dots
    # were neither inspected nor said (PASS, no warning); a stain of the same size the dots show through needs nothing
    scene = SC.render_condition(SC.NOMINAL.replace(px_per_mm=8.0), seed=101)
    m, hidden = _disc(scene)
    assert len(hidden) >= 10
    img = scene.image.astype(np.float32)
    img = np.where(m, 130.0, img) if what == "coin" else np.where(m, 0.7 * img, img)
    res = SC.inspector_for(scene).inspect(img.astype(np.uint8), name="sheet")
    said = [w for w in res.summary["warnings"] if "hold no dots" in w or "lying on the sheet" in w]
    if what == "coin":
        area = res.summary["detection"].get("covered_in_text_mm2", 0.0)
        assert 0.8 * np.pi * 12.0 ** 2 <= area <= 1.05 * np.pi * 12.0 ** 2, area
        # (session 26: its sites counted as hidden, the sheet incomplete; the warning says so, once)
        assert len(said) == 1 and "hidden by something lying on the sheet" in said[0], res.summary["warnings"]
        assert res.summary["verdict"] == "incomplete" and res.summary["incomplete"]["hidden"]["covered"]
    else:
        ev = SC.evaluate(scene, res)
        assert ev["recall"] > 0.99, ev["recall"]  # (its dots were read through it)
        assert not said, said
