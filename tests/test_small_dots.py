"""An undersized dot is a defect to report, at every scale a user scans at."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from braillecheck import synth as S

FOUR_LINES = "".join(S.DEFAULT_TEXT.splitlines(keepends=True)[:4])


@pytest.mark.parametrize("dpi", [200.0, 254.0, 300.0])
def test_undersized_dot_is_a_diameter_violation(dpi, tmp_path):
    from braillecheck.options import DotOptions
    from braillecheck.pipeline import Inspector

    # the first four lines of synth's sheet (the undersized dot is line 3's, its last): the scan's height, and with
    # it the scan's pixels and the inspection's CPU, is 0.64 of the seven lines' (#17: the suite's time)
    spec = S.SheetSpec(pages_text=FOUR_LINES, defects=[S.parse_defect("undersized_dot")])
    truth = S.render_scanner_sheet(tmp_path, "u", spec, dpi=dpi, seed=2)
    small = pd.DataFrame(truth["dots"]).query("diameter_mm < 1.2")
    assert len(small) == 1
    res = Inspector(dpi=dpi, dot_options=DotOptions(light="top")).inspect(tmp_path / truth["file"])
    v = res.violations[res.violations["kind"] == "dot_diameter"]
    r = small.iloc[0]
    hit = v[(v["line"] == r["line"]) & (v["cell"] == r["cell"]) & (v["dot_a"] == r["dot"])]
    # reported too small, and near its true size: at 200 dpi (a 0.9 mm dot is 7 px across) it
    # reads 0.10 mm large, full-size dots 0.03 mm (README "Known limits")
    assert len(hit) == 1 and hit["value_mm"].iloc[0] < hit["min_mm"].iloc[0]
    assert np.isclose(hit["value_mm"].iloc[0], r["diameter_mm"], atol=0.15)
