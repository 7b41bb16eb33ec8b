"""Session 27, the command line's messages and records (new user 26 items 5, 8, 9, 11; late review 26 L1, L2, L4;
the report of a re-run folder): a camera file turned 180 deg, a forced --orientation 90, an explicit --threshold otsu
unused, the rim dots withheld in summary.json, UTF-16 and Ctrl-Z job files, an orphan earlier folder after three runs,
the report of every sheet batch.json keeps, the report's incomplete count's wording."""

from __future__ import annotations

import html
import json
import re
import shutil

import pytest
from conftest import REPO, run


@pytest.fixture(scope="module")
def scan(scan200_and_crop):
    """conftest's 200 dpi scan as page.png, its left 60 % as crop.png beside it."""
    return scan200_and_crop


def test_three_runs_leave_no_earlier_folder_unlisted(capsys, scan, tmp_path):
    """Late review 26 L1: run 1 inspects d1/s.png alone (id s); run 2 d1/s.png and d2/s.png (ids d1-s, d2-s), which
    fail (--min-dot-mm 5): d1-s's record keeps s as its earlier result; run 3 inspects both: d1-s's result replaces
    run 2's record, and s, run 1's result of the same image, was left in the folder, listed by no record (the report
    showed it as a folder of an earlier run beside d1-s). It is removed, said, as a superseded result is."""
    for d in ("d1", "d2"):
        (tmp_path / d).mkdir()
    shutil.copy(scan, tmp_path / "d1" / "s.png")
    shutil.copy(scan.parent / "crop.png", tmp_path / "d2" / "s.png")
    out = tmp_path / "out"
    both = (tmp_path / "d1" / "s.png", tmp_path / "d2" / "s.png")
    code, _, err = run(capsys, "inspect", both[0], "--dpi", "200", "--out", out)
    assert code == 0 and (out / "s").is_dir(), err
    code, _, err = run(capsys, "inspect", *both, "--dpi", "200", "--min-dot-mm", "5", "--out", out)
    batch = json.loads((out / "batch.json").read_text())
    by_id = {r["id"]: r for r in batch["sheets"]}
    assert by_id["d1-s"]["state"] == "error" and by_id["d1-s"].get("earlier_outdir", "").endswith("s"), batch
    code, _, err = run(capsys, "inspect", *both, "--dpi", "200", "--out", out)
    batch = json.loads((out / "batch.json").read_text())
    assert sorted(r["id"] for r in batch["sheets"]) == ["d1-s", "d2-s"], batch["sheets"]
    assert not (out / "s").exists(), (sorted(p.name for p in out.iterdir()), err)
    assert "held an earlier run's result of the same image (sheet s" in err, err


def test_an_explicit_threshold_otsu_unused_is_said(capsys, scan, tmp_path):
    """New user 26 item 9: --threshold adaptive on an embossed sheet (read by the matched detector) was said unused,
    --threshold otsu, the default's value, was not: a value given is said, whatever it is; none given, nothing."""
    code, _, err = run(capsys, "inspect", scan, "--dpi", "200", "--threshold", "otsu", "--out", tmp_path / "a")
    assert code == 0 and "--threshold otsu not used: the threshold detector's" in err, err
    code, _, err = run(capsys, "inspect", scan, "--dpi", "200", "--out", tmp_path / "b")
    assert code == 0 and "not used" not in err, err
    summary = json.loads((tmp_path / "a" / "page" / "summary.json").read_text())
    assert any("threshold=otsu not used" in w or "--threshold otsu not used" in w for w in summary["warnings"]) or \
        "--threshold otsu not used" in json.dumps(summary), summary.get("warnings")
    code, _, err = run(capsys, "inspect", scan, "--dpi", "200", "--threshold", "otsu", "--detector", "matched",
                       "--out", tmp_path / "c")
    assert code == 2 and "--threshold otsu: the threshold detector's" in err, err


