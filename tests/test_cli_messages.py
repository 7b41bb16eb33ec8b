"""The command line's messages and options (session 24, cli24): what new user 23 and review 23 found said wrongly
or not at all. Each test fails on main 40b375b."""

import dataclasses
import json

import pytest
from conftest import run


@pytest.fixture(scope="module")
def small_view(tmp_path_factory):
    """Three lines of the nominal camera scene, its image and true calibration written (the messages do not depend
    on the text's length: #17, a small sheet)."""
    import cv2

    from braillecheck import scenes as SC
    from braillecheck import synth as S

    root = tmp_path_factory.mktemp("small_view")
    cond = dataclasses.replace(SC.condition_by_name("nominal"), text="\n".join(S.DEFAULT_TEXT.splitlines()[:3]))
    scene = SC.render_condition(cond, seed=3)
    cv2.imwrite(str(root / "sheet.png"), scene.image)
    scene.camera_model().save(root / "cam.yaml")
    return scene, root


@pytest.mark.parametrize("value", ["0.99", "1"])
def test_min_strength_near_the_median_dot_is_refused(capsys, tmp_path, value):
    """Review 23 (HIGH): --min-strength 0.99 or 1 read 205 or 163 of the nominal scene's 362 dots and passed with exit
    0. Measured (benchmarks/README.md, session 24): up to 0.9 every dot is read on the nominal camera and scan scenes;
    above it a sound sheet's own dots are dropped. Refused, before any image is read."""
    (tmp_path / "s.png").write_bytes(b"x")
    code, _, err = run(capsys, "inspect", tmp_path / "s.png", "--dpi", "200", "--min-strength", value)
    assert code == 2 and f"--min-strength {value}: out of its range, above 0 and at most 0.9" in err, err
    from braillecheck.errors import BrailleCheckError
    from braillecheck.options import DotOptions, DotSettings

    with pytest.raises(BrailleCheckError, match="at most 0.9"):
        DotSettings.parse(DotOptions(min_strength=float(value)))


def test_dots_a_raised_min_strength_drops_make_the_sheet_incomplete_not_pass():
    """The guard behind the range: dots dropped under min_strength whose shading is then said as printed ink (so the
    weak-site pass is skipped) are counted on the lattice's empty sites; the sheet is incomplete, not passed, and
    the warning names min_strength. (min_strength 0.99 set past the parse to stand for a sheet whose own dots fall
    under a value in the range.)"""
    from braillecheck import scenes as SC
    from braillecheck.options import DotOptions

    scene = SC.render_condition(SC.condition_by_name("nominal"), seed=101)  # (review 23's scene: its 362 dots)
    ok = SC.inspector_for(scene, dot_options=DotOptions(min_strength=0.9)).inspect(scene.image, name="s")
    assert len(ok.dots) == len(scene.truth["dots"]) and ok.summary["verdict"] == "pass"
    insp = SC.inspector_for(scene)
    insp.dot_settings = dataclasses.replace(insp.dot_settings, min_strength=0.99)
    res = insp.inspect(scene.image, name="s")
    assert len(res.dots) < 0.8 * len(scene.truth["dots"])  # (the dots dropped: what the guard is for)
    assert res.summary["verdict"] == "incomplete" and not res.passed, res.summary["verdict"]
    said = [w for w in res.summary["warnings"] if "min_strength=0.99" in w and "of the lattice's empty sites" in w]
    assert len(said) == 1 and "not passed" in said[0], res.summary["warnings"]
    n = int(said[0].split(" of the lattice")[0])
    assert n >= 0.8 * (len(scene.truth["dots"]) - len(res.dots)), (n, len(res.dots))
    # the cause is the option's, and so is the advice (review 24: it was the light's, "photograph it again")
    assert res.summary["incomplete"]["causes"] == ["min_strength"], res.summary["incomplete"]["causes"]
    inc = [w for w in res.summary["warnings"] if w.startswith("incomplete:")]
    assert len(inc) == 1 and "lower --min-strength" in inc[0] and "photograph it again" not in inc[0], inc


