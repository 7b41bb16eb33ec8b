"""Property-based tests (hypothesis) of the parsers and the lattice fit, and fuzzing of
image and calibration inputs: the only outcomes are success or a clean BrailleCheckError."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from braillecheck import braille as B
from braillecheck.calibration import parse_board
from braillecheck.camera import load_camera
from braillecheck.errors import BrailleCheckError
from braillecheck.lattice import fit_lattice
from braillecheck.standards import parse_profile

FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@FAST
@given(st.text(max_size=12))
def test_board_spec_parses_or_refuses(spec):
    try:
        cols, rows = parse_board(spec)
    except BrailleCheckError as exc:
        assert "board=" in str(exc)
    else:
        assert cols >= 2 and rows >= 2


@FAST
@given(st.integers(2, 200), st.integers(2, 200))
def test_board_spec_round_trip(c, r):
    assert parse_board(f"{c}x{r}") == (c, r)


cells = st.lists(st.lists(st.integers(0, 63), max_size=30), max_size=25)


@FAST
@given(cells)
def test_brf_round_trip(page):
    text = B.page_to_brf(page)
    back = B.parse_brf(text)[0]
    # trailing blank cells and blank trailing lines are not represented in BRF
    def norm(p):
        p = [list(line) for line in p]
        for line in p:
            while line and line[-1] == 0:
                line.pop()
        while p and not p[-1]:
            p.pop()
        return p
    assert norm(back) == norm(page)
    assert norm(B.parse_unicode(B.page_to_unicode(page))[0]) == norm(page)


@FAST
@given(st.text(max_size=200))
def test_brf_parser_never_crashes(text):
    try:
        B.parse_brf(text)
    except BrailleCheckError:
        pass


numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-5, 20), st.text(max_size=4),
                    st.none(), st.booleans())


@FAST
@given(st.dictionaries(st.sampled_from(["dot_pitch_mm", "cell_pitch_mm", "line_pitch_mm", "dot_diameter_mm",
                                        "position_deviation_mm", "name"]),
                       st.one_of(numbers, st.dictionaries(st.sampled_from(["nominal", "min", "max"]), numbers)),
                       max_size=6))
def test_profile_parser_accepts_only_consistent_profiles(data):
    try:
        p = parse_profile(data, "p.yaml")
    except BrailleCheckError:
        return
    for q in ("dot_pitch_mm", "cell_pitch_mm", "line_pitch_mm", "dot_diameter_mm"):
        t = getattr(p, q)
        assert 0 <= t.min <= t.nominal <= t.max and math.isfinite(t.max)


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.7, 0.7), st.floats(2.3, 2.6), st.floats(6.0, 7.6), st.floats(10.0, 10.6),
       st.integers(0, 2**31 - 1), st.floats(0.0, 0.15))
def test_lattice_recovers_labels(theta, dp, cp, lp, seed, missing):
    """Random rotation (rad), pitches within the standards' ranges, random missing dots."""
    rng = np.random.default_rng(seed)
    n_lines, n_cells = 6, 14
    page = rng.integers(1, 64, size=(n_lines, n_cells))
    pts, labels = [], []
    for li in range(n_lines):
        for ci in range(n_cells):
            for d in B.cell_dots(int(page[li, ci])):
                if rng.random() < missing:
                    continue
                col, row = (d - 1) // 3, (d - 1) % 3
                pts.append((ci * cp + col * dp, li * lp + row * dp))
                labels.append((li, ci, d))
    pts = np.array(pts) + rng.normal(0, 0.01, (len(pts), 2))
    c, s = math.cos(theta), math.sin(theta)
    xy = pts @ np.array([[c, s], [-s, c]]) + rng.uniform(-50, 50, 2)
    labels = np.array(labels)
    try:
        out, fit = fit_lattice(xy)
    except BrailleCheckError:
        return  # saying it cannot is allowed
    got = out[["line", "cell", "dot"]].to_numpy()
    # labels agree up to the offset of the first line / cell that holds a dot
    off = labels.min(0) * [1, 1, 0]
    assert (got == labels - off).all()
    assert abs(fit.cell_pitch_mm - cp) < 0.02 and abs(fit.line_pitch_mm - lp) < 0.02


@pytest.fixture(scope="module")
def seeds(tmp_path_factory):

    from braillecheck import synth as S

    d = tmp_path_factory.mktemp("fuzz")
    t = S.render_scanner_sheet(d, "seed", S.SheetSpec(pages_text="AB CD\nEF GH\n"), dpi=120, seed=1)
    png = (d / t["file"]).read_bytes()
    from test_calibration import OPENCV_SAMPLE

    return d, png, OPENCV_SAMPLE.encode()


def _mutate(data: bytes, rng) -> bytes:
    b = bytearray(data)
    for _ in range(rng.integers(1, 8)):
        op = rng.integers(0, 3)
        i = int(rng.integers(0, max(1, len(b))))
        if op == 0 and b:
            b[i % len(b)] = int(rng.integers(0, 256))
        elif op == 1:
            del b[i: i + int(rng.integers(1, 64))]
        else:
            b[i:i] = bytes(rng.integers(0, 256, int(rng.integers(1, 16))).astype(np.uint8))
    return bytes(b)


