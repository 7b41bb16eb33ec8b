"""A batch lends the light of its sheets that decided it to the sheets whose light's sign is a guess
(#15 item 3: a one-sided sheet scanned from its back shows pits only, which under --light auto read
as bumps lit from the other side). braillecheck/shared_light.py, braillecheck/batch.py."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import run
from scipy.spatial import cKDTree

from braillecheck import synth as S
from braillecheck.options import DotOptions, InspectSettings
from braillecheck.shared_light import plan

DPI = 150
#: the sheets' first four lines (of seven): the light is decided, lent and refused on them as on the whole
#: page, in 0.67 of its pixels and 370 of its 705 dots (#17: each test inspects three sheets)
FRONT = "".join(S.DEFAULT_TEXT.splitlines(keepends=True)[:4])
BACK = "".join(S.DEFAULT_BACK_TEXT.splitlines(keepends=True)[:4])


@pytest.fixture(scope="module")
def scans(tmp_path_factory):
    """150 dpi scans on one scanner, its lamp at the top of the image: two interpoint sheets (both
    kinds of dot: they decide the light), one lit from the bottom (another scanner), and a
    one-sided sheet seen from its back (pits only), laid upside down on the glass: lit from the
    sheet's bottom, which is the image's top."""
    root = tmp_path_factory.mktemp("shared-light")
    specs = {
        "two_a": S.SheetSpec(pages_text=FRONT, back_text=BACK, light="top"),
        "two_b": S.SheetSpec(pages_text=BACK, back_text=FRONT, light="top", rotation_deg=-1.0),
        "two_lit_below": S.SheetSpec(pages_text=FRONT, back_text=BACK, light="bottom"),
        "pits": S.SheetSpec(pages_text="", back_text=FRONT, light="bottom", rotation_deg=181.0),
    }
    truth = {}
    for name, spec in specs.items():
        info = S.render_scanner_sheet(root, name, spec, dpi=DPI, seed=3)
        truth[name] = pd.DataFrame(info["dots"])
    return root, truth


def inspect(capsys, root: Path, names: str, out: Path, *options):
    """`braillecheck inspect` of the scenes `names` ("two_a two_b pits") at the scenes' dpi into `out`:
    (exit code, stdout, stderr)."""
    return run(capsys, "inspect", *(root / f"{n}.png" for n in names.split()), "--dpi", DPI, "--out", out, *options)


def shared_light(out: Path) -> dict:
    """batch.json's shared_light of the run into `out`."""
    return json.loads((out / "batch.json").read_text())["shared_light"]


def _matched(out: Path, name: str, truth: pd.DataFrame, side: str) -> int:
    """How many of the sheet's reported `side` dots lie within 0.3 mm of a true dot of that side."""
    d = pd.read_csv(out / name / "dots.csv")
    d = d[((d["side"] == side) if "side" in d else True) & (d["line"] >= 0)]  # one side inspected: no column
    t = truth[truth["side"] == side]
    if d.empty or t.empty:
        return 0
    dist, _ = cKDTree(t[["x_px", "y_px"]].to_numpy()).query(d[["x_px", "y_px"]].to_numpy())
    return int((dist < 0.3 * DPI / 25.4).sum())