def test_a_printed_sheet_read_whole_at_a_raised_min_strength_is_not_incomplete():
    """Review 24: a printed sheet at min_strength 0.5 (the value a user tries when 0.4 reads 7 ink strokes as dots)
    read all its 149 dots, yet its ink strokes on empty sites, 6+ sigma out, were counted as dots min_strength
    dropped and the sheet was said incomplete. Only candidates the default would read as dots count."""
    from braillecheck import scenes as SC
    from braillecheck import synth as S
    from braillecheck.options import DotOptions

    text = "\n".join(line[:8] for line in S.DEFAULT_TEXT.splitlines())
    scene = SC.render_condition(SC.NOMINAL.replace(name="n", noise=0.0, print_contrast=0.3, text=text), seed=2)
    res = SC.inspector_for(scene, dot_options=DotOptions(min_strength=0.5)).inspect(scene.image, name="p")
    ev = SC.evaluate(scene, res)
    assert ev["tp"] == ev["n_true"] and ev["stray"] == 0, ev  # (every dot read: nothing dropped)
    assert res.summary.get("incomplete") is None, res.summary.get("incomplete")
    assert not [w for w in res.summary["warnings"] if "min_strength=0.5" in w], res.summary["warnings"]


@pytest.mark.parametrize("level", ["0.5451", "0.9"])
def test_a_fixed_threshold_refusal_names_the_threshold_first(capsys, small_view, tmp_path, level):
    """New user 23: --detector threshold --threshold 0.5451 was refused as "all detections read as pits ... check
    --light", 0.9 as "no sheet found ... the calibration's scale is wrong". The threshold is named as the likely
    cause, first, with what to try."""
    _, root = small_view
    code, _, err = run(capsys, "inspect", root / "sheet.png", "--calibration", root / "cam.yaml", "--detector",
                       "threshold", "--threshold", level, "--out", tmp_path / "o")
    assert code == 1, err
    line = [x for x in err.splitlines() if "error:" in x]
    assert len(line) == 1, err
    cause = line[0].split(": ", 3)[-1]
    assert f"the fixed --threshold {level} is the likely cause" in cause and "try --threshold otsu" in cause, cause
    assert cause.index("--threshold") < min([cause.index(w) for w in ("--light", "calibrat") if w in cause] + [9999])


@pytest.mark.parametrize("args,message", [
    (["--detector", "matched", "--threshold", "0.5"], "--threshold 0.5: the threshold detector's"),
    (["--detector", "matched", "--weighted-centroid"], "--weighted-centroid: the threshold detector's"),
    (["--detector", "threshold", "--min-strength", "0.6"], "--min-strength 0.6: the matched detector's"),
    (["--ink", "--min-strength", "0.6"], "--min-strength 0.6: the matched detector's"),
    (["--ink", "--light", "top"], "--light top: ink dots have no highlight and shadow"),
])
def test_options_that_cannot_apply_are_refused(capsys, tmp_path, args, message):
    """New user 23: options the detection never uses were ignored unsaid; those meaningless with the others given
    are refused at once (exit 2, one line)."""
    (tmp_path / "s.png").write_bytes(b"x")
    code, _, err = run(capsys, "inspect", tmp_path / "s.png", "--dpi", "200", *args)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1, err


def test_options_one_sheet_did_not_use_are_said_once(capsys, small_view, tmp_path):
    """--threshold and --weighted-centroid on a sheet the auto detector reads as embossed, and --ink on embossed
    dots: said once on stderr and in summary.json's warnings (they were ignored unsaid)."""
    _, root = small_view
    code, _, err = run(capsys, "inspect", root / "sheet.png", "--calibration", root / "cam.yaml", "--threshold",
                       "0.5", "--weighted-centroid", "--out", tmp_path / "o")
    assert code == 0, err
    assert err.count("--threshold 0.5 and --weighted-centroid not used") == 1, err
    warnings = json.loads((tmp_path / "o" / "sheet" / "summary.json").read_text())["warnings"]
    assert sum("--threshold 0.5 and --weighted-centroid not used" in w for w in warnings) == 1, warnings
    code, _, err = run(capsys, "inspect", root / "sheet.png", "--calibration", root / "cam.yaml", "--ink",
                       "--out", tmp_path / "o2")
    assert err.count("--ink given, but the dots look embossed") == 1, err
    code, _, err = run(capsys, "inspect", root / "sheet.png", "--calibration", root / "cam.yaml", "--out",
                       tmp_path / "o3")
    assert "not used" not in err and "look embossed" not in err, err


