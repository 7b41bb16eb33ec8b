"""Findings: violations grouped into their causes, against synthetic truth and the bundled defects sheet
(issue 19, cases 5, 6, 7 and 9)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

REPO = Path(__file__).resolve().parents[1]
CAUSE = {"displaced_dot": "dot_displaced", "shifted_line": "line_shifted", "shifted_cells": "cells_shifted",
         "undersized_dot": "small_dot"}


def _text(page: str) -> str:
    """The report without its embedded images."""
    import re

    return re.sub(r"data:image/[a-z]+;base64,[A-Za-z0-9+/=]+", "", page)


def _check_findings(findings: pd.DataFrame, defects: list):
    """One finding per injected defect, at its place (1-based in findings), of the right size."""
    assert len(findings) == len(defects), findings[["cause", "line", "cell", "dot", "description"]]
    for d in defects:
        f = findings[findings["cause"] == CAUSE[d["kind"]]]
        assert len(f) == 1, (d, findings)
        f = f.iloc[0]
        assert f["line"] == d["line"] + 1, (d, f)
        if d["kind"] in ("displaced_dot", "undersized_dot"):
            assert (f["cell"], f["dot"]) == (d["cell"] + 1, d["dot"]), (d, f)
        if d["kind"] == "displaced_dot":
            assert abs(f["size_mm"] - np.hypot(d["dx_mm"], d["dy_mm"])) < 0.05
        if d["kind"] == "shifted_line":
            assert abs(f["size_mm"] - d["dy_mm"]) < 0.05 and "down" in f["description"]
        if d["kind"] == "shifted_cells":
            assert f["cell"] == d["cell"] + 1 and abs(f["size_mm"] - d["dx_mm"]) < 0.05
            assert f"cells {d['cell'] + 1}-" in f["description"]
        if d["kind"] == "undersized_dot":
            assert abs(f["value_mm"] - d["diameter_mm"]) < 0.1
    assert findings["violations"].sum() >= len(defects)


def test_four_injected_defects_are_four_findings_in_the_right_places(inspected):
    root, truth, results = inspected
    sheet = next(s for s in truth["sheets"] if s["name"] == "defects")
    res = results["defects"]
    _check_findings(res.findings, sheet["defects"])
    # every violation is explained by one of them
    from braillecheck.findings import find_findings

    f, explained = find_findings(res.dots, res.measurements, res.violations, res.summary)
    assert (explained > 0).all()
    assert results["clean"].findings.empty


@pytest.fixture(scope="module")
def bundled(tmp_path_factory, bundled_camera):
    """The bundled sample camera calibrated (conftest's bundled_camera, once a session), and both bundled sheets
    inspected and written."""
    from braillecheck.output import write_result
    from braillecheck.pipeline import Inspector

    tmp = tmp_path_factory.mktemp("bundled")
    shutil.copy(bundled_camera, tmp / "camera.yaml")
    ins = Inspector(calibration=tmp / "camera.yaml", expect=REPO / "sample_data" / "sheet-clean.brf")
    res = {n: ins.inspect(REPO / "sample_data" / f"sheet-{n}.jpg", name=n) for n in ("clean", "defects")}
    for n, r in res.items():
        write_result(r, tmp / n)
    return tmp, res


def test_bundled_truth_matches_the_bundled_images(bundled):
    # case 9: truth.json must describe the bundled images (it put the shifted cells on line 0)
    tmp, res = bundled
    truth = json.loads((REPO / "sample_data" / "truth.json").read_text())
    for s in truth["sheets"]:
        assert (REPO / "sample_data" / s["file"]).is_file(), s["file"]
    sheet = next(s for s in truth["sheets"] if s["name"] == "defects")
    got = res["defects"].dots
    want = pd.DataFrame(sheet["dots"])
    want = want[want["side"] == "recto"]
    m = got.merge(want, on=["line", "cell", "dot"], suffixes=("", "_t"))
    assert len(m) == len(want) == len(got)
    # each dot where truth puts it, relative to the sheet's first dot (the frames differ by a rigid motion)
    from conftest import rigid_fit

    resid, _ = rigid_fit(m[["x_mm", "y_mm"]].to_numpy(), m[["x_mm_t", "y_mm_t"]].to_numpy())
    err = np.sqrt((resid ** 2).sum(1))
    assert err.max() < 0.2 and np.median(err) < 0.02  # the line-0 truth was 0.45 mm off on 13 cells
    # and the truth's defects are the findings
    defects = [d for d in sheet["defects"]]
    f = res["defects"].findings
    _check_findings(f[~f["cause"].isin(["dot_missing", "dot_extra"])], defects)
    # the paper fills these views: the finder is unsure (no paper edge), which summary.json says, but with every
    # detection on the braille's lattice it is no warning (it was, on both sheets of the demo, in session 16)
    for r in res.values():
        assert "unsure" in r.summary["detection"]["sheet"]["unsure"]
        assert not [w for w in r.summary["warnings"] if "unsure" in w]


def test_findings_csv_and_expect_results_where_people_look(bundled):
    # case 5: --expect's missing dots drawn and listed without NaN rows; case 7: findings.csv
    tmp, res = bundled
    f = pd.read_csv(tmp / "defects" / "findings.csv")
    assert {"finding", "cause", "line", "cell", "dot", "size_mm", "description"} <= set(f.columns)
    assert (f["finding"] == np.arange(1, len(f) + 1)).all()
    # the defects sheet has the clean sheet's text: no missing dots there, but the job check ran
    assert res["defects"].summary["content"]["match"]
    from braillecheck.report import build_report

    page, _ = build_report([tmp / "clean", tmp / "defects"])
    page = _text(page)
    assert "NaN" not in page and "nan" not in page
    for r in f.itertuples():
        assert r.description in page.replace("&#x27;", "'")


def test_missing_dots_are_findings_drawn_on_the_overlay(bundled, tmp_path):
    # case 5: a dot the job has and the sheet lacks is a finding, drawn where the lattice puts it
    from braillecheck import braille
    from braillecheck.output import overlay_layout_image
    from braillecheck.pipeline import Inspector

    tmp, res = bundled
    page = [list(line) for line in braille.load_pages(REPO / "sample_data" / "sheet-clean.brf")[0]]
    c = next(i for i, v in enumerate(page[0]) if v and not v & 4)
    page[0][c] |= 4  # the job has dot 3 here, the sheet has not
    job = tmp_path / "job.txt"
    job.write_text(braille.page_to_unicode(page) + "\n")
    r = Inspector(calibration=tmp / "camera.yaml", expect=job).inspect(REPO / "sample_data" / "sheet-clean.jpg")
    miss = r.findings[r.findings["cause"] == "dot_missing"]
    assert len(miss) == 1, r.findings
    f = miss.iloc[0]
    assert (f["line"], f["dot"]) == (1, 3) and "dot missing: line 1" in f["description"]
    img, lay = overlay_layout_image(r)
    assert len(lay.missing_px) == 1
    # drawn where dot 3 of that cell is: two dot pitches below the cell's dot 1
    d = r.dots.set_index(["line", "cell", "dot"])
    key = (0, int(f["cell"]) - 1, 1)
    if key in d.index:
        one = r.dot_plane.loc[[int(d.loc[key, "dot_id"])]].to_numpy()
        x1, y1 = (r.rectifier.plane_to_rect_px(one)[0] + 0.5) * lay.scale - 0.5
        xm, ym = lay.missing_px[0]
        px_mm = r.rectifier.px_per_mm * lay.scale
        assert abs(xm - x1) < 0.3 * px_mm and abs((ym - y1) / px_mm - 5.0) < 0.3


def test_wrong_job_is_explained(bundled, tmp_path):
    from braillecheck.output import write_result
    from braillecheck.pipeline import Inspector
    from braillecheck.report import build_report

    tmp, res = bundled
    job = tmp_path / "other.txt"
    job.write_text("\u283f" * 30 + "\n" + "\u2809" * 30 + "\n")
    r = Inspector(calibration=tmp / "camera.yaml", expect=job).inspect(REPO / "sample_data" / "sheet-clean.jpg")
    assert list(r.findings["cause"]) == ["wrong_job"]
    assert "wrong job" in r.findings.iloc[0]["description"] and "%" in r.findings.iloc[0]["description"]
    write_result(r, tmp_path / "w")
    page, _ = build_report([tmp_path / "w"])
    page = _text(page)
    assert "Wrong job" in page
    assert "NaN" not in page and "nan" not in page


def test_overlay_labels_only_findings_without_overlap_and_frames_only_their_line(inspected):
    # case 6: labels only for findings, placed without overlap, 1-based; a shifted line frames its own dots
    from braillecheck.output import overlay_layout_image

    root, truth, results = inspected
    res = results["defects"]
    img, lay = overlay_layout_image(res)
    assert [n for n, *_ in lay.labels] == list(res.findings["finding"])
    boxes = [b for *_, b in lay.labels]
    for i, a in enumerate(boxes):
        assert 0 <= a[0] < a[2] < img.shape[1] and 0 <= a[1] < a[3] < img.shape[0]
        for b in boxes[i + 1:]:
            assert a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1], (a, b)
    line = res.findings[res.findings["cause"] == "line_shifted"].iloc[0]
    framed = lay.framed_ids[int(line["finding"])]
    d = res.dots.set_index("dot_id")
    assert set(d.loc[list(framed), "line"]) == {line["line"] - 1}
    assert framed == set(d.index[d["line"] == line["line"] - 1])
    label = next(t for n, t, _ in lay.labels if n == line["finding"])
    assert f"line {line['line']} shifted" in label


def test_overlay_stays_legible_on_a_real_page(shared_datasets):
    # case 6 on a real 200 dpi DSBI scan (about 2000 dots): one label per finding, none overlapping
    pages = sorted((shared_datasets / "dsbi-train").rglob("*.jpg"), key=lambda p: -p.stat().st_size)[:1] \
        if shared_datasets.exists() else []
    if not pages:
        pytest.skip("DSBI not available in ../shared/datasets")
    from braillecheck.output import overlay_layout_image
    from braillecheck.pipeline import Inspector

    res = Inspector(dpi=200, dot_options=None).inspect(pages[0])
    img, lay = overlay_layout_image(res)
    assert len(res.dots) > 1000
    assert len(lay.labels) <= len(res.findings) and len(lay.labels) >= min(len(res.findings), 20)
    # hundreds of findings: the MAX_FRAMED that explain most violations are framed, the rest counted
    from braillecheck.output import MAX_FRAMED

    assert len(lay.frames) == min(len(res.findings), MAX_FRAMED)
    assert lay.not_framed == max(0, len(res.findings) - MAX_FRAMED)
    if lay.not_framed:
        least = res.findings.set_index("finding").loc[list(lay.frames), "violations"].min()
        assert (res.findings.loc[~res.findings["finding"].isin(list(lay.frames)), "violations"] <= least).all()
    # the crops show the findings the overlay frames, not the first ones in the table
    from braillecheck.output import finding_crops

    assert set(finding_crops(res)) <= set(lay.frames) and len(finding_crops(res)) >= 0.9 * len(lay.frames)
    boxes = [b for *_, b in lay.labels]
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1]


def test_one_run_of_shifted_cells_is_one_segment():
    # per-cell offsets along the line (mm) of the bench scene's defects sheet calibrated with
    # refine_rounds=3: cells 7-19 (1-based) shifted 0.45 mm. The median split found its step a cell
    # inside the run and cut it into three pieces (6, 7, 8-18 here, 0-based); neighbours of one
    # offset within the finding threshold are one run.
    from braillecheck.findings import _segments

    cells = np.array([0, 1, 2, 3, 5, 6, 7, 8, 10, 11, 12, 13, 15, 16, 17, 18])
    off = np.array([0.0023, 0.0037, 0.0023, -0.0037, -0.0008, 0.4426, 0.4455, 0.4523, 0.4471, 0.4387, 0.4479,
                    0.4404, 0.4353, 0.4458, 0.4472, 0.4472])
    segs = _segments(cells, off, 0.1)
    assert [(lo, hi) for lo, hi, _ in segs] == [(0, 5), (6, 18)]
    assert abs(segs[0][2]) < 0.01 and abs(segs[1][2] - 0.447) < 0.005
    # two real steps stay three runs, each at its offset
    off2 = off.copy()
    off2[cells >= 12] += 0.3
    segs = _segments(cells, off2, 0.1)
    assert [(lo, hi) for lo, hi, _ in segs] == [(0, 5), (6, 11), (12, 18)]
    assert [round(o, 1) for *_, o in segs] == [0.0, 0.4, 0.7]


def test_a_sheet_to_another_spacing_is_its_scale_and_its_scatter_not_hundreds_of_dots(tmp_path):
    """A sheet embossed to a wider spacing (as DSBI's Massage pages: pitches +11 %) whose dots scatter by
    0.12 mm (hand-embossed): its pitch violations are the scale's (the sheet_scale findings, looked at
    first, explain them), and its scattered dots are one finding. Before, each dot a little off its site
    claimed its pitch violations first: on DSBI M+1 227 findings (205 single displaced dots), the scale's
    explaining 2-6 violations each; now 17."""
    from braillecheck import synth as S
    from braillecheck.dots import DotOptions
    from braillecheck.pipeline import Inspector

    spec = S.SheetSpec(pages_text=S.DEFAULT_TEXT, dot_pitch_mm=2.8, cell_pitch_mm=6.7, line_pitch_mm=11.0,
                       position_jitter_mm=0.12)
    scan = S.render_scanner_sheet(tmp_path, "wide", spec, dpi=150, seed=4)
    res = Inspector(dpi=150, dot_options=DotOptions(light="top")).inspect(tmp_path / scan["file"])
    f = res.findings
    scale = f[f["cause"] == "sheet_scale"]
    assert len(scale) == 4, f[["cause", "description"]]
    v = res.violations
    for kind in ("dot_horizontal", "dot_vertical", "cell", "line"):
        n_kind = int((v["kind"] == kind).sum())
        (n_claimed,) = scale.loc[scale["description"].str.contains(
            {"dot_horizontal": "across", "dot_vertical": "down", "cell": "cell pitch", "line": "line pitch"}[kind]),
            "violations"]
        assert n_claimed >= 0.9 * n_kind, (kind, n_claimed, n_kind)
    scattered = f[(f["cause"] == "dot_displaced")]
    assert len(scattered) == 1 and "dots displaced across the sheet" in scattered["description"].iloc[0], scattered
    assert len(f) <= 20, f[["cause", "description"]]


def test_a_sheet_with_a_few_dozen_dots_a_little_off_gets_its_farthest_ten_and_one_finding_for_the_rest(tmp_path):
    """Under a quarter of a sheet's dots displaced, but dozens (a review: DSBI OPD+1, 210 of its 253 findings
    single displaced dots, 20 % of its dots): the 10 farthest keep findings of their own, the rest are one."""
    from braillecheck import synth as S
    from braillecheck.dots import DotOptions
    from braillecheck.pipeline import Inspector

    spec = S.SheetSpec(pages_text=S.DEFAULT_TEXT, position_jitter_mm=0.05)
    scan = S.render_scanner_sheet(tmp_path, "jitter", spec, dpi=150, seed=4)
    res = Inspector(dpi=150, dot_options=DotOptions(light="top")).inspect(tmp_path / scan["file"])
    shown = res.findings[res.findings["cause"] == "dot_displaced"]
    rest = shown[shown["description"].str.contains("more dots displaced across the sheet")]
    assert len(rest) == 1 and len(shown) == 11, shown["description"].tolist()
    n_rest = int(rest["description"].iloc[0].split()[0])
    assert 10 < n_rest < 0.25 * len(res.dots), (n_rest, len(res.dots))
    single = shown.drop(rest.index)
    assert (single["size_mm"] >= rest["size_mm"].iloc[0]).all()  # the farthest are the ones named
    # which dots are named does not hang on the table's order: a pitch shared by two displaced dots is the
    # farther's (a review: in table order the sheet's second-farthest dot was in no finding at all)
    import copy

    from braillecheck.findings import find_findings

    def named(dots):
        f, _ = find_findings(dots, res.measurements, res.violations, copy.deepcopy(res.summary))
        f = f[(f["cause"] == "dot_displaced") & ~f["description"].str.contains("more dots displaced")]
        return sorted(f["dot_ids"].astype(int))

    assert named(res.dots) == sorted(single["dot_ids"].astype(int))
    for order in (res.dots.iloc[::-1], res.dots.sample(frac=1, random_state=1)):
        assert named(order.reset_index(drop=True)) == named(res.dots)


@pytest.mark.parametrize("side", ["recto", "both"])
def test_a_failed_sheet_says_the_finder_was_unsure(bundled, tmp_path, side):
    """The bundled sheet with its braille painted over but for a patch (the paper fills the view: no paper edge):
    no lattice, and the failure's message, all the command line and a batch show of it, carries the sheet
    finder's doubt and its advice (session 16's review: only `--side both` kept it, in the detection's warnings)."""
    import cv2

    from braillecheck.errors import InspectionFailed
    from braillecheck.pipeline import Inspector

    tmp, _ = bundled
    img = cv2.imread(str(REPO / "sample_data" / "sheet-clean.jpg"), cv2.IMREAD_GRAYSCALE)
    out = cv2.medianBlur(img, 31)
    y0, x0 = img.shape[0] // 2, img.shape[1] // 2
    out[y0:y0 + 60, x0:x0 + 120] = img[y0:y0 + 60, x0:x0 + 120]
    cv2.imwrite(str(tmp_path / "few.png"), out)
    with pytest.raises(InspectionFailed) as exc:
        Inspector(calibration=tmp / "camera.yaml", side=side).inspect(tmp_path / "few.png", name="few")
    msg = str(exc.value)
    assert msg.startswith("few: ") and "lattice" in msg, msg
    assert "the sheet finder is unsure" in msg and "dark table" in msg, msg
    assert any("unsure" in w for w in exc.value.detection.get("warnings", []))
    assert "sheet_unsure" not in exc.value.detection


