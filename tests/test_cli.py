"""The command line: exit codes, one-line errors, files written, through the real entry point."""

import json

import numpy as np
import pandas as pd
import pytest
from conftest import run

from braillecheck import __version__


def test_version_and_help(capsys):
    code, out, _ = run(capsys, "--version")
    assert code == 0 and __version__ in out
    code, out, _ = run(capsys, "--help")
    assert code == 0 and "inspect" in out and "calibrate" in out


def test_usage_error_is_exit_2(capsys):
    code, _, err = run(capsys, "inspect")
    assert code == 2


# one camera: the command's outputs and exit codes do not depend on it (the inspection's accuracy with
# both cameras is test_inspect's)
@pytest.mark.parametrize("scene", ["bench"], indirect=True)
def test_inspect_writes_outputs_and_exit_codes(calibrated, capsys, tmp_path):
    root, truth, _ = calibrated
    out = tmp_path / "out"
    code, stdout, err = run(capsys, "inspect", root / "clean.png", "--calibration", root / "camera.yaml", "--out", out)
    assert code == 0, err
    for f in ("dots.csv", "measurements.csv", "violations.csv", "summary.json", "overlay.png"):
        assert (out / "clean" / f).is_file()
    dots = pd.read_csv(out / "clean" / "dots.csv")
    assert list(dots.columns) == ["dot_id", "line", "cell", "dot", "x_mm", "y_mm", "x_px", "y_px", "diameter_mm",
                                  "deviation_mm", "reason"]
    meas = pd.read_csv(out / "clean" / "measurements.csv")
    assert list(meas.columns) == ["kind", "line", "cell", "dot_a", "dot_b", "id_a", "id_b", "value_mm", "nominal_mm",
                                  "min_mm", "max_mm", "ok", "uncertainty_mm", "status"]
    s = json.loads((out / "clean" / "summary.json").read_text())
    assert s["pass"] is True and s["counts"]["dots"] == len(dots)
    code, stdout, err = run(capsys, "inspect", root / "defects.png", root / "clean.png", "--calibration",
                            root / "camera.yaml", "--out", out)
    assert code == 1
    combined = pd.read_csv(out / "violations.csv")
    assert set(combined.loc[combined["kind"].notna(), "sheet"]) == {"defects"}
    assert set(combined["sheet"]) == {"defects", "clean"}  # every input is listed, with its state


@pytest.mark.parametrize("args,message", [
    (["inspect", "nope.png", "--dpi", "200"], "no such sheet file"),
    (["inspect", "{img}", "--dpi", "200", "--standard", "nope"], "unknown standard"),
    (["inspect", "{img}"], "give the scale"),
    (["inspect", "{txt}", "--dpi", "200"], "not a readable image"),
    (["calibrate", "{img}", "--board", "0x0", "--square", "10"], "--board"),
    (["calibrate", "{img}", "--board", "9x6", "--square", "-1"], "positive"),
    (["inspect", "{img}", "--calibration", "{img}"], "not a calibration file (not YAML text"),
])
def test_bad_input_is_one_line_exit_2(capsys, tmp_path, args, message, monkeypatch):
    import cv2

    monkeypatch.chdir(tmp_path)  # no --out: ./braillecheck-out, not the checkout's (a user's results may be there)
    earlier = tmp_path / "braillecheck-out" / "sheet-clean"  # an earlier run's result there: still one line
    earlier.mkdir(parents=True)
    (earlier / "summary.json").write_text("{}")
    img = tmp_path / "img.png"
    cv2.imwrite(str(img), np.full((100, 120), 200, np.uint8))
    txt = tmp_path / "text.png"
    txt.write_text("this is not an image")
    args = [a.format(img=img, txt=txt) for a in args]
    code, out, err = run(capsys, *args)
    assert code == 2
    assert message in err
    assert err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize("args,message", [
    (["calibrate", "{img}", "--board", "9x6", "--square", "10", "-o", "{d}/same.yaml", "--report", "{d}/same.yaml"],
     "writes too"),
    (["inspect", "{img}", "--dpi", "200", "--out", "{d}/o", "--report", "{d}/r.html", "--pdf", "{d}/r.html"],
     "writes too"),
    (["inspect", "{img}", "--dpi", "200", "--out", "{d}/o", "--report", "{d}/o/img/qa.html"], "lies inside"),
    (["inspect", "{img}", "--dpi", "200", "--out", "{d}/o", "--report", "{d}/o/img"], "lies inside"),
    (["inspect", "{img}", "--dpi", "200", "--out", "{d}/o", "--check-elevation"], "needs --lights"),
    (["synth", "{d}/s", "--defect", "low_dot"], "--lights"),
    (["synth", "{d}/s", "--defect", "displaced_dot:dx_mm=nan"], "not a finite number"),
    (["synth", "{d}/s", "--defect", "undersized_dot:diameter_mm=-1"], "must be above 0"),
    (["synth", "{d}/s", "--defect", "burst_dot:depth_share=1.5", "--lights", "top,left,bottom"], "between 0 and 1"),
])
def test_conflicting_outputs_and_options_fail_before_any_work(capsys, tmp_path, args, message):
    """Two outputs on one file, a report inside a sheet folder (deleted when the folder is
    renamed into place), options that would be ignored or give a wrong truth: exit 2 at once,
    nothing written."""
    import cv2

    img = tmp_path / "img.png"
    cv2.imwrite(str(img), np.full((100, 120), 200, np.uint8))
    d = tmp_path / "w"
    d.mkdir()
    code, out, err = run(capsys, *[a.format(img=img, d=d) for a in args])
    assert code == 2 and message in err, err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert list(d.iterdir()) == []