def test_a_utf16_job_is_read_and_a_ctrl_z_end_accepted(capsys, tmp_path):
    """Late review 26 L4: a UTF-16 job file (a text editor's "Unicode") was refused as "binary: byte 0x01", a BRF ending
    in Ctrl-Z (0x1A, DOS's end-of-file mark, which braille editors write) as "character '\\x1a' is not North American
    ASCII braille". Both read as the same job as their ASCII / UTF-8 copy; UTF-16 without its byte order mark, and
    text after a Ctrl-Z, refused naming it (exit 2)."""
    from braillecheck.braille import load_pages

    brf, uni = "ABC ,HELLO\n#A\fXYZ\n", "\u2801\u2803\u2809 \u2813\n"
    (tmp_path / "a.brf").write_text(brf)
    (tmp_path / "a.txt").write_text(uni, encoding="utf-8")
    (tmp_path / "eof.brf").write_bytes(brf.encode() + b"\x1a")
    (tmp_path / "eof2.brf").write_bytes(brf.replace("\n", "\r\n").encode() + b"\x1a\r\n\x1a")
    (tmp_path / "u16.brf").write_bytes(b"\xff\xfe" + brf.encode("utf-16-le"))
    (tmp_path / "u16.txt").write_bytes(b"\xff\xfe" + uni.encode("utf-16-le"))
    (tmp_path / "u16be.txt").write_bytes(b"\xfe\xff" + uni.encode("utf-16-be"))
    want_brf, want_uni = load_pages(tmp_path / "a.brf"), load_pages(tmp_path / "a.txt")
    for name in ("eof.brf", "eof2.brf", "u16.brf"):
        assert load_pages(tmp_path / name) == want_brf, name
    for name in ("u16.txt", "u16be.txt"):
        assert load_pages(tmp_path / name) == want_uni, name
    (tmp_path / "nobom.brf").write_bytes(brf.encode("utf-16-le"))
    (tmp_path / "mid.brf").write_bytes(b"ABC\n\x1aXYZ\n")
    for name, said in (("nobom.brf", "UTF-16 text without its byte order mark"),
                       ("mid.brf", "a Ctrl-Z (0x1A")):
        code, _, err = run(capsys, "inspect", REPO / "sample_data" / "sheet-clean.jpg", "--dpi", "200", "--expect",
                           tmp_path / name, "--out", tmp_path / "o")
        assert code == 2 and said in err and err.count("\n") == 1, err


def test_rim_dots_withheld_are_in_summary_json_and_the_report(capsys, bundled_camera, tmp_path):
    """Late review 26 L2: the dots read at a coin's rim (cut by it, their rows withheld) were said on stderr only;
    summary.json had them under detection, not with the unread counts, and the report said their 20 rows as "dot
    diameter(s) withheld: over the tolerance by less than a clipped edge's bias". counts.rim_dots_withheld and
    incomplete.rim_dots_withheld hold them (the dots of the rows withheld, as measurements.csv has them), and the report
    says them as the rim's."""
    import cv2
    import pandas as pd

    img = cv2.imread(str(REPO / "sample_data" / "sheet-clean.jpg"))
    cv2.circle(img, (900, 600), 115, (150, 150, 150), -1, lineType=cv2.LINE_AA)  # (new user 26's coin.png)
    cv2.imwrite(str(tmp_path / "coin.png"), img)
    out = tmp_path / "o"
    code, _, err = run(capsys, "inspect", tmp_path / "coin.png", "--calibration", bundled_camera, "--light", "top",
                       "--out", out, "--report", tmp_path / "qa.html")
    s = json.loads((out / "coin" / "summary.json").read_text())
    m = pd.read_csv(out / "coin" / "measurements.csv")
    held = m[m["status"] == "withheld"]
    sized = set(held.loc[held["kind"] == "dot_diameter", "id_a"])  # (the rim dots' own rows; pitches pair them)
    n = s["counts"]["rim_dots_withheld"]
    assert s["verdict"] == "incomplete" and len(held) and n >= len(sized) >= 1, (err, s["counts"])
    assert s["incomplete"]["rim_dots_withheld"]["dots"] == n and s["incomplete"]["rim_dots_withheld"]["rows"] == len(
        held), s["incomplete"]["rim_dots_withheld"]
    assert f"the {n} dots read at its rim, cut by it, not measured" in err, err
    page = html.unescape(re.sub("<[^>]+>", "", (tmp_path / "qa.html").read_text()))
    assert f"{len(held)} measurement(s) withheld (diameters, pitches and places) of the {n} dot(s) read at " \
           "the rim" in page and "clipped edge" not in page


