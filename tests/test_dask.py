"""`inspect --dask ADDRESS`: the batch on a Dask distributed cluster gives the same outputs under the same
integrity rules (issue 19). Runs against a small LocalCluster; skipped when dask is not installed
(.ci/run installs the extra, so CI runs it)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from conftest import run

from braillecheck import synth as S

distributed = pytest.importorskip("distributed")

SHORT_TEXT = ",A SAMPLE SHEET\nMEASUR+ DOTS\n#ABC #DEF\n"


@pytest.fixture(scope="module")
def cluster():
    # one worker thread in this process: spares the machine's two cores
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None,
                                  silence_logs=40) as c:
        yield c


@pytest.mark.slow
def test_dask_batch_gives_the_same_outputs(cluster, capsys, tmp_path):
    root = tmp_path / "in"
    for d in ("a", "b"):
        (root / d).mkdir(parents=True)
    S.render_scanner_sheet(root / "a", "page", S.SheetSpec(pages_text=SHORT_TEXT), dpi=150, seed=1)
    S.render_scanner_sheet(root / "b", "page", S.SheetSpec(pages_text=SHORT_TEXT, defects=[
        S.parse_defect("shifted_line:line=1,dy_mm=0.5")]), dpi=150, seed=2)
    (root / "broken.png").write_text("not an image")
    inputs = [root / "a" / "page.png", root / "b" / "page.png", root / "broken.png"]
    local, remote = tmp_path / "local", tmp_path / "remote"
    code_l, _, _ = run(capsys, "inspect", *inputs, "--dpi", 150, "--out", local)
    code_r, out, err = run(capsys, "inspect", *inputs, "--dpi", 150, "--out", remote, "--dask",
                           cluster.scheduler_address, "--report", remote / "qa.html")
    assert code_r == code_l == 2, err
    bl = json.loads((local / "batch.json").read_text())
    br = json.loads((remote / "batch.json").read_text())
    assert [(s["id"], s["state"]) for s in br["sheets"]] == [(s["id"], s["state"]) for s in bl["sheets"]] == [
        ("a-page", "pass"), ("b-page", "fail"), ("broken", "error")]
    for sid in ("a-page", "b-page"):
        for f in ("dots.csv", "violations.csv", "findings.csv"):
            pd.testing.assert_frame_equal(pd.read_csv(local / sid / f), pd.read_csv(remote / sid / f))
    assert not [p for p in remote.iterdir() if p.name.startswith(".")]
    assert "b-page" in (remote / "qa.html").read_text()


def test_dask_unreachable_scheduler_is_bad_input(capsys, tmp_path):
    import cv2

    cv2.imwrite(str(tmp_path / "s.png"), np.full((100, 100), 200, np.uint8))
    code, out, err = run(capsys, "inspect", tmp_path / "s.png", "--dpi", 150, "--out", tmp_path / "o",
                         "--dask", "tcp://127.0.0.1:9")
    assert code == 2 and "--dask" in err and err.count("\n") == 1
