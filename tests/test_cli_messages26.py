"""Session 26, the command line's messages (new user 25 M3, M4, L1-L5; review 25 F6): a wrong --dpi told the scale
the sheet reads at whenever the scale check fires, a re-run's batch.json, a forced --orientation 180, wording."""

from __future__ import annotations

import json

import pytest
from conftest import run

#: DSBI page M+5's scan: 200 dpi, its braille larger than marburg-medium's (it reads as braille at about 226 dpi)
M5 = ("Massage", "M+5.jpg")


def _pitches(scale: dict) -> list:
    import pandas as pd

    return pd.DataFrame([(k, v * f) for k, v in (("dot_horizontal", 2.5), ("dot_vertical", 2.5), ("cell", 6.0),
                                                   ("line", 10.0)) for f in [scale[k]] * 10],
                        columns=["kind", "value_mm"])


def test_a_failing_sheet_at_a_wrong_scale_is_told_the_scale_it_reads_at():
    """New user 25 (M3): M+5 told --dpi 300 FAILed with 1730 violations and "is the scanner's resolution right?"
    (its pitches -24 to -27 %, not alike enough to point to one resolution), while --dpi 400 was refused with "Try
    --dpi 226". The same words now, from the sheet's dot pitch, where its kinds agree within KINDS_AGREE_PCT; the
    check marks the scale doubtful."""
    from braillecheck.sanity import scale_check
    from braillecheck.standards import load_profile

    m = _pitches({"dot_horizontal": 0.757, "dot_vertical": 0.754, "cell": 0.737, "line": 0.728})  # M+5 at --dpi 300
    sc = scale_check(m, load_profile("marburg-medium"), mode="scanner", px_per_mm=300 / 25.4, given=("dpi", 300))
    assert sc["doubtful"] and abs(sc["reads_at_px_per_mm"] - 300 / 25.4 * 0.7555) < 0.01, sc
    assert "The sheet reads as braille at about 8.92 px/mm (227 dpi), 0.76 times the scale given (--dpi 300): try " \
           "--dpi 227" in sc["warning"], sc["warning"]
    # --px-per-mm given by hand: the same, in its option
    sc = scale_check(m, load_profile("marburg-medium"), mode="scanner", px_per_mm=11.81, given=("px_per_mm", 11.81))
    assert "reads as braille at about 8.92 px/mm (227 dpi), 0.76 times the scale given (--px-per-mm 11.81): try " \
           "--px-per-mm 8.92," in sc["warning"], sc["warning"]
    # kinds that disagree (the dots read wrong at the scale given): no scale said here, the pipeline reads again
    m = _pitches({"dot_horizontal": 0.866, "dot_vertical": 0.87, "cell": 0.748, "line": 0.731})  # M+5 at --dpi 600
    sc = scale_check(m, load_profile("marburg-medium"), mode="scanner", px_per_mm=600 / 25.4, given=("dpi", 600))
    assert sc["doubtful"] and sc["reads_at_px_per_mm"] is None and "reads as braille" not in sc["warning"]
    # a camera's scale check doubts the calibration, not a scale given: not marked
    sc = scale_check(m, load_profile("marburg-medium"), mode="camera")
    assert sc["warning"] and not sc["doubtful"]


def test_a_wrong_dpi_that_fails_the_sheet_says_the_scale_on_every_channel(capsys, tmp_path, shared_datasets):
    """New user 25 (M3), end to end on the page itself: --dpi 600 on M+5 (200 dpi) FAILed with 176 violations and no
    scale to try. Read again at its own scale: the hint on stderr, in summary.json's warning, its violations marked
    (the PASS/FAIL line, counts.violations_scale_doubtful, the report's verdict)."""
    page = shared_datasets / "dsbi-train" / M5[0] / M5[1]
    if not page.exists():
        pytest.skip("../shared/datasets/dsbi-train not present")
    out = tmp_path / "o"
    code, stdout, err = run(capsys, "inspect", page, "--dpi", "600", "--out", out, "--report", tmp_path / "r.html")
    assert code == 1, err
    said = [x for x in err.splitlines() if "scale check" in x]
    import re

    reads = [float(m) for m in re.findall(r"reads as braille at about (\d+\.\d+) px/mm", said[0])] if said else []
    # (the page's own 200 dpi is 7.87 px/mm; braille to marburg-medium's pitches reads it at 8.6-9.2)
    assert len(said) == 1 and reads and 8.6 < reads[0] < 9.2 and "(--dpi 600): try --dpi 2" in said[0], err
    assert "violations measured at a doubtful scale (see the scale check's warning)" in stdout, stdout
    summary = json.loads((out / "M+5" / "summary.json").read_text())
    assert summary["scale_check"]["doubtful"] and 8.6 < summary["scale_check"]["reads_at_px_per_mm"] < 9.2
    assert summary["counts"]["violations_scale_doubtful"] == summary["counts"]["violations"] > 0
    assert any(f"reads as braille at about {reads[0]:.2f} px/mm" in w for w in summary["warnings"])
    html = (tmp_path / "r.html").read_text()
    assert "FAIL (at a doubtful scale: see the scale check&#x27;s warning)" in html or \
           "FAIL (at a doubtful scale: see the scale check's warning)" in html


