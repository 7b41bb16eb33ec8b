"""Monte Carlo check of the stated expanded uncertainty (k = 2): does the 95 % interval
hold the truth about 95 % of the time? And the method terms it states, measured.

    python benchmarks/bench_uncertainty.py [--scans 6] [--scan-seed0 1000] [--pos-jitter 0.05]
        [--dia-jitter 0.15] [--trials 2] [--real PAGE.jpg]

1. Scanner sheets with printer jitter (`synth.render_scanner_sheet`, 200 dpi, light from the
   top, every dot moved by N(0, pos-jitter) mm per axis and its diameter by N(0, dia-jitter / 2)):
   every measurement against the rendered truth, per kind; every dot's centre error per axis
   (less the sheet's median offset, which moves the lattice with the dots and no pitch or
   position sees) against its stated centre sigma, across and along the light; and the method
   terms: the centre error beyond the stated noise part (`CENTRE_METHOD_MM`), its slope along
   the light on the dot's diameter (`CENTRE_DIAMETER_SLOPE`), the diameter error beyond its
   noise part (`DIAMETER_METHOD_MM`).
2. Camera scenes (`synth.generate`, bench and wide cameras alternating, calibrated every
   trial): coverage with the calibration's covariance in, and the calibration part alone
   (true pixels through the estimated camera against 2 u_cal). Measurements within a trial
   share one calibration, so its coverage's effective sample size is nearer the number of
   trials than of pairs.
3. A real page (`--real`, e.g. DSBI's SYF+4.jpg at 200 dpi, light from the top): the status
   counts per kind and the median U.
4. The capture matrix's hot spot (`--hotspot-seeds 1,2,...`; tuned on 1-20, 101, 102): every dot's
   diameter against the rendered truth, for the dots whose highlights clip on nearly white paper
   (`clipped_share` at least `dots.clipped.CLIPPED_SHARE_MIN`) and the others: the error's mean,
   sd, rms, 99th percentile and largest, the median U, and the coverage |error| <= U.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from braillecheck import synth as S
from braillecheck import uncertainty as U
from braillecheck.calibration import calibrate
from braillecheck.options import DotOptions
from braillecheck.pipeline import Inspector
from braillecheck.uncertainty import K_COVERAGE, calibration_std_mm, sample_cameras

PAIRS = ("dot_horizontal", "dot_vertical", "cell", "line")
TEXT = "the quick brown fox\njumps over the lazy dog\nbraille check 0123\nsphinx of black quartz"


def scan_trial(root: Path, seed: int, pos_jitter_mm: float, dia_jitter_mm: float):
    """One jittered scanner sheet: (measurements against truth, per-dot centre errors)."""
    from scipy.spatial import cKDTree

    spec = S.SheetSpec(pages_text=TEXT, light="top", position_jitter_mm=pos_jitter_mm,
                       diameter_jitter_mm=dia_jitter_mm)
    info = S.render_scanner_sheet(root, "scan", spec, dpi=200.0, seed=seed, ss=2)
    res = Inspector(dpi=200.0).inspect(root / info["file"])
    td = pd.DataFrame(info["dots"])
    f = res.all_dots[res.all_dots["side"] == "recto"]
    dist, idx = cKDTree(td[["plane_x_mm", "plane_y_mm"]].to_numpy()).query(f[["plane_x_mm", "plane_y_mm"]].to_numpy())
    good = dist < 0.5
    f, idx = f[good], idx[good]
    lu = np.asarray(res.summary["detection"]["light_vector"], float)
    across = np.array([-lu[1], lu[0]])
    err = f[["plane_x_mm", "plane_y_mm"]].to_numpy() - td[["plane_x_mm", "plane_y_mm"]].to_numpy()[idx]
    err -= np.median(err, axis=0)
    total = f[["centre_var_x_mm2", "centre_cov_xy_mm2", "centre_cov_xy_mm2", "centre_var_y_mm2"]].to_numpy()
    total = total.reshape(-1, 2, 2)
    meth = U.centre_method_cov(f, lu)[:, [0, 2, 2, 1]].reshape(-1, 2, 2)
    dia = f["diameter_mm"].to_numpy()
    cen = pd.DataFrame({
        "err_along": err @ lu, "err_across": err @ across,
        "s_along": np.sqrt(np.einsum("i,nij,j->n", lu, total, lu)),
        "s_across": np.sqrt(np.einsum("i,nij,j->n", across, total, across)),
        "n_along": np.sqrt(np.einsum("i,nij,j->n", lu, total - meth, lu)),
        "n_across": np.sqrt(np.einsum("i,nij,j->n", across, total - meth, across)),
        "dia_excess": dia - np.nanmedian(dia)})
    d = res.dots
    dist, idx = cKDTree(td[["x_px", "y_px"]].to_numpy()).query(d[["x_px", "y_px"]].to_numpy())
    tmap, okm = dict(zip(d["dot_id"], idx)), dict(zip(d["dot_id"], dist < 2.0))
    m = res.measurements
    m = m[m["kind"].isin(PAIRS + ("dot_diameter",))].copy()
    m = m[[okm.get(a, False) and okm.get(b, False) for a, b in zip(m["id_a"], m["id_b"])]]
    ta, tb = np.array([tmap[a] for a in m["id_a"]]), np.array([tmap[b] for b in m["id_b"]])
    txy = td[["plane_x_mm", "plane_y_mm"]].to_numpy()
    m["true_mm"] = np.where(m["kind"] == "dot_diameter", td["diameter_mm"].to_numpy()[ta],
                            np.linalg.norm(txy[ta] - txy[tb], axis=1))
    m["err_mm"] = m["value_mm"] - m["true_mm"]
    m["covered"] = np.abs(m["err_mm"]) <= m["uncertainty_mm"]
    return m, cen


def coverage_table(m: pd.DataFrame, title: str):
    print(f"\n## {title}\n")
    print("| kind | n | error mean mm | error std mm | mean U mm | coverage |")
    print("|---|---|---|---|---|---|")
    for kind, g in m.groupby("kind", sort=False):
        print(f"| {kind} | {len(g)} | {g['err_mm'].mean():+.4f} | {g['err_mm'].std():.4f} | "
              f"{g['uncertainty_mm'].mean():.4f} | {g['covered'].mean() * 100:.1f} % |")
    pm = m[m["kind"].isin(PAIRS)]
    print(f"| all pitches | {len(pm)} | {pm['err_mm'].mean():+.4f} | {pm['err_mm'].std():.4f} | "
          f"{pm['uncertainty_mm'].mean():.4f} | {pm['covered'].mean() * 100:.1f} % |")


def scans(n: int, pos_jitter_mm: float, dia_jitter_mm: float, seed0: int = 1000):
    ms, cs = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(n):
            m, c = scan_trial(Path(tmp) / f"s{i}", seed0 + i, pos_jitter_mm, dia_jitter_mm)
            ms.append(m)
            cs.append(c)
    m, c = pd.concat(ms), pd.concat(cs)
    coverage_table(m, f"Scanner sheets with printer jitter ({n} sheets, 200 dpi, position N(0, {pos_jitter_mm}) mm "
                      f"per axis, diameter N(0, {dia_jitter_mm / 2}) mm)")
    print("\n| dot centre, per axis | n | error rms mm | stated sigma rms mm | noise part rms mm | "
          "error / sigma std | within 2 sigma |")
    print("|---|---|---|---|---|---|---|")
    for ax in ("across", "along"):
        e, s, nz = c[f"err_{ax}"], c[f"s_{ax}"], c[f"n_{ax}"]
        print(f"| {ax} the light | {len(c)} | {np.sqrt((e ** 2).mean()):.4f} | {np.sqrt((s ** 2).mean()):.4f} | "
              f"{np.sqrt((nz ** 2).mean()):.4f} | {(e / s).std():.2f} | {(np.abs(e) <= 2 * s).mean() * 100:.1f} % |")
    # the method terms, measured: what the error holds beyond the stated noise part
    ok = np.isfinite(c["dia_excess"])
    slope = float(np.polyfit(c.loc[ok, "dia_excess"], c.loc[ok, "err_along"], 1)[0])
    rest = c.loc[ok, "err_along"] - slope * c.loc[ok, "dia_excess"]
    beyond = {ax: np.sqrt(max(0.0, (v ** 2).mean() - (c.loc[ok, f"n_{ax}"] ** 2).mean()))
              for ax, v in (("across", c.loc[ok, "err_across"]), ("along", rest))}
    dm = m[m["kind"] == "dot_diameter"]
    u_noise2 = (dm["uncertainty_mm"] / K_COVERAGE) ** 2 - U.DIAMETER_METHOD_MM ** 2
    dia_beyond = np.sqrt(max(0.0, (dm["err_mm"] ** 2).mean() - u_noise2.mean()))
    print(f"\nmethod terms measured: centre beyond noise {beyond['across']:.4f} mm across the light, "
          f"{beyond['along']:.4f} mm along it after a slope of {slope:.3f} mm per mm of diameter over the median "
          f"(stated: CENTRE_METHOD_MM = {U.CENTRE_METHOD_MM}, CENTRE_DIAMETER_SLOPE = {U.CENTRE_DIAMETER_SLOPE}); "
          f"diameter beyond noise {dia_beyond:.4f} mm, mean error {dm['err_mm'].mean():+.4f} mm "
          f"(stated: DIAMETER_METHOD_MM = {U.DIAMETER_METHOD_MM})")


def real_page(path: Path):
    res = Inspector(dpi=200.0, dot_options=DotOptions(light="top")).inspect(path)
    m = res.measurements
    print(f"\n## {path.name} (200 dpi, light from the top): status per kind\n")
    t = pd.crosstab(m["kind"], m["status"]).reindex(columns=["ok", "uncertain", "violation"], fill_value=0)
    med = m.groupby("kind")["uncertainty_mm"].median()
    print("| kind | ok | uncertain | violation | median U mm |")
    print("|---|---|---|---|---|")
    for kind, r in t.iterrows():
        print(f"| {kind} | {r['ok']} | {r['uncertain']} | {r['violation']} | {med[kind]:.3f} |")
    c = m["status"].value_counts()
    print(f"| all | {c.get('ok', 0)} | {c.get('uncertain', 0)} | {c.get('violation', 0)} | |")
    f = res.all_dots[res.all_dots["side"] == "recto"]
    noise = np.sqrt(f["centre_noise_var_mm2"]).median()
    print(f"\ncentre sigma per axis, median: noise part {noise:.4f} mm, all (noise and method) "
          f"{np.sqrt((f['centre_var_x_mm2'] + f['centre_var_y_mm2']) / 2).median():.4f} mm")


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


def hotspot(seeds) -> None:
    """Section 4: diameters of the clipped and the other dots of the matrix's hotspot condition."""

    from braillecheck import scenes as SC
    from braillecheck.dots.clipped import CLIPPED_SHARE_MIN

    rows = []
    for seed in seeds:
        scene = SC.render_condition(SC.condition_by_name("hotspot"), seed=seed)
        res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
        d, t, pairs, share = SC.matched_with_clipping(scene, res)
        m = res.measurements
        U = m[m["kind"] == "dot_diameter"].set_index("id_a")["uncertainty_mm"]
        for i, j in pairs:
            if np.isfinite(d.loc[i, "diameter_mm"]):
                rows.append(dict(seed=seed, clipped=share[i] >= CLIPPED_SHARE_MIN,
                                 err=d.loc[i, "diameter_mm"] - t.loc[j, "diameter_mm"], U=U[d.loc[i, "dot_id"]]))
        print(f"hotspot seed {seed}: {len(res.violations)} violations, "
              f"{res.summary['detection'].get('clipped', {}).get('clipped_dots', 0)} clipped dots", flush=True)
    r = pd.DataFrame(rows)
    print(f"\n### Hot spot, seeds {','.join(map(str, seeds))}: diameter (measured - true), mm\n")
    print("| dots | n | mean | sd | rms | p99 | max | median U | coverage |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, g in (("clipped", r[r["clipped"]]), ("not clipped", r[~r["clipped"]])):
        e = g["err"].to_numpy()
        print(f"| {name} | {len(g)} | {e.mean():+.4f} | {e.std():.4f} | {np.sqrt((e ** 2).mean()):.4f} | "
              f"{np.percentile(e, 99):+.4f} | {e.max():+.4f} | {g['U'].median():.4f} | "
              f"{(np.abs(e) <= g['U']).mean() * 100:.1f} % |")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scans", type=int, default=6)
    ap.add_argument("--pos-jitter", type=float, default=0.05)
    ap.add_argument("--dia-jitter", type=float, default=0.15)
    ap.add_argument("--real", type=Path, default=None)
    ap.add_argument("--trials", type=int, default=2)
    ap.add_argument("--views", type=int, default=12)
    ap.add_argument("--ss", type=int, default=2)
    ap.add_argument("--seed0", type=int, default=500, help="the camera trials' first seed")
    ap.add_argument("--scan-seed0", type=int, default=1000,
                    help="the scanner sheets' first seed (the method terms are tuned on 900-902, checked on 1000-)")
    ap.add_argument("--hotspot-seeds", default="", help="section 4: the matrix's hotspot on these seeds (e.g. 1,2,3)")
    a = ap.parse_args()
    t0 = time.process_time()
    if a.hotspot_seeds:
        hotspot([int(x) for x in a.hotspot_seeds.split(",") if x.strip()])
    if a.scans:
        scans(a.scans, a.pos_jitter, a.dia_jitter, a.scan_seed0)
    if a.real is not None:
        real_page(a.real)
    if not a.trials:
        print(f"\nCPU time {time.process_time() - t0:.0f} s")
        return
    alls, cals = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(a.trials):
            preset = ("bench", "wide")[i % 2]
            m, p = trial(Path(tmp) / f"t{i}", a.seed0 + i, preset, a.views, a.ss)
            m["trial"], p["trial"] = i, i
            alls.append(m)
            cals.append(p)
            print(f"camera trial {i} ({preset}): coverage {m['covered'].mean() * 100:.1f} % of {len(m)}, "
                  f"calibration part "
                  f"{p['cal_covered'].mean() * 100:.1f} %", flush=True)
    m = pd.concat(alls)
    p = pd.concat(cals)
    coverage_table(m, f"Camera scenes, {a.trials} trials (bench and wide cameras), calibration covariance in")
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