@pytest.mark.parametrize("name,advice", [("photo.HEIC", "heif-convert photo.HEIC out.jpg"),
                                         ("img.CR2", "dcraw -T img.CR2")])
def test_a_heic_or_raw_file_named_directly_gets_the_folders_advice(capsys, tmp_path, name, advice):
    """New user 23: a HEIC or CR2 file named directly was "not a readable image" with no advice; the folder walker
    told what to do. Named directly: the same advice, with a command."""
    (tmp_path / name).write_bytes(b"ftypheic not decodable")
    code, _, err = run(capsys, "inspect", tmp_path / name, "--dpi", "200", "--out", tmp_path / "o")
    assert code == 2 and "not a readable image" not in err and advice in err, err
    assert ("save it as JPEG or PNG" if name.endswith("HEIC") else "export it as TIFF, PNG or JPEG") in err


def test_a_folders_skipped_files_are_grouped_by_reason(tmp_path, capsys):
    """Review 23 (9): a DSBI folder's note repeated "(not an image: only .png, .jpg, ... are read)" once per .txt
    file, 20 times. Each reason is said once, after its files."""
    from braillecheck.fileio import collect_images

    (tmp_path / "page.jpg").write_bytes(b"x")
    for i in range(25):
        (tmp_path / f"page{i:02d}.txt").write_text("x")
    (tmp_path / "scan 2.pdf").write_bytes(b"%PDF-1.4")
    notes: list = []
    collect_images([tmp_path], "sheet", notes=notes)
    assert len(notes) == 1 and notes[0].count("not an image: only") == 1, notes
    assert "26 files skipped" in notes[0] and "page00.txt, page01.txt" in notes[0] and "and 5 more" in notes[0]
    assert "pdftoppm -r 300 -png 'scan 2.pdf' page" in notes[0], notes


@pytest.mark.parametrize("told", ["150", "180"])
def test_a_wrong_dpi_is_told_the_resolution_the_pitches_point_to(capsys, scan200, tmp_path, told):
    """New user 23: --dpi 150 on a 200 dpi scan got "is the scanner's resolution (--dpi / --px-per-mm) right?"
    without the resolution to try. Named: the nearest common dpi with its px/mm."""
    code, _, err = run(capsys, "inspect", scan200, "--dpi", told, "--out", tmp_path / "o")
    said = [x for x in err.splitlines() if "scale check" in x]
    assert len(said) == 1 and "The pitches point to 200 dpi (7.87 px/mm" in said[0], err
    assert f"against the {told} dpi" in said[0] and "give --dpi 200;" in said[0], said


def test_the_scale_check_names_no_resolution_where_the_pitches_disagree():
    """Pitches off unlike each other (a sheet to another standard, a skewed scan) point to no one resolution."""
    import pandas as pd

    from braillecheck.sanity import scale_check
    from braillecheck.standards import load_profile

    rows = [(k, v) for k, v in (("dot_horizontal", 2.5 * 1.10), ("dot_vertical", 2.5 * 0.92), ("cell", 6.0 * 1.10),
                                ("line", 10.0 * 0.92)) for _ in range(10)]
    sc = scale_check(pd.DataFrame(rows, columns=["kind", "value_mm"]), load_profile("marburg-medium"),
                     mode="scanner", px_per_mm=200 / 25.4)
    assert sc["warning"] and "point to" not in sc["warning"], sc["warning"]
    rows = [(k, v * 4 / 3) for k, v in (("dot_horizontal", 2.5), ("dot_vertical", 2.5), ("cell", 6.0),
                                        ("line", 10.0)) for _ in range(10)]
    sc = scale_check(pd.DataFrame(rows, columns=["kind", "value_mm"]), load_profile("marburg-medium"),
                     mode="scanner", px_per_mm=150 / 25.4)
    assert "point to 200 dpi (7.87 px/mm" in sc["warning"], sc["warning"]
    # a condition, not an order (review 24: a sheet embossed 20 % large, scanned at the 200 dpi given, was told
    # "try --dpi 240", which passes it): the other reading is said too
    assert "if the scan was made at 200 dpi, give --dpi 200" in sc["warning"], sc["warning"]
    assert "if it was scanned at the 150 dpi given, the braille itself is 33 % larger" in sc["warning"], sc["warning"]