def test_a_failed_rerun_keeps_the_batchs_record_and_the_report_agrees_with_itself(capsys, scan200, tmp_path):
    """New user 25 (M4): a first run of 4 inputs (one a broken link's error), then a re-run of one that failed:
    batch.json listed the 1 input alone; `report` showed 3 sheets (the broken link's error gone, two through a note)
    and its header counted the re-run's sheet as "could not be inspected" while its row, section and CSV showed the
    earlier result. batch.json keeps the earlier entries, each with its run; the report's header counts as its rows."""
    import pandas as pd

    scans = tmp_path / "scans"
    scans.mkdir()
    for n in ("scan001", "scan002", "scan003"):
        (scans / f"{n}.png").write_bytes(scan200.read_bytes())
    (scans / "scan004.png").symlink_to(scans / "gone.png")
    out = tmp_path / "out1"
    code, _, err = run(capsys, "inspect", scans, "--dpi", "200", "--out", out)
    assert code == 2, err
    assert len(json.loads((out / "batch.json").read_text())["sheets"]) == 4
    (scans / "scan003.png").write_bytes(b"not an image")
    code, _, err = run(capsys, "inspect", scans / "scan003.png", "--dpi", "200", "--out", out)
    assert code == 2 and "kept as it was" in err, err
    batch = json.loads((out / "batch.json").read_text())
    runs = {r["id"]: (r["run"], r["state"]) for r in batch["sheets"]}
    assert runs == {"scan001": (1, "pass"), "scan002": (1, "pass"), "scan004": (1, "error"),
                    "scan003": (2, "error")}, runs
    assert batch["run"] == 2 and batch["this_run"]["sheets"] == ["scan003"] and batch["counts_all"]["error"] == 2, batch
    assert batch["counts"] == batch["this_run"]["counts"] and batch["counts"]["error"] == 1, batch  # (review 26 F4)
    html, csv = tmp_path / "r.html", tmp_path / "r.csv"
    code, _, err = run(capsys, "report", out, "--html", html, "--csv", csv)
    assert code == 0 and "3 sheets of earlier runs into the same folder, which batch.json keeps" in err, err
    page = html.read_text()
    # the header as the rows and batch.json: scan003 counted as this run's error (new user 26: batch.json said error,
    # the report fail), shown with its kept earlier PASS named as such; the broken link's error kept
    assert "4 sheets: <span class='pass'>2 pass</span>" in page and "2 could not be inspected</span>; shown with an " \
           "earlier run's result, kept (this run's re-run could not be inspected or was not reached), counted as " \
           "this run's: scan003; 3 of earlier runs into this folder (batch.json keeps them), each marked with its " \
           "run." in page
    assert "<td class='error'>could not be inspected: " in page and "the numbers shown: an earlier run&#x27;s " \
           "result (PASS), kept" in page
    assert "scan004" in page and "(run 1, an earlier run into this folder)" in page
    rows = pd.read_csv(csv)
    assert sorted(rows["sheet"]) == ["scan001", "scan002", "scan003", "scan004"], rows
    assert dict(zip(rows["sheet"], rows["state"]))["scan003"] == "error"