def test_blank_sheet_exit_1(capsys, tmp_path):
    import cv2

    cv2.imwrite(str(tmp_path / "blank.png"), np.full((300, 300), 200, np.uint8))
    code, out, err = run(capsys, "inspect", tmp_path / "blank.png", "--dpi", "200", "--out", tmp_path / "o")
    assert code == 1 and "no recto dots" in err and "the image is blank" in err, err
    assert not (tmp_path / "o" / "blank" / "dots.csv").exists()


@pytest.mark.slow
def test_synth_and_calibrate_commands(capsys, tmp_path):
    code, out, err = run(capsys, "synth", tmp_path / "s", "--views", "6", "--size", "800x600", "--seed", "2")
    assert code == 0, err
    truth = json.loads((tmp_path / "s" / "truth.json").read_text())
    assert len(truth["views"]) == 6
    code, out, err = run(capsys, "calibrate", tmp_path / "s" / "views", "--board", "9x6", "--square", "12",
                         "--reference", tmp_path / "s" / "reference.png", "--output", tmp_path / "cam.yaml",
                         "--report", tmp_path / "calib.html")
    # 6 views fail the "8 or more" check: the calibration is written, but the exit code says it failed
    assert code == 1, err
    assert "FAIL 6 views used" in err and "FAIL: the calibration did not pass every check: views;" in out
    assert "RMS" in out and (tmp_path / "cam.yaml").is_file()
    assert "<img" in (tmp_path / "calib.html").read_text()
    # without a reference view the report says there is no inspection plane (a new user: only stderr said it)
    code, out, err = run(capsys, "calibrate", tmp_path / "s" / "views", "--board", "9x6", "--square", "12",
                         "--output", tmp_path / "lens.yaml", "--report", tmp_path / "lens.html")
    assert "note: no --reference view" in err
    page = (tmp_path / "lens.html").read_text()
    assert "<h2>Inspection plane</h2><p><b>None.</b> no --reference view" in page and "lens.yaml" in page


def test_synth_into_an_earlier_scene_replaces_it_and_keeps_other_files(capsys, tmp_path):
    # a second scene with fewer views left the first one's views beside its own (calibrate reads them all)
    out = tmp_path / "s"
    code, _, err = run(capsys, "synth", out, "--views", "3", "--size", "320x240", "--supersample", "1")
    assert code == 0, err
    (out / "notes.txt").write_text("mine")
    code, stdout, err = run(capsys, "synth", out, "--views", "1", "--size", "320x240", "--supersample", "1",
                            "--seed", "5")
    assert code == 0 and "held an earlier scene" in err, err
    assert sorted(p.name for p in (out / "views").iterdir()) == ["view01.png"]
    assert (out / "notes.txt").read_text() == "mine"
    assert json.loads((out / "truth.json").read_text())["seed"] == 5
    assert f"braillecheck calibrate {out / 'views'} --board 9x6 --square 12" in stdout  # the next command
    code, stdout, err = run(capsys, "synth", out, "--condition", "nominal", "--seed", "1")
    assert code == 0 and "held an earlier scene" in err, err
    assert not (out / "views").exists() and not (out / "reference.png").exists()
    assert (out / "notes.txt").is_file() and (out / "camera.yaml").is_file()


