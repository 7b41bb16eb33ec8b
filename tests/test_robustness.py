"""Bad input, faults and interrupts, for every command: a one-line error naming the file,
exit code 2, no traceback, and no partial output (earlier good output untouched)."""

import errno
import json
import struct
import zlib

import cv2
import numpy as np
import pytest

from braillecheck import synth as S
from braillecheck.cli import main


def run(capsys, *args):
    with pytest.raises(SystemExit) as exc:
        main([str(a) for a in args])
    out = capsys.readouterr()
    return exc.value.code, out.out, out.err


def _png_header_claiming(path, w, h):
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    ihdr = struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IEND", b""))


@pytest.fixture(scope="module")
def scan(tmp_path_factory):
    """A small flatbed scan of a clean sheet and variants of it."""
    d = tmp_path_factory.mktemp("scan")
    t = S.render_scanner_sheet(d, "good", S.SheetSpec(pages_text=S.DEFAULT_TEXT), dpi=200, seed=2)
    good = d / t["file"]
    img = cv2.imread(str(good), cv2.IMREAD_GRAYSCALE)
    cv2.imwrite(str(d / "sixteen.png"), img.astype(np.uint16) * 257)
    rgba = cv2.cvtColor(img, cv2.COLOR_GRAY2BGRA)
    cv2.imwrite(str(d / "rgba.png"), rgba)
    data = good.read_bytes()
    (d / "truncated.png").write_bytes(data[: len(data) // 2])
    ok, jpg = cv2.imencode(".jpg", img)
    (d / "truncated.jpg").write_bytes(jpg.tobytes()[: len(jpg) // 2])
    (d / "empty.png").write_bytes(b"")
    (d / "text.png").write_text("not an image at all\n")
    cv2.imwrite(str(d / "tiny.png"), np.full((1, 1), 200, np.uint8))
    cv2.imwritemulti(str(d / "pages.tif"), [img, img])
    _png_header_claiming(d / "huge.png", 100_000, 100_000)
    (d / "folder.png").mkdir()
    return d


BAD_IMAGES = [
    ("missing.png", "no such"),
    ("folder.png", "is a folder"),
    ("empty.png", "empty file"),
    ("text.png", "not a readable image"),
    ("truncated.png", "truncated"),
    ("truncated.jpg", "truncated"),
    ("tiny.png", "too small"),
    ("pages.tif", "multi-page TIFF"),
    ("huge.png", "more than the limit"),
]


@pytest.mark.parametrize("name,message", BAD_IMAGES)
def test_inspect_bad_images(capsys, scan, tmp_path, name, message):
    code, out, err = run(capsys, "inspect", scan / name, "--dpi", "200", "--out", tmp_path / "out")
    assert code == 2, err
    assert (message if name != "folder.png" else "folder holds no images") in err and name in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "out").exists()  # nothing written, not even an empty --out folder


@pytest.mark.parametrize("name,message", BAD_IMAGES)
def test_calibrate_bad_views(capsys, scan, tmp_path, name, message):
    out = tmp_path / "cam.yaml"
    code, _, err = run(capsys, "calibrate", scan / name, "--board", "9x6", "--square", "12", "--output", out)
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("name", ["sixteen.png", "rgba.png"])
def test_16_bit_and_rgba_simply_work(capsys, scan, tmp_path, name):
    code, out, err = run(capsys, "inspect", scan / name, "--dpi", "200", "--out", tmp_path / "o")
    assert code == 0, err
    assert (tmp_path / "o" / name.split(".")[0] / "dots.csv").is_file()


def test_pixel_limit_is_configurable(capsys, scan, tmp_path, monkeypatch):
    monkeypatch.setenv("BRAILLECHECK_MAX_PIXELS", "1000")
    code, _, err = run(capsys, "inspect", scan / "good.png", "--dpi", "200", "--out", tmp_path / "o")
    assert code == 2 and "BRAILLECHECK_MAX_PIXELS" in err


GOOD_CAL = """%YAML:1.0
image_width: {w}
image_height: {h}
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ {f}, 0., {cx}, 0., {f}, {cy}, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
plane_rvec: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0., 0., 0. ]
plane_tvec: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0., 0., 250. ]
"""


@pytest.mark.parametrize("text,message", [
    ("{{ this is: [not yaml", "not a valid YAML"),
    ("image_width: 10\n", "missing required key"),
    (GOOD_CAL.replace("data: [ {f}, 0., {cx}", "data: [ 0., 0., {cx}"), "not a valid (invertible) camera matrix"),
    (GOOD_CAL.replace("image_width: {w}", "image_width: 999"), "uncropped and at its full size"),  # what to do
    ("", "empty calibration file"),
    # the board's corners, read where a view of the board is refused (exit 3 with a KeyError before)
    (GOOD_CAL + "board_width: nine\nboard_height: 6\n", "board_width must be a whole number"),
    (GOOD_CAL + "board_width: 9\n", "missing required key 'board_height'"),
])
def test_bad_calibration_files(capsys, scan, tmp_path, text, message):
    img = cv2.imread(str(scan / "good.png"), cv2.IMREAD_GRAYSCALE)
    h, w = img.shape
    p = tmp_path / "cal.yaml"
    p.write_text(text.format(w=w, h=h, f=2500.0, cx=w / 2, cy=h / 2))
    code, _, err = run(capsys, "inspect", scan / "good.png", "--calibration", p, "--out", tmp_path / "o")
    assert code == 2, err
    assert message in err and err.count("\n") == 1


@pytest.mark.parametrize("text,message", [
    ("dot_pitch_mm: {nominal: 2.5, min: 2.6, max: 2.4}\ncell_pitch_mm: {nominal: 6, min: 5.8, max: 6.2}\n"
     "line_pitch_mm: {nominal: 10, min: 9.8, max: 10.2}\ndot_diameter_mm: {nominal: 1.45, min: 1.3, max: 1.6}\n",
     "greater than max"),
    ("dot_pitch_mm: {nominal: 2.5, min: -2.4, max: 2.6}\ncell_pitch_mm: {nominal: 6, min: 5.8, max: 6.2}\n"
     "line_pitch_mm: {nominal: 10, min: 9.8, max: 10.2}\ndot_diameter_mm: {nominal: 1.45, min: 1.3, max: 1.6}\n",
     "must not be negative"),
    ("- a list\n", "a YAML mapping"),
])
def test_bad_profiles(capsys, scan, tmp_path, text, message):
    p = tmp_path / "profile.yaml"
    p.write_text(text)
    code, _, err = run(capsys, "inspect", scan / "good.png", "--dpi", "200", "--standard", p, "--out", tmp_path / "o")
    assert code == 2 and message in err and str(p) in err


def test_unwritable_output_leaves_nothing(capsys, scan, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, _, err = run(capsys, "inspect", scan / "good.png", "--dpi", "200", "--out", blocker / "sub")
    assert code == 2 and "cannot" in err and err.count("\n") == 1
    code, _, err = run(capsys, "calibrate", scan / "good.png", "--board", "9x6", "--square", "12",
                       "--output", blocker / "cam.yaml")
    assert code == 2
    code, _, err = run(capsys, "report", tmp_path, "--html", blocker / "qa.html")
    assert code == 2


def test_disk_full_keeps_earlier_good_output(capsys, scan, tmp_path, monkeypatch):
    out = tmp_path / "o"
    code, _, _ = run(capsys, "inspect", scan / "good.png", "--dpi", "200", "--out", out)
    assert code == 0
    before = {p.name: p.read_bytes() for p in (out / "good").iterdir()}
    real_open = open

    class Full:
        def __init__(self, fh):
            self.fh = fh

        def write(self, data):
            raise OSError(errno.ENOSPC, "No space left on device")

        def __getattr__(self, k):
            return getattr(self.fh, k)

        def __enter__(self):
            return self

        def __exit__(self, *a):
            self.fh.close()

    def full_open(path, mode="r", *a, **k):
        fh = real_open(path, mode, *a, **k)
        return Full(fh) if "w" in mode and ".tmp" in str(path) else fh

    import braillecheck.fileio as fio

    monkeypatch.setattr(fio, "open", full_open, raising=False)
    code, _, err = run(capsys, "inspect", scan / "good.png", "--dpi", "200", "--out", out)
    assert code == 2 and "No space left" in err and err.count("\n") == 1
    after = {p.name: p.read_bytes() for p in (out / "good").iterdir()}
    assert after == before  # untouched, and no temporary files left behind


def test_interrupt_in_a_batch(capsys, scan, tmp_path, monkeypatch):
    import shutil

    for i in range(3):
        shutil.copy(scan / "good.png", tmp_path / f"s{i}.png")
    from braillecheck.pipeline import Inspector

    real = Inspector.inspect
    calls = {"n": 0}

    def flaky(self, image, name=None):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(self, image, name)

    monkeypatch.setattr(Inspector, "inspect", flaky)
    out = tmp_path / "o"
    code, _, err = run(capsys, "inspect", tmp_path / "s0.png", tmp_path / "s1.png", tmp_path / "s2.png", "--dpi", "200",
                       "--out", out)
    assert code == 130 and "interrupted" in err
    assert (out / "s0" / "summary.json").is_file()
    assert not (out / "s1").exists() or not any((out / "s1").iterdir())
    assert not (out / "s2").exists()


def test_batch_keeps_going_past_an_unreadable_sheet(capsys, scan, tmp_path):
    out = tmp_path / "o"
    code, stdout, err = run(capsys, "inspect", scan / "text.png", scan / "good.png", "--dpi", "200", "--out", out)
    assert code == 2  # the worst sheet's: an unreadable file is bad input
    assert "text.png" in err and (out / "good" / "summary.json").is_file()
    assert json.loads((out / "batch.json").read_text())["sheets"][0]["state"] == "error"


def test_two_jobs_give_the_same_results(capsys, scan, tmp_path):
    import shutil

    import pandas as pd

    for i in range(2):
        shutil.copy(scan / "good.png", tmp_path / f"s{i}.png")
    code, _, err = run(capsys, "inspect", tmp_path / "s0.png", tmp_path / "s1.png", "--dpi", "200", "--jobs", "2",
                       "--out", tmp_path / "o")
    assert code == 0, err
    a = pd.read_csv(tmp_path / "o" / "s0" / "dots.csv")
    b = pd.read_csv(tmp_path / "o" / "s1" / "dots.csv")
    pd.testing.assert_frame_equal(a, b)


@pytest.mark.parametrize("args,message", [
    (["report", "{missing}", "--html", "{tmp}/r.html"], "no such folder"),
    (["report", "{tmp}", "--html", "{tmp}/r.html"], "holds no inspection results"),
    (["synth", "{tmp}/s", "--text", "{missing}"], "no such file"),
    (["synth", "{tmp}/s", "--size", "10x10"], "--size"),
    (["synth", "{tmp}/s", "--defect", "smudge"], "unknown defect"),
    (["demo", "{blocker}/sub"], "cannot"),
    (["inspect", "{blocker}", "--dpi", "200", "--min-strength", "0"], "--min-strength"),
    # (5 was taken, then the sheet had no dots, the option unnamed; session 22)
    (["inspect", "{blocker}", "--dpi", "200", "--min-strength", "5"],
     "--min-strength 5: out of its range, above 0 and at most 0.9"),
    (["inspect", "{blocker}", "--dpi", "200", "--expect", "{empty}"], "holds no braille"),  # was 'wrong job: 0 %'
    (["synth", "{tmp}/s", "--text", "{empty}"], "holds no braille"),
])
def test_other_commands_bad_input(capsys, tmp_path, args, message):
    blocker = tmp_path / "blocker"
    blocker.write_text("x")
    (tmp_path / "empty.brf").write_text("\n  \n")  # blank lines only
    args = [a.format(tmp=tmp_path, missing=tmp_path / "missing.brf", blocker=blocker, empty=tmp_path / "empty.brf")
            for a in args]
    code, _, err = run(capsys, *args)
    assert code == 2, err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_matched_detector_on_ink_is_refused(capsys, scan, tmp_path):
    # ink dots have no highlight and shadow for the matched filter (this crashed with a TypeError)
    out = tmp_path / "out"
    code, _, err = run(capsys, "inspect", scan / "good.png", "--dpi", "200", "--ink", "--detector", "matched",
                       "--out", out)
    assert code == 2 and "--detector threshold" in err and err.count("\n") == 1 and "Traceback" not in err, err
    assert not out.exists() or not any(out.iterdir())


def test_no_sheet_found_names_a_scale_far_off_too():
    """A calibration made with --square 25 for a 12 mm board rectifies the sheet at half its size: the paper's
    edge is not found and a new user was told only to photograph the whole sheet. Where the detections are
    typically far from any braille dot pitch apart, the scale is named beside the missing paper."""
    from braillecheck.dots.diagnose import explain_failure

    gy, gx = np.mgrid[0:6, 0:8]
    xy_mm = np.c_[gx.ravel(), gy.ravel()] * 1.2  # dots 1.2 mm apart: the sheet at half its size
    info = {"sheet": {"found": False, "why": "no edge of the paper was found"}}
    why = explain_failure(info, xy_mm, (2.2, 2.6))
    assert why.startswith("no sheet found") and "scale far off" in why and "--square" in why, why
    right = explain_failure(info, xy_mm * 2.5 / 1.2, (2.2, 2.6))
    assert "scale far off" not in right, right


@pytest.mark.slow
@pytest.mark.parametrize("told, says", [("300", "--dpi 200 (201 dpi as read"), ("400", "Try --dpi 200"),
                                        ("100", "try --dpi 200")])
def test_a_scale_given_finer_than_the_scans_is_named(capsys, scan, tmp_path, told, says):
    """A 200 dpi scan told 300 or 400 dpi: its dots look 2/3 or 1/2 of their size and pitch. A new user was refused
    as 'pits only, try --side verso' or 'no lattice', the scale never named (the other way round, told 150 dpi, it
    was). The refusal now names the scale the sheet reads at: from the detections' spacing (told 300: 1.67 mm
    apart) or, where the detector looking for dots twice their size finds other things at braille-like spacings
    (told 400), from reading the sheet at the scale it shows; told 100 dpi the scale was said far off, and now the
    scale to try is named too."""
    code, _, err = run(capsys, "inspect", scan / "good.png", "--dpi", told, "--out", tmp_path / "out")
    assert code == 1 and ("is the scale right" in err or "scale far off" in err) and says in err, err
    assert err.count("\n") == 1 and "Traceback" not in err
    # the scale leads, before the other causes' advice (new user 24: --dpi 600 on a 300 dpi scan led with "--side
    # verso ... --light"), and the scale read from the standard's pitches may be another standard's (the scale
    # check's warning says so: a 200 dpi DSBI page told 300 was told "Try --dpi 217", which passed its pitches)
    scale_said = "is the scale right" if "is the scale right" in err else "scale far off"
    assert "--side verso" not in err or err.index(scale_said) < err.index("--side verso"), err
    if scale_said == "is the scale right":
        assert "or the sheet is made to another standard than marburg-medium" in err, err


@pytest.mark.parametrize("data, kind", [(b"%PDF-1.7\n%\xe2\xe3\xcf\xd3\n1 0 obj", "a PDF document"),
                                        (b"%!PS-Adobe-3.0\n", "a PostScript document")])
def test_a_document_given_as_the_sheet_or_the_job_is_named(capsys, scan, tmp_path, data, kind):
    """A PDF given by mistake was 'not a readable image (unknown format or corrupt data)' as a sheet and, as the
    job, 'line 1: character '¬' is not North American ASCII braille' (new user 20): each is named, with what to
    give instead; a sheet image given as the job too."""
    doc = tmp_path / "page.pdf"
    doc.write_bytes(data + b"\n" * 64)
    code, _, err = run(capsys, "inspect", doc, "--dpi", "200", "--out", tmp_path / "o1")
    assert code == 2 and f"{kind}, not an image" in err and "PNG or TIFF" in err and err.count("\n") == 1, err
    for job, named in ((doc, kind), (scan / "good.png", "a PNG image")):
        code, _, err = run(capsys, "inspect", scan / "good.png", "--dpi", "200", "--expect", job, "--out",
                           tmp_path / "o2")
        assert code == 2 and f"{named}, not a braille job" in err and err.count("\n") == 1, err


def test_a_brf_that_begins_like_a_bitmap_is_still_a_job(tmp_path):
    from braillecheck.braille import load_pages

    job = tmp_path / "bm.brf"
    job.write_text("BMP ,H5\n")  # a BRF line beginning with BM: braille, not a BMP's header
    assert load_pages(job)[0][0]


@pytest.mark.parametrize("args, option", [(["inspect", "{sheet}", "--dpi", "200", "--out", "{tmp}/o",
                                            "--pdf", "{tmp}/qa.html"], "--pdf"),
                                           (["inspect", "{sheet}", "--dpi", "200", "--out", "{tmp}/o",
                                            "--report", "{tmp}/qa.pdf"], "--report"),
                                           (["report", "{tmp}", "--html", "{tmp}/qa.pdf"], "--html"),
                                           (["report", "{tmp}", "--html", "{tmp}/qa.html", "--csv", "{tmp}/v.json"],
                                            "--csv")])
def test_an_output_named_for_another_kind_of_file_is_refused(capsys, scan, tmp_path, args, option):
    """`--pdf out.html` wrote a PDF under .html, which a browser showed as garbage (new user 20): a name whose
    suffix is another known kind's is refused before any work; nothing is written."""
    args = [a.format(sheet=scan / "good.png", tmp=tmp_path) for a in args]
    code, _, err = run(capsys, *args)
    assert code == 2 and f"{option} " in err and "give a name ending in" in err and err.count("\n") == 1, err
    assert not (tmp_path / "o").exists() and not (tmp_path / "qa.html").exists()
