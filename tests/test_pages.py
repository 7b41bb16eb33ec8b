"""A second sheet or page in the view, and text cut by the image's edge (session 20's sweep: both PASSed without a
word). The truth is the rendered pages' own dots and the crop."""

import cv2
import numpy as np
import pandas as pd
import pytest

from braillecheck import synth as S
from braillecheck.batch import _edge_lines
from braillecheck.dots import DotOptions
from braillecheck.dots.sheet import find_sheet
from braillecheck.pipeline import Inspector

DPI = 200
S_PX = DPI / 25.4


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    d = tmp_path_factory.mktemp("pages")
    t1 = S.render_scanner_sheet(d, "p1", S.SheetSpec(pages_text=S.DEFAULT_TEXT, rotation_deg=0.5), dpi=DPI, seed=1)
    t2 = S.render_scanner_sheet(d, "p2", S.SheetSpec(pages_text=S.DEFAULT_BACK_TEXT, rotation_deg=2.5), dpi=DPI,
                                seed=2)
    return d, t1, t2, cv2.imread(str(d / "p1.png"), 0), cv2.imread(str(d / "p2.png"), 0)


def _two_on_a_lid(a, b, lid, gap_mm=8.0):
    """Two scanned pages side by side on the lid (`lid`: its grey), the second 3 mm lower."""
    gap, dy, o = int(gap_mm * S_PX), int(3 * S_PX), int(5 * S_PX)
    img = np.full((max(a.shape[0], b.shape[0] + dy) + 2 * o, a.shape[1] + gap + b.shape[1] + 2 * o), lid, np.uint8)
    img[o:o + a.shape[0], o:o + a.shape[1]] = a
    img[o + dy:o + dy + b.shape[0], o + a.shape[1] + gap:o + a.shape[1] + gap + b.shape[1]] = b
    return img


def _spread(a, b):
    """A book's two facing pages touching at the gutter (its shadow 12 mm wide, 45 % at the fold), a dark surround."""
    o = int(8 * S_PX)
    h = max(a.shape[0], b.shape[0])
    img = np.full((h + 2 * o, a.shape[1] + b.shape[1] + 2 * o), 40, np.float32)
    img[o:o + a.shape[0], o:o + a.shape[1]] = a
    img[o:o + b.shape[0], o + a.shape[1]:o + a.shape[1] + b.shape[1]] = b
    x = np.arange(img.shape[1])
    img[o:o + h] *= (1 - 0.55 * np.exp(-0.5 * ((x - o - a.shape[1]) / (4 * S_PX)) ** 2))[None, :]
    return np.clip(img, 0, 255).astype(np.uint8)


def _finder(img):
    return find_sheet(img / 255.0, np.ones(img.shape, bool), S_PX)


@pytest.mark.parametrize("scene", ["dark_lid", "spread"])
def test_a_second_page_in_view_is_said(pages, scene):
    _, _, _, a, b = pages
    img = _two_on_a_lid(a, b, 40) if scene == "dark_lid" else _spread(a, b)
    found = _finder(img)
    # the sheet found is one page; the other page's paper (its area between the finder's edge bands) is said
    page_mm2 = b.size / S_PX ** 2
    assert found.share < 0.6
    assert "a second sheet or page with braille" in found.second and "one sheet at a time" in found.second
    assert 0.6 * page_mm2 <= found.second_mm2 <= 1.05 * page_mm2
    assert found.info()["second"] == found.second


def test_one_page_on_a_dark_lid_is_not_said_as_two(pages):
    _, _, _, a, _ = pages
    o = int(5 * S_PX)
    img = np.full((a.shape[0] + 2 * o, a.shape[1] + 2 * o), 40, np.uint8)
    img[o:-o, o:-o] = a
    found = _finder(img)
    assert found.found and not found.second and "second" not in found.info()
    assert not _finder(a).second  # the page filling the scan