@pytest.mark.slow
def test_a_pits_only_sheet_borrows_the_batchs_light_and_reads_its_pits_as_pits(scans, capsys, tmp_path):
    root, truth = scans
    out = tmp_path / "out"
    code, stdout, err = inspect(capsys, root, "two_a two_b pits", out, "--side", "both", "--jobs", 2)
    assert code == 0, err
    batch = json.loads((out / "batch.json").read_text())
    shared = batch["shared_light"]
    assert shared["lent"] and shared["lenders"] == ["two_a", "two_b"] and shared["weak"] == ["pits"], shared
    assert shared["agreement_deg"] < 5 and shared["from"] == "top", shared
    # every pit found, on the verso, where it is; nothing reported as this side's bumps
    pits = truth["pits"]
    assert (pits["side"] == "verso").all()
    assert _matched(out, "pits", truth["pits"], "verso") == len(pits)
    dots = pd.read_csv(out / "pits" / "dots.csv")
    assert (dots["side"] == "verso").all(), dots["side"].value_counts()
    s = json.loads((out / "pits" / "summary.json").read_text())
    assert s["shared_light"]["borrowed"] and s["shared_light"]["turned"] and s["detection"]["light_sign"] == "borrowed"
    assert s["shared_light"]["from"] == ["two_a", "two_b"]
    assert any(n.startswith("light borrowed from the batch") and "--light" in n for n in s["notes"]), s["notes"]
    rec = {r["id"]: r for r in batch["sheets"]}["pits"]
    assert rec["shared_light"]["borrowed"] and rec["state"] == "pass"
    # said on stderr; the sheet's line printed as it finished and again with the borrowed light; the
    # guess's warning, held until the batch's light was known, not at all
    assert "pits.png: light borrowed from the batch" in err and "--no-shared-light" in err
    assert "light's sign is a guess" not in err
    assert sum("pits.png" in ln for ln in stdout.splitlines()) == 2
    # the lenders' own dots, both sides, where they are
    for name in ("two_a", "two_b"):
        t = truth[name]
        for side in ("recto", "verso"):
            assert _matched(out, name, t, side) == int((t["side"] == side).sum()), (name, side)
    assert not [p for p in out.iterdir() if ".partial-" in p.name or ".old-" in p.name]


@pytest.mark.slow
def test_a_pits_only_sheet_inspected_as_the_recto_is_an_error_in_the_command_lines_words(scans, capsys, tmp_path):
    """--side recto (the default) with --jobs 2: the pits-only sheet has no recto dots in the batch's light.
    Its ERROR line, batch.json and the combined CSV say so in the command line's words, once: with --jobs
    the main process had no worker's settings, and said "side='verso'", then "try --side verso" again."""
    root, _ = scans
    out = tmp_path / "out"
    code, stdout, err = inspect(capsys, root, "two_a two_b pits", out, "--jobs", 2)
    assert code == 1, err
    line = [ln for ln in stdout.splitlines() if ln.startswith("ERROR") and "pits.png" in ln]
    assert len(line) == 1, stdout
    rec = {r["id"]: r for r in json.loads((out / "batch.json").read_text())["sheets"]}["pits"]
    assert rec["state"] == "error"
    for text in (line[0], rec["reason"]):
        assert "inspect it with --side verso (or --side both)" in text and "side='" not in text, text
        assert text.count("--side verso") == 1, text
    combined = pd.read_csv(out / "violations.csv")
    assert not combined["reason"].fillna("").str.contains("side='").any()


def test_decided_sheets_that_disagree_lend_nothing_and_the_weak_sheet_says_why(scans, capsys, tmp_path):
    root, truth = scans
    out = tmp_path / "out"
    code, stdout, err = inspect(capsys, root, "two_a two_lit_below pits", out, "--side", "both")
    assert code == 0, err
    shared = shared_light(out)
    assert not shared["lent"] and shared["agreement_deg"] > 170 and "disagree" in shared["reason"], shared
    # the guess stands: its pits reported as this side's bumps, with today's warning and the reason
    dots = pd.read_csv(out / "pits" / "dots.csv")
    assert (dots["side"] == "recto").all() and _matched(out, "pits", truth["pits"], "verso") == 0
    assert "pits.png: the light's sign is a guess" in err
    assert "pits.png: no light could be borrowed from the batch: the 2 sheets that decided the light disagree" in err
    s = json.loads((out / "pits" / "summary.json").read_text())
    assert s["shared_light"] == {"borrowed": False, "reason": shared["reason"]}
    assert s["detection"]["light_sign"] == "weak"
    assert any(n.startswith("no light could be borrowed") for n in s["notes"])


