"""The light's sign on one-kind flatbed scans from the dot's colour (dots.light.glass_sign; #15 item 3).

A bump's top touches the scanner's glass: a white additive component in its point-symmetric part,
which on tinted paper raises the blue channel more than the red; a pit lacks it. Rendered patches with
and without that component, on tan and white paper, and DSBI's one-kind pages M+1 (bumps) and M+2
(pits) alone, read from ../shared when present."""

import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from braillecheck.dots.light import glass_sign

PX_PER_MM = 200 / 25.4


def _sheet(paper_bgr, white, seed=0, n=12, shading_white=100.0):
    """A scan of n x n dots: first-order shading (odd along y, as coloured as the paper plus `shading_white`
    grey levels of white, as DSBI's scanner's highlights: 0 is a uniform tint) and, with `white` > 0, an
    additive white disc at each centre (the glass contact). Returns (bgr, centres)."""
    rng = np.random.default_rng(seed)
    step = round(4.0 * PX_PER_MM)
    size = step * (n + 1)
    xy = np.array([(step * (i + 1), step * (j + 1)) for i in range(n) for j in range(n)], float)
    impulses = np.zeros((size, size), np.float32)
    impulses[xy[:, 1].astype(int), xy[:, 0].astype(int)] = 1
    h = round(2 * PX_PER_MM)
    yy, xx = np.mgrid[-h:h + 1, -h:h + 1].astype(np.float32)
    sigma = 0.45 * PX_PER_MM
    odd = 0.25 * (-yy / sigma) * np.exp(-(xx ** 2 + yy ** 2) / (2 * sigma ** 2))  # lit from the top
    disc = np.exp(-(xx ** 2 + yy ** 2) / (2 * (0.3 * PX_PER_MM) ** 2))
    shade = cv2.filter2D(impulses, -1, odd, borderType=cv2.BORDER_CONSTANT)
    spot = cv2.filter2D(impulses, -1, disc, borderType=cv2.BORDER_CONSTANT)
    bgr = np.stack([p + (p + shading_white) * shade + white * spot for p in paper_bgr], axis=2)
    bgr += rng.normal(0, 1.5, bgr.shape)
    return np.clip(bgr, 0, 255).astype(np.uint8), xy


TAN = (110.0, 170.0, 205.0)  # blue over red 0.54, as DSBI's papers


def test_a_white_component_at_the_centre_reads_as_bumps_and_none_as_pits():
    bumps = glass_sign(*_sheet(TAN, 40.0), PX_PER_MM)
    pits = glass_sign(*_sheet(TAN, 0.0, seed=1), PX_PER_MM)
    assert bumps["call"] == "bumps" and bumps["br_even_c"] > 0.3, bumps
    assert pits["call"] == "pits" and abs(pits["br_even_c"]) < 0.1 and abs(pits["br_disk"]) < 0.05, pits
    assert abs(bumps["paper_blue_over_red"] - 110 / 205) < 0.02


def test_no_white_anywhere_is_no_evidence_not_pits():
    """A sweep: on a uniform tint (the paper's colour times a grey image: a scanner without DSBI's contact
    highlight) the cues are 0.00 / 0.00, which was called pits. Without white in the shading either, the want
    of it at the centre says nothing: weak, saying why; with the contact's white the call stays bumps."""
    plain = glass_sign(*_sheet(TAN, 0.0, seed=2, shading_white=0.0), PX_PER_MM)
    assert plain["call"] == "weak" and "no white component" in plain["why"], plain
    assert abs(plain["shading_white"] - 1.0) < 0.05 and abs(plain["br_even_c"]) < 0.1, plain
    bumps = glass_sign(*_sheet(TAN, 20.0, seed=3, shading_white=0.0), PX_PER_MM)
    assert bumps["call"] == "bumps", bumps


def _tinted_scan(folder, gains_bgr, light="top", dpi=200):
    """synth's flatbed scan of the nominal one-sided sheet (bumps lit from `light`), coloured by a per-channel
    gain (B, G, R): a tinted paper on a scanner without a contact highlight. Returns (path, truth dots)."""
    from braillecheck import synth as S

    info = S.render_scanner_sheet(folder, "plain", S.SheetSpec(pages_text=S.DEFAULT_TEXT, light=light), dpi=dpi)
    grey = cv2.imread(str(folder / "plain.png"), cv2.IMREAD_GRAYSCALE).astype(np.float32)
    path = folder / "tinted.png"
    cv2.imwrite(str(path), np.clip(np.dstack([grey * g for g in gains_bgr]), 0, 255).astype(np.uint8))
    return path, [d for d in info["dots"] if d["side"] == "recto"]