def test_the_second_page_is_warned_by_the_inspection(pages):
    d, t1, t2, a, b = pages
    path = d / "two_dark.png"
    cv2.imwrite(str(path), _two_on_a_lid(a, b, 40))
    res = Inspector(dpi=DPI, dot_options=DotOptions(light="top")).inspect(path)
    read = int((res.dots["line"] >= 0).sum())
    assert read in (len(t1["dots"]), len(t2["dots"]))  # one page, read whole (on main: PASS, no word of the other)
    assert any(w.startswith("a second sheet or page with braille") for w in res.summary["warnings"])
    assert res.summary["detection"]["sheet"]["second_mm2"] > 0.6 * min(a.size, b.size) / S_PX ** 2


@pytest.fixture(scope="module")
def cut_page(tmp_path_factory):
    d = tmp_path_factory.mktemp("cut")
    t = S.render_scanner_sheet(d, "page", S.SheetSpec(pages_text=S.DEFAULT_TEXT), dpi=DPI, seed=3)
    return d, pd.DataFrame(t["dots"]), cv2.imread(str(d / "page.png"), 0)


# (the image's side: the cell beyond each line's last one read, against the places between the lines as near the
# side, where a scan's shaded rim shows as much: DSBI math+4, math+6; session 21)
# (session 22: "right_gap", in the gap between cells 13 and 14, cell 14's first column 0.5 mm beyond the side: no cut
# dot shows, the lines end together there: PASSed unsaid on main; "bottom_low", 3.2 mm below line 4's top row, the
# rest of the line beyond: said on main too on this page, a guard of the short last line's probe)
@pytest.mark.parametrize("edge", ["bottom", "bottom_low", "right", "right_close", "right_gap"])
def test_text_cut_by_the_image_edge_is_said(cut_page, edge):
    d, truth, g = cut_page
    if edge == "bottom":  # through line 4's second dot row
        img = g[:int(round(truth.loc[(truth["line"] == 3) & (truth["dot"] == 2), "y_px"].median()))]
    elif edge == "bottom_low":
        img = g[:int(round(truth.loc[(truth["line"] == 3) & (truth["dot"] == 1), "y_px"].median() + 3.2 * S_PX))]
    elif edge == "right_gap":
        img = g[:, :int(truth.loc[truth["cell"] == 14, "x_px"].min() - 0.5 * S_PX)]
    else:  # through cell 14's second column (its first 3.2 mm inside), or 1.25 mm past its first (main: PASS, unsaid)
        img = g[:, :int(truth.loc[truth["cell"] == 14, "x_px"].min() + (3.2 if edge == "right" else 1.25) * S_PX)]
    path = d / f"cut_{edge}.png"
    cv2.imwrite(str(path), img)
    res = Inspector(dpi=DPI, dot_options=DotOptions(light="top")).inspect(path)
    h, w = img.shape
    # the truth: the lines (0-based as summary.json's, the top line is the first read) with dots beyond the image's
    # edge or within a dot's
    # diameter of it (not found whole) where the cell before lies wholly inside (the text runs up to the edge; a line
    # whose last cell before it is a space is not told from one that ends there)
    r = S_PX * 1.5
    beyond = (truth["x_px"] > w - r) | (truth["y_px"] > h - r)
    runs = [line for line, g in truth.groupby("line") if beyond[g.index].any()
            and g.loc[~beyond[g.index], "cell"].max() >= g.loc[beyond[g.index], "cell"].min() - 1]
    cut = res.summary["detection"]["edge_cut"]["recto"]
    said = [x for x in res.summary["warnings"] if x.startswith("the braille runs to the image's edge")]
    assert len(said) == 1 and "not inspected" in said[0] and "--expect" in said[0]
    read = sorted(res.dots.loc[res.dots["line"] >= 0, "line"].unique())
    listed = set(cut["lines"]) | set(cut["may_continue"])
    if edge.startswith("right"):
        # every line said cut is cut, and most of the cut ones are listed, cut or that may continue (on main: none,
        # no warning) (a line whose cell at the edge is a space, its text on beyond it, may continue: the lines end
        # together there; cut in the gap between two cells, no cut dot shows: they may continue)
        on_beyond = [line for line, g in truth.groupby("line") if beyond[g.index].any()]
        assert set(cut["lines"]) <= set(on_beyond) and len(listed) >= 0.6 * len(runs) and len(runs) >= 4
        assert not cut["after"] and not cut["before"]
    else:  # line 4 is read in part (its top row: it runs on beyond the edge) or not at all (the line after the last)
        assert (cut["lines"] == [3] and read[-1] == 3) or (cut["after"] and not cut["lines"] and read[-1] == 2)
    # braille seen cut is not inspected: the sheet is not passed (review 23: a glare's was incomplete, a cut one PASS)
    if cut["lines"] or cut["after"]:
        assert res.summary["verdict"] == "incomplete" and not res.passed
        assert res.summary["incomplete"]["causes"] == ["edge"]
        where = res.summary["incomplete"]["edge"]["recto"]["edges"]
        assert where == ["right" if edge.startswith("right") else "bottom"]
        assert "text runs beyond the image's edge" in _edge_lines(res.summary)
        assert "so the sheet is not passed (verdict 'incomplete'" in said[0]
    else:  # (only lines that may continue: a warning, the verdict as read)
        assert res.summary["verdict"] == "pass" and cut["may_continue"]
        assert "may continue beyond the image's edge" in _edge_lines(res.summary)


