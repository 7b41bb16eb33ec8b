"""Content check against the job sent to the embosser, and orientation of the sheet."""

import dataclasses
import json

import pandas as pd
import pytest

from braillecheck import braille as B
from braillecheck import synth as S
from braillecheck.pipeline import Inspector

TEXT = S.DEFAULT_TEXT
LINES = TEXT.rstrip("\n").split("\n")


def _swap(line_no, cell_no, ch):
    lines = list(LINES)
    s = lines[line_no]
    lines[line_no] = s[:cell_no] + ch + s[cell_no + 1:]
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    d = tmp_path_factory.mktemp("content")
    (d / "job.brf").write_text(TEXT)
    (d / "job.pef").write_text(B.page_to_pef(B.parse_brf(TEXT)))
    return d


def render(d, name, **changes):
    spec = dataclasses.replace(S.SheetSpec(pages_text=TEXT), **changes)
    t = S.render_scanner_sheet(d, name, spec, dpi=200, seed=4)
    return d / t["file"], pd.DataFrame(t["dots"])


def content_rows(res):
    v = res.violations
    return v[v["kind"].isin(["missing_dot", "extra_dot", "wrong_job", "missing_line", "extra_line", "mirrored"])]


def test_clean_sheet_has_no_content_errors(job):
    img, _ = render(job, "clean")
    for expect in ("job.brf", "job.pef"):
        res = Inspector(dpi=200, expect=job / expect).inspect(img)
        c = res.summary["content"]
        assert c["match"] and c["wrong_cells"] == 0 and content_rows(res).empty
        assert (c["line_offset"], c["cell_offset"], c["rotated_180"], c["mirrored"]) == (0, 0, False, False)
        assert c["agreement"] == 1.0 and "missing_lines" not in c and "extra_lines" not in c


@pytest.mark.parametrize("case", ["dropped", "added", "swapped", "line_missing"])
def test_content_defects_found_at_the_right_place(job, case):
    if case == "dropped":
        img, _ = render(job, case, defects=[S.parse_defect("missing_dot:line=2,cell=5,dot=1")])
        want = {("missing_dot", 2, 5, 1)}
    elif case == "added":
        img, _ = render(job, case, defects=[S.parse_defect("extra_dot:line=4,cell=8,dot=6")])
        want = {("extra_dot", 4, 8, 6)}
    elif case == "swapped":
        # line 1 cell 1 is 'A' (dot 1): print 'L' (dots 1 2 3) instead
        img, _ = render(job, case, pages_text=_swap(1, 1, "L"))
        want = {("extra_dot", 1, 1, 2), ("extra_dot", 1, 1, 3)}
    else:
        missing = "\n".join("" if i == 3 else text for i, text in enumerate(LINES)) + "\n"
        img, _ = render(job, case, pages_text=missing)
        cells = B.parse_brf(TEXT)[0][3]
        want = {("missing_dot", 3, c, d) for c, v in enumerate(cells) for d in B.cell_dots(v)}
    res = Inspector(dpi=200, expect=job / "job.brf").inspect(img)
    got = {(r.kind, r.line, r.cell, r.dot_a) for r in content_rows(res).itertuples()}
    assert got == want
    c = res.summary["content"]
    assert c["match"] and c["wrong_cells"] == len({(k[1], k[2]) for k in want})
    if case == "swapped":
        cell = c["cells"][0]
        assert (cell["expected_brf"], cell["detected_brf"]) == ("A", "L")
        assert (cell["expected_unicode"], cell["detected_unicode"]) == ("\u2801", "\u2807")


def test_sheet_rotated_180_is_registered_and_checked(job):
    img, _ = render(job, "r180", rotation_deg=180.6, defects=[S.parse_defect("missing_dot:line=2,cell=5,dot=1")])
    res = Inspector(dpi=200, expect=job / "job.brf").inspect(img)
    assert res.summary["orientation"]["recto"]["rotation_deg"] == 180
    got = {(r.kind, r.line, r.cell, r.dot_a) for r in content_rows(res).itertuples()}
    assert got == {("missing_dot", 2, 5, 1)}
    # forced upright, the registration finds the half turn itself and reports it in the sheet's frame
    res = Inspector(dpi=200, expect=job / "job.brf", orientation="0").inspect(img)
    assert res.summary["content"]["rotated_180"] is True
    assert len(content_rows(res)) == 1