def test_a_sheets_light_is_taken_in_the_input_images_frame():
    from braillecheck.shared_light import light_record

    decided = {"light": "auto (-90 deg in the rectified image; sign: the wider template is the bumps' (...))",
               "light_vector": [0.0, -1.0], "sign_cue": {"ratio": 1.1}}
    assert light_record(decided) == {"sign": "decided", "direction_deg": 270.0, "width_ratio": 1.1}
    # a rectified image upside down against the photo: towards its top is towards the photo's bottom
    turned = light_record(dict(decided, frame_to_image=[[1.0, 0.0], [0.0, -1.0]]))
    assert turned["direction_deg"] == 90.0
    weak = light_record({"light": "auto (...; sign: majority, 300 of 300 main lobes)", "light_vector": [1.0, 0.0],
                         "light_sign": "weak"})
    assert weak["sign"] == "weak" and weak["direction_deg"] == 0.0
    assert light_record({"mode": "ink"}) is None


def _rec(sid, sign, deg, ratio=1.2):
    return {"id": sid, "light": {"sign": sign, "direction_deg": deg, "width_ratio": ratio}}


def test_the_plan_lends_only_consistent_evidence_from_a_fixed_rig():
    scan = InspectSettings(dpi=200)
    batch = [_rec("a", "decided", 268.0), _rec("b", "decided", 272.5), _rec("w", "weak", 91.0)]
    p = plan(batch, scan)
    assert p["lent"] and p["lenders"] == ["a", "b"] and abs(p["agreement_deg"] - 4.5) < 1e-6
    (to,) = p["to"]
    assert to["turned"] and float(to["light"]) == pytest.approx(271.0)  # its own axis, on the batch's side
    # a weak sheet already on the batch's side keeps its axis and side
    assert plan(batch[:2] + [_rec("w", "weak", 266.0)], scan)["to"][0]["turned"] is False
    # hand-held photos: the light moves from shot to shot
    p = plan(batch, InspectSettings(px_per_mm="auto"))
    assert not p["lent"] and "--px-per-mm auto" in p["reason"]
    # one decided sheet is not enough; nor one decided by a thin margin
    p = plan([batch[0], _rec("b", "decided", 270.0, ratio=1.01), batch[2]], scan)
    assert not p["lent"] and p["reason"].startswith("1 sheet of") and "thinner margin" in p["reason"]
    assert p["decided"] == {"a": 268.0}, p  # batch.json names the sheet that did decide (it was empty)
    # a weak sheet whose own axis is across the batch's is not lit as they are
    p = plan(batch[:2] + [_rec("w", "weak", 180.0)], InspectSettings(calibration="camera.yaml"))
    assert not p["lent"] and "off the batch's" in p["refused"]["w"]
    # the user's word: turned off, or a light given
    assert plan(batch, scan, enabled=False)["reason"].startswith("turned off (--no-shared-light)")
    assert not plan(batch, InspectSettings(dpi=200, dot_options=DotOptions(light="top")))["lent"]
    # alone, nothing to borrow from
    assert "only sheet" in plan([batch[2]], scan)["reason"]


@pytest.mark.slow
def test_dsbi_pits_only_page_gets_its_pits_as_pits_in_a_batch(shared_datasets, tmp_path):
    """DSBI M+2 (pits only) under default options reads its pits as bumps lit from below; in one batch
    with two two-sided pages of the same scanner it borrows their light (from the top) or, now, the
    scan's colour settles its sign first (dots.light.glass_sign: pits, as --side verso has them), and
    its pits are measured as the verso, matched to their annotations."""
    folder = shared_datasets / "dsbi-train"
    if not folder.is_dir():
        pytest.skip("../shared/datasets/dsbi-train not present")
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import dsbi

    pages = ["Massage/M+2", "Massage/M+8", "Math/math+5"]
    (tmp_path / "train.txt").write_text("\n".join(str(folder / p) + ".jpg" for p in pages) + "\n")
    rows = {r["page"]: r for r in dsbi.evaluate(tmp_path, "verso", verbose=False, batch=True)}
    m2 = rows["M+2"]
    # --side verso: the guess already reads the pits as pits (the colour or the batch confirms it) or is turned
    assert m2["light_sign"] in ("borrowed", "confirmed", "colour") and m2["truth"] > 250, m2
    assert m2["light_sign"] != "colour" or (m2["glass_call"] == "pits" and not m2["glass_turned"]), m2
    assert m2["borrowed"] == (m2["light_sign"] == "borrowed"), m2
    assert m2["precision"] >= 0.9 and m2["recall"] >= 0.9, (m2["precision"], m2["recall"])
    assert not rows["M+8"]["borrowed"] and rows["M+8"]["light_sign"] == "decided"
    assert np.isfinite(rows["M+8"]["light_deg"]) and abs(rows["M+8"]["light_deg"] - 270) < 10


