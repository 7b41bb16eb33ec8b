"""The lattice followed over a bent, angled or partly unreadable sheet (#16), on dot sets with known labels."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from braillecheck import braille as B
from braillecheck.errors import InspectionFailed
from braillecheck.lattice import fit_lattice, fit_oriented

DP, CP, LP = 2.5, 6.0, 10.0


def page(n_lines=12, n_cells=28, seed=0, full=False):
    """Dots (N, 2) of a page of random text on the ideal lattice (mm), and their (line, cell, dot)."""
    rng = np.random.default_rng(seed)
    pts, labels = [], []
    for li in range(n_lines):
        for ci in range(n_cells):
            for d in (range(1, 7) if full else B.cell_dots(int(rng.integers(1, 64)))):
                col, row = (d - 1) // 3, (d - 1) % 3
                pts.append((ci * CP + col * DP, li * LP + row * DP))
                labels.append((li, ci, d))
    return np.array(pts, float), np.array(labels)


def photographed(xy, tilt=0.25, bow_mm=3.0, seed=1):
    """A sheet seen at an angle (a homography with a 15 deg-like keystone) and curled: every line
    bows by `bow_mm` over its length (a parabola across the page), and a little noise."""
    rng = np.random.default_rng(seed)
    x, y = xy[:, 0], xy[:, 1]
    w, h = np.ptp(x), np.ptp(y)
    t = (x - x.mean()) / (w / 2)
    y = y + bow_mm * (1 - t ** 2)  # the middle of each line lies bow_mm further down than its ends
    H = np.array([[1.0, 0.08, 5.0], [0.03, 1.0, 3.0], [tilt / w * 0.5, tilt / h * 0.3, 1.0]])
    p = np.column_stack([x, y, np.ones(len(x))]) @ H.T
    return p[:, :2] / p[:, 2:3] + rng.normal(0, 0.03, (len(x), 2))


def labels_agree(out, labels):
    got = out[["line", "cell", "dot"]].to_numpy()
    ok = got[:, 0] >= 0
    off = np.median(got[ok, :2] - labels[ok, :2], 0).astype(int)
    right = (ok & (got[:, 0] - labels[:, 0] == off[0]) & (got[:, 1] - labels[:, 1] == off[1])
             & (got[:, 2] == labels[:, 2]))
    return right.mean()


def test_a_curled_page_seen_at_an_angle_is_read_whole():
    xy, labels = page()
    p = photographed(xy)
    out, fit = fit_lattice(p)
    assert labels_agree(out, labels) == 1.0
    assert fit.model.startswith("homography")
    # the rigid lattice alone (stages 1-4 on the whole sheet) does not hold here
    from braillecheck.lattice.fit import rigid_labels
    from braillecheck.lattice.model import LatticePrior

    assert rigid_labels(p, LatticePrior())["quality"] < 0.9


def test_a_bowed_line_is_reported_as_bowed():
    xy, labels = page(n_lines=6)
    x = xy[:, 0]
    t = (x - x.mean()) / (np.ptp(x) / 2)
    bent = xy.copy()
    # line 3 bows by 0.7 mm against its straight neighbours (a whole curled page bows together and
    # is followed much further: test_a_curled_page_seen_at_an_angle_is_read_whole)
    bent[:, 1] += np.where(labels[:, 0] == 3, 0.7 * (1 - t ** 2), 0.0)
    out, fit = fit_lattice(bent)
    assert labels_agree(out, labels) == 1.0
    lines = {d["line"]: d for d in fit.lines}
    assert abs(lines[3]["bow_mm"] - 0.7) < 0.05, lines[3]
    assert all(abs(lines[k]["bow_mm"]) < 0.05 for k in lines if k != 3)
    assert abs(lines[2]["pitch_to_next_mm"] - (LP + 0.7)) < 0.1  # at the middle of both spans


def test_shifted_line_and_shifted_cells_are_measured_not_refused():
    # one line shifted by 0.8 mm down the page, and on another line the cells from cell 13 on
    # shifted by 0.9 mm along it: both are placed, and their positions deviate where they are
    xy, labels = page(n_lines=8)
    xy = xy.copy()
    xy[labels[:, 0] == 4, 1] += 0.8
    moved = (labels[:, 0] == 6) & (labels[:, 1] >= 13)
    xy[moved, 0] += 0.9
    out, fit = fit_lattice(xy)
    assert labels_agree(out, labels) >= 0.998  # the rest unplaced, none placed wrongly:
    got = out[["line", "cell", "dot"]].to_numpy()
    assert ((got == labels).all(1) | (got[:, 0] == -1)).all()
    dev = out["deviation_mm"].to_numpy()
    placed = got[:, 0] >= 0
    assert np.all(np.abs(dev[(labels[:, 0] == 4) & placed] - 0.8) < 0.1)
    assert np.all(np.abs(dev[moved & placed] - 0.9) < 0.1)
    others = (labels[:, 0] != 4) & ~moved & placed
    assert np.percentile(dev[others], 99) < 0.05
    line4 = next(d for d in fit.lines if d["line"] == 4)
    assert abs(line4["offset_mm"] - 0.8) < 0.05
    assert abs(next(d for d in fit.lines if d["line"] == 3)["pitch_to_next_mm"] - (LP + 0.8)) < 0.05


def test_the_part_that_reads_is_reported_and_the_rest_has_a_reason():
    # the bottom third of the page lost (nothing detected) and stains scattered there instead
    xy, labels = page()
    keep = labels[:, 0] < 8
    rng = np.random.default_rng(5)
    stains = np.column_stack([rng.uniform(0, 160, 40), rng.uniform(85, 120, 40)])
    out, fit = fit_lattice(np.vstack([xy[keep], stains]))
    assert labels_agree(out.iloc[:keep.sum()], labels[keep]) == 1.0
    s = out.iloc[keep.sum():]
    placed = (s["line"] >= 0).sum()
    assert placed <= 2, s[s["line"] >= 0]  # a stain may sit on a site by chance
    assert set(s.loc[s["line"] < 0, "reason"]) <= {"off_lattice", "isolated", "stray", "occupied", "no_row"}
    assert (s.loc[s["line"] < 0, "reason"] != "").all()
    assert (out.iloc[:keep.sum()]["reason"] == "").all()


def test_no_braille_at_all_is_refused_and_says_so():
    rng = np.random.default_rng(3)
    with pytest.raises(InspectionFailed, match="braille lattice"):
        fit_lattice(rng.uniform(0, 200, (300, 2)))


def text_page(text):
    """Dots (mm) of BRF text on the ideal lattice."""
    pts = []
    for li, cells in enumerate(B.parse_brf(text)[0]):
        for ci, c in enumerate(cells):
            for d in B.cell_dots(int(c)):
                pts.append((ci * CP + (d - 1) // 3 * DP, li * LP + (d - 1) % 3 * DP))
    return np.array(pts, float)


def test_an_upside_down_curled_page_is_turned_and_an_upright_one_is_not():
    from braillecheck.synth import DEFAULT_BACK_TEXT, DEFAULT_TEXT

    # braille text: the top row used more than the bottom row; lines start together, end raggedly
    p = photographed(text_page(DEFAULT_TEXT + DEFAULT_BACK_TEXT), bow_mm=2.0)
    _, _, _, turned, _ = fit_oriented(p)
    assert turned == 0
    _, _, _, turned, how = fit_oriented(-p)
    assert turned == 180, how


def test_a_short_page_of_full_lines_turned_round_is_turned_back():
    """The bundled English sheet: seven lines, nearly all full, so they start and end as raggedly (first cells'
    spread 0.76, last cells' 0.82) and the margins cannot tell up from down; its top row holds 1.43 times the bottom
    row's dots. Turned round (or a quarter turn the wrong way), the margins' coin flip vetoed the rows and it was read
    upside down and passed (a new user, session 18)."""
    text = (Path(__file__).resolve().parents[1] / "sample_data" / "sheet-clean.brf").read_text()
    p = photographed(text_page(text), bow_mm=0.0)
    _, _, _, turned, _ = fit_oriented(p)
    assert turned == 0
    _, _, _, turned, how = fit_oriented(-p)
    assert turned == 180, how
    # the photo's reading turned round: its margins tipped to 'start together' by a hair (a dot missed at a line's
    # end), its rows 98 and 140 dots: read as it lay. The rows decide where the margins do not
    from braillecheck.lattice.orientation import upside_down

    first, last = [0, 0, 0, 0, 0, 0, 1], [19, 20, 19, 20, 20, 19, 20]
    rows = []
    for line, (a, b) in enumerate(zip(first, last)):
        rows += [(line, a, 1), (line, b, 3)]
    table = pd.DataFrame(rows, columns=["line", "cell", "dot"])
    table = pd.concat([table, pd.DataFrame({"line": 0, "cell": 5, "dot": [1] * (98 - 7) + [3] * (140 - 7)})])
    flip, how = upside_down(table)
    assert flip and "top row 98 dots, bottom row 140; lines start and end as raggedly" == how, how


@pytest.mark.slow
def test_px_per_mm_auto_reads_an_angled_handheld_photo_and_says_pitches_were_not_measured():
    from braillecheck import scenes as SC
    from braillecheck.pipeline import Inspector

    cond = SC.NOMINAL.replace(name="handheld_tilt15", **dict(SC.HANDHELD, tilt_deg=(12.0, 9.0)))
    scene = SC.render_condition(cond, seed=7)
    res = Inspector(px_per_mm="auto").inspect(scene.image, name="sheet")
    ev = SC.evaluate(scene, res)
    assert ev["cells_ok"] >= 0.99 * ev["n_cells"], ev
    assert res.summary["scale"]["mode"] == "auto" and res.summary["scale"]["absolute_pitches_measured"] is False
    assert abs(res.summary["scale"]["px_per_mm"] - scene.truth["px_per_mm"]) < 0.1 * scene.truth["px_per_mm"]
    assert any("absolute pitches were NOT measured" in n for n in res.summary["notes"])
    assert res.summary["orientation"]["recto"]["rotation_deg"] == 0


@pytest.mark.slow
def test_px_per_mm_auto_reads_an_upside_down_curled_handheld_photo():
    from braillecheck import scenes as SC
    from braillecheck.pipeline import Inspector

    # seed 1 was refused while a bump's own side lobes (0.64 of its response on this soft-lit
    # photo) made it unusable for the dot templates: the paper texture's then turned the light round
    cond = SC.NOMINAL.replace(name="handheld_tilt15_curl_upside_down",
                              **dict(SC.HANDHELD, tilt_deg=(12.0, 9.0), curl_radius_mm=160.0, rotation_deg=180.0))
    scene = SC.render_condition(cond, seed=1)
    res = Inspector(px_per_mm="auto").inspect(scene.image, name="sheet")
    ev = SC.evaluate(scene, res)
    assert ev["cells_ok"] >= 0.99 * ev["n_cells"], ev
    assert ev["recall"] >= 0.99 and ev["precision"] >= 0.99, ev
    assert res.summary["orientation"]["recto"]["rotation_deg"] == 180


@pytest.mark.slow
@pytest.mark.parametrize("dark", ["left", "right"])
def test_px_per_mm_auto_reads_the_darker_side_of_a_photo_under_uneven_light(dark):
    # a new user's photo of the bundled sheet under a 2:1 light ramp: the scale search looks at the bright
    # region only, and the warped view was the dots found there with 15 mm round them: 285 of the 362 dots,
    # the darker side's cells never looked at, and PASS
    from pathlib import Path

    import cv2

    from braillecheck.dots import DotOptions
    from braillecheck.pipeline import Inspector

    img = cv2.imread(str(Path(__file__).resolve().parents[1] / "sample_data" / "sheet-clean.jpg"),
                     cv2.IMREAD_GRAYSCALE).astype(np.float32)
    ramp = np.linspace(0.5, 1.0, img.shape[1], dtype=np.float32)
    img = np.clip(img * (ramp if dark == "left" else ramp[::-1])[None, :], 0, 255).astype(np.uint8)
    res = Inspector(px_per_mm="auto", dot_options=DotOptions(light="top")).inspect(img, name="sheet")
    assert len(res.dots) == 362 and (res.dots["line"] >= 0).all()  # every dot of the sheet, on the lattice
    assert res.summary["counts"]["lines"] == 7 and res.summary["counts"]["cells"] == 120


def test_a_block_of_text_far_below_the_rest_is_read_on_its_own_lattice():
    # the last two lines 46.3 mm further down than the line pitch puts them and 3 % wider (a stain
    # between; embossed apart): beyond every wave's reach, and the page homography's sites are off
    # by more than its snap tolerance there; the block is read on its own rows and cells
    xy, labels = page(n_lines=8)
    far = labels[:, 0] >= 6
    xy = xy.copy()
    xy[far, 1] += 46.3
    xy[far, 0] = xy[far, 0].mean() + 1.03 * (xy[far, 0] - xy[far, 0].mean())
    out, fit = fit_lattice(xy)
    assert labels_agree(out[~far], labels[~far]) == 1.0
    assert labels_agree(out[far], labels[far]) == 1.0  # its own line offset: a guess across the gap
    assert (out.loc[far, "reason"] == "").all()


@pytest.mark.parametrize("quarter_turns", [1, 3])
def test_a_page_turned_by_90_deg_is_read_turned_and_the_shortcut_holds_upright(quarter_turns):
    """The turned reading is skipped only where a central patch reads far worse turned
    (orientation.turned_cannot_win); a page lying turned still gets it, and either way the
    answer is the one with both readings fitted in full."""
    from braillecheck.geometry import rotation_2d
    from braillecheck.lattice import orientation as O

    xy, labels = page(seed=1)
    p = xy @ rotation_2d(np.radians(1.5)).T + np.random.default_rng(1).normal(0, 0.03, xy.shape)
    keep = O.turned_cannot_win
    for pts, skipped, want in ((p, True, (0,)), (O.quarter_turn(p, -quarter_turns), False, (90, 270))):
        assert O.turned_cannot_win(pts, None) is skipped
        out, fit, _, deg, how = fit_oriented(pts)
        assert deg in want, how
        try:  # the full decision, with the shortcut off
            O.turned_cannot_win = lambda *a: False
            out_full, fit_full, _, deg_full, _ = fit_oriented(pts)
        finally:
            O.turned_cannot_win = keep
        assert deg_full == deg and fit_full.quality == fit.quality and out_full.equals(out)
        if deg == 0:
            assert labels_agree(out, labels) > 0.99


def test_a_lean_refit_from_the_first_labels_places_the_dots_as_a_whole_fit_does():
    """The centres' lean taken off moves the dots by hundredths of a mm: the lattice fitted again from the first
    fit's labels (the pipeline's refit, lattice.orientation.refit_oriented) places every dot where a whole fit
    of the moved dots does, with its pitches within 1e-3 mm, the deviations within 0.05 mm (median 0.02: the
    bent lattice's sites are at the seed's pitches, and a whole fit's seed on the moved dots has its own, here
    0.02-0.03 mm off the first's), and turned as the first fit had it (a page turned by 90 deg too)."""
    from braillecheck.lattice.orientation import quarter_turn, refit_oriented

    xy, labels = page(seed=4)
    rng = np.random.default_rng(9)
    for turns in (0, 1):
        p = quarter_turn(photographed(xy, seed=5), -turns)
        first = fit_oriented(p)
        assert first[3] == 90 * turns
        moved = p + rng.normal(0, 0.02, p.shape) + [0.03, -0.01]  # a lean of 0.03 mm and its scatter
        out, fit, turned_xy, turned_deg, _ = refit_oriented(moved, first)
        whole, whole_fit, _, _, _ = fit_oriented(moved)
        assert turned_deg == 90 * turns
        assert labels_agree(out, labels) == 1.0
        assert (out[["line", "cell", "dot"]].to_numpy() == whole[["line", "cell", "dot"]].to_numpy()).all()
        for k in ("dot_pitch_h_mm", "dot_pitch_v_mm", "cell_pitch_mm", "line_pitch_mm"):
            assert abs(getattr(fit, k) - getattr(whole_fit, k)) < 1e-3
        moved_by = np.abs(out["deviation_mm"].to_numpy() - whole["deviation_mm"].to_numpy())
        assert np.nanmax(moved_by) < 0.05 and np.nanmedian(moved_by) < 0.02
        assert np.allclose(turned_xy, quarter_turn(moved, turns))
