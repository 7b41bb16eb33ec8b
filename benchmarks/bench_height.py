"""Dot height from N images under known lights, on synthetic scenes with exact truth.

One sheet (the default text, 362 dots) with every dot's height drawn uniformly from
0.1-0.9 mm, paper albedo texture (2 %), sensor noise, blur and vignetting, plus the four
height defects (low_dot, flat_dot, burst_dot, missing_height). Camera: the bench preset
(1600x1200, ~10 px/mm), lights top, left, bottom, right at 35 deg; the 3- and 2-light rows
use the first 3 / 2 of those images. Scanner: 200 dpi, a fixed lamp at 35 deg, the sheet
turned by 90 deg (+ up to 0.8 deg and 1.5 mm of jitter) between the 4 scans. Rows with a
wrong elevation pass every light's elevation off by the stated amount.

    python benchmarks/bench_height.py [--quick] [--profile en-iso-17351]

Prints per row: dots found / in truth, per-dot height error (rms, bias, max) over the
matched dots, and whether every dot below the profile's lowest height limit was reported.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from braillecheck import synth as S
from braillecheck import synth_lit as SL
from braillecheck.lights import Light, parse_lights
from braillecheck.photometric import inspect_lit
from braillecheck.pipeline import Inspector


def score(res, truth_dots, low_limit):
    tr = pd.DataFrame(truth_dots)
    tr = tr[tr["side"] == "recto"].reset_index(drop=True)
    d = res.dots
    from scipy.spatial import cKDTree

    tree = cKDTree(d[["x_px", "y_px"]].to_numpy())
    dist, idx = tree.query(tr[["x_px", "y_px"]].to_numpy(), distance_upper_bound=0.8 * res.rectifier.px_per_mm)
    ok = np.isfinite(dist)
    est = d["height_mm"].to_numpy()[idx[ok]]
    true = tr["height_mm"].to_numpy()[ok]
    dome = (tr["shape"].to_numpy()[ok] == "dome")
    e = est - true
    good = np.isfinite(e)
    reported = {int(i) for i in (x["dot_id"] for x in res.summary["height"]["low_dots"])}
    low_true = np.nonzero(tr["height_mm"].to_numpy() < low_limit)[0]
    missed = [int(j) for j in low_true if not (ok[j] and int(d["dot_id"].iloc[idx[j]]) in reported)]
    false_low = len(reported) - (len(low_true) - len(missed))
    ed = e[good & dome]
    out = dict(found=f"{int(ok.sum())}/{len(tr)}", rms_mm=float(np.sqrt(np.mean(ed**2))), bias_mm=float(ed.mean()))
    # rms by true height: where the 0.02 mm target holds
    for lo, hi in BINS:
        sel = good & dome & (true >= lo) & (true < hi)
        out[f"rms_{lo:g}-{hi:g}"] = float(np.sqrt(np.mean(e[sel] ** 2))) if sel.any() else float("nan")
    out.update(low_true=len(low_true), low_missed=len(missed), low_false=false_low)
    htrue = tr["height_mm"].to_numpy()
    out["missed_as"] = " ".join(f"{htrue[j]:.3f}->" + (f"{d['height_mm'].iloc[idx[j]]:.3f}" if ok[j] else "not found")
                                for j in missed) or "-"
    # shapes: what the flattened and the burst dot were called, and domes called otherwise
    shp = d["shape"].to_numpy()[idx[ok]]
    tshape = tr["shape"].to_numpy()[ok]
    out["flat_as"] = ",".join(shp[tshape == "flat"]) or "-"
    out["burst_as"] = ",".join(shp[tshape == "burst"]) or "-"
    out["domes_not_domed"] = int(((tshape == "dome") & (true >= 0.08) & (shp != "domed")).sum())
    # the defect dots (flat, burst, and the lowest: low_dot, missing_height): true -> measured
    odd = (tshape != "dome") | (true < 0.15)
    out["defects"] = " ".join(f"{t_}:{a:.3f}->{b:.3f}" for t_, a, b in zip(tshape[odd], true[odd], est[odd]))
    return out


BINS = ((0.05, 0.3), (0.3, 0.5), (0.5, 0.7), (0.7, 0.95))


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="4-light rows and the scanner only")
    ap.add_argument("--profile", default="marburg-medium")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--cases", default="", help="only these rows, e.g. 'camera:4:0,camera:3:0,scanner:4:5' "
                                                 "(scene:lights:elevation error in deg)")
    a = ap.parse_args(argv)
    spec = S.SheetSpec(pages_text=S.DEFAULT_TEXT, dot_height_mm=0.5, height_jitter_mm=0.4,
                       defects=[S.parse_defect(k) for k in S.HEIGHT_DEFECTS])
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        cases = [(4, 0.0), (3, 0.0), (2, 0.0), (4, 5.0), (4, -5.0), (3, 5.0), (3, -5.0), (2, 5.0), (2, -5.0)]
        if a.quick:
            cases = [(4, 0.0)]
        wanted = [c.split(":") for c in a.cases.split(",") if c]
        if wanted:
            cases = [(int(n), float(de)) for s_, n, de in wanted if s_ == "camera"]
        prof = Inspector(dpi=200, standard=a.profile).profile
        low = max([prof.dot_height_mm.min if prof.dot_height_mm else 0.0]
                  + [r["min"] for r in prof.dot_height_percentiles])
        four = parse_lights("top:35,left:35,bottom:35,right:35")
        if cases:
            t = time.perf_counter()
            cam = SL.render_lit_camera(Path(tmp) / "cam", spec, four, seed=a.seed)
            print(f"rendered the camera scene in {time.perf_counter() - t:.0f} s (under load)", file=sys.stderr)
            ins = Inspector(calibration=cam["camera_model"], standard=a.profile)
            files = [Path(tmp) / "cam" / f for f in cam["lit"]["files"]]
            for n, de in cases:
                lights = [Light(lt.azimuth_deg, lt.elevation_deg + de, lt.label) for lt in four[:n]]
                t = time.process_time()
                res = inspect_lit(ins, [str(f) for f in files[:n]], lights, check_elevation=(n == 4))
                r = score(res, cam["lit"]["dots"], low)
                rows.append(dict(scene="camera", lights=n, elevation_error_deg=de, cpu_s=time.process_time() - t,
                                 elevation_est_deg=res.summary["photometric"]["elevation_offset_deg"], **r))
                print(rows[-1], file=sys.stderr)
        scan_cases = [0.0] if a.quick else [0.0, 5.0, -5.0]
        if wanted:
            scan_cases = [float(de) for s_, n, de in wanted if s_ == "scanner"]
        if scan_cases:
            sc = SL.render_lit_scanner(Path(tmp) / "scan", spec, seed=a.seed)
            ins = Inspector(dpi=sc["lit"]["dpi"], standard=a.profile)
            files = [Path(tmp) / "scan" / f for f in sc["lit"]["files"]]
        for de in scan_cases:
            lights = parse_lights(",".join(f"{e}:{35 + de}" for e in ("top", "left", "bottom", "right")))
            t = time.process_time()
            res = inspect_lit(ins, [str(f) for f in files], lights, check_elevation=True)
            r = score(res, sc["lit"]["dots"], low)
            rows.append(dict(scene="scanner 200 dpi", lights=4, elevation_error_deg=de,
                             cpu_s=time.process_time() - t,
                             elevation_est_deg=res.summary["photometric"]["elevation_offset_deg"], **r))
            print(rows[-1], file=sys.stderr)
    df = pd.DataFrame(rows)
    print(f"per-dot height error in mm (domed dots, true heights 0.1-0.9 mm; rms_A-B: dots whose true height is "
          f"in [A, B)); low: true height below {low:g} mm ({a.profile}), missed = not reported, false = reported "
          "but not below; cpu_s: process CPU time of inspect_lit (4-light rows: with check_elevation); "
          "elevation_est_deg: the offset check_elevation measured (the right correction is minus the error)")
    print(df.to_string(index=False, float_format=lambda v: f"{v:.4f}"))


if __name__ == "__main__":
    main()
