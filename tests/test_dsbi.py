"""Real 200 dpi scans of interpoint braille (DSBI), read from ../shared when present.

These guard the real-data results against regressions; they do not claim the issue's
99 % target (see the closing note and benchmarks/dsbi.py for the full numbers)."""

import contextlib
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import dsbi  # noqa: E402

PAGES = ["Massage/M+8", "Math/math+5", "Shaver Yang Fengting/SYF+4"]


@contextlib.contextmanager
def _evaluated(results: dict | None = None):
    """dsbi.evaluate inspects its first page once untimed before the timed pass (a benchmark's warm-up):
    here one Inspector's second inspection of a page returns its first's result (an inspection
    depends on the Inspector's settings and the image only) instead of inspecting the page again.
    `results`, when given, receives each page's InspectionResult by its image's file name."""
    from braillecheck.pipeline import Inspector

    real = Inspector.inspect

    def inspect(self, image, name=None, rectified=None):
        if rectified is not None or not isinstance(image, (str, Path)):
            return real(self, image, name, rectified)
        done = self.__dict__.setdefault("_test_results", {})
        key = (str(image), name)
        if key not in done:
            done[key] = real(self, image, name)
        if results is not None:
            results[Path(image).name] = done[key]
        return done[key]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Inspector, "inspect", inspect)
        yield dsbi.evaluate


@pytest.fixture(scope="module")
def folder(shared_datasets):
    f = shared_datasets / "dsbi-train"
    if not f.is_dir():
        pytest.skip("../shared/datasets/dsbi-train not present")
    return f


@pytest.fixture(scope="module")
def rows(folder, tmp_path_factory):
    # a small folder view with just the chosen pages
    sub = tmp_path_factory.mktemp("dsbi")
    (sub / "train.txt").write_text("\n".join(str(folder / p) + ".jpg" for p in PAGES) + "\n")
    with _evaluated() as evaluate:
        return {r["page"]: r for r in evaluate(sub, "recto", light="auto", verbose=False)}


def test_annotation_mapping_lands_on_detected_dots(rows):
    for r in rows.values():
        assert abs(r["offset_x_mm"]) < 0.15 and abs(r["offset_y_mm"]) < 0.25, r


def test_recto_detection_on_real_scans(rows):
    for page, r in rows.items():
        assert r["precision"] >= 0.98 and r["recall"] >= 0.98, (page, r["precision"], r["recall"])
        assert r["other_side_as_this"] <= 0.01 * r["truth"], page


def test_pitches_agree_with_the_annotation_grid(rows):
    for page, r in rows.items():
        for kind in ("dot_horizontal", "dot_vertical", "cell", "line"):
            assert abs(r[f"{kind}_mm"] - r[f"{kind}_grid_mm"]) < 0.1, (page, kind)


@pytest.mark.slow
def test_verso_detection_on_a_real_scan(folder, tmp_path):
    # the other side's dots (pits seen from this side), on a page whose verso annotations line up
    (tmp_path / "train.txt").write_text(str(folder / "Math/math+4") + ".jpg\n")
    with _evaluated() as evaluate:
        (r,) = evaluate(tmp_path, "verso", light="top", verbose=False)
    assert r["precision"] >= 0.97 and r["recall"] >= 0.97, (r["precision"], r["recall"])
    assert r["other_side_as_this"] <= 0.01 * r["truth"]


@pytest.mark.slow
def test_a_last_line_below_a_gap_of_stray_marks_is_placed(folder, tmp_path):
    # M+1: a one-sided sheet's bumps, a gap with a few marks, then one last line of 36 dots. The
    # waves of lattice/follow.py reached that line from a stray mark, placed its top row a row
    # off and left the rest off_lattice; lattice/blocks.py now takes the block with the placed
    # dots at its edge when its own lattice places more of them (230 dots matched before, 247)
    # (against M+1's annotations, which lie about 0.3 mm off its dots: 248 of 286 at 6e96bf3, 230 at 1d2539a;
    # 243 with session 15's weighted base circles, whose centres move by hundredths of a mm against them, the
    # last line placed all the same: its 36 dots are asserted below)
    # the page's inspection the evaluation made (200 dpi, light top, embossed) is the one asserted on below: an
    # Inspector of its own (the mode auto, which resolves to embossed here) read the same 365 dots, 293 placed,
    # the same warnings, for 1.7 s of CPU more
    (tmp_path / "train.txt").write_text(str(folder / "Massage/M+1") + ".jpg\n")
    inspected = {}
    with _evaluated(inspected) as evaluate:
        (r,) = evaluate(tmp_path, "recto", light="top", verbose=False)
    assert r["tp"] >= 0.84 * r["truth"], (r["tp"], r["truth"])
    res = inspected["M+1.jpg"]
    placed = res.dots[res.dots["line"] >= 0]
    assert placed["line"].max() == 21 and (placed["line"] == 21).sum() == 36, placed["line"].value_counts()
    # the diameters its scan cannot resolve: what to do says scan (a scanner's light is not the user's to set)
    (said,) = [w for w in res.summary["warnings"] if "cannot tell" in w]
    assert "scan the sheet at a higher resolution" in said and "photograph" not in said


# more pits than bumps among the strong dots: a majority rule takes the pits for bumps lit from below
@pytest.mark.parametrize("page", ["Massage/M+6", "Math/math+6", "Math/math+8"])
def test_light_sign_found_where_pits_outnumber_bumps(folder, page):
    from braillecheck.pipeline import Inspector

    res = Inspector(dpi=dsbi.DPI).inspect(folder / f"{page}.jpg")
    light = res.summary["detection"]["light_vector"]
    assert light[1] < -0.95, res.summary["detection"]["light"]  # from the top, as on every DSBI scan


def test_a_wrong_given_light_is_warned_about_and_the_right_one_is_not(folder):
    """#15: math+1 has both kinds of dot (288 bumps, 233 pits); its scanner's light comes from the
    top. Given as bottom, the pits it makes have the wider template, as bumps do: a warning naming
    light=top, the dots measured as given. Given as top: no such warning."""
    from braillecheck.dots import DotOptions
    from braillecheck.pipeline import Inspector

    def doubts(light):
        res = Inspector(dpi=dsbi.DPI, dot_options=DotOptions(light=light, mode="embossed")).inspect(
            folder / "Math/math+1.jpg")
        return [w for w in res.summary["detection"].get("warnings", []) if w.startswith("the light was given as")]

    wrong = doubts("bottom")
    assert len(wrong) == 1 and "light=top" in wrong[0], wrong
    assert doubts("top") == []


@pytest.mark.slow
def test_both_scans_of_a_sheet_agree_on_its_dots(folder, tmp_path):
    # math+1's bumps are math+2's pits: the same physical dots on two scans, no annotation involved
    (tmp_path / "train.txt").write_text("".join(str(folder / f"Math/math+{k}") + ".jpg\n" for k in (1, 2)))
    rows = dsbi.cross_face(tmp_path)
    assert {(r["bumps_of"], r["pits_of"]) for r in rows} == {("math+1", "math+2"), ("math+2", "math+1")}
    for r in rows:
        assert r["pairs"] >= 0.99 * min(r["bumps"], r["pits"]), r
        assert r["rms_x_mm"] < 0.05 and r["rms_y_mm"] < 0.05, r  # 0.055 mm across with the filter peaks