def test_a_forced_half_turn_that_the_sheet_contradicts_is_said_first():
    """Review 25 (F6): --orientation 180 on a sheet that reads upright mirrored its findings (lines and cells counted
    from the other corner) with the light-sign warning alone. Said first, with the cells' and rows' evidence; a sheet
    that lies upside down told 180, or read as it lies, is not warned; one that lies upside down told 0 is."""
    import numpy as np

    from braillecheck import scenes as SC

    sc = SC.render_condition(SC.condition_by_name("defects"), seed=101)
    res = SC.inspector_for(sc, orientation=180).inspect(sc.image, name="d")
    first = res.summary["warnings"][0]
    assert first.startswith("orientation=180 was given, but the sheet reads upright (top row ") and \
        "its cells read as printed so, score +" in first and "mirrored turned by 180 deg, score -" in first, first
    upright = SC.inspector_for(sc, orientation=0).inspect(sc.image, name="d")
    assert not [w for w in upright.summary["warnings"] if "was given" in w], upright.summary["warnings"]
    turned = np.ascontiguousarray(np.rot90(sc.image, 2))
    told0 = SC.inspector_for(sc, orientation=0).inspect(turned, name="d")
    # (the camera image turned: a turned file too, said first since session 27, then the orientation given)
    said = [w for w in told0.summary["warnings"] if not w.startswith("the image looks turned by 180 deg against")]
    assert said[0].startswith("orientation=0 was given, but the sheet reads turned by 180 deg"), \
        told0.summary["warnings"][:2]
    told180 = SC.inspector_for(sc, orientation=180).inspect(turned, name="d")
    assert not [w for w in told180.summary["warnings"] if "was given" in w], told180.summary["warnings"]


def test_unread_sites_before_the_first_cell_and_one_dot_are_worded_as_people_count():
    """New user 25 (L2): "cells -2-11" in an incomplete sheet's warning (the unread sites' message kept the lattice's
    own numbers; the hidden area's counts them apart since session 25), and "1 lie inside the photographed paper"."""
    from braillecheck.pipeline import outside_view_warning
    from braillecheck.unread import message

    inc = {"sides": {"recto": {"lines": [-1, 0, 1], "region_mm": [10.0, 20.0, 80.0, 40.0], "cells": [-3, 10],
                               "at_white": 12, "at_black": 0, "weak_unread": 0}},
           "paper_level_pct": {"p95": 100, "p5": 60, "median": 90}, "clipped_white_pct": 50, "sheet_at_white_pct": 5,
           "unread_sites": 12, "share_pct": 3.0, "causes": ["light"]}
    said = message(inc)
    assert "(lines 1-2 and 1 line before line 1, cells 1-11 and 3 cells before cell 1 (x 10-80 mm" in said, said
    assert "cells -" not in said and "lines -" not in said, said
    w = outside_view_warning({"dots": 3, "cells": 2, "lines": [0], "beyond_image": 2, "inside_paper": 1})
    assert "2 lie beyond the image's edge" in w and "1 lies inside the photographed paper" in w, w


def test_a_folder_linked_inside_itself_and_a_hidden_file_are_noted_with_their_folder(tmp_path):
    """New user 25 (L3): files taken once through a folder linked inside itself (123 glob paths, 3 files) got no note,
    though README says so; the hidden-file note lacked the folder the other notes lead with."""
    import glob

    from braillecheck.fileio import collect_images

    for n in ("a", "b", "c"):
        (tmp_path / f"{n}.png").write_bytes(b"x")
    (tmp_path / "self").symlink_to(tmp_path)
    pattern = str(tmp_path / "**" / "*.png")
    assert len(glob.glob(pattern, recursive=True)) > 3
    notes: list = []
    assert len(collect_images([pattern], "sheet", notes)) == 3
    assert notes == [f"{pattern}: 1 linked folder ({tmp_path / 'self'}) leads to a folder searched already (a folder "
                     "linked inside itself?): searched once, each file used once"], notes
    (tmp_path / "._a.png").write_bytes(b"\x00\x05\x16\x07")
    notes = []
    collect_images([tmp_path], "sheet", notes)
    assert notes == [f"{tmp_path}: 1 hidden file skipped (._a.png: a Mac's resource fork?); name it to inspect it"]


