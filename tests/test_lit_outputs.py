"""`inspect --lights` writes what a batch writes: every violation explained by a finding, a
status on every row, the folder complete or absent, the job in summary.json; and it refuses
what it cannot do (--px-per-mm auto, --jobs) with exit 2."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from conftest import inspect_cli

from braillecheck import synth as S


@pytest.fixture(scope="module")
def low_dot_scans(tmp_path_factory):
    from braillecheck import synth_lit as SL

    root = tmp_path_factory.mktemp("lit_out")
    spec = S.SheetSpec(pages_text=",LOW DOT SHEET\n#ABC ,DEF\n", dot_height_mm=0.5,
                       defects=[S.parse_defect("low_dot:line=0,cell=1,dot=1,height_mm=0.1")])
    truth = SL.render_lit_scanner(root, spec, seed=5)
    return [str(root / f) for f in truth["lit"]["files"]]


@pytest.mark.slow
def test_lit_outputs_explain_every_violation(low_dot_scans, tmp_path, capsys):
    out = tmp_path / "o"
    r = inspect_cli(capsys, *low_dot_scans, "--dpi", "200", "--lights", "top,left,bottom,right",
                    "--standard", "nls-800", "--out", str(out), "--job", "J7")
    assert r.returncode == 1, r.stderr  # the low dot fails the sheet
    (sheet,) = [p for p in out.iterdir()]
    assert not sheet.name.startswith(".")  # renamed from its temporary name: no partial folder left
    assert (sheet / "height_map.png").is_file()
    summary = json.loads((sheet / "summary.json").read_text())
    assert summary["meta"] == {"job": "J7"} and summary["sheet_id"] == sheet.name
    assert summary["input"] == low_dot_scans[0]
    m = pd.read_csv(sheet / "measurements.csv")
    assert m["status"].notna().all()
    h = m[m["kind"] == "dot_height"]
    assert len(h) > 20 and set(h["status"]) <= {"ok", "violation"}
    v = pd.read_csv(sheet / "violations.csv")
    f = pd.read_csv(sheet / "findings.csv")
    low = v[v["kind"] == "dot_height"]
    # the 0.1 mm dot (line 0, cell 1, dot 1) is a violation, and a 'low_dot' finding says where
    assert ((low["line"] == 0) & (low["cell"] == 1) & (low["dot_a"] == 1)).any()
    assert f["violations"].sum() == len(v) and summary["counts"]["findings"] == len(f)
    lf = f[f["cause"] == "low_dot"]
    assert ((lf["line"] == 1) & (lf["cell"] == 2) & (lf["dot"] == 1)).any()


def test_lit_refuses_auto_scale_and_jobs(low_dot_scans, tmp_path, capsys):
    r = inspect_cli(capsys, *low_dot_scans, "--px-per-mm", "auto", "--lights", "top,left,bottom,right",
             "--out", str(tmp_path / "a"))
    assert r.returncode == 2 and "--lights needs a known scale" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = inspect_cli(capsys, *low_dot_scans, "--dpi", "200", "--jobs", "2", "--lights", "top,left,bottom,right",
             "--out", str(tmp_path / "b"))
    assert r.returncode == 2 and "--jobs" in r.stderr
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
