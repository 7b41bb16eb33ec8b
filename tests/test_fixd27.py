"""Session 27, the new user's message fixes (d): the `braillecheck report` hints runnable as printed (no --html
needed), a scale read at the one given not doubted, a non-image named directly said as in a folder, a failed single
re-run's ERROR line on stdout."""

from __future__ import annotations

import json
import re
import shlex
import shutil
from pathlib import Path

import pytest
from conftest import run

#: `braillecheck report ...` as a message prints it
HINT = re.compile(r"`(braillecheck report [^`]*)`")


def _pitches(scale: dict):
    import pandas as pd

    return pd.DataFrame([(k, v * f) for k, v in (("dot_horizontal", 2.5), ("dot_vertical", 2.5), ("cell", 6.0),
                                                   ("line", 10.0)) for f in [scale[k]] * 10],
                        columns=["kind", "value_mm"])


def _run_hints(capsys, texts) -> list:
    """Every `braillecheck report ...` hint in `texts`, run as printed: each must write its report (exit 0)."""
    hints = sorted({h for t in texts for h in HINT.findall(t)})
    for h in hints:
        args = shlex.split(h)[2:]
        code, stdout, err = run(capsys, "report", *args)
        assert code == 0, (h, err)
        written = re.search(r"report of \d+ sheets?: (\S+\.html)", stdout)
        assert written and Path(written.group(1)).is_file(), (h, stdout)
    return hints


def test_a_failed_single_rerun_prints_its_error_and_a_report_hint_that_runs(capsys, scan200, tmp_path):
    """New user 27 (MED-2, LOW-3): a sheet inspected, then its file replaced by a corrupt one and re-run with
    --report qa2.html: stdout showed only "report: qa2.html" (the error on stderr alone), and the error's
    `braillecheck report out/scan_001_copy` failed "Missing option '--html'" (exit 2)."""
    scans = tmp_path / "in"
    scans.mkdir()
    shutil.copy(scan200, scans / "scan_001_copy.png")
    out = tmp_path / "out"
    code, _, err = run(capsys, "inspect", scans / "scan_001_copy.png", "--dpi", "200", "--out", out)
    assert code == 0, err
    (scans / "scan_001_copy.png").write_bytes(b"not an image")
    code, stdout, err = run(capsys, "inspect", scans / "scan_001_copy.png", "--dpi", "200", "--out", out,
                            "--report", tmp_path / "qa2.html")
    assert code == 2 and "kept as it was" in err, err
    assert any(ln.startswith(f"ERROR {scans / 'scan_001_copy.png'}: ") for ln in stdout.splitlines()), stdout
    reasons = [r.get("reason", "") for r in json.loads((out / "batch.json").read_text())["sheets"]]
    hints = _run_hints(capsys, [err, *reasons])
    assert hints == [f"braillecheck report {out / 'scan_001_copy'}"], hints
    assert (out / "scan_001_copy-report.html").is_file()  # beside the sheet's folder, not in it
    assert not (out / "scan_001_copy" / "report.html").exists()


def test_an_earlier_result_under_another_id_has_a_hint_that_runs(capsys, scan200, tmp_path):
    """The same image inspected as `s` alone, then as d1/s.png beside d2/s.png (ids d1-s, d2-s) failing: d1-s's
    error names `s` as its earlier result with `braillecheck report OUT/s`, which runs; a single result folder
    of a batch without --html is written as OUT/report.html, said on stdout."""
    for d in ("d1", "d2"):
        (tmp_path / d).mkdir()
        shutil.copy(scan200, tmp_path / d / "s.png")
    out = tmp_path / "out"
    code, _, err = run(capsys, "inspect", tmp_path / "d1" / "s.png", "--dpi", "200", "--out", out)
    assert code == 0, err
    code, stdout, err = run(capsys, "inspect", tmp_path / "d1" / "s.png", tmp_path / "d2" / "s.png", "--dpi", "200",
                            "--min-dot-mm", "5", "--out", out)
    reasons = [r.get("reason", "") for r in json.loads((out / "batch.json").read_text())["sheets"]]
    hints = _run_hints(capsys, [err, stdout, *reasons])
    assert f"braillecheck report {out / 's'}" in hints, (hints, err)
    code, stdout, err = run(capsys, "report", out)  # README's `braillecheck report results/`
    assert code == 0 and stdout.startswith("report of ") and f"{out / 'report.html'} (no --html given)" in stdout, \
        (stdout, err)
    assert (out / "report.html").is_file()
    code, _, err = run(capsys, "report", out, out / "s")  # two folders: which report is not guessed
    assert code == 2 and "--html FILE.html" in err, err