@pytest.mark.slow
def test_the_dask_path_lends_the_light_too(scans, capsys, tmp_path):
    distributed = pytest.importorskip("distributed")
    root, truth = scans
    out = tmp_path / "out"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None,
                                  silence_logs=40) as cluster:
        code, stdout, err = inspect(capsys, root, "two_a two_b pits", out, "--side", "both",
                                    "--dask", cluster.scheduler_address)
    assert code == 0, err
    shared = shared_light(out)
    assert shared["lent"] and shared["lenders"] == ["two_a", "two_b"] and not shared["confirmed"], shared
    # --side both: the guess read the pits as bumps (turned round), so the sheet is inspected again, on the
    # cluster, with the batch's light: every pit on the verso
    s = json.loads((out / "pits" / "summary.json").read_text())
    assert s["detection"]["light_sign"] == "borrowed" and s["shared_light"]["turned"], s["shared_light"]
    assert _matched(out, "pits", truth["pits"], "verso") == len(truth["pits"])
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


@pytest.mark.slow
def test_a_guess_on_the_batchs_side_is_confirmed_not_inspected_again(scans, capsys, tmp_path):
    # --side verso reads a one-kind sheet's dots as pits: the guess already lies on the batch's side
    root, truth = scans
    out = tmp_path / "out"
    code, stdout, err = inspect(capsys, root, "two_a two_b pits", out, "--side", "verso")
    assert code == 0, err
    shared = shared_light(out)
    assert shared["confirmed"] == ["pits"] and shared["lenders"] == ["two_a", "two_b"], shared
    assert "inspected again" not in err and sum("pits.png" in ln for ln in stdout.splitlines()) == 1, (stdout, err)
    assert "pits.png: the light's sign on this sheet was a guess" in err and "confirmed" in err
    s = json.loads((out / "pits" / "summary.json").read_text())
    assert s["detection"]["light_sign"] == "confirmed" and s["shared_light"]["confirmed"], s["shared_light"]
    # the guess's warning is gone from every place a user reads it (stderr, the report: user_warnings, notes)
    from braillecheck.pipeline import user_warnings

    assert not [w for w in user_warnings(s) + s["notes"] if "light's sign is a guess" in w], s
    assert _matched(out, "pits", truth["pits"], "verso") == len(truth["pits"])


@pytest.mark.slow
def test_an_interrupt_before_the_reinspection_says_the_first_reading_stands(scans, capsys, tmp_path, monkeypatch):
    import braillecheck.batch as B

    root, truth = scans
    first = B._inspect_one

    def interrupted_when_relit(path, sid, out, meta, debug, light=None, shared=None):
        if light is not None:
            raise KeyboardInterrupt
        return first(path, sid, out, meta, debug, light, shared)

    monkeypatch.setattr(B, "_inspect_one", interrupted_when_relit)
    out = tmp_path / "out"
    code, stdout, err = inspect(capsys, root, "two_a two_b pits", out, "--side", "both")
    assert code == 130, err
    assert "3 of 3 sheets done, 0 not inspected, 1 not inspected again with the batch's light" in stdout, stdout
    assert "pits.png: interrupted before its inspection with the batch's light" in err, err
    batch = json.loads((out / "batch.json").read_text())
    assert batch["interrupted"] and batch["shared_light"]["interrupted"] == ["pits"], batch["shared_light"]
    s = json.loads((out / "pits" / "summary.json").read_text())
    assert s["shared_light"]["borrowed"] is False and "interrupted" in s["shared_light"]["reason"], s["shared_light"]
    assert s["detection"]["light_sign"] == "weak"


