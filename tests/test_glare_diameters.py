"""Diameters under a lamp's glare and with several lights (session 24; new user 23's H1 and H3)."""

import json
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest

from braillecheck.lights import parse_lights

REPO = Path(__file__).parents[1]


def _glared(path: Path, out: Path, amplitude: float) -> Path:
    """The photo with an added Gaussian glare (sigma 0.12 of its diagonal, `amplitude` x the paper's p60 at its
    peak, centred as the rendered hot spot), saved as a JPEG of quality 92 (new user 23's lamp_0.7.jpg)."""
    im = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE).astype(np.float32)
    h, w = im.shape
    yy, xx = np.mgrid[0:h, 0:w]
    sig = 0.12 * np.hypot(w, h)
    glare = amplitude * np.percentile(im, 60) * np.exp(-((xx - 0.38 * w) ** 2 + (yy - 0.42 * h) ** 2) / (2 * sig**2))
    cv2.imwrite(str(out), np.clip(im + glare, 0, 255).astype(np.uint8), [cv2.IMWRITE_JPEG_QUALITY, 92])
    return out


def _diameter_errors(res, truth_dots: pd.DataFrame):
    """(measured - true diameter, mm; U) of the measured dots, matched by line, cell and dot."""
    m = res.measurements
    U = m[m["kind"] == "dot_diameter"].set_index("id_a")["uncertainty_mm"]
    x = res.dots.merge(truth_dots, on=["line", "cell", "dot"], suffixes=("", "_t"))
    e = (x["diameter_mm"] - x["diameter_mm_t"]).to_numpy(float)
    u = U.reindex(x["dot_id"]).to_numpy(float)
    ok = np.isfinite(e)
    return e[ok], u[ok]


@pytest.fixture(scope="module")
def glared_sample(tmp_path_factory, bundled_camera):
    from braillecheck.options import DotOptions
    from braillecheck.pipeline import Inspector

    tmp = tmp_path_factory.mktemp("glare")
    img = _glared(REPO / "sample_data" / "sheet-clean.jpg", tmp / "lamp_0.7.jpg", 0.7)
    res = Inspector(calibration=bundled_camera, dot_options=DotOptions(light="top")).inspect(img)
    truth = json.loads((REPO / "sample_data" / "truth.json").read_text())
    dots = pd.DataFrame(next(s for s in truth["sheets"] if s["file"] == "sheet-clean.jpg")["dots"])
    return res, dots[dots["side"] == "recto"]


def test_glare_on_a_photo_reads_no_false_small_diameters(glared_sample):
    """The bundled clean sheet under a glare of 0.7 x its paper: the dots in the glare's clipped middle show only
    their shadow side's crescent; their base circles, fitted to blinded rays, read 1.18-1.20 mm for 1.45 (main: 9
    dot_diameter violations, 85.5 % of the diameters within U, the worst -0.36 mm)."""
    res, truth = glared_sample
    v = res.violations
    assert not (v["kind"] == "dot_diameter").any(), v[v["kind"] == "dot_diameter"]
    e, u = _diameter_errors(res, truth)
    assert len(e) >= 300
    assert np.mean(np.abs(e) <= u) >= 0.95, np.mean(np.abs(e) <= u)
    assert e.min() > -0.3


def test_rendered_hot_spot_blind_dots_within_their_uncertainty():
    """The capture matrix's hot spot at 0.7 x the paper's white: the dots whose edge rays are nearly all blinded
    (the paper at white) read inwards; their uncertainty says so (main: 56 % of them within U over seeds 1-3)."""

    from braillecheck import scenes as SC

    blind_share = 0.8  # (dots.clipped.CLIPPED_BLIND_SHARE; written out, so that the test runs on main too)

    scene = SC.render_condition(SC.condition_by_name("hotspot").replace(hotspot=0.7), seed=1)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    d, t, pairs, share = SC.matched_with_clipping(scene, res)
    m = res.measurements
    U = m[m["kind"] == "dot_diameter"].set_index("id_a")["uncertainty_mm"]
    rows = [(d.loc[i, "diameter_mm"] - t.loc[j, "diameter_mm"], U[d.loc[i, "dot_id"]]) for i, j in pairs
            if share[i] >= blind_share and np.isfinite(d.loc[i, "diameter_mm"])]
    e, u = np.array(rows).T
    assert len(e) >= 30
    assert np.mean(np.abs(e) <= u) >= 0.9, np.mean(np.abs(e) <= u)
    assert not (res.violations["kind"] == "dot_diameter").any()


@pytest.mark.slow
def test_lights_diameters_as_one_image_reads_them(lit_camera, monkeypatch):
    """inspect --lights measured the diameters on the relit image (lit from 15 deg, no cast shadows), whose base
    circles read small (new user 23: 1.248 mm for 1.450, 90 violations; here -0.032 mm median, 90 % within U): they
    are now each image's own (the median over the images), as one image's inspection reads them."""
    from braillecheck import photometric
    from braillecheck.photometric import inspect_lit
    from braillecheck.pipeline import Inspector

    monkeypatch.setattr(photometric, "FIT_MIN_HEIGHT_MM", np.inf)  # (the heights' cap fit: not what is checked)
    root, truth = lit_camera
    files = [str(root / f) for f in truth["lit"]["files"]][:4]
    res = inspect_lit(Inspector(calibration=root / "camera.yaml", standard="marburg-medium"), files,
                      parse_lights("top,left,bottom,right"))
    tr = pd.DataFrame(truth["lit"]["dots"])
    e, u = _diameter_errors(res, tr)
    assert len(e) == len(tr)  # every dot measured: those no image finds alone from the relit image, its bias off
    assert abs(np.median(e)) < 0.02 and np.mean(np.abs(e) <= u) >= 0.97, (np.median(e), np.mean(np.abs(e) <= u))
    info = res.summary["photometric"]["diameters"]
    assert info["relit_bias_mm"] is not None and info["from_relit"] < len(tr) / 4


@pytest.fixture(scope="module")
def lit_camera(lit_camera_views):
    """test_height's lit camera views (conftest's session render): the first four images are the sheet lying still
    under the lights top, left, bottom, right."""
    return lit_camera_views
