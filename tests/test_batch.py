"""Batches a production line can trust: every input accounted for, unique sheet ids, a sheet's
folder complete or absent, Ctrl-C honoured within a second (issue 19, cases 1-4 and 10)."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import run

from braillecheck import synth as S

SHEET_FILES = {"dots.csv", "measurements.csv", "violations.csv", "findings.csv", "summary.json", "overlay.png"}
SHORT_TEXT = ",A SAMPLE SHEET\nMEASUR+ DOTS\n#ABC #DEF\n"


@pytest.fixture(scope="module")
def scans(tmp_path_factory):
    """Two small 150 dpi scans: a clean one and one with a shifted line."""
    root = tmp_path_factory.mktemp("scans")
    clean = S.render_scanner_sheet(root, "clean", S.SheetSpec(pages_text=SHORT_TEXT), dpi=150, seed=1)
    bad = S.render_scanner_sheet(root, "bad", S.SheetSpec(pages_text=SHORT_TEXT, defects=[
        S.parse_defect("shifted_line:line=1,dy_mm=0.5")]), dpi=150, seed=2)
    import cv2

    cv2.imwrite(str(root / "white.png"), np.full((200, 300), 230, np.uint8))
    (root / "not-an-image.png").write_text("this is not an image")
    return root, root / clean["file"], root / bad["file"]


def test_sheet_ids_are_unique_and_derived_from_the_path():
    from braillecheck.sheet_id import sheet_ids

    ids = sheet_ids([Path("a/page1.png"), Path("b/page1.png"), Path("b/page2.png")])
    assert ids == ["a-page1", "b-page1", "page2"]
    # the same file gets the same id whatever comes with it in the batch
    assert sheet_ids([Path("x/scan.jpg")]) == ["scan"]
    assert len(set(sheet_ids([Path("p.png"), Path("p.jpg")]))) == 2
    deep = sheet_ids([Path("r/a/x/p.png"), Path("r/b/x/p.png")])
    assert deep == ["a-x-p", "b-x-p"]
    # characters a folder name cannot safely hold are replaced, and ids stay unique
    odd = sheet_ids([Path("a b/p?.png"), Path("a_b/p?.png")])
    assert len(set(odd)) == 2 and all("/" not in i and "?" not in i and " " not in i for i in odd)


def test_sheet_ids_keep_unicode_letters_and_tell_cleaned_names_apart_shortly(tmp_path):
    # session 21's new user: 'página-ü #3' became 'p_gina-_3'; two names cleaning made equal in one folder climbed to
    # the absolute path ('tmp-newuser21-work-col-p_gina-140f4f7f')
    from braillecheck.sheet_id import sheet_ids

    assert sheet_ids([tmp_path / "col" / "página-ü #3.jpeg"]) == ["página-ü_3"]
    pair = sheet_ids([tmp_path / "col" / "página #3.jpeg", tmp_path / "col" / "página ?3.jpeg"])
    assert len(set(pair)) == 2 and all(i.startswith("página_3-") and len(i) == len("página_3-") + 8 for i in pair)
    # stable: the same file's id does not depend on where its folder lies
    assert sheet_ids([tmp_path / "x" / "col" / "página #3.jpeg", tmp_path / "x" / "col" / "página ?3.jpeg"]) == pair


def test_every_input_is_accounted_for_in_report_csv_and_json(scans, capsys, tmp_path):
    # case 1: sheets that fail to inspect must not vanish from the report and the combined CSV
    root, clean, bad = scans
    out = tmp_path / "out"
    code, stdout, err = run(capsys, "inspect", root / "white.png", root / "not-an-image.png", clean,
                            "--dpi", 150, "--out", out, "--report", out / "qa.html")
    assert code == 2  # the worst: an unreadable file is bad input
    batch = json.loads((out / "batch.json").read_text())
    states = {Path(s["path"]).name: s["state"] for s in batch["sheets"]}
    assert states == {"white.png": "error", "not-an-image.png": "error", "clean.png": "pass"}
    why = {Path(s["path"]).name: s["reason"] for s in batch["sheets"]}
    assert "not a readable image" in why["not-an-image.png"] and "no recto dots" in why["white.png"]
    combined = pd.read_csv(out / "violations.csv")
    assert set(combined["path"]) == {str(root / n) for n in ("white.png", "not-an-image.png", "clean.png")}
    assert set(combined["state"]) == {"error", "pass"}
    # nothing failed: the columns are still a violations.csv's (a new user's all-pass day had only four)
    clean_dir = next(Path(s["outdir"]) for s in batch["sheets"] if s["state"] == "pass")
    own = list(pd.read_csv(clean_dir / "violations.csv").columns)
    assert list(combined.columns) == ["sheet", "path", "state", "reason"] + own
    assert {"kind", "value_mm", "uncertainty_mm", "status"} <= set(own)
    page = (out / "qa.html").read_text()
    assert "3 sheets" in page and "1 pass" in page and "2 could not be inspected" in page
    for name in ("white.png", "not-an-image.png", "clean.png"):
        assert str(root / name) in page
    assert "not a readable image" in page


def test_two_sheets_of_one_name_in_two_folders_stay_apart(scans, capsys, tmp_path):
    # case 3: folders a/page1.png (clean) and b/page1.png (a shifted line)
    root, clean, bad = scans
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "a" / "page1.png").write_bytes(clean.read_bytes())
    (tmp_path / "b" / "page1.png").write_bytes(bad.read_bytes())
    out = tmp_path / "out"
    code, stdout, err = run(capsys, "inspect", tmp_path / "a" / "page1.png", tmp_path / "b" / "page1.png",
                            "--dpi", 150, "--out", out, "--report", out / "qa.html")
    assert code == 1
    assert (out / "a-page1" / "summary.json").is_file() and (out / "b-page1" / "summary.json").is_file()
    sa = json.loads((out / "a-page1" / "summary.json").read_text())
    sb = json.loads((out / "b-page1" / "summary.json").read_text())
    assert sa["sheet"] == "a-page1" and sa["pass"] and sa["input"] == str(tmp_path / "a" / "page1.png")
    assert sb["sheet"] == "b-page1" and not sb["pass"]
    combined = pd.read_csv(out / "violations.csv")
    v = combined[combined["kind"].notna()]
    assert set(v["sheet"]) == {"b-page1"} and set(v["path"]) == {str(tmp_path / "b" / "page1.png")}
    batch = json.loads((out / "batch.json").read_text())
    assert [s["id"] for s in batch["sheets"]] == ["a-page1", "b-page1"]
    page = (out / "qa.html").read_text()
    assert "id='sheet-a-page1'" in page and "id='sheet-b-page1'" in page
    assert str(tmp_path / "b" / "page1.png") in page


def _interrupt(cmd, cwd, after_lines: int, env=None):
    """Run the CLI, send SIGINT once `after_lines` sheets have finished; returns (code, out, err, stop_s)."""
    env = dict(os.environ, **(env or {}))
    env.pop("BRAILLECHECK_PROGRESS", None)
    p = subprocess.Popen([sys.executable, "-m", "braillecheck.cli"] + cmd, cwd=cwd, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=env)
    lines = []
    while len([ln for ln in lines if ln.startswith(("PASS", "FAIL"))]) < after_lines:
        ln = p.stdout.readline()
        if not ln:
            break
        lines.append(ln)
    t0 = time.perf_counter()
    p.send_signal(signal.SIGINT)
    # "stopped" is printed as soon as no sheet is being inspected any more (workers included)
    stop_s = None
    for ln in p.stdout:
        lines.append(ln)
        if ln.startswith("stopped") and stop_s is None:
            stop_s = time.perf_counter() - t0
    code = p.wait(timeout=60)
    return code, "".join(lines), p.stderr.read(), stop_s


@pytest.mark.slow
@pytest.mark.parametrize("jobs", [1, 2])
def test_interrupted_batch_accounts_for_every_sheet_and_leaves_no_half_folder(scans, tmp_path, jobs):
    # cases 2 and 4: after Ctrl-C every sheet folder is complete or absent, batch.json and the report
    # say which sheets were not inspected, and the batch stops within a second (workers too)
    root, clean, bad = scans
    inputs = []
    for i in range(10):
        d = tmp_path / "in" / f"box{i}"
        d.mkdir(parents=True)
        (d / "page.png").write_bytes((bad if i % 2 else clean).read_bytes())
        inputs.append(d / "page.png")
    out = tmp_path / "out"
    code, stdout, err, stop_s = _interrupt(["inspect", *map(str, inputs), "--dpi", "150", "--out", str(out),
                                            "--jobs", str(jobs), "--report", str(out / "qa.html")],
                                           cwd=tmp_path, after_lines=2)
    assert code == 130, err
    assert "Traceback" not in err
    assert stop_s is not None and stop_s < 1.5, (stop_s, stdout)  # under load: 1 s asked, 0.5 s margin
    batch = json.loads((out / "batch.json").read_text())
    assert batch["interrupted"] is True
    assert [s["path"] for s in batch["sheets"]] == list(map(str, inputs))
    done = [s for s in batch["sheets"] if s["state"] in ("pass", "fail")]
    missing = [s for s in batch["sheets"] if s["state"] == "not_inspected"]
    assert len(done) >= 2 and missing and len(done) + len(missing) == 10
    time.sleep(1.0)  # nothing more appears after the process has gone
    folders = [p for p in out.iterdir() if p.is_dir()]
    assert sorted(p.name for p in folders) == sorted(s["id"] for s in done), (folders, done)
    for f in folders:
        assert {p.name for p in f.iterdir() if p.is_file()} >= SHEET_FILES, f
    assert not [p for p in out.iterdir() if p.name.startswith(".")], list(out.iterdir())
    page = (out / "qa.html").read_text()
    assert "interrupted" in page and f"{len(missing)} not inspected" in page
    for s in missing:
        assert s["path"] in page
    combined = pd.read_csv(out / "violations.csv")
    assert set(combined["path"]) == set(map(str, inputs))
    assert "not inspected" in err or "interrupted" in err


def test_report_to_an_impossible_path_fails_before_the_batch(scans, capsys, tmp_path):
    root, clean, bad = scans
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, stdout, err = run(capsys, "inspect", clean, "--dpi", 150, "--out", tmp_path / "out",
                            "--report", blocker / "qa.html")
    assert code == 2 and "--report" in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_debug_shows_the_traceback_of_a_sheet_error_and_keeps_exit_2(scans, capsys, tmp_path):
    root, clean, bad = scans
    code, stdout, err = run(capsys, "--debug", "inspect", root / "not-an-image.png", clean, "--dpi", 150,
                            "--out", tmp_path / "o")
    assert code == 2
    assert "Traceback" in err and "not a readable image" in err
    code, stdout, err = run(capsys, "--debug", "inspect", tmp_path / "nope.png", "--dpi", 150)
    assert code == 2 and "no such" in err


def test_progress_lines_as_sheets_finish_when_piped(scans, capsys, tmp_path, monkeypatch):
    # in this process: stderr is pytest's capture, no terminal, as a pipe is (the CLI asks isatty());
    # the real interpreter's piped output is the interrupt tests' and test_synth_says_what_it_does_when_piped's
    root, clean, bad = scans
    monkeypatch.delenv("BRAILLECHECK_PROGRESS", raising=False)
    code, stdout, err = run(capsys, "inspect", clean, bad, "--dpi", 150, "--out", tmp_path / "o")
    assert code == 1, err
    lines = [ln for ln in stdout.splitlines() if ln.startswith(("PASS", "FAIL"))]
    assert len(lines) == 2, stdout
    assert lines[0].startswith("PASS") and str(clean) in lines[0] and " s" in lines[0]
    assert lines[1].startswith("FAIL") and str(bad) in lines[1]


def test_synth_says_what_it_does_when_piped(tmp_path):
    env = dict(os.environ)
    env.pop("BRAILLECHECK_PROGRESS", None)
    p = subprocess.run([sys.executable, "-m", "braillecheck.cli", "synth", str(tmp_path / "s"), "--views", "2",
                        "--size", "400x300", "--supersample", "1"], capture_output=True, text=True, env=env,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    assert "rendering" in p.stderr and "view" in p.stderr


def test_progress_bar_shows_the_time_left(scans, capsys, tmp_path, monkeypatch):
    # the bar is on where a terminal is (BRAILLECHECK_PROGRESS forces it here): with an ETA column
    root, clean, bad = scans
    monkeypatch.setenv("BRAILLECHECK_PROGRESS", "1")
    monkeypatch.setenv("COLUMNS", "160")
    code, stdout, err = run(capsys, "inspect", clean, bad, "--dpi", 150, "--out", tmp_path / "o")
    assert code == 1, err
    assert "ETA" in err and "2/2" in err
    # one sheet: no bar (it would say 0/1 until the sheet's own line says it is done; rich's import and its
    # refresh thread are 0.1 s of a one-sheet run, issue #17)
    code, stdout, err = run(capsys, "inspect", clean, "--dpi", 150, "--out", tmp_path / "one")
    assert code == 0, err
    assert "ETA" not in err and "1/1" not in err and "PASS" in stdout


def test_a_sheet_that_fails_on_a_rerun_keeps_the_earlier_result_named_as_not_this_runs(scans, capsys, tmp_path):
    """(It was removed, so that it would not pass for this run's; new user 23 lost a result so to a wrong option.
    It is kept as it was, and the error and batch.json, which the report reads, name it as not this run's.)"""
    root, clean, _ = scans
    sheet = tmp_path / "in.png"
    sheet.write_bytes(clean.read_bytes())
    out = tmp_path / "o"
    code, _, err = run(capsys, "inspect", sheet, "--dpi", 150, "--out", out)
    assert code == 0 and (out / "in" / "dots.csv").is_file(), err
    before = (out / "in" / "dots.csv").read_bytes()
    sheet.write_bytes((root / "white.png").read_bytes())  # the same file name, now nothing to read
    code, _, err = run(capsys, "inspect", sheet, "--dpi", 150, "--out", out)
    assert code in (1, 2) and "kept as it was (not this run's)" in err, err
    assert (out / "in" / "dots.csv").read_bytes() == before
    batch = json.loads((out / "batch.json").read_text())
    assert [s["state"] for s in batch["sheets"]] == ["error"] and batch["sheets"][0]["earlier_outdir"] == str(
        out / "in")


def test_folders_made_for_a_failing_single_input_are_all_removed(scans, capsys, tmp_path):
    root, _, _ = scans
    code, _, err = run(capsys, "inspect", root / "white.png", "--dpi", 150, "--out", tmp_path / "n1" / "n2" / "n3")
    assert code in (1, 2), err
    assert not (tmp_path / "n1").exists()


def test_outputs_never_overwrite_inputs_or_the_batch_files(scans, capsys, tmp_path):
    root, clean, _ = scans
    sheet = tmp_path / "in.png"
    sheet.write_bytes(clean.read_bytes())
    before = sheet.read_bytes()
    code, _, err = run(capsys, "inspect", sheet, "--dpi", 150, "--out", tmp_path / "o", "--report", sheet)
    assert code == 2 and "which the command reads" in err and err.count("\n") == 1, err
    assert sheet.read_bytes() == before and not (tmp_path / "o").exists()
    for reserved in ("batch.json", "violations.csv"):
        code, _, err = run(capsys, "inspect", sheet, "--dpi", 150, "--out", tmp_path / "o",
                           "--report", tmp_path / "o" / reserved)
        assert code == 2 and reserved in err, err
    code, _, err = run(capsys, "inspect", sheet, "--dpi", 150, "--out", tmp_path / "o")
    assert code == 0, err
    listing = (tmp_path / "o" / "batch.json").read_text()
    code, _, err = run(capsys, "report", tmp_path / "o", "--html", tmp_path / "o" / "batch.json")
    assert code == 2 and (tmp_path / "o" / "batch.json").read_text() == listing, err
    code, _, err = run(capsys, "report", tmp_path / "o", "--html", tmp_path / "r", "--csv", tmp_path / "r")
    assert code == 2 and "own name" in err, err


def test_a_recursive_glob_skips_the_earlier_results_inside_it(scans, capsys, tmp_path):
    _, clean, _ = scans
    (tmp_path / "g").mkdir()
    (tmp_path / "g" / "in.png").write_bytes(clean.read_bytes())
    pattern = str(tmp_path / "g" / "**" / "*.png")
    for _ in range(2):
        code, stdout, err = run(capsys, "inspect", pattern, "--dpi", 150, "--out", tmp_path / "g" / "out")
        assert code == 0, err
    batch = json.loads((tmp_path / "g" / "out" / "batch.json").read_text())
    assert [s["id"] for s in batch["sheets"]] == ["in"]
    assert "--out" in err and "skipped" in err
    # a sheet named on the command line is inspected wherever it lies, --out . included
    code, _, err = run(capsys, "inspect", tmp_path / "g" / "in.png", "--dpi", 150, "--out", tmp_path / "g")
    assert code == 0 and (tmp_path / "g" / "in" / "dots.csv").is_file() and "skipped" not in err, err


def test_a_failed_sheet_is_named_by_its_path_and_a_fixed_threshold_is_named_as_the_cause(scans, capsys, tmp_path):
    _, clean, _ = scans
    code, _, err = run(capsys, "inspect", clean, "--dpi", 150, "--detector", "threshold", "--threshold", "0.95",
                       "--out", tmp_path / "o")
    assert code == 1 and err.startswith(f"braillecheck: error: {clean}: ") and "--threshold otsu" in err, err


def test_earlier_runs_sheet_folders_in_the_same_out_are_said_by_inspect_and_report(scans, capsys, tmp_path):
    """A second run into the same --out keeps the first run's sheet in batch.json (its run marked, session 26); the
    first run's sheet folder stays and `report` shows it: both say so (new user: 125 stale violations in the CSV
    unsaid)."""
    _, clean, _ = scans
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    a.write_bytes(clean.read_bytes())
    b.write_bytes(clean.read_bytes())
    out = tmp_path / "o"
    assert run(capsys, "inspect", a, "--dpi", 150, "--out", out)[0] == 0
    code, _, err = run(capsys, "inspect", b, "--dpi", 150, "--out", out)
    assert code == 0 and "earlier runs" in err and ": a;" in err, err
    code, _, err = run(capsys, "report", out, "--html", tmp_path / "r.html")
    assert code == 0 and "earlier runs" in err and "reported too: a (" in err, err


def test_a_result_of_another_image_with_the_same_name_is_not_replaced_unsaid(scans, capsys, tmp_path):
    """Scanners name files scan001.png every day: yesterday's result in --out is replaced by another
    image's of the same name (and removed when the new one cannot be read), and both are said."""
    _, clean, bad = scans
    day1, day2 = tmp_path / "day1", tmp_path / "day2"
    day1.mkdir()
    day2.mkdir()
    (day1 / "scan001.png").write_bytes(clean.read_bytes())
    (day2 / "scan001.png").write_bytes(bad.read_bytes())
    out = tmp_path / "o"
    code, _, err = run(capsys, "inspect", day1 / "scan001.png", "--dpi", 150, "--out", out)
    assert code == 0 and "another image" not in err, err
    code, _, err = run(capsys, "inspect", day1 / "scan001.png", "--dpi", 150, "--out", out)
    assert code == 0 and "another image" not in err, err  # the same image again: nothing to say
    code, _, err = run(capsys, "inspect", day2 / "scan001.png", "--dpi", 150, "--out", out)
    assert code == 1 and f"held the result of another image ({day1 / 'scan001.png'})" in err, err  # bad: FAIL
    summary = json.loads((out / "scan001" / "summary.json").read_text())
    assert summary["input"] == str(day2 / "scan001.png")
    assert [w for w in summary["warnings"] if f"held the result of another image ({day1 / 'scan001.png'})" in w]
    # the identity is of the bytes inspected (the read's digest), the same as the file's now
    assert summary["input_sha256"] == hashlib.sha256((day2 / "scan001.png").read_bytes()).hexdigest()
    (day1 / "scan001.png").write_bytes(b"not an image")
    code, _, err = run(capsys, "inspect", day1 / "scan001.png", "--dpi", 150, "--out", out)
    assert code == 2 and f"of another image ({day2 / 'scan001.png'})" in err and (out / "scan001").exists(), err


def test_another_image_is_told_by_its_content_not_by_the_path_as_typed(scans, capsys, tmp_path, monkeypatch):
    _, clean, bad = scans
    day1, day2, same = tmp_path / "day1", tmp_path / "day2", tmp_path / "same"
    for d in (day1, day2, same):
        d.mkdir()
    (day1 / "scan001.png").write_bytes(clean.read_bytes())
    (day2 / "scan001.png").write_bytes(bad.read_bytes())
    (same / "scan001.png").write_bytes(clean.read_bytes())
    out = tmp_path / "o"
    monkeypatch.chdir(day1)
    assert run(capsys, "inspect", "scan001.png", "--dpi", 150, "--out", out)[0] == 0
    monkeypatch.chdir(day2)  # the same name typed in another folder: another image
    code, _, err = run(capsys, "inspect", "scan001.png", "--dpi", 150, "--out", out)
    assert "held the result of another image (scan001.png)" in err, err
    code, _, err = run(capsys, "inspect", "../day2/scan001.png", "--dpi", 150, "--out", out)
    assert "another image" not in err, err  # the same file by another path
    code, _, err = run(capsys, "inspect", "../same/scan001.png", "--dpi", 150, "--out", out)
    assert "another image" in err, err
    code, _, err = run(capsys, "inspect", str(day1 / "scan001.png"), "--dpi", 150, "--out", out)
    assert "another image" not in err, err  # the same content (same/ holds day1's bytes)
    (day1 / "scan001.png").write_bytes(bad.read_bytes())  # the scanner wrote today's scan over it
    code, _, err = run(capsys, "inspect", str(day1 / "scan001.png"), "--dpi", 150, "--out", out)
    assert f"held the result of another image ({day1 / 'scan001.png'}, since changed)" in err, err


@pytest.mark.skipif(not Path("/proc/self/status").is_file(), reason="reads the workers' signal mask in /proc")
def test_batch_workers_ignore_ctrl_c_from_their_first_instruction():
    """A Ctrl-C while a --jobs worker still imported (pandas, the pipeline) killed it, and the pool then hung
    in join() with nothing written (a new user, session 12: 1 in 6 tries). The workers are spawned with
    SIGINT ignored already: read from their kernel signal mask right after the spawn, before any of their
    Python runs, and the batch's own handler is back in the main process."""
    from braillecheck.batch import _new_pool
    from braillecheck.options import InspectSettings

    before = signal.getsignal(signal.SIGINT)
    pool = _new_pool(2, InspectSettings(dpi=200))
    try:
        assert signal.getsignal(signal.SIGINT) is before
        for proc in pool._pool:
            status = Path(f"/proc/{proc.pid}/status").read_text()
            ignored = int(next(ln for ln in status.splitlines() if ln.startswith("SigIgn:")).split()[1], 16)
            assert ignored & (1 << (signal.SIGINT - 1)), (proc.pid, hex(ignored))
    finally:
        pool.terminate()
        pool.join()


def test_a_closed_stdout_does_not_stop_the_batch(scans, tmp_path):
    """`braillecheck inspect ... | head -1`: the reader ends after the first sheet's line. click ended the
    command there with exit 1 and no word (the other sheets not inspected, no batch.json); now the batch
    runs to its end, writes everything, says once on stderr that stdout was closed and exits 0 (all pass)."""
    root, clean, bad = scans
    inputs = []
    for i in range(3):
        (tmp_path / f"s{i}.png").write_bytes(clean.read_bytes())
        inputs.append(str(tmp_path / f"s{i}.png"))
    out = tmp_path / "out"
    env = {k: v for k, v in os.environ.items() if k != "BRAILLECHECK_PROGRESS"}
    p = subprocess.Popen([sys.executable, "-m", "braillecheck", "inspect", *inputs, "--dpi", "150", "--out", str(out),
                          "--light", "top", "--report", str(out / "qa.html")], cwd=tmp_path,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    first = p.stdout.readline()
    p.stdout.close()
    code = p.wait(timeout=120)
    err = p.stderr.read()
    assert first.startswith("PASS"), first
    assert code == 0, err
    assert "standard output was closed" in err and "Traceback" not in err, err
    batch = json.loads((out / "batch.json").read_text())
    assert [s["state"] for s in batch["sheets"]] == ["pass"] * 3
    assert (out / "qa.html").is_file() and (out / "violations.csv").is_file()


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_a_full_or_closed_standard_output_or_error_does_not_stop_the_inspection(scans, tmp_path):
    """A review: stdout on a full disk (`> /dev/full`) raised an internal error (exit 3) after the first sheet and
    wrote no batch.json; a process started with stdout or stderr closed (`>&-`, `2>&-`) ended with an
    AttributeError on isatty (exit 3, nothing written). Each now runs to its end and exits with its own code."""
    root, clean, bad = scans
    env = {k: v for k, v in os.environ.items() if k != "BRAILLECHECK_PROGRESS"}
    cmd = f"'{sys.executable}' -m braillecheck inspect '{clean}' --dpi 150 --light top --out"
    for name, redirect in (("full", "> /dev/full"), ("closed", ">&- 2>&-")):
        out = tmp_path / name
        done = subprocess.run(["sh", "-c", f"{cmd} '{out}' {redirect}"], capture_output=True, text=True, env=env,
                              timeout=120)
        assert done.returncode == 0, (name, done.stderr)
        assert "Traceback" not in done.stderr and "internal error" not in done.stderr, done.stderr
        if name == "full":
            assert "standard output could not be written (No space left on device)" in done.stderr, done.stderr
        batch = json.loads((out / "batch.json").read_text())
        assert [s["state"] for s in batch["sheets"]] == ["pass"], batch


def test_a_ctrl_c_while_the_report_is_written_says_what_is_complete(scans, tmp_path, monkeypatch, capsys):
    """A review: an interrupt after batch.json, while the report was written, said the sheets not inspected
    'are listed in batch.json and the report' (every sheet was inspected; there was no report). It now says the
    report was being written, that the rest is complete, and the command that writes the report."""
    from braillecheck import report as report_module

    root, clean, bad = scans

    def interrupted(*a, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(report_module, "write_report", interrupted)
    out = tmp_path / "out"
    code, _, err = run(capsys, "inspect", clean, "--dpi", "150", "--light", "top", "--out", out,
                       "--report", out / "qa.html")
    assert code == 130
    assert err.strip().endswith(f"braillecheck: interrupted while writing the report: the sheets' folders, "
                                f"batch.json and violations.csv in {out} are complete; `braillecheck report "
                                f"'{out}' --html '{out / 'qa.html'}'` writes it"), err
    batch = json.loads((out / "batch.json").read_text())
    assert batch["interrupted"] is False and [s["state"] for s in batch["sheets"]] == ["pass"]
    assert not (out / "qa.html").exists()


def test_an_interrupted_rerun_says_where_the_earlier_complete_result_is(scans, capsys, tmp_path, monkeypatch):
    """A new user re-ran a sheet into the folder holding its complete result and pressed Ctrl-C: the folder was
    kept as it was, but batch.json and the report said only "not inspected" and hid it. The record names the
    earlier result (earlier_outdir, the reason, the report's row)."""
    from braillecheck import batch as batch_module

    root, clean, bad = scans
    out = tmp_path / "o"
    code, _, err = run(capsys, "inspect", clean, bad, "--dpi", 150, "--out", out)
    assert code == 1, err  # the shifted line fails
    before = (out / "clean" / "dots.csv").read_bytes()

    def ctrl_c(*a, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(batch_module, "_inspect_one", ctrl_c)
    code, _, err = run(capsys, "inspect", clean, bad, "--dpi", 150, "--out", out, "--report", out / "qa.html")
    assert code == 130, err
    assert (out / "clean" / "dots.csv").read_bytes() == before
    sheets = json.loads((out / "batch.json").read_text())["sheets"]
    assert [s["state"] for s in sheets] == ["not_inspected", "not_inspected"]
    said = "earlier run's complete result of this image"
    assert all(s["earlier_outdir"] == str(out / s["id"]) and said in s["reason"] for s in sheets), sheets
    assert "earlier run&#x27;s complete result" in (out / "qa.html").read_text()


def test_what_the_inputs_left_out_is_in_batch_json_too(capsys, scans, tmp_path):
    """A folder's hidden file skipped and its subfolder's images not used were said on stderr only, so a batch read
    later from batch.json (or the report) did not say them (new user 20). They are in batch.json's input_notes."""
    import shutil

    root, clean, _ = scans
    d = tmp_path / "in"
    (d / "more").mkdir(parents=True)
    shutil.copy(clean, d / "a.png")
    shutil.copy(clean, d / "more" / "b.png")
    (d / "._a.png").write_bytes(b"\x00\x05\x16\x07")  # a Mac's resource fork
    code, _, err = run(capsys, "inspect", d, "--dpi", 150, "--out", tmp_path / "out")
    assert code == 0, err
    notes = json.loads((tmp_path / "out" / "batch.json").read_text())["input_notes"]
    assert len(notes) == 2 and notes[0].startswith(f"{d}: 1 hidden file skipped (._a.png"), notes
    assert "1 image in its subfolders is not used" in notes[1] and all(n in err for n in notes), (notes, err)


def test_a_hidden_image_that_is_no_resource_fork_is_not_called_one(tmp_path, capsys):
    # session 21's new user: a real JPEG named '.hidden.jpg' was skipped as "a Mac's resource forks?"
    from braillecheck.fileio import collect_images

    (tmp_path / "a.png").write_bytes(b"x")
    (tmp_path / ".hidden.png").write_bytes(b"x")
    notes = []
    collect_images([tmp_path], notes=notes)
    assert notes[0].startswith(f"{tmp_path}: 1 hidden file skipped (.hidden.png)") and "resource fork" not in notes[0]
    (tmp_path / "._a.png").write_bytes(b"\x00\x05\x16\x07")
    notes = []
    collect_images([tmp_path], notes=notes)
    assert "resource fork" not in notes[0]  # (one of the two is not a fork)


def test_a_folders_pdf_and_other_files_are_said_skipped_with_why(tmp_path, capsys):
    # session 22: a PDF beside the scans was skipped unsaid (stderr and batch.json said nothing)
    from braillecheck.errors import BrailleCheckError
    from braillecheck.fileio import collect_images

    (tmp_path / "a.png").write_bytes(b"x")
    (tmp_path / "scan 2.pdf").write_bytes(b"%PDF-1.4")
    (tmp_path / "notes.txt").write_text("x")
    (tmp_path / ".DS_Store").write_bytes(b"x")  # a desktop's own file: unsaid
    notes = []
    assert collect_images([tmp_path], "sheet", notes=notes) == [tmp_path / "a.png"]
    assert len(notes) == 1 and "2 files skipped" in notes[0], notes
    assert "scan 2.pdf (a PDF, not an image: export its pages as images" in notes[0]
    assert "notes.txt (not an image" in notes[0] and ".DS_Store" not in notes[0]
    assert notes[0] in capsys.readouterr().err
    (tmp_path / "a.png").unlink()
    with pytest.raises(BrailleCheckError, match=r"folder holds no images \(2 files skipped.*scan 2.pdf \(a PDF"):
        collect_images([tmp_path], "sheet")