def test_the_report_of_a_rerun_folder_shows_every_sheet_and_its_incomplete_cause(capsys, scan, tmp_path):
    """A second run into the same --out with --report: batch.json keeps run 1's sheet (counts_all counts it), the
    report listed run 2's sheet alone. It shows every sheet batch.json lists, the earlier run's marked with its run,
    as `braillecheck report OUT` does; and its headline's incomplete count says the sheets' cause as their rows and
    sections do (new user 26 item 11: "1 incomplete (part of the braille not read)" beside "INCOMPLETE (braille cut
    at the image's edge)")."""
    out = tmp_path / "out"
    code, _, err = run(capsys, "inspect", scan, "--dpi", "200", "--out", out)
    assert code == 0, err
    code, _, err = run(capsys, "inspect", scan.parent / "crop.png", "--dpi", "200", "--out", out, "--report",
                       tmp_path / "qa.html", "--pdf", tmp_path / "qa.pdf")
    batch = json.loads((out / "batch.json").read_text())
    assert sum(batch["counts_all"].values()) == 2 and sorted(r["id"] for r in batch["sheets"]) == ["crop", "page"]
    text = html.unescape(re.sub("<[^>]+>", "", (tmp_path / "qa.html").read_text()))
    assert "2 sheets: 1 pass, 0 fail, 1 incomplete (braille cut at the image's edge); 1 of earlier runs into this " \
           "folder" in text, text[:600]
    assert "PASS (run 1, an earlier run into this folder)" in text and "part of the braille not read" not in text
    from braillecheck.report import find_records, pdf_pages

    lines = [t for _, body, _ in pdf_pages(find_records([out])) for t in body]
    assert any("1 incomplete (braille cut at the image's edge)" in t for t in lines), lines[:8]


def test_a_forced_quarter_turn_is_the_cause_its_follow_on_warnings_say(capsys, bundled_camera, tmp_path):
    """New user 26 item 8: --orientation 90 on the bundled photo, which reads upright: the forced turn was said first,
    and then the scale check asked "is this calibration for this camera and set-up?" and 74 detections were "8-dot
    braille's dots 7 and 8". Both now name the orientation given as their cause, not the calibration or 8-dot
    braille."""
    code, _, err = run(capsys, "inspect", REPO / "sample_data" / "sheet-clean.jpg", "--calibration", bundled_camera,
                       "--light", "top", "--orientation", "90", "--out", tmp_path / "o")
    warnings = [w for w in err.splitlines() if "warning:" in w]
    assert "--orientation 90 was given, but the sheet reads upright" in warnings[0], err
    scale = next(w for w in warnings if "scale check:" in w)
    assert "as the orientation given reads them (--orientation 90" in scale and "calibration for" not in scale, scale
    assert "8-dot" not in err and "off the lattice as the orientation given reads it" in err, err
    s = json.loads((tmp_path / "o" / "sheet-clean" / "summary.json").read_text())
    assert s["warnings"][0].startswith("--orientation 90 was given") and not s["scale_check"]["doubtful"], s["warnings"]


@pytest.mark.parametrize("light", ["top", "bottom"])
def test_a_camera_file_turned_180_deg_is_said_turned(capsys, bundled_camera, tmp_path, light):
    """New user 26 item 5: the bundled photo turned 180 deg (as a viewer applying the EXIF orientation tag writes it),
    inspected with its calibration: --light top (the light in the camera's frame) refused "... light from another
    side", --light bottom (as the file shows it) FAILed with 142 violations, the warning blaming flatness, a tilt or a
    moved camera. Both name the turn (the image turned back reads flat on the calibration's plane), first, and say to
    turn the file back; not the light or the flatness."""
    import cv2

    img = cv2.rotate(cv2.imread(str(REPO / "sample_data" / "sheet-clean.jpg")), cv2.ROTATE_180)
    cv2.imwrite(str(tmp_path / "rot180.png"), img)
    code, out, err = run(capsys, "inspect", tmp_path / "rot180.png", "--calibration", bundled_camera, "--light", light,
                         "--out", tmp_path / "o")
    said = "the image looks turned by 180 deg against its calibration"
    first = next(line for line in err.splitlines() if "error:" in line or "warning:" in line)
    assert said in first and "turn this one back by 180 deg" in first, err
    assert "light from another side" not in err and "does not lie flat" not in err, err
    if light == "bottom":
        s = json.loads((tmp_path / "o" / "rot180" / "summary.json").read_text())
        assert s["warnings"][0].startswith(said) and s["turned_file"]["turned_deg"] == 180, s["warnings"][:2]
    else:
        assert code == 1 and "turned back, its 362 dots lie flat" in err, err
