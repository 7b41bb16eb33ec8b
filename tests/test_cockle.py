"""Cockled paper (many small bends) in a calibrated camera view: the scene option (scenes.Condition cockle_mm,
cockle_period_mm) and the inspection's height field (braillecheck.lattice.cockle) that takes the raised paper's
parallax off, leaves a flat sheet and real defects alone, and says what it cannot take off."""

import numpy as np
import pytest

from braillecheck import scenes as SC
from braillecheck.errors import BrailleCheckError


def _cockled(A_mm: float, L_mm: float, defects=(), seed: int = 101):
    cond = SC.NOMINAL.replace(name=f"cockle_{A_mm}_{L_mm}", cockle_mm=A_mm, cockle_period_mm=L_mm,
                              defects=tuple(defects), clean=not defects)
    return SC.render_condition(cond, seed=seed)


def _inspect(scene):
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    return res, SC.evaluate(scene, res)


def _cockle_summary(res) -> dict:
    return res.summary["surface"]["recto"]["cockle"]


@pytest.fixture(scope="module")
def cockled_04():
    sc = _cockled(0.4, 30.0)
    return sc, *_inspect(sc)


def test_flat_condition_unchanged():
    """A zero cockle is the flat sheet: the truth's condition carries no cockle keys (held-out seeds render as
    before), and a cockled sheet's dots are seen moved by the parallax of the raised paper."""
    assert "cockle_mm" not in SC.NOMINAL.as_dict()
    flat = SC.render_condition(SC.NOMINAL, seed=101)
    wavy = _cockled(0.4, 30.0)
    a = np.array([[d["x_px"], d["y_px"]] for d in flat.truth["dots"]])
    b = np.array([[d["x_px"], d["y_px"]] for d in wavy.truth["dots"]])
    shift_mm = np.hypot(*(b - a).T) / flat.truth["px_per_mm"]
    assert 0.05 < shift_mm.max() < 0.3  # r h / D: up to 0.4 mm x ~90 mm / 195 mm
    assert wavy.truth["condition"]["cockle_mm"] == 0.4
    with pytest.raises(BrailleCheckError, match="cockled"):
        SC.render_condition(SC.NOMINAL.replace(name="x", cockle_mm=0.4, curl_radius_mm=300.0))


def test_cockle_taken_off(cockled_04):
    """A 0.4 mm cockle of period 30 mm: measured on the plane its dots scattered by 0.043 mm rms (pitch p95 0.074)
    and it PASSed in silence; its height field is found and the positions come back to the flat sheet's."""
    sc, res, ev = cockled_04
    r, p = np.array(ev["resid"]), np.array(ev["pitch_err"])
    assert ev["recall"] == 1.0 and ev["violations"] == 0
    assert np.sqrt((r ** 2).mean()) < 0.02
    assert np.percentile(p, 95) < 0.035
    ck = _cockle_summary(res)
    assert ck["found"] and ck["residual_mm"] < 0.5 * ck["residual_flat_mm"]
    assert 0.5 < ck["height_max_mm"] - ck["height_min_mm"] < 1.0  # the truth's 0.8 mm peak to peak (at the dots)
    assert any("cockled" in w for w in res.summary["warnings"])


def test_flat_sheet_left_alone():
    """The flat sheet's residuals are no smooth field: no height field, no word of cockle."""
    sc = SC.render_condition(SC.NOMINAL, seed=101)
    res, _ = _inspect(sc)
    ck = _cockle_summary(res)
    assert not ck["found"] and ck["coherence"] > 1.0
    assert not any("cockled" in w for w in res.summary["warnings"])


@pytest.mark.parametrize("defect", ["displaced_dot:dx_mm=0.3", "shifted_line:dy_mm=0.25"])
def test_defects_kept_on_cockled_sheet(defect):
    """A displaced dot (0.3 mm) and a shifted line (0.25 mm) on a 0.6 mm cockle are still found: the height field
    moves dots along their rays only, smoothly, and its robust weights leave a step alone."""
    sc = _cockled(0.6, 30.0, defects=(defect,))
    res, ev = _inspect(sc)
    assert _cockle_summary(res)["found"]
    assert ev["defects_found"] == 1


def test_too_fine_is_said():
    """A cockle finer than the field follows (period 25 mm) is not taken off but said, with what to try."""
    sc = _cockled(0.4, 25.0)
    res, _ = _inspect(sc)
    said = [w for w in res.summary["warnings"] if "cockled" in w]
    assert said and "glass" in said[0] and "longer lens" in said[0]


def test_strong_cockle_is_read_and_said():
    """A 0.8 mm cockle under the 35 deg light: its facets' shading read as edges over the whole view and no sheet was
    found (refused, "cockled sheet under a low light"). Since light22 the sheet finder takes a slow change of the
    light for a ramp, not an edge: the sheet is found and read, every dot and cell, no false violation, and the
    cockle is said."""
    sc = _cockled(0.8, 30.0)
    res, ev = _inspect(sc)
    assert ev["recall"] == 1.0 and ev["precision"] == 1.0 and ev["cells_ok"] == ev["n_cells"]
    assert ev["violations"] == 0 and res.summary["pass"]
    assert [w for w in res.summary["warnings"] if "cockled" in w], res.summary["warnings"]
