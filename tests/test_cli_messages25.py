"""The command line's messages and options (session 25, cli25): what new user 24 (its items 6-17) and review 24 (7)
found said wrongly or not at all. Each test fails on main 667ab65."""

import json

import numpy as np
import pytest
from conftest import run


@pytest.fixture(scope="module")
def scan200(tmp_path_factory):
    """Three lines of the default text, scanned at 200 dpi; and the default text with a small dot, over-exposed (x1.35:
    its highlights clipped, some dots' base diameters not measured, as test_clipped's)."""
    import cv2

    from braillecheck import synth as S

    root = tmp_path_factory.mktemp("scan200_25")
    S.render_scanner_sheet(root, "page", S.SheetSpec(pages_text="\n".join(S.DEFAULT_TEXT.splitlines()[:3])), dpi=200,
                           seed=3)
    spec = S.SheetSpec(pages_text=S.DEFAULT_TEXT, defects=[  # (test_clipped's scene)
        dict(kind="undersized_dot", line=3, cell=0, dot=1, diameter_mm=0.9)])
    t = S.render_scanner_sheet(root, "small", spec, dpi=200, seed=2)
    grey = cv2.imread(str(root / t["file"]), 0).astype(np.float32)
    cv2.imwrite(str(root / "over.png"), np.clip(grey * 1.35, 0, 255).astype(np.uint8))
    return root


def test_diameters_not_measured_are_said_on_the_line_and_in_batch_json(capsys, scan200, tmp_path):
    """New user 24 (6): a PASS with 43 dots' base diameters not measured (a glare) said it on stderr and in
    summary.json only; the PASS line and batch.json were silent (batch.json's unchecked_dots counts --expect's
    dots outside the view). Said on the line, counted in batch.json's unmeasured_diameters."""
    out = tmp_path / "o"
    code, stdout, err = run(capsys, "inspect", scan200 / "over.png", "--dpi", "200", "--light", "top", "--out", out)
    n = json.loads((out / "over" / "summary.json").read_text())["counts"].get("diameters_not_measured", 0)
    assert n >= 1, err
    line = stdout.splitlines()[0]
    assert f", {n} diameter{'s' if n > 1 else ''} not measured (see the warning): not checked" in line, line
    assert json.loads((out / "batch.json").read_text())["sheets"][0]["unmeasured_diameters"] == n
    code, stdout, err = run(capsys, "inspect", scan200 / "page.png", "--dpi", "200", "--light", "top", "--out",
                            tmp_path / "o2")
    assert code == 0 and "not measured" not in stdout, stdout
    assert json.loads((tmp_path / "o2" / "batch.json").read_text())["sheets"][0]["unmeasured_diameters"] == 0


def test_a_failed_reruns_kept_result_is_in_the_report(capsys, scan200, tmp_path):
    """New user 24 (8), review 24 (7): `report` after a failed re-run listed the sheet as error and left its kept
    earlier result out of the HTML and the CSV (other earlier runs' folders were reported). Included, marked as an
    earlier run's, the re-run's failure said."""
    import pandas as pd

    out = tmp_path / "o"
    code, _, err = run(capsys, "inspect", scan200 / "page.png", "--dpi", "200", "--out", out)
    assert code == 0, err
    code, _, err = run(capsys, "inspect", scan200 / "page.png", "--dpi", "400", "--out", out)
    assert code in (1, 2) and "kept as it was" in err, err
    html, csv = tmp_path / "r.html", tmp_path / "r.csv"
    code, stdout, err = run(capsys, "report", out, "--html", html, "--csv", csv)
    assert code == 0, err
    page = html.read_text()
    assert "id='sheet-page'" in page, "the kept result's section is missing"
    assert "an earlier run&#x27;s result, kept: this run&#x27;s re-run could not be inspected" in page
    rows = pd.read_csv(csv)
    # (in this run's state, as batch.json counts it; the earlier result's verdict in the reason: new user 26)
    assert len(rows) == 1 and rows["state"].iloc[0] == "error" and "(pass)" in rows["reason"].iloc[0], rows
    assert "an earlier run's result, kept: this run's re-run could not be inspected" in rows["reason"].iloc[0]
    assert str(out / "page") in rows["reason"].iloc[0]
    from braillecheck.report import find_records, pdf_pages

    pages = pdf_pages(find_records([out]))
    kept_head = "page: could not be inspected; an earlier run's result, kept: PASS"
    assert any(kept_head in head and any("re-run could not be inspected" in t for t in body)
               for head, body, _ in pages), [p[0] for p in pages]


