"""Where a random capture's pitch error comes from (issue #15): an error budget per scene.

    python benchmarks/pitch_budget.py [--seeds 1-40] [--jobs 2] [--csv out.csv]

Each of capture_random's scenes (tuning seeds only: below 1000) is rendered twice from the same
seed: as drawn, and without the sensor's noise and JPEG (``noise=0, jpeg=None``: the same paper,
dots, light, optics blur and geometry; the noise is the renderer's last draw). Both are inspected
and scored as capture_random does. Every pitch measured in both (keyed by the true dots it joins)
gives its signed error against the truth, split into

  noise      the error as drawn less the error without noise (the sensor's noise and JPEG)
  clean      the error without noise: the estimator's bias (light, size, neighbours), the
             rectification and the lattice's assignment
  optics     the true dot centres' camera pixels mapped to the plane by the tool's own camera
             model (pixel_to_plane): the rectification's part of `clean` (flat sheets only)
  kind bias  the mean of `clean` per pitch kind and dot pair (dots 1-4, 2-5, ...; cells; lines):
             a pitch of one kind that reads long or short everywhere (neighbour lobes, the
             dot's position in its cell)

and the noise part is set against its Cramer-Rao bound: per dot, the Fisher information of a
shift of the dot's clean image (its gradient, within 1.25 mm of the centre) under the noise
measured on that scene (the drawn image less the clean one, per pixel: sensor noise with JPEG's
loss); a pitch's bound adds its two dots' along the pitch. The noise part's rms over the bound's
is the estimator's efficiency loss (1: the estimator is as good as any unbiased one can be).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from capture_random import BAR, map_jobs, parse_seeds, random_condition, truth_index_of  # noqa: E402

from braillecheck import scenes as SC  # noqa: E402

WINDOW_MM = 1.25  # the Fisher information is summed within this distance of a dot's centre


def _pitch_errors(scene, res) -> dict:
    """{(kind, dot_a, dot_b, truth index a, truth index b): signed error mm} of the pitches joining matched dots."""
    t, tid = truth_index_of(scene, res)
    txy = t[["x_mm", "y_mm"]].to_numpy()
    m = res.measurements
    m = m[m["kind"].isin(SC.PITCH_KINDS)]
    out = {}
    for k, da, db, a, b, v in zip(m["kind"], m["dot_a"], m["dot_b"], m["id_a"], m["id_b"], m["value_mm"]):
        if a in tid and b in tid:
            ja, jb = tid[a], tid[b]
            out[(k, int(da), int(db), ja, jb)] = float(v - np.hypot(*(txy[ja] - txy[jb])))
    return out


def _fisher_sd_mm(scene, clean_img, noise_var, dots) -> np.ndarray:
    """(N, 2, 2) each true dot's Cramer-Rao covariance of its centre (sheet-frame mm, via the local
    pixel Jacobian), from the clean image's gradient and the per-pixel noise variance."""
    img = clean_img.astype(np.float64) / 255.0
    gy, gx = np.gradient(img)
    H, W = img.shape
    out = np.full((len(dots), 2, 2), np.nan)
    for n, d in enumerate(dots):
        if not d.get("in_frame"):
            continue
        s = d["scale_px_per_mm"]
        rp = WINDOW_MM * s
        x0, x1 = int(max(0, d["x_px"] - rp)), int(min(W, d["x_px"] + rp + 2))
        y0, y1 = int(max(0, d["y_px"] - rp)), int(min(H, d["y_px"] + rp + 2))
        yy, xx = np.mgrid[y0:y1, x0:x1]
        disc = (xx - d["x_px"]) ** 2 + (yy - d["y_px"]) ** 2 <= rp * rp
        a, b = gx[y0:y1, x0:x1][disc], gy[y0:y1, x0:x1][disc]
        F = np.array([[a @ a, a @ b], [a @ b, b @ b]]) / noise_var  # per px^2 of shift
        try:
            out[n] = np.linalg.inv(F) / (s * s)  # px^2 -> mm^2 (the local scale; shape-preserving enough here)
        except np.linalg.LinAlgError:
            pass
    return out