@pytest.mark.parametrize("case", ["over-exposed", "turned, light given"])
def test_a_failed_sheet_is_told_its_likelier_cause(bundled, tmp_path, case):
    """A new user's edits of the bundled sheet (session 17): over-exposed x1.3 (55 % of the view at white), or turned
    round with light=top (its bumps now lit from below, all read as pits). Both failed with "no sheet found: no edge
    of the paper ... too faint against the table", the paper filling the view as in the sheet that passes."""
    import cv2

    from braillecheck.dots.diagnose import FILLS_VIEW_CAUSE
    from braillecheck.errors import InspectionFailed
    from braillecheck.options import DotOptions
    from braillecheck.pipeline import Inspector

    tmp, _ = bundled
    img = cv2.imread(str(REPO / "sample_data" / "sheet-clean.jpg"), cv2.IMREAD_GRAYSCALE)
    img = np.clip(img * 1.3, 0, 255).astype(np.uint8) if case == "over-exposed" else img[::-1, ::-1]
    cv2.imwrite(str(tmp_path / "sheet.png"), img)
    with pytest.raises(InspectionFailed) as exc:
        Inspector(calibration=tmp / "camera.yaml", dot_options=DotOptions(light="top")).inspect(tmp_path / "sheet.png",
                                                                                              name="sheet")
    msg = str(exc.value)
    assert FILLS_VIEW_CAUSE not in msg and "unsure" not in msg or case != "over-exposed", msg
    if case == "over-exposed":
        assert "over-exposed: 55 % of the view is at the sensor's white" in msg and "lower the exposure" in msg, msg
    else:
        # (a camera image turned round is a file turned against its calibration: said as such since session 27,
        # new user 26 item 5, not the light's side)
        assert "the image looks turned by 180 deg against its calibration" in msg, msg
        assert "turn this one back by 180 deg" in msg and FILLS_VIEW_CAUSE not in msg, msg
        # (the light or the side is the cause: the finder's doubt about the paper's edge is beside the point there,
        # a new user's --light bottom had both in one long line; it stays in the detection's warnings)
        assert "the sheet finder is unsure" not in msg, msg