def test_fuzzed_pngs_and_calibrations_fail_cleanly(seeds, tmp_path):
    from braillecheck.pipeline import inspect_sheet

    d, png, cal = seeds
    rng = np.random.default_rng(0)
    outcomes = {"ok": 0, "clean error": 0}
    for k in range(200):
        p = tmp_path / f"m{k}.png"
        p.write_bytes(_mutate(png, rng))
        try:
            inspect_sheet(p, dpi=120)
            outcomes["ok"] += 1
        except BrailleCheckError:
            outcomes["clean error"] += 1
    for k in range(200):
        p = tmp_path / f"c{k}.yaml"
        p.write_bytes(_mutate(cal, rng))
        try:
            load_camera(p)
            outcomes["ok"] += 1
        except BrailleCheckError:
            outcomes["clean error"] += 1
    assert sum(outcomes.values()) == 400
    assert outcomes["clean error"] > 0


@FAST
@given(st.dictionaries(st.sampled_from(["image_width", "image_height", "camera_matrix", "distortion_coefficients",
                                        "plane_rvec", "plane_tvec", "distortion_model"]),
                       st.one_of(numbers, st.lists(st.one_of(st.floats(-1e4, 1e4), st.integers(-5, 5)), max_size=12),
                                 st.fixed_dictionaries({"rows": st.integers(0, 4), "cols": st.integers(0, 4),
                                                        "data": st.lists(st.floats(-1e4, 1e4), max_size=12)})),
                       max_size=7))
def test_calibration_yaml_loads_or_refuses(tmp_path_factory, data):
    import yaml

    p = tmp_path_factory.mktemp("cal") / "c.yaml"
    p.write_text(yaml.safe_dump(data))
    try:
        cam = load_camera(p)
    except BrailleCheckError:
        return
    assert cam.camera_matrix.shape == (3, 3) and cam.image_width_px > 0


def test_stray_marks_are_left_unassigned_and_displaced_dots_are_not():
    # a lattice with some empty cells, one dot displaced by 0.35 mm (a defect to measure), and
    # marks 1.2-1.25 mm from the nearest site, in empty cells (stains): only the marks are left out
    dp, cp, lp = 2.5, 6.0, 10.0
    empty = {(1, 3), (2, 7), (3, 5)}
    pts = [(ci * cp + col * dp, li * lp + row * dp) for li in range(5) for ci in range(12)
           for col in (0, 1) for row in (0, 1, 2) if (li, ci) not in empty]
    pts = np.array(pts, float)
    displaced = 40
    pts[displaced] += (0.35, 0.0)
    marks = np.array([(3 * cp + 1.1, 1 * lp + 0.6), (7 * cp + dp + 0.7, 2 * lp + dp + 1.0),
                      (5 * cp - 0.9, 3 * lp + 0.8)])
    out, fit = fit_lattice(np.vstack([pts, marks]))
    assert (out["line"].to_numpy()[len(pts):] == -1).all()
    assert (out["line"].to_numpy()[:len(pts)] >= 0).all()
    assert abs(out["deviation_mm"].iloc[displaced] - 0.35) < 0.05
    assert fit.unassigned == len(marks)


def test_marks_between_two_rows_do_not_chain_them_into_one():
    # two marks in the gap between a line's first and second rows, each less than the row
    # tolerance (0.4 dot pitch) from the next: clustered by gaps alone, the two rows and the
    # marks became one row, and the whole line was left unassigned (DSBI M+10 verso, line 18)
    dp, cp, lp = 2.5, 6.0, 10.0
    pts = np.array([(ci * cp + col * dp, li * lp + row * dp) for li in range(5) for ci in range(12)
                    for col in (0, 1) for row in (0, 1, 2)], float)
    marks = np.array([(4 * cp + 0.5 * dp, 2 * lp + 0.85), (7 * cp + 0.5 * dp, 2 * lp + 1.65)])
    out, fit = fit_lattice(np.vstack([pts, marks]))
    line = out["line"].to_numpy()
    assert (line[len(pts):] == -1).all()
    truth = np.repeat(np.arange(5), 12 * 6)
    assert (line[:len(pts)] - line[0] == truth).all()
    assert fit.unassigned == len(marks)


def test_scattered_marks_are_not_a_lattice():
    # 60 marks scattered over a page (stains on a sheet with no dots of this side): no braille
    from braillecheck.errors import InspectionFailed

    rng = np.random.default_rng(3)
    with pytest.raises(InspectionFailed, match="do not form a braille lattice"):
        fit_lattice(rng.uniform(0, 200, (60, 2)))


def test_a_single_line_leaves_the_line_pitch_unknown():
    dp, cp = 2.5, 6.0
    pts = np.array([(ci * cp + col * dp, row * dp) for ci in range(10) for col in (0, 1) for row in (0, 1, 2)], float)
    out, fit = fit_lattice(pts)
    assert (out["line"] == 0).all() and fit.n_lines == 1
    assert fit.as_dict()["line_pitch_mm"] is None
    assert abs(fit.as_dict()["cell_pitch_mm"] - cp) < 1e-3