@pytest.mark.parametrize("flip", ["left_right", "top_bottom"])
def test_a_mirrored_image_is_said_mirrored_and_compared_unmirrored(job, tmp_path, flip):
    # session 21's sweep: the clean scan mirrored (a scan through film, a mirrored export) read as "wrong job: only
    # 46 % agree"; the content agrees once un-mirrored, which is said, with what to do, and a dot the print left
    # out is still found at its place on the sheet
    import cv2

    img, _ = render(job, "mirror_src", defects=[S.parse_defect("missing_dot:line=2,cell=5,dot=1")])
    page = cv2.imread(str(img), cv2.IMREAD_UNCHANGED)
    cv2.imwrite(str(tmp_path / "m.png"), page[:, ::-1] if flip == "left_right" else page[::-1])
    res = Inspector(dpi=200, expect=job / "job.brf").inspect(tmp_path / "m.png")
    c = res.summary["content"]
    assert c["match"] and c["mirrored"] and c["agreement"] > 0.99, c
    rows = content_rows(res)
    assert sorted(rows["kind"]) == ["mirrored", "missing_dot"], rows
    assert not res.passed
    # the missing dot: the job's line 2, cell 5, dot 1, where the mirrored image shows it (in the sheet's frame)
    cell = c["cells"][0]
    assert (cell["expected_line"], cell["expected_cell"], cell["missing_dots"]) == (2, 5, [1])
    missing = rows[rows["kind"] == "missing_dot"].iloc[0]
    ids = res.dots[(res.dots["line"] == missing["line"]) & (res.dots["cell"] == missing["cell"])]
    assert missing["dot_a"] not in set(ids["dot"]) and len(ids), ids  # an empty site of a cell the sheet has
    said = [w for w in res.summary["warnings"] if w.startswith("mirrored")]
    assert said and "--side verso" in said[0] and "flip it back" in said[0], res.summary["warnings"]
    assert not [w for w in res.summary["warnings"] if w.startswith("wrong job")]
    assert "mirrored" in set(res.findings["cause"])


def _lines_of(rows, kind):
    return sorted(rows.loc[rows["kind"] == kind, "line"].tolist())


def test_a_line_left_out_is_one_missing_line_and_the_rest_compares_clean(job):
    # session 21's sweep: the job with its line 2 (0-based) left out, the lines after moved up: one line offset for
    # the page put 34 missing dots on "line -1", wrong cells on lines 0-1 that are right, and nothing said a line
    # was missing
    lines = LINES[:2] + LINES[3:]
    img, _ = render(job, "drop_line", pages_text="\n".join(lines) + "\n")
    res = Inspector(dpi=200, expect=job / "job.brf").inspect(img)
    c = res.summary["content"]
    rows = content_rows(res)
    assert list(rows["kind"]) == ["missing_line"], rows
    assert _lines_of(rows, "missing_line") == [2]  # the job's line (the sheet has none)
    assert c["missing_lines"] == [{"expected_line": 2, "after_line": 1}]
    assert c["wrong_cells"] == 0 and "outside_view" not in c and c["agreement"] > 0.8
    assert [w for w in res.summary["warnings"] if "the job's line 3 is not on the sheet" in w]
    f = res.findings[res.findings["cause"] == "line_missing"]
    assert f["line"].tolist() == [3] and not res.passed


def test_a_line_embossed_twice_is_said_and_the_rest_compares_clean(job):
    # the job's line 2 embossed twice, so its last line (6) fell off the page's end: was offset -1 for the page,
    # 40 missing dots on the sheet's line 7, errors on lines 0-2 that are right
    lines = LINES[:3] + [LINES[2]] + LINES[3:6]
    img, _ = render(job, "dup_line", pages_text="\n".join(lines) + "\n")
    res = Inspector(dpi=200, expect=job / "job.brf").inspect(img)
    c = res.summary["content"]
    rows = content_rows(res)
    assert sorted(rows["kind"]) == ["extra_line", "missing_line"], rows
    assert _lines_of(rows, "extra_line")[0] in (2, 3)  # the sheet's lines 2 and 3 are both the job's line 2
    assert c["extra_lines"][0]["duplicate_of"] == 2
    assert _lines_of(rows, "missing_line") == [6] and c["wrong_cells"] == 0, c
    said = [w for w in res.summary["warnings"] if "embossed twice" in w]
    assert said and "the job's line 3 embossed twice" in said[0] and "the job's line 7 is not on the sheet" in said[0]
    assert set(res.findings["cause"]) >= {"line_extra", "line_missing"} and not res.passed