def test_a_failed_rerun_keeps_the_earlier_result_as_it_was(capsys, scan200, tmp_path):
    """New user 23: a re-run into the folder holding a sheet's result, refused (here a wrong --dpi), removed the
    earlier result. It is kept as it was and named as not this run's; batch.json lists this run's error."""
    out = tmp_path / "o"
    code, _, err = run(capsys, "inspect", scan200, "--dpi", "200", "--out", out)
    assert code == 0, err
    before = {f.name: f.read_bytes() for f in (out / "page").iterdir() if f.is_file()}
    code, _, err = run(capsys, "inspect", scan200, "--dpi", "400", "--out", out)
    assert code in (1, 2) and "error" in err, err
    assert {f.name: f.read_bytes() for f in (out / "page").iterdir() if f.is_file()} == before
    assert f"{out / 'page'} holds an earlier run's result of this image, kept as it was" in err, err
    sheet = json.loads((out / "batch.json").read_text())["sheets"][0]
    assert sheet["state"] == "error" and sheet["earlier_outdir"] == str(out / "page"), sheet


def test_counts_of_one_are_singular():
    """Review 23 (9): "1 lattice sites", "cells 10-10", "x 54-54 mm"; new user 23: "1 violations, 1 findings"."""
    from braillecheck.batch import _fmt_line
    from braillecheck.pipeline import InspectionResult
    from braillecheck.unread import message

    inc = {"unread_sites": 1, "share_pct": 0.3, "clipped_white_pct": 0, "sheet_at_white_pct": 0,
           "sides": {"recto": {"lines": [3], "cells": [9, 9], "region_mm": [54.2, 30.0, 54.4, 33.0], "at_white": 0,
                               "at_black": 0, "weak_unread": 1}}}
    said = message(inc)
    assert said.startswith("incomplete: 1 lattice site in") and "line 4, cell 10 (x 54 mm, y 30-33 mm)" in said, said
    rec = {"state": "fail", "path": "a.png", "seconds": 1.0, "dots": 1, "violations": 1, "findings": 1,
           "outdir": "o/a", "unread_sites": 1}
    line = _fmt_line(rec)
    assert "(1 dot, 1 violation, 1 finding, 1 lattice site could not be read" in line, line
    assert "(2 dots, 0 violations, 2 findings" in _fmt_line(dict(rec, dots=2, violations=0, findings=2))
    assert "incomplete" in InspectionResult.passed.__doc__


def test_a_real_small_dot_a_raised_min_strength_drops_is_said_and_not_passed():
    """New user 24: at --min-strength 0.9 (in the range) a real 0.9 mm dot (a defect: at the default a dot_diameter
    violation) was dropped, fewer than 3 such candidates were said in summary.json only, and the sheet PASSed with
    exit 0. One candidate as strong as the default reads as a dot is now warned of, the sheet incomplete, the cause
    and the advice the option's."""
    from braillecheck import scenes as SC
    from braillecheck.options import DotOptions

    cond = SC.NOMINAL.replace(name="small", defects=("undersized_dot:line=3,cell=0,dot=1,diameter_mm=0.8",),
                              clean=False)
    scene = SC.render_condition(cond, seed=101)
    base = SC.inspector_for(scene).inspect(scene.image, name="s")
    assert (base.violations["kind"] == "dot_diameter").any(), base.violations  # (the default reads it: a defect)
    res = SC.inspector_for(scene, dot_options=DotOptions(min_strength=0.9)).inspect(scene.image, name="s")
    if len(res.dots) == len(base.dots):  # (read at 0.9 all the same: nothing dropped, nothing to say)
        pytest.skip("the undersized dot stands above min_strength 0.9 in this render")
    assert res.summary["verdict"] != "pass" and not res.passed, res.summary["verdict"]
    said = [w for w in res.summary["warnings"] if "min_strength=0.9 given" in w]
    assert len(said) == 1, res.summary["warnings"]
    assert res.summary["incomplete"]["causes"] == ["min_strength"], res.summary["incomplete"]
