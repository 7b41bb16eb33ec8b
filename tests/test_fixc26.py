"""Session 26, the batch record and messages (review 26 F3-F5, new user 26 items 3, 4, 10, 11): an image listed twice
in batch.json under two ids, batch.json's counts of earlier runs, a failed re-run's state in the report, a dark
object's verdict, an option named for the wrong command, the summary table's INCOMPLETE wording, a binary file
given as the job."""

from __future__ import annotations

import json
import re
import shutil

import pytest
from conftest import run


@pytest.fixture(scope="module")
def scan200(tmp_path_factory):
    """Three lines of the default text, scanned at 200 dpi, and the same sheet's left 60 % (its lines cut)."""
    import cv2

    from braillecheck import synth as S

    root = tmp_path_factory.mktemp("scan200_fixc26")
    S.render_scanner_sheet(root, "page", S.SheetSpec(pages_text="\n".join(S.DEFAULT_TEXT.splitlines()[:3])), dpi=200,
                           seed=3)
    im = cv2.imread(str(root / "page.png"))
    cv2.imwrite(str(root / "crop.png"), im[:, :int(im.shape[1] * 0.6)])
    return root / "page.png"


def test_an_image_given_under_another_id_is_listed_once(capsys, scan200, tmp_path):
    """Review 26 F3: run 1 inspects d1/s.png and d2/s.png (ids d1-s, d2-s), run 2 d1/s.png alone (id s): batch.json
    listed d1-s, d2-s and s, 3 sheets for 2 images, and the combined violations.csv held d1/s.png's rows twice. The
    earlier entry of the same image is dropped and its folder removed (this run's result replaces it), said."""
    import pandas as pd

    for d in ("d1", "d2"):
        (tmp_path / d).mkdir()
    shutil.copy(scan200, tmp_path / "d1" / "s.png")
    shutil.copy(scan200.parent / "crop.png", tmp_path / "d2" / "s.png")
    out = tmp_path / "out"
    code, _, err = run(capsys, "inspect", tmp_path / "d1" / "s.png", tmp_path / "d2" / "s.png", "--dpi", "200",
                       "--out", out)
    assert code == 1 and (out / "d1-s").is_dir() and (out / "d2-s").is_dir(), err
    code, _, err = run(capsys, "inspect", tmp_path / "d1" / "s.png", "--dpi", "200", "--out", out)
    assert code == 0, err
    batch = json.loads((out / "batch.json").read_text())
    assert sorted((r["id"], r["run"]) for r in batch["sheets"]) == [("d2-s", 1), ("s", 2)], batch["sheets"]
    assert batch["counts_all"]["pass"] + batch["counts_all"]["incomplete"] == 2, batch["counts_all"]
    assert not (out / "d1-s").exists() and (out / "s").is_dir() and (out / "d2-s").is_dir()
    assert "held an earlier run's result of the same image (sheet d1-s, run 1), removed" in err, err
    rows = pd.read_csv(out / "violations.csv")
    assert sorted(set(rows["sheet"])) == ["d2-s", "s"], rows


def test_batch_json_counts_are_this_runs_and_counts_all_every_sheet(capsys, scan200, tmp_path):
    """Review 26 F4: a PASS-only re-run showed counts.fail 1 from an earlier run's sheet (its own counts in this_run
    alone), and the settings were this run's for every sheet. `counts` are this run's, `counts_all` every sheet's; a
    kept sheet carries its run's settings."""
    scans = tmp_path / "scans"
    scans.mkdir()
    import cv2

    shutil.copy(scan200, scans / "a.png")
    # (another file: its own sheet)
    cv2.imwrite(str(scans / "b.png"), cv2.imread(str(scan200)), [cv2.IMWRITE_PNG_COMPRESSION, 1])
    out = tmp_path / "out"
    code, _, err = run(capsys, "inspect", scans / "a.png", "--dpi", "200", "--out", out, "--standard", "ada-2010")
    first = json.loads((out / "batch.json").read_text())
    assert first["counts"]["fail"] == 1, (code, err)
    code, _, err = run(capsys, "inspect", scans / "b.png", "--dpi", "200", "--out", out)
    assert code == 0, err
    batch = json.loads((out / "batch.json").read_text())
    assert batch["counts"] == batch["this_run"]["counts"] and batch["counts"]["fail"] == 0, batch["counts"]
    assert batch["counts_all"]["fail"] == 1 and batch["counts_all"]["pass"] == 1, batch["counts_all"]
    kept = next(r for r in batch["sheets"] if r["id"] == "a")
    assert kept["settings"]["standard"] == first["settings"]["standard"] != batch["settings"]["standard"], kept