def test_wrong_job_is_one_mismatch_not_thousands_of_errors(job, tmp_path):
    img, _ = render(job, "other", pages_text=S.DEFAULT_BACK_TEXT)
    res = Inspector(dpi=200, expect=job / "job.brf").inspect(img)
    rows = content_rows(res)
    assert list(rows["kind"]) == ["wrong_job"]
    assert res.summary["content"]["match"] is False and not res.passed
    # said where the user looks (new user 20: only in findings.csv), and the job's page that agrees named
    assert [w for w in res.summary["warnings"] if w.startswith("wrong job: only")], res.summary["warnings"]
    (tmp_path / "book.brf").write_text(S.DEFAULT_BACK_TEXT + "\n\f" + TEXT)
    assert not [w for w in res.summary["warnings"] if "give --page" in w]  # (a one-page job: no other page)
    img2, _ = render(job, "job_page2")
    said = [w for w in Inspector(dpi=200, expect=tmp_path / "book.brf").inspect(img2).summary["warnings"]
            if w.startswith("wrong job")]
    assert len(said) == 1 and said[0].endswith("give --page 2"), said


def test_the_jobs_print_given_as_expect_is_said_not_placed_beyond_the_view(job, tmp_path):
    # session 20's sweep: a plain-English .txt given as the job read as BRF: "wrong job" (right), and a warning that
    # 106 of its dots "lie outside the inspected view ...: photograph the whole sheet" (another text's registration)
    img, _ = render(job, "clean_for_print")
    (tmp_path / "job.txt").write_text("Braille quality\nA sample sheet to measure the pitches.\n")
    res = Inspector(dpi=200, expect=tmp_path / "job.txt").inspect(img)
    assert list(content_rows(res)["kind"]) == ["wrong_job"]
    assert "outside_view" not in res.summary["content"]
    warned = res.summary["warnings"]
    assert not [w for w in warned if "were not inspected" in w], warned
    assert [w for w in warned if "mixes upper- and lower-case letters, as print text does" in w], warned
    (tmp_path / "lower.brf").write_text(TEXT.lower())  # a lower-case BRF is braille: agrees, nothing said
    res = Inspector(dpi=200, expect=tmp_path / "lower.brf").inspect(img)
    assert res.summary["content"]["match"] and not [w for w in res.summary["warnings"] if "print text" in w]