@pytest.mark.slow
def test_a_wrong_lights_entry_is_named_not_blamed_on_a_move(lit_camera_views):
    """New user 24 (9): --lights top,top,bottom,right for images lit top, left, bottom, right was refused as "the sheet
    or the camera moved between shots (moved by up to 0.70 mm)". Each image's shading is tested against its entry:
    the wrong entry is named, with the light its image shows. (17): --side verso with --lights was told "under the
    light given (--light 270)", no --light given."""
    from braillecheck.errors import BrailleCheckError
    from braillecheck.lights import parse_lights
    from braillecheck.photometric import inspect_lit
    from braillecheck.pipeline import Inspector

    # the first four of conftest's lit camera views (test_height's, test_glare_diameters'): the sheet lying still
    # under the lights top, left, bottom, right
    root, truth = lit_camera_views
    files = [str(root / f) for f in truth["lit"]["files"]][:4]
    ins = Inspector(calibration=root / "camera.yaml")
    with pytest.raises(BrailleCheckError) as exc:
        inspect_lit(ins, files, parse_lights("top,top,bottom,right"))
    said = str(exc.value)
    assert "--lights entry 2 (top)" in said and "about left" in said and "moved between shots" not in said, said
    assert "entry 1" not in said and "entry 3" not in said and "entry 4" not in said, said
    # (17) --side verso on its bumps: the light named is the first entry's, not a --light the user never gave
    with pytest.raises(BrailleCheckError) as exc:
        inspect_lit(Inspector(calibration=root / "camera.yaml", side="verso"), files,
                    parse_lights("top,left,bottom,right"))
    said = str(exc.value)
    assert "under the first --lights entry's light (top)" in said and "light given" not in said, said
    assert "light=" not in said and "check also --lights' entries" in said, said


@pytest.mark.parametrize("args,message", [
    (["--lights", "top,bottom", "--light", "bottom"], "--light bottom: with --lights each image's light is given"),
    (["--lights", "top,bottom", "--ink"], "--ink: --lights measures embossed dots' heights"),
])
def test_options_lights_does_not_use_are_refused(capsys, tmp_path, args, message):
    """New user 24 (11): --lights with --light (the first light used, unsaid) or --ink (heights measured all the same)
    were taken without a word; refused, one line, exit 2, before any image is read."""
    for n in ("a.png", "b.png"):
        (tmp_path / n).write_bytes(b"x")
    code, _, err = run(capsys, "inspect", tmp_path / "a.png", tmp_path / "b.png", "--dpi", "200", *args,
                       "--out", tmp_path / "o")
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1, err


def test_no_shared_light_with_a_given_light_is_said(capsys, scan200, tmp_path):
    """New user 24 (11): --no-shared-light with --light top has nothing to turn off (only --light auto borrows the
    batch's light): said once; without --light nothing is said."""
    code, _, err = run(capsys, "inspect", scan200 / "page.png", "--dpi", "200", "--light", "top", "--no-shared-light",
                       "--out", tmp_path / "o")
    assert code == 0 and err.count("--no-shared-light: nothing to turn off") == 1, err
    code, _, err = run(capsys, "inspect", scan200 / "page.png", "--dpi", "200", "--no-shared-light",
                       "--out", tmp_path / "o2")
    assert code == 0 and "--no-shared-light" not in err, err


def test_a_forced_orientation_the_sheet_contradicts_is_said(capsys, scan200, tmp_path):
    """New user 24 (10): --orientation 90 forced on an upright sheet FAILed with its pitches off, an 8-dot braille and a
    scale check warning, no word of --orientation. Where the sheet's own reading is the other axis, the first
    warning says the orientation given, and to drop it; the sheet turned by 90 deg and given its turn is not told
    so."""
    import cv2

    code, _, err = run(capsys, "inspect", scan200 / "page.png", "--dpi", "200", "--orientation", "90", "--out",
                       tmp_path / "o")
    warned = [x for x in err.splitlines() if "warning" in x]
    assert warned and "--orientation 90 was given, but the sheet reads upright" in warned[0], err
    assert "drop it (--orientation auto finds the turn)" in warned[0], err
    summary = json.loads((tmp_path / "o" / "page" / "summary.json").read_text())
    assert summary["warnings"][0].startswith("--orientation 90 was given"), summary["warnings"]
    cv2.imwrite(str(tmp_path / "turned.png"), np.rot90(cv2.imread(str(scan200 / "page.png"), 0)))
    code, _, err = run(capsys, "inspect", tmp_path / "turned.png", "--dpi", "200", "--out", tmp_path / "o2")
    turn = json.loads((tmp_path / "o2" / "turned" / "summary.json").read_text())["orientation"]["recto"]["rotation_deg"]
    assert code == 0 and turn in (90, 270), err
    code, _, err = run(capsys, "inspect", tmp_path / "turned.png", "--dpi", "200", "--orientation", turn, "--out",
                       tmp_path / "o3")
    assert code == 0 and "--orientation" not in err, err


