"""An interpoint sheet's weak pit candidates where a bump's cast shadow ends are not read as low pits
(braillecheck.worn.in_bump_shadow; capture_random's tuning seed 286); beside the shadow or on the bump's lit side they
are (review 23: DSBI math+4's true verso pit at 10 sigma, 1.32 mm beside a bump's axis, was dropped)."""

from __future__ import annotations

import numpy as np

from braillecheck import scenes as SC


def test_shadow_end_is_not_a_pit():
    """A bump 0.725 mm in base radius, its shadow measured to 1.05 mm, the light from +x: a pit centred 1.45 mm
    away from the light straddles the shadow's end; one 1.77 mm diagonal (an interpoint site), one 1.2 mm on the lit
    side, one beside the shadow (0.52 mm along it, 1.32 mm across: DSBI math+4's true pit) and one 2.5 mm across do
    not. Session 23's rule (the swept base in every direction) took the lit-side and the beside points too."""
    from braillecheck.worn import in_bump_shadow

    bump = np.array([[100.0, 100.0]])
    ppm = 10.0
    pts = bump + ppm * np.array([[-1.45, 0.0], [-1.25, -1.25], [1.2, 0.0], [-0.52, 1.32], [0.0, 2.5]])
    got = in_bump_shadow(pts, bump, (1.0, 0.0), 1.05, 0.725, ppm)
    assert got.tolist() == [True, False, False, False, False]
    assert not in_bump_shadow(pts, bump, None, 1.05, 0.725, ppm).any()  # no light known: none


def test_one_sweep_for_pits_and_shadowed_dots():
    """dots.low_light.shadowed_dots (a dot's base in another bump's shadow) and worn.in_bump_shadow (a pit at a
    shadow's end) are one sweep (low_light.in_swept_base): the same in mm as in pixels off its boundaries, the shadow's
    end a part of the swept base, a point on the lit side within the base's reach in the first only."""
    from braillecheck.dots.low_light import in_swept_base, shadowed_dots

    rng = np.random.default_rng(0)
    ppm = 7.874
    bumps_mm = np.array([[10.0, 10.0], [14.0, 12.5]])
    pts_mm = rng.uniform(6.0, 18.0, (400, 2))
    light = (0.6, -0.8)
    centres = np.concatenate([bumps_mm, pts_mm])
    radii = np.full(len(centres), 0.725)
    is_bump = np.arange(len(centres)) < 2
    base = shadowed_dots(centres, radii, is_bump, light, 1.1)[2:]
    whole_px = in_swept_base(pts_mm * ppm, 0.725 * ppm, bumps_mm * ppm, 0.725 * ppm, light, 1.1 * ppm)
    assert base.tolist() == whole_px.tolist() and 10 < base.sum() < 200
    end = in_swept_base(pts_mm, 0.725, bumps_mm, 0.725, light, 1.1, end_only=True)
    assert end.any() and not (end & ~base).any()  # (the end: within the swept base)
    lit = bumps_mm[0] + 1.2 * np.asarray(light) / np.hypot(*light)  # 1.2 mm towards the light
    assert shadowed_dots(np.stack([bumps_mm[0], lit]), np.full(2, 0.725), np.array([True, False]), light, 1.1)[1]
    assert not in_swept_base(lit[None], 0.725, bumps_mm[:1], 0.725, light, 1.1, end_only=True)[0]


def test_curled_interpoint_sheet_reads_no_low_pits_in_bump_shadows():
    """Seed 286 of capture_random (a clean interpoint sheet curled to 217 mm, 28 deg light, 14.9 px/mm): main read 4
    weak pit candidates (0.20-0.36 of the typical dot's shading, 13-22 noise sigmas) on the verso's empty sites as
    low pits, each 1.38-1.51 mm from a bump straight away from the light, the end of its shadow: 4 low_dot and 16
    more false violations, precision 99.30 %. Now none is read (the candidates in a bump's shadow counted, those on
    sites listed and said in summary.json)."""
    cond = SC.Condition(name="random_286", width_px=2400, height_px=1800, share=0.847, rotation_deg=-10.56,
                        tilt_deg=(5.26, -1.5), k1=-0.243, background="wood", light_azimuth_deg=44.4,
                        light_elevation_deg=28.3, ambient=0.21, gradient=1.35, vignetting=0.15, blur_px=0.7,
                        motion_mm=0.085, noise=3.24, tint="cream", fibres=0.027, texture=0.036, interpoint=True,
                        curl_radius_mm=217.0)
    scene = SC.render_condition(cond, seed=286)
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    ev = SC.evaluate(scene, res)
    assert ev["recall"] == 1.0 and ev["precision"] >= 0.998, ev["precision"]
    v = res.violations
    assert not (v["kind"] == "low_dot").any(), v[["kind", "side", "line", "cell", "dot_a"]]
    assert len(v) <= 3, v[["kind", "side", "line", "cell", "dot_a", "value_mm"]]
    ws = res.summary["detection"]["weak_sites"]
    verso = ws["sides"]["verso"]
    assert ws.get("read_as_dots", 0) == 0 and verso["in_bump_shadow"] > 0, ws
    assert verso["in_bump_shadow_significant"] == len(verso["in_bump_shadow_sites"]) >= 1, verso
    assert "cannot be told from the shadow" in verso["in_bump_shadow_said"]
    # review 24 (5): said where the user looks (stderr, the report's warnings), once, with what to try
    said = [w for w in res.summary["warnings"] if "may be hidden where a recto bump's cast shadow ends" in w]
    assert len(said) == 1 and said[0].startswith(f"verso: {verso['in_bump_shadow_significant']} pit"), said
    assert "--side verso" in said[0] and "from another side" in said[0], said[0]
    site = verso["in_bump_shadow_sites"][0]
    assert f"line {site['line'] + 1} cell {site['cell'] + 1} dot {site['dot']}" in said[0]  # (from 1, as people)


def test_no_hidden_pit_warning_without_a_significant_candidate():
    from braillecheck.worn import bump_shadow_warning

    assert bump_shadow_warning({"sides": {"verso": {"in_bump_shadow": 10}, "recto": {}}}) is None
    assert bump_shadow_warning({"sides": {}}) is None