def test_a_whole_page_is_not_said_cut(cut_page):
    d, _, g = cut_page
    res = Inspector(dpi=DPI, dot_options=DotOptions(light="top")).inspect(d / "page.png")
    assert "edge_cut" not in res.summary["detection"]
    assert not any("image's edge" in x for x in res.summary["warnings"]) and _edge_lines(res.summary) == ""
    assert res.summary["verdict"] == "pass" and "incomplete" not in res.summary
    assert res.summary["counts"]["unread_sites"] == 0  # (new user 24: absent on a PASS, present when incomplete)


@pytest.fixture(scope="module")
def wide_page(tmp_path_factory):
    d = tmp_path_factory.mktemp("wide")
    line = "ABCDEFGHIJ" * 5
    S.render_scanner_sheet(d, "wide", S.SheetSpec(pages_text="\n".join([line[i:i + 40] for i in range(8)]) + "\n"),
                           dpi=DPI)
    return d, cv2.imread(str(d / "wide.png"), 0)


# session 21's new user: a page of 8 lines of 40 cells, wider than the bed, cut at 144 mm (in the gap before a cell on
# every line: 435 of 800 dots read) and below its 5th line's top row (55 mm: one dot of line 5 read): both PASSed unsaid
@pytest.mark.parametrize("cut", ["right_144", "bottom_55"])
def test_a_page_wider_than_the_bed_is_said_cut(wide_page, cut):
    d, g = wide_page
    mm = int(cut.split("_")[1])
    img = g[:, :int(mm / 25.4 * DPI)] if cut.startswith("right") else g[:int(mm / 25.4 * DPI)]
    path = d / f"{cut}.png"
    cv2.imwrite(str(path), img)
    res = Inspector(dpi=DPI, dot_options=DotOptions(light="top")).inspect(path)
    said = res.summary["detection"]["edge_cut"]["recto"]
    read = sorted(res.dots.loc[res.dots["line"] >= 0, "line"].unique())
    if cut.startswith("right"):  # every line runs on beyond the side (cut in the gap between two cells: they may)
        assert sorted(said["lines"] + said["may_continue"]) == list(range(8)) and read == list(range(8))
    else:  # line 5, read in part, runs on beyond the bottom
        assert said["lines"] == [read[-1]] or said["after"]
        assert "text runs beyond the image's edge" in _edge_lines(res.summary)
        assert res.summary["verdict"] == "incomplete"