def test_an_interrupted_rerun_hint_and_the_readme_command_run(capsys, scan200, tmp_path, monkeypatch):
    """An interrupted re-run's record says `braillecheck report OUT/ID` shows the earlier complete result: it runs."""
    from braillecheck import batch as batch_module

    shutil.copy(scan200, tmp_path / "a.png")
    shutil.copy(scan200, tmp_path / "b.png")
    out = tmp_path / "o"
    code, _, err = run(capsys, "inspect", tmp_path / "a.png", tmp_path / "b.png", "--dpi", "200", "--out", out)
    assert code == 0, err

    def ctrl_c(*a, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(batch_module, "_inspect_one", ctrl_c)
    code, stdout, err = run(capsys, "inspect", tmp_path / "a.png", tmp_path / "b.png", "--dpi", "200", "--out", out)
    assert code == 130, err
    monkeypatch.undo()
    reasons = [r.get("reason", "") for r in json.loads((out / "batch.json").read_text())["sheets"]]
    hints = _run_hints(capsys, [err, stdout, *reasons])
    assert sorted(hints) == [f"braillecheck report {out / 'a'}", f"braillecheck report {out / 'b'}"], hints


def test_a_scale_read_at_the_one_given_is_not_doubted():
    """New user 27 (MED-5): DSBI's math+2 (200 dpi) given --dpi 220: dot pitches -0.8 / +0.0 %, cell -0.1 %, line
    -4.6 %: "reads as braille at about 8.63 px/mm (219 dpi), 1.00 times the scale given ... try --dpi 219" and its
    violations "measured at a doubtful scale". A scale read within COMMON_DPI_PCT of the one given is the one given;
    the session-26 cases stand (M+5 at --dpi 300: try --dpi 227; DSBI's own 200 dpi: another standard)."""
    from braillecheck.sanity import is_given_scale, scale_check
    from braillecheck.standards import load_profile

    marburg = load_profile("marburg-medium")
    m = _pitches({"dot_horizontal": 0.992, "dot_vertical": 1.0, "cell": 0.999, "line": 0.954})
    sc = scale_check(m, marburg, mode="scanner", px_per_mm=220 / 25.4, given=("dpi", 220))
    assert sc["warning"] and "line pitch" in sc["warning"] and not sc["doubtful"], sc
    assert "try --dpi" not in sc["warning"] and "the dot pitch reads at the scale given" in sc["warning"], sc["warning"]
    assert sc["reads_at_px_per_mm"] is None
    assert is_given_scale(219 / 25.4, 220 / 25.4) and not is_given_scale(227 / 25.4, 300 / 25.4)
    assert not is_given_scale(228 / 25.4, 200 / 25.4)  # (DSBI's own: another standard's braille, said so)
    m5 = _pitches({"dot_horizontal": 0.757, "dot_vertical": 0.754, "cell": 0.737, "line": 0.728})
    sc = scale_check(m5, marburg, mode="scanner", px_per_mm=300 / 25.4, given=("dpi", 300))
    assert sc["doubtful"] and "try --dpi 227" in sc["warning"], sc["warning"]


def test_math2_at_a_near_dpi_is_not_a_doubtful_scale(capsys, tmp_path, shared_datasets):
    """The new user's run: math+2.jpg --dpi 220 --light top FAILs on its own pitches, not "at a doubtful scale"."""
    page = shared_datasets / "dsbi-train" / "Math" / "math+2.jpg"
    if not page.exists():
        pytest.skip("../shared/datasets/dsbi-train not present")
    out = tmp_path / "o"
    code, stdout, err = run(capsys, "inspect", page, "--dpi", "220", "--light", "top", "--out", out)
    assert code == 1 and "doubtful scale" not in stdout, stdout
    sc = json.loads((out / "math+2" / "summary.json").read_text())["scale_check"]
    assert not sc["doubtful"] and "try --dpi 219" not in err, err


def test_a_text_file_named_directly_is_said_as_in_a_folder(capsys, tmp_path):
    """New user 27 (LOW-2): in/notes.txt named directly was "not a readable image (unknown format or corrupt data)",
    in a folder "not an image: only .png, .jpg ... are read": the same words both ways."""
    from braillecheck.fileio import NOT_AN_IMAGE

    (tmp_path / "in").mkdir()
    (tmp_path / "in" / "notes.txt").write_text("my notes")
    code, _, err = run(capsys, "inspect", tmp_path / "in" / "notes.txt", "--dpi", "200", "--out", tmp_path / "o")
    assert code == 2 and NOT_AN_IMAGE in err and "not a readable image" not in err, err