def test_a_view_auto_scale_cannot_read_is_told_its_cause(monkeypatch):
    """--px-per-mm auto on a view with no lattice at any scale (a new user's blank grey image, session 18) was told
    only that its detections form no lattice; at a scale given the cause is named. The detection at the scale that
    agreed best with its own spacing is diagnosed: here 3 highlight-beside-shadow spots, too few for braille."""
    import pandas as pd

    from braillecheck import selfcal
    from braillecheck.errors import InspectionFailed
    from braillecheck.pipeline import Inspector

    rng = np.random.default_rng(3)
    found = pd.DataFrame({"x_rect_px": rng.uniform(0, 800, 30), "y_rect_px": rng.uniform(0, 600, 30), "side": "recto",
                          "response": 1.0})
    info = {"mode": "embossed", "sheet": {"found": True}, "light_evidence": {"peaks": 3, "coherence": 0.9}}

    def trials(*args, **kwargs):
        yield 8.0, found, info

    monkeypatch.setattr(selfcal, "detect_at_auto_scale", trials)
    img = np.clip(180 + rng.normal(0, 3, (600, 800)), 0, 255).astype(np.uint8)
    with pytest.raises(InspectionFailed) as exc:
        Inspector(px_per_mm="auto").inspect(img, name="blank")
    msg = str(exc.value)
    assert msg.startswith("blank: ") and "only 3 spots on the sheet show a highlight beside a shadow" in msg, msg
    assert "scale far off" not in msg, msg


def test_auto_scale_keeps_a_refusal_that_names_the_steep_light(monkeypatch):
    """--px-per-mm auto tries the detection at several scales and dropped every refusal: an interpoint sheet under a
    70 deg light, refused at a given scale as too steep, was told 'no braille dots found at any scale' (review 18)."""
    import braillecheck.dots as dots
    from braillecheck.errors import InspectionFailed
    from braillecheck.pipeline import Inspector

    def refuse(*args, **kwargs):
        raise InspectionFailed("the light is too steep: the dots show almost no highlight; lower the light")

    monkeypatch.setattr(dots, "detect_dots", refuse)
    img = np.full((600, 800), 180, np.uint8)
    with pytest.raises(InspectionFailed) as exc:
        Inspector(px_per_mm="auto").inspect(img, name="ip70")
    assert "too steep" in str(exc.value) and "lower the light" in str(exc.value), str(exc.value)


def test_a_median_just_outside_its_tolerance_prints_outside_it():
    from braillecheck.findings import places_outside

    assert places_outside(9.9996, 10.0, 10.2) == 4 and f"{9.9996:.4f}" == "9.9996"
    assert places_outside(10.35, 10.0, 10.2) == 3
    assert places_outside(10.2000004, 10.0, 10.2) == 6
