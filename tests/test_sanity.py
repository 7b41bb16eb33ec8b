"""The per-sheet scale check: a wrong calibration is warned about, a right one is not."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from braillecheck import synth as S
from braillecheck.camera import CameraModel
from braillecheck.sanity import SCALE_CHECK_PCT, scale_check
from braillecheck.standards import load_profile


def _other_camera(truth) -> CameraModel:
    """A perfect calibration of the other synthetic camera at the same resolution, with the
    inspection plane it would get from its own reference view."""
    other = {"bench": "wide", "wide": "bench"}[truth["camera"]["name"]]
    cam = S.make_camera(other, truth["camera"]["image_width"], truth["camera"]["image_height"])
    b = S.Board(truth["board"]["cols"], truth["board"]["rows"], truth["board"]["square_mm"])
    rvec, tvec = S.look_at_pose(cam, b.centre_mm, 4.0, -3.0, 0.0, cam.sheet_distance_mm)
    return CameraModel(cam.width_px, cam.height_px, cam.K, cam.D, rvec, tvec, source=f"{other}.yaml")


@pytest.fixture(scope="module")
def wrong(calibrated, tmp_path_factory):
    """The clean sheet inspected with the other camera's calibration by the command line: its
    summary.json and stderr."""
    import contextlib
    import io

    from braillecheck.cli import main

    root, truth, result = calibrated
    tmp = tmp_path_factory.mktemp("wrong")
    _other_camera(truth).save(tmp / "other.yaml")
    err = io.StringIO()
    with contextlib.redirect_stderr(err), pytest.raises(SystemExit):
        main(["inspect", str(root / "clean.png"), "--calibration", str(tmp / "other.yaml"), "--out", str(tmp / "o")])
    return json.loads((tmp / "o" / "clean" / "summary.json").read_text()), err.getvalue(), tmp / "o" / "clean"


def test_wrong_camera_is_warned_about(wrong):
    summary, err, _ = wrong
    sc = summary["scale_check"]
    # (summary.json's warnings hold the detector's too: the light's sign a guess on these one-kind sheets)
    assert not sc["ok"] and [w for w in summary["warnings"] if w.startswith("scale check")] == [sc["warning"]]
    assert "is this calibration for this camera and set-up" in sc["warning"]
    assert f"braillecheck: warning: {Path(summary['input'])}: scale check" in err  # once, naming the input
    assert err.count("scale check") == 1
    worst = max([abs(v) for v in sc["deviation_pct"].values()] + [abs(sc["across_down_pct"])])
    assert worst > 2 * SCALE_CHECK_PCT


def test_right_calibration_is_not_warned_about(inspected):
    root, truth, results = inspected
    for name, res in results.items():
        sc = res.summary["scale_check"]
        assert sc["ok"] and not [w for w in res.summary["warnings"] if w.startswith("scale check")], (name, sc)
        assert max(abs(v) for v in sc["deviation_pct"].values()) < 0.5  # per cent: the margin to the threshold
        assert abs(sc["across_down_pct"]) < 0.5


def _meas(scale_across, scale_down, n=40):
    rows = []
    rng = np.random.default_rng(0)
    for kind, nominal, s in (("dot_horizontal", 2.5, scale_across), ("dot_vertical", 2.5, scale_down),
                             ("cell", 6.0, scale_across), ("line", 10.0, scale_down)):
        rows += [(kind, v) for v in nominal * s + rng.normal(0, 0.01, n)]
    return pd.DataFrame(rows, columns=["kind", "value_mm"])


@pytest.mark.parametrize("across,down,warn", [(1.0, 1.0, False), (1.01, 0.99, False), (1.04, 1.04, True),
                                              (1.0, 1.05, True), (0.95, 0.95, True)])
def test_scale_check_threshold(across, down, warn):
    sc = scale_check(_meas(across, down), load_profile("marburg-medium"))
    assert sc["ok"] is (not warn)
    assert (sc["warning"] is not None) is warn


def test_auto_scale_names_the_standard_not_a_scanner_setting():
    """--px-per-mm auto (no scale given) on a sheet whose pitches are not the standard's proportions (sweep 21: a
    California sign read as marburg-medium, across/down -20 %): the warning asked whether the scanner's resolution
    was right. It names the standard, not a setting the user did not give; a scan's warning is as before."""
    auto = scale_check(_meas(0.8, 1.0), load_profile("marburg-medium"), mode="auto")["warning"]
    assert auto and "--standard" in auto and "another standard than marburg-medium" in auto
    assert "--dpi" not in auto and "scanner" not in auto, auto
    scan = scale_check(_meas(0.8, 1.0), load_profile("marburg-medium"), mode="scanner")["warning"]
    assert "is the scanner's resolution (--dpi / --px-per-mm) right?" in scan