# session 22's review (M1): a clean scan cropped 3-3.6 mm left of its first column was said cut ("lines 2-7 continue
# beyond it"): a page's lines begin together at its margin, so lines that start together near the side are no cut;
# a whole dot within the scan's 2.5 mm margin was left unread unsaid (cropped 1.5-2.5 mm left: 5-9 of 362 dots)
@pytest.mark.parametrize("margin_mm", [1.5, 2.5, 3.0, 3.6])
def test_a_scan_cropped_close_left_of_its_text(cut_page, margin_mm):
    d, truth, g = cut_page
    x0 = int(round(truth["x_px"].min() - margin_mm * S_PX))
    path = d / f"left_{margin_mm}.png"
    cv2.imwrite(str(path), g[:, x0:])
    res = Inspector(dpi=DPI, dot_options=DotOptions(light="top")).inspect(path)
    read = int((res.dots["line"] >= 0).sum())
    cut = (res.summary["detection"].get("edge_cut") or {}).get("recto")
    if read == len(truth):  # every dot read: nothing cut, nothing said (main: "lines 2-7 continue beyond it")
        assert cut is None
        assert not any("image's edge" in w for w in res.summary["warnings"])
        return
    # the dots the margin kept from the search are said, as many as the truth's unread ones (main: no count; the lines
    # said to continue beyond the side, which they do not)
    n = len(truth) - read
    assert cut["margin"]["dots"] == n and cut["margin"]["edges"] == ["left"]
    said = [w for w in res.summary["warnings"] if w.startswith("the braille runs to the image's edge")]
    # (at least: a crop through the text leaves as few in the margin, the rest beyond the edge: review 23, DSBI M+1
    # cut at 40 %, "3 dots" of 72 beyond it)
    assert len(said) == 1 and f"at least {n} whole dot{'s' if n > 1 else ''} within the scan's 2.5 mm margin at its " \
        "left" in said[0] and "3 mm or more of paper round the text" in said[0]
    assert set(cut["lines"]) <= {6}  # (line 7's first cell lies within a dot's diameter of the side at 1.5 mm)
    # (and the PASS / FAIL line says them: not "text runs beyond the image's edge" without a line beyond it)
    assert _edge_lines(res.summary) == (f"at least {n} dot{'s' if n > 1 else ''} within the scan's margin not read "
                                        "(the text may continue beyond it)" if not cut["lines"] else
                                        "text runs beyond the image's edge (line 7)")
    if not cut["lines"]:  # (the page's bed is no question: the dots lie inside the image)
        assert "scanner bed" not in said[0] and "scanner's bed" not in said[0]
    # dots not read are braille not inspected: incomplete, as a glare's (review 23: PASS, exit 0)
    assert res.summary["verdict"] == "incomplete" and res.summary["incomplete"]["causes"] == ["edge"]
    assert res.summary["incomplete"]["edge"]["recto"]["margin_dots"] == n


@pytest.fixture(scope="module")
def prose_page(tmp_path_factory):
    """Session 22's new user's page (H1): 10 lines of 27-30 cells of words with spaces between them, wider than the
    bed, turned 0.5 deg."""
    import random

    rng = random.Random(5)
    lines = []
    for _ in range(10):
        words, n = [], 0
        while n < 28:
            w = "".join(rng.choice("ABCDEFGHIJKLMNOPQRSTUVWXYZ") for _ in range(rng.randint(2, 6)))
            words.append(w)
            n += len(w) + 1
        lines.append(" ".join(words)[:30].rstrip())
    d = tmp_path_factory.mktemp("prose")
    t = S.render_scanner_sheet(d, "page", S.SheetSpec(pages_text="\n".join(lines) + "\n", rotation_deg=0.5), dpi=DPI,
                               seed=7)
    return d, pd.DataFrame(t["dots"]), cv2.imread(str(d / "page.png"), 0)