def test_a_failed_rerun_has_one_state_in_batch_json_and_the_report(capsys, scan200, tmp_path):
    """New user 26 (3): a corrupt file re-run into the --out whose earlier run had its name: batch.json counted it
    error, `braillecheck report` fail ("2 fail, 1 could not be inspected" beside batch.json's fail 1 / error 2), and its
    row read "FAIL: <error>" beside the old image's numbers. One state, this run's, everywhere; the kept earlier
    result named as such, with its verdict."""
    scans = tmp_path / "scans"
    scans.mkdir()
    for n in ("s1", "s2"):
        shutil.copy(scan200, scans / f"{n}.png")
    out = tmp_path / "out1"
    code, _, err = run(capsys, "inspect", scans, "--dpi", "200", "--out", out)
    assert code == 0, err
    (scans / "s2.png").write_bytes(b"\x89PNG\r\n\x1a\n broken")
    code, _, err = run(capsys, "inspect", scans / "s2.png", "--dpi", "200", "--out", out)
    assert code == 2, err
    batch = json.loads((out / "batch.json").read_text())
    assert batch["counts_all"]["pass"] == 1 and batch["counts_all"]["error"] == 1, batch["counts_all"]
    html, csv = tmp_path / "r.html", tmp_path / "r.csv"
    code, _, err = run(capsys, "report", out, "--html", html, "--csv", csv)
    assert code == 0, err
    page = html.read_text()
    assert "2 sheets: <span class='pass'>1 pass</span>, <span class='fail'>0 fail</span>, " \
           "<span class='error'>1 could not be inspected</span>" in page, page[:3000]
    row = re.search(r"<td class='(\w+)'>([^<]*)</td><td>\d+</td>", page[page.index("s2</a>"):])
    assert row and row.group(1) == "error" and row.group(2).startswith("could not be inspected: "), row
    assert "the numbers shown: an earlier run&#x27;s result (PASS), kept" in row.group(2), row.group(2)
    assert "FAIL" not in row.group(2) and "PASS: " not in page
    import pandas as pd

    rows = pd.read_csv(csv)
    assert dict(zip(rows["sheet"], rows["state"])) == {"s1": "pass", "s2": "error"}, rows


def test_a_dark_object_is_said_as_one_object_in_the_reports_verdict():
    """Review 26 F5: a coin (one object that is also dark) read "hidden by a dark area and an object on the sheet"
    while stderr said one object (82b55b1). The dark area is named only where it hides sites beyond the objects'."""
    from braillecheck.report import _verdict

    def s(hidden):
        return {"verdict": "incomplete", "pass": False, "incomplete": {"causes": ["hidden"], "hidden": hidden}}

    coin = s({"sites": 44, "dark_level_pct": 40.0, "covered": [{"sites": 44, "area_mm2": 900, "level_pct": 40}]})
    assert _verdict(coin) == "INCOMPLETE (braille hidden by an object on the sheet)", _verdict(coin)
    both = s({"sites": 60, "dark_level_pct": 40.0, "covered": [{"sites": 44, "area_mm2": 900, "level_pct": 40}]})
    assert _verdict(both) == "INCOMPLETE (braille hidden by a dark area and an object on the sheet)"


def _inspect_options() -> set:
    import typer

    from braillecheck.cli import app

    cmd = typer.main.get_command(app).commands["inspect"]
    return {o for p in cmd.params for o in [*p.opts, *getattr(p, "secondary_opts", [])] if o.startswith("--")}