def test_a_pdf_named_directly_is_advised_by_its_name(capsys, tmp_path):
    """New user 25 (L4): a folder's note named the PDF in its pdftoppm command; named directly it was 'file.pdf'."""
    (tmp_path / "page 5.pdf").write_bytes(b"%PDF-1.4\n")
    code, _, err = run(capsys, "inspect", tmp_path / "page 5.pdf", "--dpi", "200", "--out", tmp_path / "o")
    assert code == 2 and "`pdftoppm -r 300 -png 'page 5.pdf' page`" in err and "file.pdf" not in err, err


def test_a_report_whose_folder_does_not_exist_is_said_to_be_created(capsys, scan200, tmp_path):
    """New user 25 (L5): --report /nonexist/dir/q.html made /nonexist/dir unsaid. Said on stderr, one line (the
    --out folder's own files, made by the run anyway, are not)."""
    report = tmp_path / "no" / "dir" / "q.html"
    code, _, err = run(capsys, "inspect", scan200, "--dpi", "200", "--out", tmp_path / "o", "--report", report,
                       "--pdf", tmp_path / "o" / "q.pdf")
    assert code == 0 and report.is_file(), err
    said = [x for x in err.splitlines() if "does not exist" in x]
    assert said == [f"braillecheck: note: --report {report}: its folder {report.parent} does not exist: it is "
                    f"created (from {tmp_path / 'no'})"], err
    html = tmp_path / "later" / "r.html"
    code, _, err = run(capsys, "report", tmp_path / "o", "--html", html)
    assert code == 0 and f"--html {html}: its folder {html.parent} does not exist: it is created" in err, err


def test_a_usual_resolution_read_as_another_standards_braille_leads_with_the_standard():
    """DSBI's pages at their own 200 dpi read at about 228 dpi (their braille 14 % larger than marburg-medium's):
    told "try --dpi 228" first, no scanner's resolution; a scan given 300 dpi that reads at 227 (0.76 times: no
    standard's braille is so far from another's) is told the resolution first."""
    from braillecheck.sanity import reads_at

    own = reads_at(8.97, ("dpi", 200), "marburg-medium")
    assert "likelier made to another standard than marburg-medium" in own
    assert own.index("another standard") < own.index("try --dpi 228")
    wrong = reads_at(8.92, ("dpi", 300), "marburg-medium")
    assert "likelier" not in wrong and wrong.index("try --dpi 227") < wrong.index("another standard")


def test_a_scale_within_braille_standards_spread_is_not_told_to_change_alone():
    """Review 26: a true 254 dpi scan of braille 10 % larger than marburg-medium's (read at 278 dpi) was told "try
    --dpi 278" as the fix; within braille's spread of standards the two causes are said alike, and a scale far off
    still leads with the scale."""
    from braillecheck.sanity import reads_at, scale_doubt

    assert scale_doubt(8.97, ("dpi", 200)) == "standard"  # (DSBI's own 200 dpi, read at 228: no usual resolution)
    assert scale_doubt(10.96, ("dpi", 254)) == "either" and scale_doubt(10.96, ("px_per_mm", 10)) == "either"
    assert scale_doubt(8.92, ("dpi", 600)) == "scale" and scale_doubt(8.92, ("dpi", 300)) == "scale"
    said = reads_at(10.96, ("px_per_mm", 10), "marburg-medium")
    assert "either the sheet is made to another standard than marburg-medium (then the scale given is right" in said
    assert said.index("another standard") < said.index("try --px-per-mm 10.96")


def test_a_page_at_its_own_resolution_is_not_marked_at_a_doubtful_scale(capsys, tmp_path, shared_datasets):
    """Review 26: every DSBI page at its own 200 dpi (braille larger than marburg-medium's) was marked "violations
    measured at a doubtful scale", counts.violations_scale_doubtful and the report's verdict: the scale given is
    right, the standard is not; its scale check still warns, leading with the standard."""
    page = shared_datasets / "dsbi-train" / M5[0] / M5[1]
    if not page.exists():
        pytest.skip("../shared/datasets/dsbi-train not present")
    out = tmp_path / "o"
    code, stdout, err = run(capsys, "inspect", page, "--dpi", "200", "--light", "top", "--out", out)
    assert code == 1, err
    assert "doubtful scale" not in stdout, stdout
    summary = json.loads((out / "M+5" / "summary.json").read_text())
    sc = summary["scale_check"]
    assert not sc["doubtful"] and "violations_scale_doubtful" not in summary["counts"]
    assert sc["warning"] and "made to another standard than marburg-medium" in sc["warning"]