def test_px_per_mm_auto_warns_on_stderr_and_a_bad_scale_is_exit_2(capsys, tmp_path):
    import cv2

    from braillecheck import scenes as SC

    scene = SC.render_condition(SC.NOMINAL.replace(name="hh", **SC.HANDHELD), seed=3)
    cv2.imwrite(str(tmp_path / "photo.png"), scene.image)
    code, out, err = run(capsys, "inspect", tmp_path / "photo.png", "--px-per-mm", "auto", "--out", tmp_path / "o")
    assert code in (0, 1), err
    assert "absolute pitches were NOT measured" in err
    assert "findings, relative: sizes not measured) -> " in out, out  # on the PASS / FAIL line too (a new user)
    summary = json.loads((tmp_path / "o" / "photo" / "summary.json").read_text())
    assert summary["scale"]["absolute_pitches_measured"] is False and summary["mode"] == "auto"
    # sizes under the nominal scale are not measured: never a violation, their status says so
    import pandas as pd

    m = pd.read_csv(tmp_path / "o" / "photo" / "measurements.csv")
    sizes = m["kind"].isin(["dot_horizontal", "dot_vertical", "cell", "line", "dot_diameter"])
    assert sizes.sum() > 100 and (m.loc[sizes, "status"] == "not_measured").all()
    assert m.loc[sizes, "ok"].isna().all() and m.loc[~sizes, "ok"].notna().all()  # neither in nor out
    v = pd.read_csv(tmp_path / "o" / "photo" / "violations.csv")
    assert not v["kind"].isin(["dot_horizontal", "dot_vertical", "cell", "line", "dot_diameter"]).any()
    code, _, err = run(capsys, "inspect", tmp_path / "photo.png", "--px-per-mm", "five", "--out", tmp_path / "o2")
    assert code == 2 and "--px-per-mm five" in err and len(err.strip().splitlines()) == 1


def test_synth_condition_writes_a_capture_with_its_truth(capsys, tmp_path):
    # a capture condition of the matrix from the command line: the image, the true camera where
    # calibrated, the truth; a wrong name lists the known ones and writes nothing
    code, out, err = run(capsys, "synth", tmp_path / "c", "--condition", "corner", "--seed", "4")
    assert code == 0, err
    truth = json.loads((tmp_path / "c" / "truth.json").read_text())
    assert truth["condition"]["name"] == "corner" and len(truth["dots"]) > 300
    assert (tmp_path / "c" / "camera.yaml").is_file() and f"--calibration {tmp_path / 'c' / 'camera.yaml'}" in out
    from braillecheck.fileio import read_gray

    img = read_gray(tmp_path / "c" / "sheet.png", "sheet")
    assert img.shape == (truth["camera"]["image_height"], truth["camera"]["image_width"])
    code, out, err = run(capsys, "synth", tmp_path / "d", "--condition", "nope")
    assert code == 2 and "handheld" in err and not (tmp_path / "d").exists()
    code, out, err = run(capsys, "synth", tmp_path / "d", "--condition", "handheld", "--lights", "top,left")
    assert code == 2 and "--lights" in err and not (tmp_path / "d").exists()
    for extra in (["--camera", "foo"], ["--light", "left"], ["--views", "3"]):  # none of them would be used
        code, out, err = run(capsys, "synth", tmp_path / "d", "--condition", "bg_wood", *extra)
        assert code == 2 and extra[0] in err and not (tmp_path / "d").exists(), err


def test_calibrate_never_writes_over_a_view_and_checks_the_offset_first(capsys, tmp_path):
    import cv2

    views = []
    for i in range(2):
        views.append(tmp_path / f"v{i}.png")
        cv2.imwrite(str(views[-1]), np.full((60, 80), 128, np.uint8))
    before = views[0].read_bytes()
    code, _, err = run(capsys, "calibrate", *views, "--board", "9x6", "--square", "12", "-o", views[0])
    assert code == 2 and "which the command reads" in err and err.count("\n") == 1, err
    assert views[0].read_bytes() == before
    code, _, err = run(capsys, "calibrate", *views, "--board", "9x6", "--square", "12", "-o", tmp_path / "c.yaml",
                       "--reference", views[0], "--plane-offset-mm", "nan")
    assert code == 2 and "--plane-offset-mm" in err, err  # at once, not after the views were searched
    assert not (tmp_path / "c.yaml").exists()
    code, _, err = run(capsys, "calibrate", tmp_path, "--board", "9x6", "--square", "12", "-o", tmp_path / "c.yaml",
                       "--plots", tmp_path)  # the plots' PNGs would go among the views (coverage.png, ...)
    assert code == 2 and "--plots" in err and err.count("\n") == 1, err
    assert views[0].read_bytes() == before and not (tmp_path / "c.yaml").exists()


def test_a_scale_that_cannot_be_the_images_is_refused_at_once(capsys, tmp_path):
    """A dot under 3 px across, or an image under 4 dots across, at the given scale: exit 2 naming the
    option (these crashed inside the detector with exit 3)."""
    import cv2

    img = tmp_path / "s.png"
    cv2.imwrite(str(img), np.full((300, 400), 200, np.uint8))
    for opt, value, says in (("--px-per-mm", "0.5", "px across"), ("--dpi", "40", "px across"),
                             ("--px-per-mm", "1000", "image's scale"), ("--dpi", "inf", "positive")):
        code, _, err = run(capsys, "inspect", img, opt, value, "--out", tmp_path / "o")
        assert code == 2 and opt in err and says in err and err.count("\n") == 1, err
        assert not (tmp_path / "o").exists()
    code, _, err = run(capsys, "synth", tmp_path / "d", "--seed", "-1")
    assert code == 2 and "--seed" in err and not (tmp_path / "d").exists(), err