# session 22's new user (H1): the prose page cut down its right side at 149-152 mm PASSed with 148 of 748 dots unread
# and no word (its lines end raggedly: 6 of 10 reach the side, 4 end a word space before it; the rule wanted 80 % of
# them together); cut at its left (the right 150 mm kept) it was said
@pytest.mark.parametrize("cut_mm", [149, 150, 152, -144])
def test_a_prose_page_cut_at_its_side_raggedly_is_said(prose_page, cut_mm):
    d, truth, g = prose_page
    w = int(round(abs(cut_mm) / 25.4 * DPI))
    x0 = 0 if cut_mm > 0 else g.shape[1] - w
    path = d / f"cut_{cut_mm}.png"
    cv2.imwrite(str(path), g[:, x0:x0 + w])
    res = Inspector(dpi=DPI, dot_options=DotOptions(light="top")).inspect(path)
    cut = res.summary["detection"]["edge_cut"]["recto"]
    beyond = truth[(truth["x_px"] - x0 < 0.75 * S_PX) | (truth["x_px"] - x0 > w - 0.75 * S_PX)]
    assert len(beyond) > 100 and beyond["line"].nunique() == 10
    # every line runs on beyond the side (main: none said, or a subset): cut, or that may continue
    assert sorted(cut["lines"] + cut["may_continue"]) == list(range(10))
    side = cut["sides"][0]
    assert side["edge"] == ("right" if cut_mm > 0 else "left") and side["of"] == 10 and side["lines"] >= 6
    said = [x for x in res.summary["warnings"] if x.startswith("the braille runs to the image's edge")]
    assert len(said) == 1 and f"{side['lines']} of 10 lines end within" in said[0]
    assert not cut["may_continue"] or "or the scan may have cut it" in said[0]


def test_a_photo_cut_by_the_frame_lists_only_the_lines_seen_cut():
    """Review 23: the capture matrix's cut_by_edge (a camera's photo, the sheet's right side past the frame; seed 101,
    truth: lines 1-3 from 0 have dots beyond it) was said "lines 1-7 continue beyond it" (the side rule's lines, 4 of
    them wholly in the frame), with a scan's words. The lines seen cut are listed apart from those that may continue.
    Review 24: the seen-cut list is checked against the truth's lines whose cut dot shows in the frame (line 3's
    dots lie wholly past it, its last cell inside: it may continue, as lines 5-6 that end there); new user 24:
    summary.json's lines count from 0 as dots.csv and the truth do, the warning's from 1."""
    from braillecheck import scenes as SC

    sc = SC.render_condition(SC.condition_by_name("cut_by_edge"), seed=101)
    t = pd.DataFrame(sc.truth["dots"])
    truth = {int(v) for v in t.loc[~t["in_frame"], "line"].unique()}
    r_px = 0.75 * t["scale_px_per_mm"]  # (a dot's disc partly in the frame: its cut shows)
    h, w = sc.image.shape[:2]
    shows = ~t["in_frame"] & (t["x_px"] - r_px < w) & (t["y_px"] - r_px < h) & (t["x_px"] + r_px > 0) & (
        t["y_px"] + r_px > 0)
    seen = {int(v) for v in t.loc[shows, "line"].unique()}
    assert seen == {1, 2} and truth == {1, 2, 3}
    res = SC.inspector_for(sc).inspect(sc.image, name="sheet")
    cut = res.summary["detection"]["edge_cut"]["recto"]
    assert cut["lines"] == sorted(seen), (cut, seen)  # (main: [2, 3], from 1)
    assert truth <= set(cut["lines"]) | set(cut["may_continue"]) and 0 not in cut["lines"]
    assert res.summary["incomplete"]["edge"]["recto"]["lines"] == cut["lines"]
    assert cut["edges"] == ["right"] and res.summary["verdict"] == "incomplete"
    said = [w for w in res.summary["warnings"] if w.startswith("the braille runs to the image's edge")]
    assert len(said) == 1 and "may continue beyond it" in said[0] and "photograph the whole sheet" in said[0]
    assert "lines 2-3 run on beyond it" in said[0], said[0]  # (people's lines, from 1)
    assert "scan" not in said[0].replace("--expect", ""), said[0]  # (a camera's photo has no scan)