@pytest.mark.parametrize("across", [1.02, 1.06])
def test_the_scale_checks_options_are_named_with_their_command(across):
    """New user 26 (4): the scale check's warning on a calibrated camera suggested --plane-offset-mm, which `inspect`
    does not have ("No such option", exit 2). Every option it names is inspect's, or named with its command."""
    import pandas as pd

    from braillecheck.sanity import scale_check
    from braillecheck.standards import load_profile

    nominal_mm = (("dot_horizontal", 2.5), ("dot_vertical", 2.5), ("cell", 6.0), ("line", 10.0))
    meas = pd.DataFrame([(k, v * across) for k, v in nominal_mm for _ in range(10)], columns=["kind", "value_mm"])
    said = scale_check(meas, load_profile("marburg-medium"), mode="camera")["warning"]
    assert said and "braillecheck calibrate --plane-offset-mm" in said, said
    mine = _inspect_options()
    for m in re.finditer(r"(?<![\w-])--[a-z][a-z0-9-]+", said):
        before = said[:m.start()]
        assert m.group() in mine or before.endswith(("braillecheck calibrate ", "calibrate's ")), (m.group(), said)


def test_the_summary_tables_incomplete_is_the_sections(capsys, scan200, tmp_path):
    """New user 26 (11): the summary table said "INCOMPLETE (part of the braille not read)" of a sheet cut at the
    image's edge, its section "INCOMPLETE (braille cut at the image's edge)". The row says the section's verdict."""
    out, html = tmp_path / "out", tmp_path / "r.html"
    code, _, err = run(capsys, "inspect", scan200.parent / "crop.png", "--dpi", "200", "--out", out, "--report", html)
    assert code == 1, err
    page = html.read_text()
    assert "<td class='incomplete'>INCOMPLETE (braille cut at the image&#x27;s edge)</td>" in page
    assert "<span class='incomplete'>INCOMPLETE (braille cut at the image's edge)</span>" in page or \
           "INCOMPLETE (braille cut at the image's edge)</span></h2>" in page


def test_a_binary_job_file_is_said_to_be_no_brf(capsys, scan200, tmp_path):
    """New user 26 (10): `--expect job.docx` said "character '\\x03' is not North American ASCII braille", no hint.
    A binary file is said to be one (a zip archive, as a Word file is), with what to give: the job exported as BRF."""
    job = tmp_path / "job.docx"
    job.write_bytes(b"PK\x03\x04junk")
    code, _, err = run(capsys, "inspect", scan200, "--dpi", "200", "--expect", job, "--out", tmp_path / "o")
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert "not a BRF or text file (binary: a zip archive, as a Word .docx or an .odt is" in err, err
    assert "export the job as BRF" in err and "North American" not in err, err


def test_a_rerun_from_another_folder_keeps_an_earlier_result_of_another_file(tmp_path, monkeypatch):
    """Late review 26: batch.json keeps a sheet's path as typed ("s.jpg"); a re-run from another folder holding another
    s.jpg resolved it there, took the earlier sheet (of A/s.jpg, its summary.json says) for this run's image and
    removed its folder. summary.json's input_path decides; a relative path as typed never does."""
    import json as _json

    from braillecheck import batch

    (tmp_path / "A").mkdir()
    (tmp_path / "B").mkdir()
    for d in ("A", "B"):
        (tmp_path / d / "s.jpg").write_bytes(b"same bytes")
    out = tmp_path / "o"
    (out / "A-s").mkdir(parents=True)
    (out / "A-s" / "summary.json").write_text(_json.dumps({"input_path": str((tmp_path / "A" / "s.jpg").resolve())}))
    (out / "batch.json").write_text(_json.dumps({"run": 1, "sheets": [{"id": "A-s", "path": "s.jpg",
                                                                       "state": "pass"}]}))
    monkeypatch.chdir(tmp_path / "B")
    said = []
    _, kept = batch._earlier_runs(out, {"s"}, [{"id": "s", "path": "s.jpg", "state": "pass", "outdir": str(out / "s")}],
                                  said.append)
    assert [r["id"] for r in kept] == ["A-s"], (kept, said)
    assert (out / "A-s" / "summary.json").is_file() and not any("removed" in m for m in said), said