@pytest.mark.parametrize("rot", [90.4, 180.4, 270.4])
def test_orientation_without_expect(job, rot):
    img, truth = render(job, f"rot{int(rot)}", rotation_deg=rot)
    res = Inspector(dpi=200).inspect(img)
    assert res.summary["orientation"]["recto"]["rotation_deg"] == int(rot // 90) * 90
    from scipy.spatial import cKDTree

    d, i = cKDTree(res.dots[["x_px", "y_px"]].to_numpy()).query(truth[["x_px", "y_px"]].to_numpy())
    m = res.dots.iloc[i]
    assert (d < 3).all()
    assert (m[["line", "cell", "dot"]].to_numpy() == truth[["line", "cell", "dot"]].to_numpy()).all()
    assert res.passed


def test_cli_expect_and_page(job, tmp_path, capsys):
    from braillecheck.cli import main

    img, _ = render(job, "cli", defects=[S.parse_defect("missing_dot:line=2,cell=5,dot=1")])
    (tmp_path / "two.brf").write_text(S.DEFAULT_BACK_TEXT + "\f" + TEXT)
    with pytest.raises(SystemExit) as e:
        main(["inspect", str(img), "--dpi", "200", "--expect", str(tmp_path / "two.brf"), "--page", "2",
              "--out", str(tmp_path / "o")])
    assert e.value.code == 1
    v = pd.read_csv(tmp_path / "o" / "cli" / "violations.csv")
    assert v[v.kind == "missing_dot"][["line", "cell", "dot_a"]].values.tolist() == [[2, 5, 1]]
    s = json.loads((tmp_path / "o" / "cli" / "summary.json").read_text())
    assert s["counts"]["wrong_cells"] == 1 and s["content"]["page"] == 2
    with pytest.raises(SystemExit) as e:
        main(["inspect", str(img), "--dpi", "200", "--expect", str(tmp_path / "two.brf"), "--page", "3"])
    assert e.value.code == 2
    assert "--page 3" in capsys.readouterr().err


def test_a_sheet_cut_by_the_view_checks_what_it_holds_and_says_what_it_does_not(job, tmp_path):
    # a new user's photo cut at its left edge: the job's cells beyond the edge were 83 findings of "dot missing"
    # (cells numbered from -2), and a cut of a third would have read as the wrong job; now they are not checked
    # and said so, and a dot missing within the view is still found
    import cv2
    import numpy as np

    img, truth = render(job, "cut", defects=[S.parse_defect("missing_dot:line=2,cell=12,dot=1")])
    page = cv2.imread(str(img))
    dpmm = 200 / 25.4
    cut_px = int(np.percentile(truth["x_px"], 40))  # through the cells, 40 % of the dots left of the cut
    cv2.imwrite(str(tmp_path / "cut.png"), page[:, cut_px:])
    res = Inspector(dpi=200, expect=job / "job.brf").inspect(tmp_path / "cut.png")
    c = res.summary["content"]
    assert c["match"] and c["agreement"] > 0.95, c
    rows = content_rows(res)
    assert list(rows["kind"]) == ["missing_dot"], rows  # only the dot the print left out
    missing = rows.iloc[0]
    assert (missing["line"] + c["line_offset"], missing["cell"] + c["cell_offset"], missing["dot_a"]) == (2, 12, 1)
    # the job's dots not checked: every one left of the cut, and none further inside it than a scan's edge margin
    # (2.5 mm, the scanner bed's rim), a dot's diameter and its rim
    gone = truth["x_px"] < cut_px
    near = truth["x_px"] < cut_px + 5.0 * dpmm
    assert gone.sum() <= c["outside_view"]["dots"] <= near.sum(), (c["outside_view"], gone.sum(), near.sum())
    # (a scan: the whole page scanned, not photographed; session 22)
    assert any("outside the inspected view" in w and "scan the whole page" in w for w in res.summary["warnings"])


def test_the_job_beyond_a_scans_edge_says_scan_the_whole_page_not_photograph():
    # session 21's new user: a scan's dots beyond the image's edge were told "photograph the whole sheet"
    from braillecheck.pipeline import outside_view_warning

    out = {"dots": 4, "cells": 2, "lines": [3], "beyond_image": 4}
    scan = outside_view_warning(out, scan=True)
    assert "scan the whole page" in scan and "photograph" not in scan
    assert "photograph the whole sheet" in outside_view_warning(out)
    split = dict(out, beyond_image=2, inside_paper=2)
    assert "beyond the image's edge (scan the whole page" in outside_view_warning(split, scan=True)


def test_the_job_s_dots_not_inspected_make_the_sheet_incomplete_not_pass(job, tmp_path):
    """New user 24: a scan cut through its text was INCOMPLETE (exit 1) without --expect, and PASSed (exit 0) with it,
    42 % of the job's dots "not inspected: not checked". With --expect the job's dots not inspected make the sheet
    incomplete too (cause 'outside_view'), and the report and batch line say so."""
    import cv2
    import numpy as np

    from braillecheck.report import _verdict

    img, truth = render(job, "cutclean")
    page = cv2.imread(str(img))
    cut_px = int(np.percentile(truth["x_px"], 30))
    cv2.imwrite(str(tmp_path / "cut.png"), page[:, cut_px:])
    res = Inspector(dpi=200, expect=job / "job.brf").inspect(tmp_path / "cut.png")
    c = res.summary["content"]
    assert c["match"] and c["outside_view"]["dots"] >= (truth["x_px"] < cut_px).sum(), c
    # (new user 24: its lines count from 0, as content.cells, dots.csv and the truth do; main: from 1)
    assert c["outside_view"]["lines"] == sorted(int(v) for v in truth.loc[truth["x_px"] < cut_px, "line"].unique())
    assert not len(res.violations), res.violations
    assert res.summary["verdict"] == "incomplete" and not res.passed, res.summary["verdict"]
    inc = res.summary["incomplete"]
    assert "outside_view" in inc["causes"] and inc["outside_view"]["dots"] == c["outside_view"]["dots"], inc
    assert _verdict(res.summary) == "INCOMPLETE (the job's dots not inspected)"
    said = [w for w in res.summary["warnings"] if "were not inspected" in w]
    assert len(said) == 1 and "so the sheet is not passed" in said[0], said
    # the whole page with --expect still passes
    whole = Inspector(dpi=200, expect=job / "job.brf").inspect(img)
    assert whole.summary["verdict"] == "pass" and "incomplete" not in whole.summary, whole.summary.get("incomplete")
