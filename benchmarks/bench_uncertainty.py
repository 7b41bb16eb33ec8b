"""Monte Carlo check of the stated expanded uncertainty (k = 2): does the 95 % interval
hold the truth about 95 % of the time?

    python benchmarks/bench_uncertainty.py [--trials 12] [--ss 2] [--views 12]

Every trial renders a new scene with `synth` (new seed: new calibration views, reference
view, sheet and noise; the bench and wide cameras alternate), calibrates it, inspects the
sheet and compares every measurement with the truth:

* all: |value - true value| <= uncertainty_mm, per kind (pitches against the true
  centre-to-centre distance on the plane, diameters against the true base diameter);
* calibration part alone: the true pixel positions of the dots mapped through the
  estimated camera, pitch errors against 2 x the calibration's own standard uncertainty
  (sampled from its covariance). This isolates the covariance propagation, which is
  small next to the centre noise on these scenes.

Measurements within a trial share one calibration, so the calibration coverage's
effective sample size is closer to the number of trials than to the number of pairs.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from braillecheck import synth as S
from braillecheck.calibration import calibrate
from braillecheck.pipeline import Inspector
from braillecheck.uncertainty import K_COVERAGE, calibration_std_mm, sample_cameras

PAIRS = ("dot_horizontal", "dot_vertical", "cell", "line")


def trial(root: Path, seed: int, preset: str, n_views: int, ss: int):
    truth = S.generate(root, seed=seed, preset=preset, n_views=n_views, ss=ss)
    r = calibrate([root / "views"], (9, 6), 12.0, reference=root / "reference.png")
    res = Inspector(calibration=r.camera).inspect(root / truth["sheets"][0]["file"])
    from scipy.spatial import cKDTree

    td = pd.DataFrame(truth["sheets"][0]["dots"])
    td = td[td["side"] == "recto"].reset_index(drop=True)
    dist, idx = cKDTree(td[["x_px", "y_px"]].to_numpy()).query(res.dots[["x_px", "y_px"]].to_numpy())
    tmap = dict(zip(res.dots["dot_id"], idx))
    ok_match = dict(zip(res.dots["dot_id"], dist < 5.0))
    txy = td[["plane_x_mm", "plane_y_mm"]].to_numpy()
    m = res.measurements
    m = m[m["kind"].isin(PAIRS + ("dot_diameter",))].copy()
    m = m[[ok_match.get(a, False) and ok_match.get(b, False) for a, b in zip(m["id_a"], m["id_b"])]]
    ta = np.array([tmap[a] for a in m["id_a"]])
    tb = np.array([tmap[b] for b in m["id_b"]])
    true = np.where(m["kind"] == "dot_diameter", td["diameter_mm"].to_numpy()[ta],
                    np.linalg.norm(txy[ta] - txy[tb], axis=1))
    m["true_mm"] = true
    m["err_mm"] = m["value_mm"] - true
    m["covered"] = np.abs(m["err_mm"]) <= m["uncertainty_mm"]
    # calibration part alone: true pixels through the estimated camera
    cam = r.camera
    pairs = m[m["kind"].isin(PAIRS)].copy()
    tdots = pd.DataFrame({"dot_id": np.arange(len(td)), "x_px": td["x_px"], "y_px": td["y_px"]})
    pairs["id_a"], pairs["id_b"] = ta[m["kind"].isin(PAIRS).to_numpy()], tb[m["kind"].isin(PAIRS).to_numpy()]
    est = cam.pixel_to_plane(tdots[["x_px", "y_px"]].to_numpy())
    cal_err = np.linalg.norm(est[pairs["id_b"]] - est[pairs["id_a"]], axis=1) - pairs["true_mm"].to_numpy()
    u_cal = calibration_std_mm(pairs, tdots, sample_cameras(cam, 200, seed))
    pairs["cal_err_mm"] = cal_err
    pairs["cal_U_mm"] = K_COVERAGE * u_cal
    pairs["cal_covered"] = np.abs(cal_err) <= K_COVERAGE * u_cal
    return m, pairs


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=12)
    ap.add_argument("--views", type=int, default=12)
    ap.add_argument("--ss", type=int, default=2)
    ap.add_argument("--seed0", type=int, default=500)
    a = ap.parse_args()
    t0 = time.process_time()
    alls, cals = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(a.trials):
            preset = ("bench", "wide")[i % 2]
            m, p = trial(Path(tmp) / f"t{i}", a.seed0 + i, preset, a.views, a.ss)
            m["trial"], p["trial"] = i, i
            alls.append(m)
            cals.append(p)
            print(f"trial {i} ({preset}): coverage {m['covered'].mean() * 100:.1f} % of {len(m)}, calibration part "
                  f"{p['cal_covered'].mean() * 100:.1f} %", flush=True)
    m = pd.concat(alls)
    p = pd.concat(cals)
    print(f"\n## Coverage of the stated 95 % interval (k = 2), {a.trials} trials (bench and wide cameras)\n")
    print("| kind | n | error mean mm | error std mm | mean U mm | coverage |")
    print("|---|---|---|---|---|---|")
    for kind, g in m.groupby("kind", sort=False):
        print(f"| {kind} | {len(g)} | {g['err_mm'].mean():+.4f} | {g['err_mm'].std():.4f} | "
              f"{g['uncertainty_mm'].mean():.4f} | {g['covered'].mean() * 100:.1f} % |")
    pm = m[m["kind"].isin(PAIRS)]
    print(f"| all pitches | {len(pm)} | {pm['err_mm'].mean():+.4f} | {pm['err_mm'].std():.4f} | "
          f"{pm['uncertainty_mm'].mean():.4f} | {pm['covered'].mean() * 100:.1f} % |")
    print(f"| everything | {len(m)} | | | | {m['covered'].mean() * 100:.1f} % |")
    per_trial = p.groupby("trial")["cal_covered"].mean()
    print(f"\ncalibration part alone (true pixels through the estimated camera): {p['cal_covered'].mean() * 100:.1f} % "
          f"of {len(p)} pitches within 2 u_cal; error rms {np.sqrt((p['cal_err_mm'] ** 2).mean()) * 1000:.2f} um, "
          f"mean 2 u_cal {p['cal_U_mm'].mean() * 1000:.2f} um; "
          f"per trial {', '.join(f'{v * 100:.0f}' for v in per_trial)} %")
    # normalised errors: a z-score's spread near 1 means the stated standard uncertainty is right
    z = p["cal_err_mm"] / (p["cal_U_mm"] / K_COVERAGE)
    print(f"calibration part, error / u_cal: std {z.std():.2f} (1.0 if the covariance is right)")
    print(f"\nCPU time {time.process_time() - t0:.0f} s")


if __name__ == "__main__":
    main()
