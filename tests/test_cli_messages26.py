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
    assert len(said) == 1 and "reads as braille at about 8.9" in said[0] and "(--dpi 600): try --dpi 22" in said[0], err
    assert "violations measured at a doubtful scale (see the scale check's warning)" in stdout, stdout
    summary = json.loads((out / "M+5" / "summary.json").read_text())
    assert summary["scale_check"]["doubtful"] and 8.6 < summary["scale_check"]["reads_at_px_per_mm"] < 9.2
    assert summary["counts"]["violations_scale_doubtful"] == summary["counts"]["violations"] > 0
    assert any("reads as braille at about 8.9" in w for w in summary["warnings"])
    html = (tmp_path / "r.html").read_text()
    assert "FAIL (at a doubtful scale: see the scale check&#x27;s warning)" in html or \
           "FAIL (at a doubtful scale: see the scale check's warning)" in html