CREAM, KRAFT = (0.66, 0.90, 0.97), (0.45, 0.62, 0.78)


@pytest.mark.parametrize("gains", [CREAM, KRAFT], ids=["cream", "kraft"])
def test_a_tinted_one_sided_scan_is_not_turned_into_pits(tmp_path, gains):
    """A sweep: a colour scan of a one-sided sheet on cream or kraft paper was refused ("its dots are the other
    side's pits by the scan's colour, br_even_c +0.00, br_disk +0.00 ... no recto dots found"). The colour has
    nothing to say there: the guess stands (bumps lit from the top, cells as printed), every dot found."""
    from scipy.spatial import cKDTree

    from braillecheck.pipeline import Inspector

    path, truth = _tinted_scan(tmp_path, gains)
    res = Inspector(dpi=200).inspect(path)
    detection = res.summary["detection"]
    assert detection["glass_sign"]["call"] == "weak" and "no white component" in detection["glass_sign"]["why"]
    assert detection["light_sign"] == "weak" and detection["light_vector"][1] < -0.95, detection  # from the top
    said = [w for w in res.summary["warnings"] if w.startswith("the light's sign is a guess")]
    assert len(said) == 1 and "the scan's colour did not tell it either" in said[0], res.summary["warnings"]
    placed = res.dots[res.dots["line"] >= 0][["x_px", "y_px"]].to_numpy()
    xy = np.array([[d["x_px"], d["y_px"]] for d in truth])
    assert len(placed) == len(xy) and (cKDTree(xy).query(placed)[0] < 0.2 * PX_PER_MM).all()
    assert res.summary["pass"], res.summary.get("violations")


def test_a_tinted_one_sided_scan_with_both_sides_reports_recto_bumps(tmp_path):
    """The same with side='both': all 362 bumps were reported as the verso's pits and the warning advised the
    wrong light. Now they are the recto's."""
    from braillecheck.pipeline import Inspector

    path, truth = _tinted_scan(tmp_path, CREAM)
    res = Inspector(dpi=200, side="both").inspect(path)
    sides = res.dots[res.dots["line"] >= 0]["side"].value_counts().to_dict()
    assert sides == {"recto": len(truth)}, sides
    assert res.summary["detection"]["light_vector"][1] < -0.95


def test_white_paper_or_a_grey_image_or_few_dots_is_weak():
    white = glass_sign(*_sheet((200.0, 200.0, 200.0), 20.0), PX_PER_MM)
    assert white["call"] == "weak" and "not tinted" in white["why"], white
    bgr, xy = _sheet(TAN, 20.0)
    grey = glass_sign(cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY), xy, PX_PER_MM)
    assert grey["call"] == "weak" and "grey" in grey["why"], grey
    few = glass_sign(bgr, xy[:30], PX_PER_MM)
    assert few["call"] == "weak" and "needed" in few["why"], few


@pytest.fixture(scope="module")
def dsbi_folder(shared_datasets):
    f = shared_datasets / "dsbi-train"
    if not (f / "Massage" / "M+2.jpg").exists():
        pytest.skip("../shared/datasets/dsbi-train not present")
    return f


def _annotations(folder, page, side, shape):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import dsbi

    return dsbi.load_annotation(folder / f"Massage/{page}+{side}.txt", (shape[1], shape[0]))["xy"]