def test_counts_of_one_are_said_without_s_in_brackets(capsys, scan200, tmp_path):
    """New user 24 (12): "1 hidden file(s)", "1 image(s)", "the job has 1 page(s)", "1 images but --lights has 2
    entries", "report of 1 sheet(s)". Counted words: singular for one, plural for more."""
    from braillecheck.fileio import collect_images

    folder = tmp_path / "f"
    (folder / "sub").mkdir(parents=True)
    (folder / "a.png").write_bytes(b"x")
    (folder / "._a.png").write_bytes(b"x")
    (folder / "sub" / "b.png").write_bytes(b"x")
    (folder / "notes.txt").write_text("x")
    notes: list = []
    collect_images([folder, folder / "a.png"], "sheet", notes=notes)
    said = " | ".join(notes)
    assert "(s)" not in said and "1 hidden file skipped (._a.png: a Mac's resource fork?); name it" in said, said
    assert "1 image in its subfolders is not used" in said and "1 file skipped, not read" in said, said
    assert "1 sheet given more than once" in said, said
    code, _, err = run(capsys, "inspect", scan200 / "page.png", "--dpi", "200", "--lights", "top,left",
                       "--out", tmp_path / "o")
    assert code == 2 and "1 image but --lights has 2 entries" in err, err
    job = tmp_path / "job.brf"
    job.write_text(",H5\n")
    code, _, err = run(capsys, "inspect", scan200 / "page.png", "--dpi", "200", "--expect", job, "--page", "2",
                       "--out", tmp_path / "o")
    assert code == 2 and "(the job has 1 page)" in err, err
    code, _, err = run(capsys, "inspect", scan200 / "page.png", "--dpi", "200", "--out", tmp_path / "o2")
    code, stdout, err = run(capsys, "report", tmp_path / "o2", "--html", tmp_path / "r.html")
    assert code == 0 and "report of 1 sheet:" in stdout, stdout
    assert "<p>1 sheet: " in (tmp_path / "r.html").read_text()


def test_a_batch_says_each_input_on_stdout_and_a_named_dead_link_as_in_a_folder(capsys, scan200, tmp_path):
    """New user 24 (13, 14): an input that could not be inspected had no stdout line ("3 sheets: 0 pass, 2 fail, 1
    could not be inspected" after 2 lines), and a link whose file is gone, named directly, refused the whole batch
    (exit 2, nothing inspected) where in a folder it was noted and the rest ran. README: a link whose file is gone is
    an input that could not be inspected; the rest are inspected and the exit code is the worst sheet's (2)."""
    dead = tmp_path / "gone.png"
    dead.symlink_to(tmp_path / "nowhere.png")
    code, stdout, err = run(capsys, "inspect", dead, scan200 / "page.png", "--dpi", "200", "--out", tmp_path / "o")
    assert code == 2, err
    lines = stdout.splitlines()
    assert any(x.startswith(f"ERROR {dead}: a link to ") and "which does not exist" in x for x in lines), stdout
    assert any(x.startswith("PASS ") for x in lines) and "2 sheets: 1 pass, 0 fail, 1 could not be inspected" in stdout
    sheets = json.loads((tmp_path / "o" / "batch.json").read_text())["sheets"]
    assert [s["state"] for s in sheets] == ["error", "pass"], sheets


def test_a_folder_of_hidden_files_only_says_they_were_skipped(capsys, tmp_path):
    """New user 24 (15): a folder holding only a Mac's ._ file was "folder holds no images", the skipped file unsaid."""
    (tmp_path / "hid").mkdir()
    (tmp_path / "hid" / "._scan.png").write_bytes(b"x")
    code, _, err = run(capsys, "inspect", tmp_path / "hid", "--dpi", "200", "--out", tmp_path / "o")
    assert code == 2 and "folder holds no images (1 hidden file skipped (._scan.png" in err, err
    assert len(err.strip().splitlines()) == 1, err
