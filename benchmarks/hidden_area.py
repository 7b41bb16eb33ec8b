"""Braille hidden by a dark area over part of the sheet (new user 24 HIGH 3): said, and only where it is.

    python benchmarks/hidden_area.py [--draws N] [--objects N] [--corners N] [--shadows N]
                                     [--clean matrix,dsbi,demo,random] [--jobs J] [--csv out.csv]

Occluded scenes (``--draws``): capture_random-like draws of scenes.Condition's ``occluder`` (right, left, top,
bottom, band, blob; the light left under it 0-0.3; its border through a dot column or between two cells, hard or
with a half-shadow; seeds 1-N, their own generator), photos and 200 dpi scans (synth's scanner sheet, the
occluder laid over the scan). The truth: the true dots under the occluder that no detection matched (within
scenes.MATCH_MM): a draw with any is one the sheet must not PASS silently. Per draw: said hidden (``incomplete``
cause ``hidden``), said otherwise (another incomplete cause, a refusal, a failure), or silent (PASS); the region's
accuracy: the share of those true dots whose lattice site is among the sites said hidden (the lattice's line and
cell offset to the truth's from the matched dots), and the said sites' share that lie under the occluder.

Objects on the text (``--objects``, session 26): a label (a rectangle) or a coin (a disc) of scenes' OBJECTS,
bright, grey or dark, each draw inspected without and with the job (--expect: every missing_dot row is false).

Corners (``--corners``, session 27, new user 27): the same objects over the text's corner or side, 0.5-0.9 of
the paper's level (a hand, a coin) or a white label, without and with the job.

Shadows (``--shadows``, session 27): a shadow the dots are read through (scenes' OCCLUDERS at 30-70 % of the
light, its edge hard or soft, the light from the capture matrix's sides; photos and scans): the true dots placed,
the violations (every one false), the verdict and what is said (``shadow_edge``: its edge's sites withheld).

Clean sets (``--clean``; false ``hidden`` on each): the capture matrix's 48 conditions at seed 101, capture_random's
tuning seeds 1-60, DSBI's pages (recto and verso, --light top: side_cut's whole pages too), the demo's sheets.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

from braillecheck import scenes as SC  # noqa: E402
from braillecheck.errors import BrailleCheckError  # noqa: E402


def occluded_condition(seed: int):
    """(the condition, scan or photo) of draw `seed`."""
    rng = np.random.default_rng([24, 3, seed])
    kind = str(rng.choice(SC.OCCLUDERS))
    level = float(rng.choice([0.0, 0.0, 0.05, 0.1, 0.2, 0.3]))
    snap = str(rng.choice(["dot", "gap", ""]))
    soft = float(rng.choice([0.0, 0.0, 1.0, 3.0]))
    at = float(rng.uniform(0.3, 0.7))
    width = float(rng.uniform(15, 40))
    base, scan = _scan_or_photo(rng)
    return base.replace(name=f"occluded_{seed}", occluder=kind, occluder_level=level, occluder_snap=snap,
                        occluder_soft_mm=soft, occluder_at=round(at, 3), occluder_width_mm=round(width, 1)), scan



def _scan_or_photo(rng):
    """(the base condition, scan or not) of an object or corner draw: a scan a third of the time (35 %), else a photo
    turned, lit, noisy and on a background of its own."""
    scan = bool(rng.random() < 0.35)
    base = SC.NOMINAL if scan else SC.NOMINAL.replace(
        rotation_deg=round(float(rng.uniform(-10, 10)), 1), light_azimuth_deg=round(float(rng.uniform(0, 360)), 0),
        light_elevation_deg=round(float(rng.uniform(25, 50)), 0), noise=round(float(rng.uniform(1, 3)), 1),
        background=str(rng.choice(SC.BACKGROUNDS)))
    return base, scan

def object_condition(seed: int, corner: bool = False):
    """(the condition, scan or photo) of object draw `seed` (session 26: scenes' OBJECTS, a label or a coin lying on
    the text; its own generator, the occluder draws unchanged): its surface bright (1.1-1.3 of the paper's level: a
    white label), grey (0.5-0.8: a coin) or dark (0.2-0.35), 10-30 mm across, anywhere over the text."""
    if corner:
        return corner_condition(seed)
    rng = np.random.default_rng([26, 1, seed])
    kind = str(rng.choice(SC.OBJECTS))
    level = float(rng.choice([rng.uniform(1.1, 1.3), rng.uniform(0.5, 0.8), rng.uniform(0.2, 0.35)]))
    width = float(rng.uniform(10, 30))
    height = float(rng.uniform(0.4, 0.8) * width)
    at, at_y = float(rng.uniform(0.2, 0.8)), float(rng.uniform(0.15, 0.85))
    soft = float(rng.choice([0.0, 0.0, 0.3, 1.0]))
    base, scan = _scan_or_photo(rng)
    return base.replace(name=f"object_{seed}", occluder=kind, occluder_level=round(level, 2),
                        occluder_soft_mm=soft, occluder_at=round(at, 3), occluder_at_y=round(at_y, 3),
                        occluder_width_mm=round(width, 1), occluder_height_mm=round(height, 1)), scan


def corner_condition(seed: int):
    """(the condition, scan or photo) of corner draw `seed` (session 27, new user 27 HIGH 1: an object over the
    text's corner or side; its own generator, the other draws unchanged): a label or a coin, 0.5-0.9 of the paper's
    level (a hand, a coin) or 1.1-1.3 (a white label), 12-26 mm across, centred at one of the text's four corners or
    on one of its four sides (the other coordinate 0.3-0.7 of the text's extent)."""
    rng = np.random.default_rng([27, 3, seed])
    kind = str(rng.choice(SC.OBJECTS))
    level = float(rng.choice([rng.uniform(0.5, 0.9), rng.uniform(0.5, 0.9), rng.uniform(1.1, 1.3)]))
    width = float(rng.uniform(12, 26))
    height = float(rng.uniform(0.5, 0.9) * width)
    ends = lambda: float(rng.choice([rng.uniform(0.0, 0.05), rng.uniform(0.95, 1.0)]))  # noqa: E731
    if rng.random() < 0.6:
        at, at_y = ends(), ends()
    elif rng.random() < 0.5:
        at, at_y = ends(), float(rng.uniform(0.3, 0.7))
    else:
        at, at_y = float(rng.uniform(0.3, 0.7)), ends()
    base, scan = _scan_or_photo(rng)
    return base.replace(name=f"corner_{seed}", occluder=kind, occluder_level=round(level, 2),
                        occluder_at=round(at, 3), occluder_at_y=round(at_y, 3),
                        occluder_width_mm=round(width, 1), occluder_height_mm=round(height, 1)), scan


#: the capture matrix's light azimuths (scenes.capture_matrix: the nominal's 0 and its light_* conditions')
SHADOW_AZIMUTHS_DEG = (0.0, 40.0, 90.0, 120.0, 150.0, 180.0, 200.0, 250.0)


def shadow_condition(seed: int):
    """(the condition, scan or photo) of shadow draw `seed` (session 27, new user 26: a shadow the dots are read
    through, its edge across the text; its own generator, the other draws unchanged): scenes' OCCLUDERS at 30-70 %
    of the light, its border hard or soft (0-3 mm), through a dot column, between two cells or anywhere, the light
    from the capture matrix's sides."""
    rng = np.random.default_rng([27, 1, seed])
    kind = str(rng.choice(SC.OCCLUDERS))
    level = float(rng.uniform(0.3, 0.7))
    soft = float(rng.choice([0.0, 0.0, 0.5, 1.0, 3.0]))
    at = float(rng.uniform(0.3, 0.7))
    snap = str(rng.choice(["dot", "gap", ""]))
    scan = bool(rng.random() < 0.3)
    base = SC.NOMINAL if scan else SC.NOMINAL.replace(
        rotation_deg=round(float(rng.uniform(-10, 10)), 1),
        light_azimuth_deg=float(rng.choice(SHADOW_AZIMUTHS_DEG)),
        light_elevation_deg=round(float(rng.uniform(25, 50)), 0), noise=round(float(rng.uniform(1, 3)), 1),
        background=str(rng.choice(SC.BACKGROUNDS)))
    return base.replace(name=f"shadow_{seed}", occluder=kind, occluder_level=round(level, 2), occluder_snap=snap,
                        occluder_soft_mm=soft, occluder_at=round(at, 3),
                        occluder_width_mm=round(float(rng.uniform(15, 40)), 1)), scan


def run_shadow(seed: int) -> dict:
    """One shadow draw: the true dots placed (matched within scenes.MATCH_MM), detections off them, the violations
    (every one false: the scene's sheet is clean), the verdict and its causes, the sites said unread."""
    import pandas as pd

    from braillecheck.pipeline import Inspector

    cond, scan = shadow_condition(seed)
    c0 = time.process_time()
    if scan:
        img, dots, _ = _scan_scene(cond, seed)
        ins, scale = Inspector(dpi=200), 200 / 25.4
    else:
        scene = SC.render_condition(cond, seed=seed)
        img, dots, ins, scale = scene.image, scene.truth["dots"], SC.inspector_for(scene), None
    t = pd.DataFrame(dots)
    t = t[t["side"] == "recto"].reset_index(drop=True)
    if "scale_px_per_mm" not in t:
        t["scale_px_per_mm"] = scale
    row = dict(seed=seed, kind=cond.occluder, scan=scan, level=cond.occluder_level, soft_mm=cond.occluder_soft_mm,
               snap=cond.occluder_snap, azimuth_deg=cond.light_azimuth_deg, truth=len(t), placed=0, extra=0,
               false_violations=0, violation_kinds="", said="refused", causes="", unread_sites=0)
    try:
        res = ins.inspect(img, name="sheet")
    except BrailleCheckError as exc:
        row["said"] = "refused: " + str(exc)[:60]
        row["cpu_s"] = round(time.process_time() - c0, 1)
        return row
    d = res.dots[res.dots["line"] >= 0]
    if "side" in d:
        d = d[d["side"] == "recto"]
    m = SC._match(d[["x_px", "y_px"]].to_numpy(), t[["x_px", "y_px"]].to_numpy(),
                  SC.MATCH_MM * t["scale_px_per_mm"].to_numpy(float))
    v = res.violations
    inc = res.summary.get("incomplete") or {}
    row.update(placed=len(m), extra=len(d) - len(m), false_violations=len(v),
               violation_kinds="+".join(sorted(set(v["kind"]))) if len(v) else "",
               said=str(res.summary.get("verdict")), causes="+".join(inc.get("causes") or []),
               unread_sites=int(res.summary["counts"].get("unread_sites", 0)),
               cpu_s=round(time.process_time() - c0, 1))
    return row


def run_object(task) -> dict:
    """One object draw (`task`: seed, with the job or not): what was said, and with the job the missing_dot rows
    (every one false: the scene's sheet has every dot) and the job's dots said hidden or unread."""
    import tempfile

    from braillecheck import synth as S
    from braillecheck.pipeline import Inspector

    seed, expect, *corner = task
    cond, scan = object_condition(seed, bool(corner and corner[0]))
    c0 = time.process_time()
    with tempfile.TemporaryDirectory() as tmp:
        job = None
        if expect:
            job = Path(tmp) / "job.brf"
            job.write_text(S.DEFAULT_TEXT)
        if scan:
            img, _, occ = _scan_scene(cond, seed)
            ins = Inspector(dpi=200, expect=job)
        else:
            scene = SC.render_condition(cond, seed=seed)
            img, occ = scene.image, scene.truth["occluder"]
            ins = SC.inspector_for(scene, expect=job)
        try:
            res = ins.inspect(img, name="sheet")
        except BrailleCheckError as exc:
            res = exc
    said, _ = _said(res)
    row = dict(seed=seed, expect=expect, kind=cond.occluder, scan=scan, level=cond.occluder_level,
               width_mm=cond.occluder_width_mm, under=occ["dots"], said=said, missing=0, job_hidden=0)
    if not isinstance(res, Exception):
        v = res.violations
        row["missing"] = int((v["kind"] == "missing_dot").sum()) if "kind" in v else 0
        ov = (res.summary.get("content") or {}).get("outside_view") or {}
        row["job_hidden"] = int(ov.get("hidden", 0)) + int(ov.get("unread", 0))
    row["cpu_s"] = round(time.process_time() - c0, 1)
    return row


def _scan_scene(cond, seed: int):
    """A 200 dpi synth scan of the default sheet with `cond`'s occluder laid over it: (image, dots, px/mm)."""
    import tempfile

    import cv2

    from braillecheck import synth as S

    with tempfile.TemporaryDirectory() as tmp:
        meta = S.render_scanner_sheet(tmp, "scan", S.SheetSpec(pages_text=S.DEFAULT_TEXT), dpi=200.0, seed=seed)
        img = cv2.imread(str(Path(tmp) / meta["file"]), cv2.IMREAD_GRAYSCALE)
    img, occ = SC.occlude(img, meta["dots"], cond, 200 / 25.4, np.random.default_rng(seed))
    return img, meta["dots"], occ


def _said(res_or_exc) -> tuple[str, dict]:
    if isinstance(res_or_exc, Exception):
        return "refused", {}
    inc = res_or_exc.summary.get("incomplete") or {}
    causes = inc.get("causes") or []
    if "hidden" in causes:
        return "hidden", inc["hidden"]
    if res_or_exc.summary.get("verdict") == "incomplete":
        return "incomplete:" + "+".join(causes), {}
    return ("fail" if len(res_or_exc.violations) else "pass"), {}


def run_occluded(seed: int) -> dict:
    from braillecheck.pipeline import Inspector

    cond, scan = occluded_condition(seed)
    c0 = time.process_time()
    if scan:
        img, dots, occ = _scan_scene(cond, seed)
        ins = Inspector(dpi=200)
        scale = 200 / 25.4
    else:
        scene = SC.render_condition(cond, seed=seed)
        img, dots, occ = scene.image, scene.truth["dots"], scene.truth["occluder"]
        ins = SC.inspector_for(scene)
        scale = None
    row = dict(seed=seed, kind=cond.occluder, scan=scan, level=cond.occluder_level, snap=cond.occluder_snap,
               soft_mm=cond.occluder_soft_mm, under=occ["dots"], unread_under=0, said="", region_recall=np.nan,
               region_precision=np.nan)
    try:
        res = ins.inspect(img, name="sheet")
    except BrailleCheckError as exc:
        res = exc
    row["said"], hidden = _said(res)
    import pandas as pd

    t = pd.DataFrame(dots)
    t = t[t["side"] == "recto"].reset_index(drop=True)
    if "scale_px_per_mm" not in t:
        t["scale_px_per_mm"] = scale
    under = t["occluded"].to_numpy(bool)
    matched = np.zeros(len(t), bool)
    offsets = Counter()
    if not isinstance(res, Exception):
        d = res.dots[(res.dots["line"] >= 0)]
        if "side" in d:
            d = d[d["side"] == "recto"]
        for i, j in SC._match(d[["x_px", "y_px"]].to_numpy(), t[["x_px", "y_px"]].to_numpy(),
                              SC.MATCH_MM * t["scale_px_per_mm"].to_numpy(float)):
            matched[j] = True
            offsets[(int(d["line"].iloc[i]) - int(t["line"].iloc[j]), int(d["cell"].iloc[i]) - int(t["cell"].iloc[j]),
                     int(d["dot"].iloc[i]) - int(t["dot"].iloc[j]))] += 1
    missed = under & ~matched
    row["unread_under"] = int(missed.sum())
    if hidden and offsets:
        (dl, dc, dd), _ = offsets.most_common(1)[0]
        sites = {tuple(s) for s in hidden["sides"].get("recto", {}).get("hidden", [])}
        if dd == 0:
            tm = t[missed]
            hit = [(int(a) + dl, int(b) + dc, int(c)) in sites for a, b, c in tm[["line", "cell", "dot"]].to_numpy()]
            row["region_recall"] = float(np.mean(hit)) if hit else np.nan
            # the said sites under the occluder: the truth's occluder at the lattice site's true place (those the
            # text has, by line and cell; the rest beyond the text are not counted)
            truth_at = {(int(a) + dl, int(b) + dc): bool(o) for a, b, o in t[["line", "cell", "occluded"]].to_numpy()}
            known = [truth_at[(a, b)] for a, b, _ in sites if (a, b) in truth_at]
            row["region_precision"] = float(np.mean(known)) if known else np.nan
    row["cpu_s"] = round(time.process_time() - c0, 1)
    return row


def run_clean(task) -> dict:
    """(set, name, hidden said?, verdict) of one clean input."""
    from braillecheck.pipeline import Inspector

    kind, arg = task
    try:
        if kind == "matrix":
            scene = SC.render_condition(SC.condition_by_name(arg), seed=101)
            res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
        elif kind == "random":
            from capture_random import condition_of

            scene = SC.render_condition(condition_of(arg), seed=arg)
            res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
        elif kind in ("dsbi_recto", "dsbi_verso"):
            from braillecheck.dots import DotOptions

            res = Inspector(dpi=200, side=kind.split("_")[1], dot_options=DotOptions(light="top")).inspect(arg)
        else:  # demo
            res = Inspector(calibration=arg[1]).inspect(arg[0])
        said, _ = _said(res)
    except BrailleCheckError:
        said = "refused"
    return dict(set=kind, name=str(arg if not isinstance(arg, tuple) else Path(arg[0]).name), said=said)


def clean_tasks(sets: list[str]) -> list:
    out = []
    if "dsbi" in sets:
        from dsbi import DEFAULT
        from dsbi import pages as dsbi_pages

        if DEFAULT.is_dir():
            pages = [p for p, _, _ in dsbi_pages(DEFAULT)]
            out += [(f"dsbi_{side}", p) for side in ("recto", "verso") for p in pages]
        else:
            print(f"no DSBI folder at {DEFAULT}: skipped")
    if "matrix" in sets:
        out += [("matrix", c.name) for c in SC.capture_matrix()]
    if "random" in sets:
        out += [("random", s) for s in range(1, 61)]
    if "demo" in sets:
        out += [("demo", (str(HERE.parent / "sample_data" / f"sheet-{n}.jpg"), "")) for n in ("clean", "defects")]
    return out


def _map(fn, tasks, jobs, echo=None):
    """fn over tasks (in order), each result echoed as it comes."""
    out = []
    if jobs > 1:
        from multiprocessing import Pool

        with Pool(jobs) as pool:
            for r in pool.imap(fn, tasks, chunksize=1):
                out.append(r)
                if echo:
                    echo(r)
        return out
    for t in tasks:
        out.append(fn(t))
        if echo:
            echo(out[-1])
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=40)
    ap.add_argument("--first", type=int, default=1)
    ap.add_argument("--objects", type=int, default=0, help="object draws (a label or a coin on the text), each "
                    "inspected without and with the job (--expect)")
    ap.add_argument("--corners", type=int, default=0, help="corner draws (session 27: a label or a coin over the "
                    "text's corner or side, 0.5-0.9 or 1.1-1.3 of the paper), each without and with the job")
    ap.add_argument("--shadows", type=int, default=0, help="shadow draws (session 27: 30-70 %% of the light left, "
                    "its edge across the text, hard or soft): dots placed, false violations, what is said")
    ap.add_argument("--clean", default="", help="comma-separated: matrix, random, dsbi, demo")
    ap.add_argument("--calibration", default=None, help="the demo's camera.yaml (for --clean demo)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--csv", default=None)
    a = ap.parse_args(argv)
    rows = []
    if a.draws:
        rows = _map(run_occluded, list(range(a.first, a.first + a.draws)), a.jobs, lambda r: print(
            f"seed {r['seed']:3d} {'scan ' if r['scan'] else 'photo'} {r['kind']:6s} level {r['level']:.2f} "
            f"snap {r['snap'] or '-':3s} soft {r['soft_mm']:.0f}: under {r['under']:3d}, unread "
            f"{r['unread_under']:3d} -> {r['said']:22s} region recall {r['region_recall']:.2f} precision "
            f"{r['region_precision']:.2f}", flush=True))
        need = [r for r in rows if r["unread_under"]]
        said_h = sum(r["said"] == "hidden" for r in need)
        other = sum(r["said"] not in ("hidden", "pass") for r in need)
        silent = sum(r["said"] == "pass" for r in need)
        rr = [r["region_recall"] for r in need if r["said"] == "hidden" and np.isfinite(r["region_recall"])]
        rp = [r["region_precision"] for r in need if r["said"] == "hidden" and np.isfinite(r["region_precision"])]
        print(f"draws with true dots hidden (unread under the occluder): {len(need)} of {len(rows)}; said hidden "
              f"{said_h}, said otherwise (incomplete for another cause, refused, failed) {other}, silent PASS "
              f"{silent}; region: median share of the hidden true dots among the sites said "
              f"{np.median(rr) if rr else float('nan'):.2f} (min {min(rr) if rr else float('nan'):.2f}), of the "
              f"said sites under the occluder {np.median(rp) if rp else float('nan'):.2f}")
        none = [r for r in rows if not r["unread_under"]]
        print(f"draws with every dot under the occluder read (or none under it): {len(none)}, said hidden "
              f"{sum(r['said'] == 'hidden' for r in none)}")
    if a.objects:
        orows = _map(run_object, [(s_, e) for s_ in range(a.first, a.first + a.objects) for e in (False, True)],
                     a.jobs, lambda r: print(
                         f"object {r['seed']:3d} {'expect' if r['expect'] else 'alone ':6s} "
                         f"{'scan ' if r['scan'] else 'photo'} {r['kind']:5s} level {r['level']:.2f} width "
                         f"{r['width_mm']:4.1f} mm: under {r['under']:3d} -> {r['said']:22s} missing {r['missing']:3d} "
                         f"job dots hidden/unread {r['job_hidden']:3d}", flush=True))
        for expect in (False, True):
            for kind in SC.OBJECTS:
                rs = [r for r in orows if r["expect"] == expect and r["kind"] == kind and r["under"]]
                print(f"objects {kind} {'with the job' if expect else 'alone'}: {len(rs)} draws with dots under it; "
                      f"said hidden {sum(r['said'] == 'hidden' for r in rs)}, incomplete otherwise "
                      f"{sum(r['said'].startswith('incomplete') for r in rs)}, silent PASS "
                      f"{sum(r['said'] == 'pass' for r in rs)}, FAIL {sum(r['said'] == 'fail' for r in rs)}, refused "
                      f"{sum(r['said'] == 'refused' for r in rs)}; false missing_dot rows "
                      f"{sum(r['missing'] for r in rs)} in {sum(r['missing'] > 0 for r in rs)} draws", flush=True)
        rows += orows
    if a.corners:
        crows = _map(run_object, [(s_, e, True) for s_ in range(a.first, a.first + a.corners) for e in (False, True)],
                     a.jobs, lambda r: print(
                         f"corner {r['seed']:3d} {'expect' if r['expect'] else 'alone ':6s} "
                         f"{'scan ' if r['scan'] else 'photo'} {r['kind']:5s} level {r['level']:.2f} width "
                         f"{r['width_mm']:4.1f} mm: under {r['under']:3d} -> {r['said']:22s} missing {r['missing']:3d} "
                         f"job dots hidden/unread {r['job_hidden']:3d}", flush=True))
        for expect in (False, True):
            rs = [r for r in crows if r["expect"] == expect and r["under"]]
            print(f"corners {'with the job' if expect else 'alone'}: {len(rs)} draws with dots under it; said hidden "
                  f"{sum(r['said'] == 'hidden' for r in rs)}, incomplete otherwise "
                  f"{sum(r['said'].startswith('incomplete') for r in rs)}, silent PASS "
                  f"{sum(r['said'] == 'pass' for r in rs)}, FAIL {sum(r['said'] == 'fail' for r in rs)}; false "
                  f"missing_dot rows {sum(r['missing'] for r in rs)} in {sum(r['missing'] > 0 for r in rs)} draws",
                  flush=True)
        rows += crows
    if a.shadows:
        srows = _map(run_shadow, list(range(a.first, a.first + a.shadows)), a.jobs, lambda r: print(
            f"shadow {r['seed']:3d} {'scan ' if r['scan'] else 'photo'} {r['kind']:6s} level {r['level']:.2f} soft "
            f"{r['soft_mm']:.1f} snap {r['snap'] or '-':3s} light {r['azimuth_deg']:3.0f}: placed {r['placed']:3d} of "
            f"{r['truth']:3d} (+{r['extra']} off), false violations {r['false_violations']:2d} "
            f"{r['violation_kinds']:14s} -> {r['said']} {r['causes']} ({r['unread_sites']} sites unread)",
            flush=True))
        ok = [r for r in srows if not r["said"].startswith("refused")]
        lost = [r for r in ok if r["placed"] < r["truth"]]
        print(f"shadows: {len(srows)} draws, refused {len(srows) - len(ok)}; true dots placed "
              f"{sum(r['placed'] for r in ok)} of {sum(r['truth'] for r in ok)}; draws with dots lost {len(lost)} "
              f"(silent PASS among them {sum(r['said'] == 'pass' for r in lost)}); draws with a false violation "
              f"{sum(r['false_violations'] > 0 for r in ok)} ({sum(r['false_violations'] for r in ok)} rows); "
              f"verdicts {dict(Counter(r['said'] for r in ok))}; said shadow_edge "
              f"{sum('shadow_edge' in r['causes'] for r in ok)}", flush=True)
        rows += srows
    if a.clean:
        sets = a.clean.split(",")
        tasks = clean_tasks(sets)
        if "demo" in sets:
            if not a.calibration:
                sys.exit("hidden_area.py: --clean demo needs --calibration (the demo's camera.yaml)")
            tasks = [t if t[0] != "demo" else ("demo", (t[1][0], a.calibration)) for t in tasks]
        crow = _map(run_clean, tasks, a.jobs, lambda r: print(f"  {r['set']} {r['name']}: {r['said']}", flush=True))
        for kind in dict.fromkeys(r["set"] for r in crow):
            rs = [r for r in crow if r["set"] == kind]
            false = [r["name"] for r in rs if r["said"] == "hidden"]
            print(f"clean {kind}: {len(rs)} inputs, said hidden {len(false)}" + (f" ({', '.join(false)})" if false
                                                                                 else "")
                  + f"; outcomes {dict(Counter(r['said'] for r in rs))}", flush=True)
        rows += crow
    if a.csv and rows:
        keys = sorted({k for r in rows for k in r})
        with open(a.csv, "w", newline="") as fh:
            w = csv.DictWriter(fh, keys)
            w.writeheader()
            w.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