@pytest.mark.slow
def test_an_interrupt_in_the_first_pass_says_the_guessed_readings_stand(scans, capsys, tmp_path, monkeypatch):
    """A new user: Ctrl-C in the first pass left the one-kind sheets read so far with their guessed light and
    nothing said so (batch.json's shared_light null, no note in their summary.json)."""
    import braillecheck.batch as B

    root, truth = scans
    first = B._inspect_one

    def interrupted_at_the_last(path, sid, out, meta, debug, light=None, shared=None):
        if sid == "two_b":
            raise KeyboardInterrupt
        return first(path, sid, out, meta, debug, light, shared)

    monkeypatch.setattr(B, "_inspect_one", interrupted_at_the_last)
    out = tmp_path / "out"
    code, stdout, err = inspect(capsys, root, "pits two_a two_b", out, "--side", "both")
    assert code == 130, err
    assert "pits.png: interrupted before the batch's light was decided" in err, err
    batch = json.loads((out / "batch.json").read_text())
    assert batch["interrupted"] and batch["shared_light"]["interrupted"] == ["pits"], batch["shared_light"]
    s = json.loads((out / "pits" / "summary.json").read_text())
    assert s["shared_light"]["borrowed"] is False and "interrupted" in s["shared_light"]["reason"], s["shared_light"]


@pytest.mark.slow
def test_a_sheet_whose_own_reading_contradicts_the_batchs_light_keeps_it_and_says_so(scans, capsys, tmp_path):
    """A sweep: the lamp at the other end for one one-sided sheet (bumps, a displaced dot) in a batch of interpoint
    sheets. It borrowed the batch's light, which made its bumps pits: "could not be inspected", and stdout printed
    both its FAIL and its ERROR line, though its own reading (cells as printed, rows upright) was right. Now that
    reading stands, as --no-shared-light gives it: FAIL with the displaced dot, one line, and the refusal said."""
    root, _ = scans
    info = S.render_scanner_sheet(tmp_path, "moved", S.SheetSpec(
        pages_text=FRONT, light="bottom",
        defects=[dict(kind="displaced_dot", line=1, cell=4, dot=1, dx_mm=0.35, dy_mm=0.0)]), dpi=DPI, seed=3)
    out = tmp_path / "out"
    code, stdout, err = run(capsys, "inspect", root / "two_a.png", root / "two_b.png", tmp_path / "moved.png",
                            "--dpi", DPI, "--out", out)
    assert code == 1, err
    batch = json.loads((out / "batch.json").read_text())
    rec = {r["id"]: r for r in batch["sheets"]}["moved"]
    assert rec["state"] == "fail", rec
    assert [ln.split()[0] for ln in stdout.splitlines() if "moved.png" in ln] == ["FAIL"], stdout
    said = "its own reading, with the light guessed, read its cells as printed"
    note = [ln for ln in err.splitlines() if "moved.png" in ln and "that reading stands" in ln]
    assert len(note) == 1 and said in note[0] and "--light" in note[0] and "light=" not in note[0], err
    assert "moved" in batch["shared_light"]["refused"], batch["shared_light"]
    s = json.loads((out / "moved" / "summary.json").read_text())
    assert s["shared_light"]["borrowed"] is False and said in s["shared_light"]["reason"], s["shared_light"]
    assert len(pd.read_csv(out / "moved" / "dots.csv")) == len(info["dots"])
    v = pd.read_csv(out / "moved" / "violations.csv")  # the displaced dot (line 1, cell 4, dot 1, 0.35 mm)
    pos = v[(v["kind"] == "position") & (v["line"] == 1) & (v["cell"] == 4) & (v["dot_a"] == 1)]
    assert len(pos) == 1 and abs(float(pos["value_mm"].iloc[0]) - 0.35) < 0.1, v