def test_an_empty_site_just_past_the_frame_is_no_cut():
    """Session 24's note: capture_random's tuning seed 23 (upside down, every true dot in the frame) was incomplete,
    cause edge: line 6's first cell has its empty dot-3 site 1.9 px past the frame's side (a dot's radius 10.6 px),
    taken for a cut cell. Part of its disc shows: no dot's shading there, no cut."""
    from braillecheck import scenes as SC

    cond = SC.Condition(name="random_23", width_px=2400, height_px=1800, share=0.804, place="cut",
                        rotation_deg=197.41, tilt_deg=(-4.06, -5.85), k1=-0.145, f_rel=1.1, background="mat",
                        light_azimuth_deg=79.6, light_elevation_deg=23.0, ambient=0.3, gradient=1.04, vignetting=0.3,
                        blur_px=0.6, noise=3.01, jpeg=88, tint="pink", fibres=0.048, texture=0.029,
                        text="  ,BRAILLE ,QUALITY\n,A SAMPLE SHEET = MEA\nSUR+ DOT1 CELL & L9E\nPITCH$ 9 MILLIMETRES4\n"
                             "#ABC #DEF #GHI ,XYZ\n=(_?W]#Y)=%[$+X!&;:4\n,EMBOSS] BY A TE/ PR\n")
    sc = SC.render_condition(cond, seed=23)
    assert all(d["in_frame"] for d in sc.truth["dots"])
    res = SC.inspector_for(sc).inspect(sc.image, name="sheet")
    cut = (res.summary["detection"].get("edge_cut") or {}).get("recto") or {}
    assert not cut.get("lines") and res.summary["verdict"] == "pass", cut  # (main: lines [7], incomplete)
    assert "incomplete" not in res.summary and res.summary["counts"]["unread_sites"] == 0


def test_a_cut_scan_is_incomplete_through_the_batch_exit_code_and_report(cut_page, tmp_path, capsys):
    """Review 23 (6): a glare's unread sites made a sheet incomplete (exit 1), braille cut at the image's edge left it
    PASS (exit 0). A scan cut through cell 14's second column: state incomplete, exit 1, the line and the report say
    why; the whole page beside it passes. (The command's entry point in this process, as test_cli's: the real
    interpreter's exit codes and streams of `braillecheck inspect` are test_batch's and test_exit's subprocess tests;
    a process of its own here was ~1 s of imports more, #17.)"""
    import json
    from pathlib import Path
    from types import SimpleNamespace

    from braillecheck.cli import main

    d, truth, g = cut_page
    path = tmp_path / "cut.png"
    cv2.imwrite(str(path), g[:, :int(truth.loc[truth["cell"] == 14, "x_px"].min() + 3.2 * S_PX)])
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        main(["inspect", str(path), str(d / "page.png"), "--dpi", str(DPI), "--light", "top", "--out", str(out),
              "--report", str(tmp_path / "r.html")])
    streams = capsys.readouterr()
    done = SimpleNamespace(returncode=exc.value.code, stdout=streams.out, stderr=streams.err)
    assert done.returncode == 1, done.stderr
    states = {Path(r["path"]).name: r["state"] for r in json.loads((out / "batch.json").read_text())["sheets"]}
    assert states == {"cut.png": "incomplete", "page.png": "pass"}, states
    line = [x for x in done.stdout.splitlines() + done.stderr.splitlines() if x.startswith("INCOMPLETE")]
    assert line and "text runs beyond the image's edge (line" in line[0], done.stdout
    assert "INCOMPLETE (braille cut at the image&#x27;s edge)" in (tmp_path / "r.html").read_text() or \
        "INCOMPLETE (braille cut at the image's edge)" in (tmp_path / "r.html").read_text()


def test_the_reports_low_dots_count_lines_and_cells_from_1(monkeypatch):
    """The report's height section said summary.json's low dots' lines and cells from 0 ("line 0 cell 3"), the
    report's violation tables and findings from 1 (new user 24, 4: one rule for people's text)."""
    from braillecheck import height_plots
    from braillecheck.height_plots import report_section

    monkeypatch.setattr(height_plots, "height_map_png", lambda *a, **k: None)  # (the text alone)
    monkeypatch.setattr(height_plots, "height_hist_png", lambda *a, **k: None)
    dots = pd.DataFrame({"height_mm": [0.1]})
    sm = {"height": {"n": 1, "median_mm": 0.1, "min_mm": 0.1, "max_mm": 0.1, "low_limit_mm": 0.2,
                     "low_dots": [{"dot_id": 0, "line": 0, "cell": 3, "dot": 2, "height_mm": 0.1}]}}
    html = report_section({"dots": dots, "summary": sm})
    assert "line 1 cell 4 dot 2 (0.100 mm)" in html, html
