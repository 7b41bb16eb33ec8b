"""Dot height by photometric stereo (--lights): parsing, normals, integration, the percentile
rule, and end to end against synthetic truth (synth_lit)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from conftest import inspect_cli

from braillecheck import synth as S
from braillecheck.errors import BrailleCheckError
from braillecheck.height import integrate, normals
from braillecheck.height_check import height_rows, percentile_reading
from braillecheck.lights import DEFAULT_ELEVATION_DEG, light_matrix, parse_lights
from braillecheck.standards import known_profiles, load_profile

SHORT_TEXT = ",HEIGHT TE/\n#ABC ,XYZ\n"


def test_parse_lights_directions_and_default_elevation():
    lts = parse_lights("top:35,left,bottom:20,45:30")
    assert [round(lt.azimuth_deg) for lt in lts] == [270, 180, 90, 45]
    assert lts[1].elevation_deg == DEFAULT_ELEVATION_DEG
    v = lts[0].vector  # from the top: -y in the image, up out of the sheet
    assert v[1] < -0.8 and v[2] == pytest.approx(np.sin(np.radians(35)))
    assert np.allclose(np.linalg.norm(light_matrix(lts), axis=1), 1)


@pytest.mark.parametrize("bad", ["top", "top:35,,left", "up:30,left", "top:95,left", "top:x,left", "top,bottom"])
def test_parse_lights_rejects(bad):
    with pytest.raises(BrailleCheckError):
        parse_lights(bad)


def test_integrate_recovers_a_bump_and_a_ramp():
    s = 10.0
    yy, xx = np.mgrid[0:160, 0:200] / s
    g = np.exp(-((xx - 10) ** 2 + (yy - 8) ** 2) / (2 * 0.5**2))
    z = 0.4 * g + 0.01 * xx
    p = 0.4 * g * (-(xx - 10) / 0.25) + 0.01
    q = 0.4 * g * (-(yy - 8) / 0.25)
    h = integrate(p, q, s)
    err = (h - h.mean()) - (z - z.mean())
    assert np.abs(err).max() < 0.004


def _ratios(n, L, a, rho):
    ndl = np.einsum("hwc,kc->khw", n, L)
    return rho[None] * (a + (1 - a) * np.clip(ndl, 0, None) / L[:, 2][:, None, None])


@pytest.mark.parametrize("spec", ["top,left,bottom,right", "top:30,left:40,bottom:35", "top,left"])
def test_normals_exact_with_ambient_and_albedo(spec):
    rng = np.random.default_rng(1)
    L = light_matrix(parse_lights(spec))
    t = rng.uniform(0, np.radians(25), (30, 30))
    ph = rng.uniform(0, 2 * np.pi, (30, 30))
    n = np.stack([np.sin(t) * np.cos(ph), np.sin(t) * np.sin(ph), np.cos(t)], -1)
    # with 2 lights the albedo cannot be separated: it is 1 (the paper level divided out)
    rho = np.ones((30, 30)) if len(L) == 2 else rng.uniform(0.9, 1.1, (30, 30))
    got, ok, albedo = normals(_ratios(n, L, 0.3, rho), L, 0.3)
    use = ok & (np.einsum("hwc,kc->khw", n, L) > 0.2).all(0)
    assert use.mean() > 0.8
    ang = np.degrees(np.arccos(np.clip((got * n).sum(-1), -1, 1)))[use]
    assert ang.max() < 0.05
    if len(L) >= 3:
        assert np.abs(albedo - rho)[use].max() < 1e-3


def test_percentile_rule_is_the_share_rule():
    rng = np.random.default_rng(2)
    for _ in range(200):
        n = int(rng.integers(20, 400))
        h = rng.uniform(0.05, 0.3, n)
        for share, t in ((0.05, 0.12), (0.01, 0.10)):
            assert (percentile_reading(h, share) >= t) == ((h < t).sum() <= share * n)


def test_profiles_have_height_limits_with_sources():
    for name in known_profiles():
        p = load_profile(name)
        assert p.dot_height_mm is not None and p.dot_height_mm.source, name
    iso = load_profile("en-iso-17351")
    assert iso.dot_height_mm.nominal == pytest.approx(0.20)
    assert [(r["percent"], r["min"]) for r in iso.dot_height_percentiles] == [(5, 0.12), (1, 0.10)]
    ada = load_profile("ada-2010")
    # (the table's inch values exactly: 0.025-0.037 in; its bracketed 0.6-0.9 mm is rounded)
    assert (ada.dot_height_mm.min, ada.dot_height_mm.max) == (0.635, 0.94) and ada.dot_shape == "domed"


def test_height_rows_iso_and_per_dot_limits():
    dots = pd.DataFrame({"dot_id": range(100), "line": 0, "cell": range(100), "dot": 1,
                         "height_mm": [0.09] * 2 + [0.11] * 3 + [0.2] * 95, "shape": "domed"})
    iso = height_rows(dots, load_profile("en-iso-17351"))
    p5 = iso[iso["kind"] == "dot_height_p5"].iloc[0]
    p1 = iso[iso["kind"] == "dot_height_p1"].iloc[0]
    assert bool(p5["ok"]) and not bool(p1["ok"])  # 5 % below 0.12 is allowed; 2 % below 0.10 is not
    nls = height_rows(dots, load_profile("nls-800"))
    per = nls[nls["kind"] == "dot_height"]
    assert (~per["ok"]).sum() == 100  # all below 0.38 mm


# ------------------------------------------------------------------------- end to end


#: The scanner scene's height defects (on SHORT_TEXT): a low dot, one that barely rose and one
#: pressed flat, all below marburg-medium's 0.4 mm.
SCAN_DEFECTS = ("low_dot:line=0,cell=1,dot=1,height_mm=0.1", "missing_height:line=0,cell=2,dot=1,height_mm=0.07",
                "flat_dot:line=1,cell=1,dot=1,height_mm=0.3")


@pytest.fixture(scope="module")
def lit_scan(tmp_path_factory):
    from braillecheck import synth_lit as SL

    root = tmp_path_factory.mktemp("lit_scan")
    spec = S.SheetSpec(pages_text=SHORT_TEXT, dot_height_mm=0.5, height_jitter_mm=0.4,
                       defects=[S.parse_defect(k) for k in SCAN_DEFECTS])
    truth = SL.render_lit_scanner(root, spec, seed=4)
    return root, truth


@pytest.fixture(scope="module")
def lit_scan_result(lit_scan):
    from braillecheck.photometric import inspect_lit
    from braillecheck.pipeline import Inspector

    root, truth = lit_scan
    ins = Inspector(dpi=200, standard="marburg-medium")
    return ins, inspect_lit(ins, [str(root / f) for f in truth["lit"]["files"]], parse_lights("top,left,bottom,right"))


def _match(res, truth):
    from scipy.spatial import cKDTree

    tr = pd.DataFrame(truth["lit"]["dots"])
    tree = cKDTree(res.dots[["x_px", "y_px"]].to_numpy())
    dist, idx = tree.query(tr[["x_px", "y_px"]].to_numpy())
    return tr, dist, idx


def _assert_low_dots_reported(res, tr, idx, limit_mm, margin_mm=0.015):
    """Every dot truly below limit_mm (by more than margin_mm, the measurement's few-um error) is
    in summary["height"]["low_dots"], and a dot_height violation when it is on the lattice; no dot
    truly above limit_mm + margin_mm is listed; the defect dots (not domes, or below 0.12 mm) are."""
    true = tr["height_mm"].to_numpy()
    ids = res.dots["dot_id"].to_numpy()[idx]
    reported = {d["dot_id"] for d in res.summary["height"]["low_dots"]}
    assert res.summary["height"]["measured"] is True  # (the single image's "not measured" note taken out)
    assert not [n for n in res.summary["notes"] if n.startswith("dot height not measured")], res.summary["notes"]
    low = set(ids[true < limit_mm - margin_mm])
    assert low <= reported, [(round(float(t), 3), float(h)) for t, h, i in
                             zip(true, res.dots["height_mm"].to_numpy()[idx], ids) if i in low - reported]
    assert not reported & set(ids[true > limit_mm + margin_mm])
    defect = set(ids[(tr["shape"] != "dome").to_numpy() | (true < 0.12)])
    assert len(defect) >= 3 and defect <= reported
    bad_ids = set(res.violations.loc[res.violations["kind"] == "dot_height", "id_a"])
    on = {i for i in low if res.dots.set_index("dot_id").loc[i, "line"] >= 0}
    assert on and on <= bad_ids


def test_scanner_four_turned_scans_heights_against_truth(lit_scan, lit_scan_result):
    root, truth = lit_scan
    ins, res = lit_scan_result
    tr, dist, idx = _match(res, truth)
    assert (dist < 0.5 * res.rectifier.px_per_mm).all()
    e = res.dots["height_mm"].to_numpy()[idx] - tr["height_mm"].to_numpy()
    dome = (tr["shape"] == "dome").to_numpy()
    # 200 dpi, 0.07-0.9 mm: within 0.02 mm rms, the tall dots too (the model fit on the scans
    # moved by their measured shifts; before it saw them divided by the photometric albedo,
    # which made dots of 0.5-0.9 mm read 0.025 mm low)
    tall = dome & (tr["height_mm"].to_numpy() >= 0.5)
    assert tall.sum() >= 15 and np.sqrt(np.mean(e[tall] ** 2)) < 0.02
    assert np.sqrt(np.mean(e[dome] ** 2)) < 0.02
    assert (res.dots["height_method"] == "fitted").sum() >= 40
    # the registration found each scan's turn; the lights used follow it
    turns = [r["turn_deg"] for r in res.summary["photometric"]["registration"]]
    want = [s["turn_deg"] for s in truth["lit"]["scans"][1:]]
    assert np.allclose(np.array(turns) % 360, -np.array(want) % 360, atol=0.3)


def test_scanner_every_dot_below_the_minimum_reported(lit_scan, lit_scan_result):
    """marburg-medium (0.4 mm minimum): the random dots below it, the low dot, the one that
    barely rose and the flattened one are all reported; none above it."""
    root, truth = lit_scan
    ins, res = lit_scan_result
    tr, dist, idx = _match(res, truth)
    assert (tr["height_mm"] < 0.4).sum() >= 10
    _assert_low_dots_reported(res, tr, idx, ins.profile.dot_height_mm.min)


def test_scanner_wrong_lights_order_is_refused(lit_scan):
    from braillecheck.photometric import inspect_lit
    from braillecheck.pipeline import Inspector

    root, truth = lit_scan
    files = [str(root / f) for f in truth["lit"]["files"]]
    with pytest.raises(BrailleCheckError, match="turned by"):
        inspect_lit(Inspector(dpi=200), files, parse_lights("top,right,bottom,left"))


def test_cli_bad_input_exit_2(lit_scan, tmp_path, capsys):
    root, truth = lit_scan
    files = [str(root / f) for f in truth["lit"]["files"]]

    def run(*args):
        return inspect_cli(capsys, *args)

    r = run(*files[:3], "--dpi", "200", "--lights", "top,left,bottom,right", "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "3 images but --lights has 4" in r.stderr
    assert not (tmp_path / "o").exists()
    # a scan of another sheet: its dots do not match
    other = tmp_path / "other"
    from braillecheck import synth_lit as SL

    SL.render_lit_scanner(other, S.SheetSpec(pages_text=",O?ER SHEET\n#DEF\n"), seed=9, turns_deg=(0, 90))
    r = run(files[0], str(other / "scan_2.png"), "--dpi", "200", "--lights", "top,left", "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "do not match" in r.stderr, r.stderr


#: The camera scene's text: the first four lines of synth's sheet (187 dots, 52 domes of 0.4 mm or more). The cap
#: fit's CPU goes with the dots it fits: on all seven lines (362 dots) inspect_lit took 22.3 s of CPU, here 14.5 s,
#: and the heights' rms error is the same (0.0073 / 0.0064 mm on the domes / tall domes, 0.0067 / 0.0060 here).
@pytest.fixture(scope="module")
def lit_camera(lit_camera_views):
    """The four lines in a camera's view under the lights top, left, bottom, right and a fifth image lit from the
    right again with the sheet moved by 0.3 mm (conftest's session render, which test_glare_diameters and
    test_cli_messages25 share)."""
    return lit_camera_views


@pytest.mark.slow
def test_camera_heights_and_moved_sheet(lit_camera, tmp_path, capsys):
    from braillecheck.photometric import inspect_lit
    from braillecheck.pipeline import Inspector

    root, truth = lit_camera
    files = [str(root / f) for f in truth["lit"]["files"]]
    ins = Inspector(calibration=root / "camera.yaml", standard="marburg-medium")
    # the first four images are of the sheet lying still
    res = inspect_lit(ins, files[:4], parse_lights("top,left,bottom,right"))
    tr, dist, idx = _match(res, truth)
    assert (dist < 0.5 * res.rectifier.px_per_mm).all()  # every dot found, the low ones too
    e = res.dots["height_mm"].to_numpy()[idx] - tr["height_mm"].to_numpy()
    dome = (tr["shape"] == "dome").to_numpy()
    assert np.sqrt(np.mean(e[dome] ** 2)) < 0.02
    tall = dome & (tr["height_mm"].to_numpy() >= 0.4)
    assert tall.sum() >= 20 and np.sqrt(np.mean(e[tall] ** 2)) < 0.02
    # the cap fit measured the tall ones (92 here): on this scene's domes of at most 0.5 mm the normals' integral
    # alone also reads within 0.02 mm (0.0046 / 0.0075 mm rms with the fit turned off), so the rms cannot tell
    assert (res.dots["height_method"] == "fitted").sum() >= 40
    # every dot below marburg-medium's 0.4 mm reported: the random ones, the low dot, the one
    # that barely rose, the flattened one
    _assert_low_dots_reported(res, tr, idx, ins.profile.dot_height_mm.min)
    # the fifth image (lit from the right) after the first: the sheet moved by 0.3 mm between them (each
    # image is registered on the first, in turn: the two images the error is about are enough for it)
    r = inspect_cli(capsys, files[0], files[4], "--calibration", root / "camera.yaml", "--lights",
                     "top,right", "--out", tmp_path / "o")
    assert r.returncode == 2 and "moved" in r.stderr and not (tmp_path / "o").exists()


@pytest.mark.slow
def test_camera_lights_on_a_plane_turned_against_the_photo(lit_camera, monkeypatch):
    """A reference board laid the other way round turns the rectified sheet by 180 deg: --lights (in the
    rectified frame) then names the other sides, and the relit image's light is not turned a second
    time (it was, and no dot was found)."""
    import dataclasses

    import cv2

    from braillecheck import photometric
    from braillecheck.photometric import inspect_lit
    from braillecheck.pipeline import Inspector

    # what this test checks (the dots found on the relit image) is decided before the heights: the cap fit
    # of the tall dots (three quarters of the CPU here; test_camera_heights_and_moved_sheet checks it)
    # only writes height_mm, so it is left out: the same dots, the same places
    monkeypatch.setattr(photometric, "FIT_MIN_HEIGHT_MM", np.inf)

    root, truth = lit_camera
    files = [str(root / f) for f in truth["lit"]["files"]][:4]
    cam = truth["camera_model"]
    R, _ = cv2.Rodrigues(np.asarray(cam.plane_rvec, float))
    turned = dataclasses.replace(cam, plane_rvec=cv2.Rodrigues(R @ np.diag([-1.0, -1.0, 1.0]))[0].ravel())
    res = inspect_lit(Inspector(calibration=turned, standard="marburg-medium"), files,
                      parse_lights("bottom,right,top,left"))
    tr, dist, idx = _match(res, truth)
    assert len(res.dots) == len(tr), len(res.dots)
    assert (dist < 0.5 * res.rectifier.px_per_mm).all()


def test_dot_shape_from_radial_profile():
    from braillecheck.height import dot_shape

    a, h = 0.725, 0.4
    R = (a * a + h * h) / (2 * h)
    r = np.array([0, 0.25, 0.5, 0.75]) * a
    dome = np.sqrt(R * R - r * r) - (R - h)
    assert dot_shape(dome, h) == "domed"
    assert dot_shape(np.minimum(dome * 1.6, h), h) == "flat"
    crater = dome - 0.35 * h * np.clip(1 - (r / (0.4 * a)) ** 2, 0, None) ** 2
    assert dot_shape(crater, float(crater.max())) == "burst"
    assert dot_shape(dome * 0.1, 0.04) == ""


TALL_MM = np.array([0.5, 0.62, 0.75, 0.9])


@pytest.fixture(scope="module")
def tall_caps():
    """Caps 0.5-0.9 mm high on a 1.45 mm base (walls steeper than the 35 deg lights, the
    tallest overhanging) drawn by synth's renderer at 10 px/mm with 3x3 sub-pixel sampling,
    blur and noise, under four lights at 35 deg: (images, lights, centres in px)."""
    from braillecheck.synth_lit import render_cap_row

    return render_cap_row(TALL_MM, np.random.default_rng(5))


def test_model_fit_measures_tall_dots_from_their_shadows(tall_caps):
    """height_fit: the fitted heights of tall caps are within 0.02 mm, from a start 0.0-0.4 mm
    off (integrating the normals reads such dots up to 0.2 mm low)."""
    from braillecheck.height_fit import fit_dot_heights

    obs, L, cen = tall_caps
    got = fit_dot_heights(obs, L, 0.3, cen, 10.0, np.full(len(TALL_MM), 0.8), np.full(len(TALL_MM), 0.5))
    assert got["ok"].all()
    assert np.abs(got["height_mm"].to_numpy() - TALL_MM).max() < 0.02
    assert np.abs(got["radius_mm"].to_numpy() - 0.725).max() < 0.03


@pytest.mark.slow
def test_elevation_error_measured_from_the_tall_dots(tall_caps):
    """Lights said to stand at 40 deg that stood at 35: the offset measured is about -5 deg."""
    from braillecheck.height_fit import estimate_elevation_offset

    obs, L, cen = tall_caps
    az = np.arctan2(L[:, 1], L[:, 0])
    e = np.radians(40.0)
    wrong = np.column_stack([np.cos(e) * np.cos(az), np.cos(e) * np.sin(az), np.full(len(L), np.sin(e))])
    off, costs = estimate_elevation_offset(obs, wrong, 0.3, cen, 10.0, np.full(len(TALL_MM), 0.75),
                                           np.full(len(TALL_MM), 0.6))
    assert abs(off - -5.0) < 2.0, costs