def test_debug_after_the_command_is_taken_as_meant(capsys, tmp_path):
    """`braillecheck inspect X --debug` (the flag belongs before the command): the traceback and the
    error, exit 2, not a usage error about --debug."""
    code, _, err = run(capsys, "inspect", tmp_path / "none.jpg", "--dpi", "200", "--debug")
    assert code == 2 and "Traceback" in err and "no such sheet file" in err, err



def test_the_cli_writes_its_own_flags_into_summary_json_and_batch_json(capsys, tmp_path):
    """summary.json's notes (and the report that shows them) and batch.json's reasons, written by the
    command line, name --light / --side as stderr does, not the library's light= / side= keywords."""
    import cv2

    from braillecheck import scenes as SC

    scene = SC.render_condition(SC.condition_by_name("back_face"), seed=3)  # one kind of dot: the sign a guess
    cv2.imwrite(str(tmp_path / "back.png"), scene.image)
    scene.camera_model().save(tmp_path / "cam.yaml")
    cv2.imwrite(str(tmp_path / "bad.png"), np.full((300, 400), 200, np.uint8))  # fails, naming --threshold
    code, _, err = run(capsys, "inspect", tmp_path / "back.png", tmp_path / "bad.png", "--calibration",
                       tmp_path / "cam.yaml", "--out", tmp_path / "o")
    summary = json.loads((tmp_path / "o" / "back" / "summary.json").read_text())
    notes = " ".join(summary["warnings"])  # the detector's warnings, in summary.json's warnings too
    assert "--side verso" in notes and "side='verso'" not in notes and "light=" not in notes, notes
    batch = (tmp_path / "o" / "batch.json").read_text()
    assert "light=" not in batch and "side='" not in batch and "mode='ink'" not in batch, batch
    from braillecheck.pipeline import Inspector

    res = Inspector(calibration=tmp_path / "cam.yaml").inspect(tmp_path / "back.png")  # the API keeps its words
    assert any("side='verso'" in n for n in res.summary["warnings"]), res.summary["warnings"]


def test_a_calibration_that_failed_its_checks_is_said_on_every_sheet_it_measures(capsys, tmp_path):
    """`calibrate` writes a calibration that fails a check (exit 1) so that it can be looked at; a new user then
    inspected with it and got PASS with nothing said. The failed checks are kept in the file and every sheet
    measured with it says so (stderr, summary.json); the same camera without them says nothing of it."""
    import dataclasses

    import cv2

    from braillecheck import scenes as SC
    from braillecheck import synth as S
    from braillecheck.camera import load_camera

    # three lines of the nominal page (the message does not depend on the text: #17, a smaller sheet)
    cond = dataclasses.replace(SC.condition_by_name("nominal"), text="\n".join(S.DEFAULT_TEXT.splitlines()[:3]))
    scene = SC.render_condition(cond, seed=3)
    cv2.imwrite(str(tmp_path / "sheet.png"), scene.image)
    cam = scene.camera_model()
    cam.save(tmp_path / "good.yaml")
    cam.meta["calibration_failed_checks"] = "views, coverage"
    cam.save(tmp_path / "failed.yaml")
    assert load_camera(tmp_path / "failed.yaml").meta["calibration_failed_checks"] == "views, coverage"
    said = "did not pass its checks when it was made (views, coverage)"
    code, _, err = run(capsys, "inspect", tmp_path / "sheet.png", "--calibration", tmp_path / "failed.yaml",
                       "--out", tmp_path / "o")
    summary = json.loads((tmp_path / "o" / "sheet" / "summary.json").read_text())
    assert said in err and any(said in w for w in summary["warnings"]), (err, summary["warnings"])
    code, _, err = run(capsys, "inspect", tmp_path / "sheet.png", "--calibration", tmp_path / "good.yaml",
                       "--out", tmp_path / "o2")
    assert code == 0 and "did not pass its checks" not in err, err
    # refused: the calibration named too. At half the calibration's size (its intrinsics scaled by 0.5, as for any
    # exact fraction): a blank view of the full 1600 x 1200 took 10 s of CPU to be refused, this one 3 s
    h, w = scene.image.shape[:2]
    cv2.imwrite(str(tmp_path / "blank.png"), np.full((h // 2, w // 2), 40, np.uint8))
    code, _, err = run(capsys, "inspect", tmp_path / "blank.png", "--calibration", tmp_path / "failed.yaml",
                       "--out", tmp_path / "o3")
    assert code == 1 and said in err, err