@pytest.fixture(scope="module")
def m2_top(dsbi_folder, tmp_path_factory):
    """The top third of M+2 (its first 779 of 2338 rows: some 8 lines of pits, 0.3 of the page's CPU): the same
    outcome as the whole page (the colour calls pits, turned, lit from the top; #17 "smaller where the test
    allows"), as cv2.imread's colour array and as a lossless file of the same pixels."""
    bgr = cv2.imread(str(dsbi_folder / "Massage/M+2.jpg"))
    top = np.ascontiguousarray(bgr[: bgr.shape[0] // 3])
    path = tmp_path_factory.mktemp("m2") / "M+2-top.png"
    cv2.imwrite(str(path), top)
    return path, top


@pytest.mark.parametrize("given", ["file", "array"])
def test_dsbi_pits_only_page_is_not_reported_as_bumps(m2_top, given):
    """M+2 shows the other side's pits only. With default options its pits used to be this side's bumps
    lit from the bottom (263 of them reported as recto dots); the scan's colour says pits, and the sheet
    is inspected as with light=top: no recto braille, and the message says which cue decided. The same
    for the scan given as cv2.imread's colour array (a review: its colour was not read, 309 pits reported as
    bumps, "a grey image"). On the page's top third (m2_top): without the file's or the array's colour read
    (pipeline.Inspector.inspect's `colour`) each case fails there as on the whole page."""
    from braillecheck.errors import InspectionFailed
    from braillecheck.pipeline import Inspector

    path, top = m2_top
    with pytest.raises(InspectionFailed) as exc:
        Inspector(dpi=200).inspect(path if given == "file" else top)
    text = str(exc.value)
    assert "the scan's colour" in text and "light=top" in text and "side='verso'" in text, text
    detection = exc.value.detection
    assert detection["light_sign"] == "colour" and detection["glass_sign"]["call"] == "pits", detection
    assert detection["glass_sign"]["turned"] and detection["light_vector"][1] < -0.95  # lit from the top


def test_dsbi_bumps_only_page_is_confirmed_by_its_colour(dsbi_folder):
    from scipy.spatial import cKDTree

    from braillecheck.pipeline import Inspector

    res = Inspector(dpi=200).inspect(dsbi_folder / "Massage/M+1.jpg")
    detection = res.summary["detection"]
    assert detection["light_sign"] == "colour" and detection["glass_sign"]["call"] == "bumps", detection
    assert not detection["glass_sign"]["turned"] and detection["light_vector"][1] < -0.95
    said = [w for w in res.summary["warnings"] if w.startswith("the light's sign from the scan's colour")]
    assert len(said) == 1 and "this side's bumps" in said[0], res.summary["warnings"]
    assert not [w for w in res.summary["warnings"] if w.startswith("the light's sign is a guess")]
    placed = res.dots[res.dots["line"] >= 0][["x_px", "y_px"]].to_numpy()
    truth = _annotations(dsbi_folder, "M+1", "recto", cv2.imread(str(dsbi_folder / "Massage/M+1.jpg")).shape)
    # (M+1's annotations lie about 0.3 mm off its dots: 246 of its 293 placed dots within 0.6 mm, as before)
    assert (cKDTree(truth).query(placed)[0] < 1.2 * PX_PER_MM).mean() > 0.95


def test_dsbi_pits_only_page_in_grey_keeps_the_guess_and_its_warning(dsbi_folder, tmp_path):
    """A grey copy of M+2: no colour to read, so the guess stands as before (its pits read as bumps lit
    from the bottom, the weak-sign warning), which now says why the colour did not tell."""
    from scipy.spatial import cKDTree

    from braillecheck.pipeline import Inspector

    grey = cv2.imread(str(dsbi_folder / "Massage/M+2.jpg"), cv2.IMREAD_GRAYSCALE)
    cv2.imwrite(str(tmp_path / "M+2-grey.png"), grey)
    res = Inspector(dpi=200).inspect(tmp_path / "M+2-grey.png")
    detection = res.summary["detection"]
    assert detection["light_sign"] == "weak" and detection["glass_sign"]["call"] == "weak", detection
    assert "grey" in detection["glass_sign"]["why"]
    said = [w for w in res.summary["warnings"] if w.startswith("the light's sign is a guess")]
    assert len(said) == 1 and "the scan's colour did not tell it either" in said[0], res.summary["warnings"]
    placed = res.dots[res.dots["line"] >= 0][["x_px", "y_px"]].to_numpy()
    pits = _annotations(dsbi_folder, "M+2", "verso", grey.shape)
    assert (cKDTree(pits).query(placed)[0] < 0.6 * PX_PER_MM).sum() > 200  # as before: the pits as recto dots
