"""Session 27, the review's fixes (c): `inspect --report` into an --out holding an earlier run's damaged folder
(review 27 M4), a forced --orientation 90's follow-on warnings (M5), the half-turn check of a refused camera sheet
(L2)."""

from __future__ import annotations

import html
import json
import re

import pytest
from conftest import REPO, run


@pytest.fixture(scope="module")
def scan(scan200_and_crop):
    """conftest's 200 dpi scan as page.png, its left 60 % as crop.png beside it."""
    return scan200_and_crop


def test_report_leaves_out_a_damaged_earlier_folder_and_keeps_the_runs_exit_code(capsys, scan, tmp_path):
    """Review 27 M4: run 1's summary.json truncated, run 2 into the same --out with --report exited 2 after
    inspecting ("incomplete or unreadable inspection results"), no report written, its own exit code lost. Now the
    report is written with run 2's sheet, the damaged earlier one said left out on stderr and in the report, and the
    exit code is the run's own."""
    out = tmp_path / "out"
    code, _, err = run(capsys, "inspect", scan, "--dpi", "200", "--out", out)
    assert code == 0, err
    summary = out / "page" / "summary.json"
    summary.write_text(summary.read_text()[:80])
    code, _, err = run(capsys, "inspect", scan.parent / "crop.png", "--dpi", "200", "--out", out, "--report",
                       tmp_path / "qa.html", "--pdf", tmp_path / "qa.pdf")
    batch = json.loads((out / "batch.json").read_text())
    own = next(r for r in batch["sheets"] if r["id"] == "crop")
    assert code == own["exit_code"] != 2, err
    assert "error:" not in err and f"{out / 'page'}: an earlier run's result, left out of this report" in err, err
    text = html.unescape(re.sub("<[^>]+>", "", (tmp_path / "qa.html").read_text()))
    assert "an earlier run's result, left out of this report: incomplete or unreadable inspection results" in text
    assert "crop" in text and (tmp_path / "qa.pdf").is_file()


def test_a_forced_quarter_turn_is_the_cause_of_the_sheet_finders_doubt_and_the_mirrored_cells(
        capsys, bundled_camera, tmp_path):
    """Review 27 M5: --orientation 90 on the bundled photo (which reads upright), the light guessed: after the forced
    turn's warning came "the sheet finder is unsure ... (74 detections off the braille's lattice)" (the detections
    off the lattice of the turned reading, not something beside the paper) and "its cells read mirrored ... inspect
    them with --side verso" (the turned reading's cells, not a sheet's back: wrong advice). Neither is said so now:
    the mirrored cells are the orientation given's reading, and summary.json keeps the sheet finder's note."""
    code, _, err = run(capsys, "inspect", REPO / "sample_data" / "sheet-clean.jpg", "--calibration", bundled_camera,
                       "--orientation", "90", "--out", tmp_path / "o")
    warnings = [w for w in err.splitlines() if "warning:" in w]
    assert "--orientation 90 was given, but the sheet reads upright" in warnings[0], err
    assert "sheet finder is unsure" not in err and "--side verso" not in err, err
    assert "cells read mirrored (score" in err and "as the orientation given reads them (--orientation 90" in err, err
    s = json.loads((tmp_path / "o" / "sheet-clean" / "summary.json").read_text())
    assert "as the orientation given reads it" in s["detection"]["sheet"]["unsure"], s["detection"]["sheet"]


def test_a_refused_sheets_back_is_not_read_again_turned_and_a_turned_files_refusal_is_said_whole(
        monkeypatch, capsys, bundled_camera, tmp_path):
    """Review 27 L2: every camera sheet refused for its light's sign under a light given was inspected twice more,
    turned back by 180 deg (~2 s of CPU: capture scene back_face with light=top, 0.7 s on main, 2.8 s on int27, the
    same refusal). Its detections sit flat on the calibration's plane as it lies: no turned-back reading now (the
    same refusal). The bundled photo turned 180 deg with --light top still is said turned, and its refusal as it lies
    is kept whole (it was cut at its first ';')."""
    import cv2

    from braillecheck import pipeline
    from braillecheck import scenes as SC
    from braillecheck.dots import DotOptions
    from braillecheck.errors import InspectionFailed

    calls = []
    said = pipeline.Inspector._half_turn_said
    monkeypatch.setattr(pipeline.Inspector, "_half_turn_said", lambda self, *a: calls.append(1) or said(self, *a))
    sc = SC.render_condition(SC.condition_by_name("back_face"), seed=101)
    with pytest.raises(InspectionFailed, match="all [0-9]+ detections read as pits under the light given") as exc:
        SC.inspector_for(sc, side="recto", dot_options=DotOptions(light="top")).inspect(sc.image, name="bf")
    assert not calls and "turned by 180" not in str(exc.value), str(exc.value)
    img = cv2.rotate(cv2.imread(str(REPO / "sample_data" / "sheet-clean.jpg")), cv2.ROTATE_180)
    cv2.imwrite(str(tmp_path / "rot180.png"), img)
    code, _, err = run(capsys, "inspect", tmp_path / "rot180.png", "--calibration", bundled_camera, "--light", "top",
                       "--out", tmp_path / "o")
    assert calls and code == 1 and "the image looks turned by 180 deg against its calibration" in err, err
    assert "as the image lies: no recto dots found on the sheet; all 362 detections read as pits" in err, err
    assert "(a one-sided sheet seen from its back), try --side verso" in err, err
