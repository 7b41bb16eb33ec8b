"""An undersized dot is a defect to report, at every scale a user scans at."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from braillecheck import synth as S


@pytest.mark.parametrize("dpi", [
    pytest.param(200.0, marks=pytest.mark.xfail(strict=True, reason="known defect: at 200-254 dpi the matched "
                                                "detector's light-and-shadow score misses a 0.9 mm dot (found at "
                                                "300 dpi); see README 'Known limits'")),
    300.0,
])
def test_undersized_dot_is_a_diameter_violation(dpi, tmp_path):
    from braillecheck.options import DotOptions
    from braillecheck.pipeline import Inspector

    spec = S.SheetSpec(pages_text=S.DEFAULT_TEXT, defects=[S.parse_defect("undersized_dot")])
    truth = S.render_scanner_sheet(tmp_path, "u", spec, dpi=dpi, seed=2)
    small = pd.DataFrame(truth["dots"]).query("diameter_mm < 1.2")
    assert len(small) == 1
    res = Inspector(dpi=dpi, dot_options=DotOptions(light="top")).inspect(tmp_path / truth["file"])
    v = res.violations[res.violations["kind"] == "dot_diameter"]
    r = small.iloc[0]
    hit = v[(v["line"] == r["line"]) & (v["cell"] == r["cell"]) & (v["dot_a"] == r["dot"])]
    assert len(hit) == 1 and np.isclose(hit["value_mm"].iloc[0], r["diameter_mm"], atol=0.1)