def test_a_photo_read_as_a_flat_scan_gets_the_flat_checks_advice_not_the_dpis():
    """Review 23: one tilt (a camera's photo given --px-per-mm) got the scale check's "is the scanner's resolution
    right?" beside the flat check's "not a flat scan? ... calibrate": where the flat check warns, the scale check refers
    to it (its pitches, off and on, stay said)."""
    p = load_profile("marburg-medium")
    for meas in (_meas(0.8, 1.0), _meas(0.95, 0.95)):  # (proportions off; every pitch 5 % short alike)
        plain = scale_check(meas, p, mode="scanner")["warning"]
        said = scale_check(meas, p, mode="scanner", not_flat=True)["warning"]
        assert plain and "scanner's resolution" in plain
        assert said and "scanner's resolution" not in said and "not a flat scan?" in said, said
        assert said.split(":")[1] == plain.split(":")[1]  # (the pitches measured, as before)


def test_warning_reaches_summary_json_and_report(wrong):
    from braillecheck.report import build_report

    s, _, folder = wrong
    assert s["warnings"] and "scale check" in s["warnings"][0]
    page, _ = build_report([folder])
    assert "is this calibration for this camera and set-up" in page


@pytest.mark.parametrize("across,down,warn", [(1.02, 1.02, True), (0.985, 0.985, True), (1.02, 1.0, False),
                                              (1.006, 1.006, False), (1.02, 1.027, False)])
def test_every_pitch_off_alike_by_1_to_3_percent_is_warned(across, down, warn):
    """Sweep 22: a scale error under the 3 % threshold (a sheet lifted 3.5-5 mm off the board's plane, a zoom, a
    board square told wrong) PASSed or FAILed on its pitches unsaid; every kind was off alike. Alike (one sign,
    within UNIFORM_SPREAD_PCT) from UNIFORM_PCT warns; kinds off differently, or by less, do not."""
    sc = scale_check(_meas(across, down), load_profile("marburg-medium"))
    assert (sc["warning"] is not None) is warn and sc["ok"] is (not warn)
    assert (sc["uniform_pct"] is not None) is warn
    if warn:
        assert "every pitch is" in sc["warning"] and "--plane-offset-mm" in sc["warning"]
    assert scale_check(_meas(across, down), load_profile("marburg-medium"), mode="auto")["uniform_pct"] is None


def test_scale_warning_names_every_kind():
    """Sweep 22: with three kinds over 3 % the warning left out a fourth at +2.99 %."""
    sc = scale_check(_meas(1.035, 1.035), load_profile("marburg-medium"))
    assert all(k in sc["warning"] for k in ("dot pitch across", "dot pitch down", "cell pitch", "line pitch"))


def test_a_sheet_off_the_calibrated_plane_is_warned_about(calibrated):
    """The clean sheet inspected with its own calibration but the plane put 2 % of the camera's distance off the
    sheet (5 mm at 250 mm: a sheet lying on a book): every pitch ~2 % off alike, warned; the true plane: not (test
    above)."""
    import dataclasses

    from braillecheck.pipeline import Inspector

    root, truth, result = calibrated
    import cv2

    R = cv2.Rodrigues(result.camera.plane_rvec)[0]
    distance_mm = abs(float(R[:, 2] @ result.camera.plane_tvec))  # the camera's distance from the plane
    cam = dataclasses.replace(result.camera, plane_offset_mm=-0.02 * distance_mm)
    res = Inspector(calibration=cam).inspect(root / "clean.png")
    sc = res.summary["scale_check"]
    assert sc["uniform_pct"] is not None and 1.0 < abs(sc["uniform_pct"]) < 3.0, sc
    assert [w for w in res.summary["warnings"] if w.startswith("scale check: every pitch")], res.summary["warnings"]


def test_a_single_image_says_dot_height_is_not_measured(inspected):
    """Sweep 22 F3: a sheet embossed 0.15 mm high under marburg-medium (0.4-0.8 mm) PASSed from one image with
    nothing about height. A single image's summary says heights were not measured and how to measure them."""
    root, truth, results = inspected
    res = next(iter(results.values()))
    assert res.summary["height"]["measured"] is False
    assert res.summary["height"]["limits"]["min_mm"] == 0.4
    notes = [n for n in res.summary["notes"] if n.startswith("dot height not measured")]
    assert len(notes) == 1 and "0.4-0.8 mm" in notes[0] and "--lights" in notes[0], res.summary["notes"]


def test_an_inch_based_embossers_pitches_are_named_as_such():
    """Review 22: an inch-based embosser (2.54 / 6.096 / 10.16 mm, inside marburg-medium's tolerances) is +1.6 % on
    every pitch alike: the warning names such an embosser first, not only a scale error."""
    sc = scale_check(_meas(1.016, 1.016), load_profile("marburg-medium"), mode="scanner")
    assert sc["warning"] and "inch-based embosser" in sc["warning"]
    assert "inch-based" not in scale_check(_meas(0.98, 0.98), load_profile("marburg-medium"))["warning"]