def budget_one(seed: int) -> dict:
    cond = random_condition(seed)
    c0 = time.process_time()
    scene = SC.render_condition(cond, seed=seed)
    clean = SC.render_condition(cond.replace(noise=0.0, jpeg=None), seed=seed)
    row = dict(seed=seed, px_per_mm=scene.truth["px_per_mm"], noise=cond.noise, jpeg=cond.jpeg or 0,
               el=cond.light_elevation_deg, face="interpoint" if cond.interpoint else cond.face,
               defocus=cond.defocus_mm, motion=cond.motion_mm, curl=cond.curl_radius_mm or 0)
    try:
        res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
        res0 = SC.inspector_for(clean).inspect(clean.image, name="sheet")
    except Exception as exc:  # a refusal or a crash: no budget
        row.update(outcome=type(exc).__name__)
        return row
    ev, ev0 = SC.evaluate(scene, res), SC.evaluate(clean, res0)
    rms = lambda r: float(np.sqrt(np.mean(np.square(r)))) if len(r) else float("nan")  # noqa: E731
    row.update(outcome="ok", recall=ev["recall"], precision=ev["precision"], rms_mm=rms(ev["resid"]),
               p95_mm=float(np.percentile(ev["pitch_err"], 95)) if ev["pitch_err"] else float("nan"),
               clean_rms_mm=rms(ev0["resid"]),
               clean_p95_mm=float(np.percentile(ev0["pitch_err"], 95)) if ev0["pitch_err"] else float("nan"))
    row["meets"] = bool(ev["recall"] >= BAR["recall"] and ev["precision"] >= BAR["precision"]
                        and row["rms_mm"] <= BAR["rms_mm"] and row["p95_mm"] <= BAR["pitch_p95_mm"])
    full, zero = _pitch_errors(scene, res), _pitch_errors(clean, res0)
    keys = sorted(set(full) & set(zero))
    row["pitches"], row["pitches_only_one"] = len(keys), len(set(full) ^ set(zero))
    e = np.array([full[k] for k in keys])
    e0 = np.array([zero[k] for k in keys])
    en = e - e0
    p95 = lambda x: float(np.percentile(np.abs(x), 95)) if len(x) else float("nan")  # noqa: E731
    row.update(both_p95=p95(e), clean_part_p95=p95(e0), noise_part_p95=p95(en),
               ms_full=float(np.mean(e**2)), ms_clean=float(np.mean(e0**2)), ms_noise=float(np.mean(en**2)))
    # the kind bias: the mean clean error per kind and dot pair
    groups = {}
    for n, k in enumerate(keys):
        groups.setdefault(k[:3], []).append(n)
    kind_mean = np.zeros(len(keys))
    for idx in groups.values():
        kind_mean[idx] = float(np.mean(e0[idx])) if len(idx) >= 5 else 0.0
    row["kind_bias_rms"] = float(np.sqrt(np.mean(kind_mean**2)))
    row["p95_without_kind_bias"] = p95(e - kind_mean)
    row["worst_kind_bias"] = max(((float(np.mean(e0[i])), g) for g, i in groups.items() if len(i) >= 5),
                                 key=lambda t: abs(t[0]), default=(float("nan"), ()))
    # optics: the true centres' pixels through the tool's camera model
    tdots = scene.truth["dots"]
    if cond.curl_radius_mm is None and res.rectifier.camera is not None:
        P = res.rectifier.camera.pixel_to_plane(np.array([[d["x_px"], d["y_px"]] for d in tdots]))
        txy = np.array([[d["x_mm"], d["y_mm"]] for d in tdots])
        eo = np.array([np.hypot(*(P[a] - P[b])) - np.hypot(*(txy[a] - txy[b])) for _, _, _, a, b in keys])
        row["optics_p95"] = p95(eo)
    else:
        row["optics_p95"] = float("nan")
    # the noise part against its Cramer-Rao bound
    diff = scene.image.astype(np.float64) - clean.image.astype(np.float64)
    paper = clean.paper_mask if clean.paper_mask is not None else np.ones(diff.shape, bool)
    noise_var = float(np.var(diff[paper])) / 255.0**2
    row["noise_sd_grey"] = math.sqrt(noise_var) * 255
    cov = _fisher_sd_mm(clean, clean.image, noise_var, tdots)
    pxy = np.array([[d["x_px"], d["y_px"]] for d in tdots])
    crb = []
    for _, _, _, a, b in keys:  # along the pitch, as the camera sees it (the local scale taken as isotropic)
        u = (pxy[b] - pxy[a]) / np.hypot(*(pxy[b] - pxy[a]))
        crb.append(float(u @ (cov[a] + cov[b]) @ u))
    crb = np.array(crb)
    fin = np.isfinite(crb)
    row["crb_rms"] = float(np.sqrt(np.mean(crb[fin]))) if fin.any() else float("nan")
    row["noise_part_rms"] = float(np.sqrt(np.mean(en[fin] ** 2))) if fin.any() else float("nan")
    row["efficiency"] = row["crb_rms"] / row["noise_part_rms"] if row["noise_part_rms"] > 0 else float("nan")
    # the clean error by the dots' kind: bumps / pits, and the lean info
    row["lean"] = str(res.summary.get("detection", {}).get("centre_lean", ""))[:60]
    row["cpu_s"] = time.process_time() - c0
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1-40")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--csv", default=None)
    a = ap.parse_args(argv)
    seeds = parse_seeds(a.seeds)
    if any(s >= 1000 for s in seeds):
        print("pitch_budget: seeds 1000 and up are held out (capture_random's report); tune below 1000",
              file=sys.stderr)
        return 2
    rows = map_jobs(budget_one, seeds, a.jobs)
    f = lambda v: "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.3f}"  # noqa: E731
    print("| seed | px/mm | noise | jpeg | el | face | meets | rms | p95 | clean p95 | noise-part p95 | optics p95 | "
          "kind-bias rms | p95 w/o kind bias | noise ms share | CRB rms | noise-part rms | CRB/noise |")
    print("|" + "---|" * 18)
    for r in rows:
        if r.get("outcome") != "ok":
            print(f"| {r['seed']} | {r['px_per_mm']:.1f} | {r['noise']} | {r['jpeg']} | {r['el']} | {r['face']} | "
                  f"{r.get('outcome')} |" + " |" * 11)
            continue
        share = r["ms_noise"] / r["ms_full"] if r["ms_full"] > 0 else float("nan")
        print(f"| {r['seed']} | {r['px_per_mm']:.1f} | {r['noise']} | {r['jpeg']} | {r['el']} | {r['face']} | "
              f"{'yes' if r['meets'] else 'no'} | {f(r['rms_mm'])} | {f(r['p95_mm'])} | {f(r['clean_p95_mm'])} | "
              f"{f(r['noise_part_p95'])} | {f(r['optics_p95'])} | {f(r['kind_bias_rms'])} | "
              f"{f(r['p95_without_kind_bias'])} | {100 * share:.0f} % | {f(r['crb_rms'])} | "
              f"{f(r['noise_part_rms'])} | {f(r['efficiency'])} |")
    ok = [r for r in rows if r.get("outcome") == "ok"]
    bad = [r for r in ok if not r["meets"] and r["p95_mm"] > BAR["pitch_p95_mm"] - 0.002]
    for name, sel in (("all read", ok), ("p95 > 0.018 and failing", bad)):
        if not sel:
            continue
        def med(k, sel=sel):
            v = [r[k] for r in sel if np.isfinite(r[k])]
            return float(np.median(v)) if v else float("nan")

        print(f"\n{name} ({len(sel)} scenes), medians: p95 {med('p95_mm'):.4f}, clean p95 {med('clean_p95_mm'):.4f}, "
              f"noise-part p95 {med('noise_part_p95'):.4f}, optics p95 {med('optics_p95'):.4f}, "
              f"kind-bias rms {med('kind_bias_rms'):.4f}, noise share of the mean square "
              f"{100 * float(np.median([r['ms_noise'] / r['ms_full'] for r in sel])):.0f} %, "
              f"CRB/noise-part rms {med('efficiency'):.2f}")
    if a.csv:
        with open(a.csv, "w", newline="") as fh:
            cols = sorted({k for r in rows for k in r})
            w = csv.DictWriter(fh, fieldnames=cols)
            w.writeheader()
            for r in rows:
                w.writerow(r)
    return 0


if __name__ == "__main__":
    sys.exit(main())
