"""Random capture conditions (issue #15): scenes whose conditions are combined at random over the
issue's ranges, as real captures are, each with exact truth, inspected as a user would and scored.

    python benchmarks/capture_random.py [--seeds 1-40] [--jobs 2] [--csv out.csv] [--save DIR]
                                        [--only-failures] [--lighter-table] [--desks] [--low-light]

The capture matrix (capture_matrix.py) varies one condition at a time from a nominal scene; this
draws every parameter at once, from the scene's seed (the same seed gives the same condition and
the same image):

  frame 1600x1200 or 2400x1800; the paper's share of the frame 20-100 %; placed at the centre,
  touching the frame's corner, or cut by its right edge; sheet turned by up to 20 deg, or upside
  down; background dark, light, wood, cutting mat or a second sheet; light azimuth any,
  elevation 15-60 deg, ambient 0.2-0.4; a gradient up to 2:1, vignetting up to 0.5, a hot spot up
  to 0.4 of white; optics blur 0.45-0.8 px, defocus up to 0.2 mm, motion blur up to 0.3 mm;
  noise x1-x4; JPEG 70-95 or lossless; k1 -0.05 to -0.4; the table tilted up to 15 deg; paper
  tint white, cream, pink or grey, texture and fibres; the front or the back face of a one-sided
  sheet, or interpoint; a gentle page curl (radius >= 200 mm) on some.

Every scene is calibrated (the true camera, as a perfect calibration gives) and clean (no
violation expected). Scoring and matching are scenes.evaluate's, as in the matrix. A scene
passes #15's bar when it is read (not refused) with recall and precision >= 99.5 %, rms <=
0.015 mm, pitch p95 <= 0.02 mm and 0 violations. A failed scene is classed:

  refused   the tool said it cannot (BrailleCheckError), with its message: an honest failure
  error     a crash (any other exception)
  missed    read, but recall < 99.5 % (dots silently not reported)
  false     read, but precision < 99.5 % (detections placed that are no true dot)
  inexact   read, but rms > 0.015 mm or pitch p95 > 0.02 mm
  violations  read, but violations reported on the clean sheet

and the tail of the output shows, per condition parameter, the failure rate by the parameter's
value (binned): which parameters the failures share.

Seeds: tune on 1-999; seeds 1000 and up are held out for the coordinator.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

from braillecheck import scenes as SC
from braillecheck.errors import BrailleCheckError

BAR = dict(recall=0.995, precision=0.995, rms_mm=0.015, pitch_p95_mm=0.02)


def random_condition(seed: int) -> SC.Condition:
    """A capture condition with every parameter drawn at random over #15's ranges, from `seed`."""
    rng = np.random.default_rng([15, seed])
    u = rng.uniform
    big = rng.random() < 0.5
    W, H = (2400, 1800) if big else (1600, 1200)
    share = round(float(np.clip(u(0.2, 1.15), 0.2, 1.0)), 3)  # about 1 in 5 covers the frame
    place = str(rng.choice(["centre", "corner", "cut"], p=[0.5, 0.25, 0.25])) if share < 0.9 else "centre"
    rot = float(u(-20, 20)) + (180.0 if rng.random() < 0.2 else 0.0)
    tilt_mag, tilt_dir = float(u(0, 15)), float(u(0, 2 * math.pi))
    face, interpoint = "front", False
    r = rng.random()
    if r < 0.2:
        face = "back"  # a one-sided sheet photographed from its back: pits only
    elif r < 0.35:
        interpoint = True
    elif r < 0.4:
        face, interpoint = "back", True
    return SC.Condition(
        name=f"random_{seed}",
        width_px=W, height_px=H, share=share, place=place, rotation_deg=round(rot, 2),
        tilt_deg=(round(tilt_mag * math.cos(tilt_dir), 2), round(tilt_mag * math.sin(tilt_dir), 2)),
        k1=round(float(u(-0.4, -0.05)), 3),
        background=str(rng.choice(SC.BACKGROUNDS)),
        light_azimuth_deg=round(float(u(0, 360)), 1),
        light_elevation_deg=round(float(u(15, 60)), 1),
        ambient=round(float(u(0.2, 0.4)), 2),
        gradient=round(float(u(1.0, 2.0)), 2) if rng.random() < 0.6 else 1.0,
        vignetting=round(float(u(0.0, 0.5)), 2),
        hotspot=round(float(u(0.1, 0.4)), 2) if rng.random() < 0.3 else 0.0,
        blur_px=round(float(u(0.45, 0.8)), 2),
        defocus_mm=round(float(u(0.05, 0.2)), 3) if rng.random() < 0.3 else 0.0,
        motion_mm=round(float(u(0.05, 0.3)), 3) if rng.random() < 0.3 else 0.0,
        noise=round(float(u(1.0, 4.0)), 2),
        jpeg=int(rng.integers(70, 96)) if rng.random() < 0.7 else None,
        tint=str(rng.choice(list(SC.TINTS))),
        fibres=round(float(u(0.02, 0.06)), 3) if rng.random() < 0.4 else 0.0,
        texture=round(float(u(0.01, 0.04)), 3),
        face=face, interpoint=interpoint,
        curl_radius_mm=round(float(u(200, 600)), 0) if rng.random() < 0.15 else None,
    )


def lighter_table_condition(seed: int) -> SC.Condition:
    """capture_random's draw for `seed` on a table lighter than the paper (``--lighter-table``).

    The sheet is not always the brightest thing in view: cream, pink or grey paper on a white desk
    (scenes.LIGHTER_BACKGROUNDS), or grey paper on the light table (0.8 against grey's 0.68). The
    paper's share (20-90 %) and placement (centre, corner, cut by the frame's edge) are drawn
    afresh, every other parameter as :func:`random_condition` draws it for the seed.
    """
    rng = np.random.default_rng([15, 2, seed])
    tint = str(rng.choice(["grey", "cream", "pink"]))
    background = "light" if tint == "grey" and rng.random() < 0.3 else "white"
    share = round(float(rng.uniform(0.2, 0.9)), 3)
    place = str(rng.choice(["centre", "corner", "cut"], p=[0.4, 0.3, 0.3]))
    return random_condition(seed).replace(name=f"lighter_{seed}", tint=tint, background=background, share=share,
                                          place=place)


#: the paper colours and desks of :func:`desk_condition`
DESK_TINTS = ("white", "cream", "pink", "ivory", "grey", "blue")
DESK_KINDS = ("white", "beige", "wood", "dark", "light", "mat", "sheet", "clipboard")


def desk_condition(seed: int) -> SC.Condition:
    """capture_random's draw for `seed` photographed in colour on the desks users have (``--desks``).

    Paper white, cream, pink, ivory, grey or light blue on a white or beige desk, wood, a dark or a light
    table, a green cutting mat, a second sheet or a brown clipboard (every pair: also paper as bright as the
    desk, told apart by colour alone, or not at all in grey); the light falls off across the desk by up to
    2.5:1 (the gradient runs over the table too) on two in three; the paper's share (20-90 %) and placement
    drawn afresh; every other parameter as :func:`random_condition` draws it for the seed (the same seeds
    there are unchanged).
    """
    rng = np.random.default_rng([15, 3, seed])
    tint = str(rng.choice(DESK_TINTS))
    background = str(rng.choice(DESK_KINDS))
    share = round(float(rng.uniform(0.2, 0.9)), 3)
    place = str(rng.choice(["centre", "corner", "cut"], p=[0.4, 0.3, 0.3]))
    gradient = round(float(rng.uniform(1.0, 2.5)), 2) if rng.random() < 2 / 3 else 1.0
    return random_condition(seed).replace(name=f"desk_{seed}", tint=tint, background=background, share=share,
                                          place=place, gradient=gradient, colour=True)


def low_light_condition(seed: int) -> SC.Condition:
    """capture_random's draw for `seed` under a light 5-20 deg above the paper (``--low-light``): below 15 deg a
    dot's shadow reaches the next dot (benchmarks/low_light.py). The elevation is drawn from its own stream, every
    other parameter as :func:`random_condition` draws it for the seed (the same seeds there are unchanged)."""
    el = round(float(np.random.default_rng([15, 4, seed]).uniform(5, 20)), 1)
    return random_condition(seed).replace(name=f"low_{seed}", light_elevation_deg=el)


def condition_of(seed: int, draw: str | bool = "") -> SC.Condition:
    """The condition of `seed` in the draw named `draw` ('' random, 'lighter' --lighter-table, 'desks' --desks,
    'low' --low-light; False and True, as run_one's third item was before --desks, are '' and 'lighter')."""
    draw = {False: "", True: "lighter"}.get(draw, draw) if isinstance(draw, bool) else draw
    return {"": random_condition, "lighter": lighter_table_condition, "desks": desk_condition,
            "low": low_light_condition}[draw](seed)


def classify(row: dict) -> list[str]:
    """Why a scene fails the bar (empty: it passes)."""
    if row["outcome"] != "ok":
        return [row["outcome"]]
    why = []
    if not row["recall"] >= BAR["recall"]:
        why.append("missed")
    if not row["precision"] >= BAR["precision"]:
        why.append("false")
    if not (row["rms_mm"] <= BAR["rms_mm"] and row["pitch_p95_mm"] <= BAR["pitch_p95_mm"]):
        why.append("inexact")
    if row["violations"] > 0:
        why.append("violations")
    return why


def parse_seeds(text: str) -> list[int]:
    """Seeds from ``1-40`` or ``3,7,9`` (ranges and single seeds, comma-separated); ValueError if malformed."""
    seeds = []
    for part in text.split(","):
        if "-" in part.strip()[1:]:
            lo, hi = part.split("-")
            seeds += list(range(int(lo), int(hi) + 1))
        elif part.strip():
            seeds.append(int(part))
    return seeds


def map_jobs(fn, tasks, jobs: int) -> list:
    """``[fn(t) for t in tasks]``, on `jobs` forked worker processes (one task at a time each) when `jobs` > 1."""
    if jobs > 1:
        from multiprocessing import get_context

        with get_context("fork").Pool(jobs) as pool:
            return pool.map(fn, tasks, chunksize=1)
    return [fn(t) for t in tasks]


def truth_index_of(scene, res):
    """(the scene's true dots as a DataFrame, {dot_id: its row there}) of the placed dots matched to a true
    dot of their side (within scenes.MATCH_MM)."""
    import pandas as pd

    t = pd.DataFrame(scene.truth["dots"])
    dots = res.dots if "side" in res.dots else res.dots.assign(side=res.summary.get("side", "recto"))
    placed = dots[dots["line"] >= 0]
    index_of = {}
    for side in ("recto", "verso"):
        ts, ds = t[t["side"] == side], placed[placed["side"] == side]
        if not len(ts) or not len(ds):
            continue
        ids, tix = ds["dot_id"].to_numpy(), ts.index.to_numpy()
        for i, j in SC._match(ds[["x_px", "y_px"]].to_numpy(), ts[["x_px", "y_px"]].to_numpy(),
                              SC.MATCH_MM * ts["scale_px_per_mm"].to_numpy()):
            index_of[int(ids[i])] = int(tix[j])
    return t, index_of


def pitch_coverage(scene, res) -> float:
    """The share of measured pitches (between two matched dots) whose error against the truth is
    within the uncertainty the tool states for it (``uncertainty_mm``, k = 2: about 95 % expected)."""
    t, index_of = truth_index_of(scene, res)
    txy = t[["x_mm", "y_mm"]].to_numpy()
    truth_of = {dot_id: txy[j] for dot_id, j in index_of.items()}
    m = res.measurements
    m = m[m["kind"].isin(SC.PITCH_KINDS)]
    within = [abs(v - float(np.hypot(*(truth_of[a] - truth_of[b])))) <= u
              for a, b, v, u in zip(m["id_a"], m["id_b"], m["value_mm"], m["uncertainty_mm"])
              if a in truth_of and b in truth_of]
    return float(np.mean(within)) if within else float("nan")


def run_one(args) -> dict:
    seed, save, draw = args
    cond = condition_of(seed, draw)
    c0 = time.process_time()
    scene = SC.render_condition(cond, seed=seed)
    render_s = time.process_time() - c0
    if save:
        import cv2

        Path(save).mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(Path(save) / f"{cond.name}.png"), scene.image)
    row = dict(seed=seed, px_per_mm=scene.truth["px_per_mm"], share=scene.truth["paper_share"], render_s=render_s,
               message="", recall=float("nan"), precision=float("nan"), rms_mm=float("nan"),
               pitch_p95_mm=float("nan"), pitch_u_mm=float("nan"), pitch_within_u=float("nan"), violations=0,
               stray=0, n_true=0, tp=0, n_det=0, viol_kinds="")
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
        ev = SC.evaluate(scene, res)
        res_mm = np.asarray(ev["resid"], float)
        pe = np.asarray(ev["pitch_err"], float)
        row.update(outcome="ok", recall=ev["recall"], precision=ev["precision"], n_true=ev["n_true"], tp=ev["tp"],
                   n_det=ev["n_det"], stray=ev["stray"], violations=ev["violations"],
                   rms_mm=float(np.sqrt(np.mean(res_mm**2))) if len(res_mm) else float("nan"),
                   pitch_p95_mm=float(np.percentile(pe, 95)) if len(pe) else float("nan"),
                   viol_kinds=",".join(f"{k}:{v}" for k, v in Counter(res.violations["kind"]).most_common())
                   if len(res.violations) else "")
        row["pitch_within_u"] = pitch_coverage(scene, res)
        row["pitch_u_mm"] = float(np.median(res.measurements.loc[res.measurements["kind"].isin(SC.PITCH_KINDS),
                                                                 "uncertainty_mm"]))
    except BrailleCheckError as exc:
        row.update(outcome="refused", message=str(exc).splitlines()[0])
    except Exception as exc:  # a crash is a result too
        row.update(outcome="error", message=f"{type(exc).__name__}: {exc}".splitlines()[0])
    row["inspect_s"] = time.perf_counter() - t0
    row["inspect_cpu_s"] = time.process_time() - c0
    row["why"] = ",".join(classify(row))
    row["condition"] = cond
    return row


PARAMS = {  # parameter -> (getter, bins or None for categories)
    "frame": (lambda c, r: f"{c.width_px}x{c.height_px}", None),
    "px_per_mm": (lambda c, r: r["px_per_mm"], (0, 6, 8, 10, 13, 99)),
    "share": (lambda c, r: r["share"], (0, 0.3, 0.5, 0.7, 0.9, 2)),
    "place": (lambda c, r: c.place, None),
    "rotation": (lambda c, r: "upside down" if abs(((c.rotation_deg + 90) % 360) - 270) < 90 else "upright", None),
    "|turn| deg": (lambda c, r: abs(((c.rotation_deg + 90) % 180) - 90), (0, 5, 10, 15, 21)),
    "tilt deg": (lambda c, r: math.hypot(*c.tilt_deg), (0, 5, 10, 16)),
    "k1": (lambda c, r: c.k1, (-0.41, -0.3, -0.2, -0.1, 0)),
    "background": (lambda c, r: c.background, None),
    "azimuth deg": (lambda c, r: c.light_azimuth_deg, (0, 45, 135, 225, 315, 360)),
    "elevation deg": (lambda c, r: c.light_elevation_deg, (0, 10, 15, 25, 35, 45, 61)),
    "gradient": (lambda c, r: c.gradient, (1, 1.001, 1.5, 2.01)),
    "vignetting": (lambda c, r: c.vignetting, (0, 0.25, 0.51)),
    "hotspot": (lambda c, r: c.hotspot, (0, 0.001, 0.25, 0.41)),
    "defocus mm": (lambda c, r: c.defocus_mm, (0, 0.001, 0.12, 0.21)),
    "motion mm": (lambda c, r: c.motion_mm, (0, 0.001, 0.15, 0.31)),
    "noise": (lambda c, r: c.noise, (1, 2, 3, 4.01)),
    "jpeg": (lambda c, r: "lossless" if c.jpeg is None else "70-79" if c.jpeg < 80 else "80-95", None),
    "tint": (lambda c, r: c.tint, None),
    "fibres": (lambda c, r: c.fibres > 0, None),
    "face": (lambda c, r: "interpoint" if c.interpoint else c.face, None),
    "curl": (lambda c, r: c.curl_radius_mm is not None, None),
}


def _bin(v, bins):
    if bins is None:
        return str(v)
    for lo, hi in zip(bins[:-1], bins[1:]):
        if lo <= v < hi:
            return f"{lo:g}-{hi:g}"
    return f">={bins[-1]:g}" if v >= bins[-1] else f"<{bins[0]:g}"


def shared(rows: list[dict]) -> list[tuple]:
    """Per parameter and value bin: (parameter, bin, scenes, failed, rate), worst rate first."""
    out = []
    for p, (get, bins) in PARAMS.items():
        groups: dict[str, list[bool]] = {}
        for r in rows:
            groups.setdefault(_bin(get(r["condition"], r), bins), []).append(bool(r["why"]))
        for b, fails in groups.items():
            out.append((p, b, len(fails), sum(fails), sum(fails) / len(fails)))
    return sorted(out, key=lambda t: (-t[4], -t[3]))


def _f(v, pct=False, nd=3):
    if isinstance(v, float) and math.isnan(v):
        return "-"
    return f"{100 * v:.1f} %" if pct else f"{v:.{nd}f}"


def describe(c: SC.Condition) -> str:
    d = {k: v for k, v in c.as_dict().items() if k in (
        "share", "place", "rotation_deg", "tilt_deg", "k1", "background", "light_azimuth_deg",
        "light_elevation_deg", "gradient", "hotspot", "defocus_mm", "motion_mm", "noise", "jpeg", "tint", "face",
        "interpoint", "curl_radius_mm", "colour")}
    short = {"light_azimuth_deg": "az", "light_elevation_deg": "el", "rotation_deg": "rot", "curl_radius_mm": "curl",
             "defocus_mm": "defocus", "motion_mm": "motion"}
    skip = {"hotspot": 0.0, "defocus_mm": 0.0, "motion_mm": 0.0, "jpeg": None, "curl_radius_mm": None,
            "interpoint": False, "face": "front", "colour": False}
    return " ".join(f"{short.get(k, k)}={v}" for k, v in d.items() if skip.get(k, object()) != v)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1-40", help="seeds, e.g. 1-40 or 3,7,9 (tune below 1000; 1000+ held out)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--csv", default=None, help="write the per-scene rows as CSV")
    ap.add_argument("--save", default=None, help="write every rendered image here")
    ap.add_argument("--only-failures", action="store_true", help="list failing scenes only")
    ap.add_argument("--lighter-table", action="store_true",
                    help="the draw on a table lighter than the paper (cream, pink, grey paper on a white desk)")
    ap.add_argument("--desks", action="store_true",
                    help="the draw in colour on the desks users have (white, beige, wood, a second sheet, ...)")
    ap.add_argument("--low-light", action="store_true",
                    help="the draw under a light 5-20 deg above the paper (every other parameter as drawn)")
    a = ap.parse_args(argv)
    try:
        seeds = parse_seeds(a.seeds)
    except ValueError:
        print(f"capture_random: bad --seeds '{a.seeds}' (e.g. 1-40 or 3,7,9)", file=sys.stderr)
        return 2
    draw = "low" if a.low_light else "desks" if a.desks else "lighter" if a.lighter_table else ""
    tasks = [(s, a.save, draw) for s in seeds]
    t0 = time.perf_counter()
    rows = map_jobs(run_one, tasks, a.jobs)
    wall = time.perf_counter() - t0

    print("| seed | px/mm | share | outcome | recall | precision | rms mm | p95 mm | U mm | within U | viol. | "
          "inspect CPU s | fails | condition |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        if a.only_failures and not r["why"]:
            continue
        print(f"| {r['seed']} | {r['px_per_mm']:.1f} | {100 * r['share']:.0f} % | {r['outcome']} | "
              f"{_f(r['recall'], True)} | {_f(r['precision'], True)} | {_f(r['rms_mm'])} | {_f(r['pitch_p95_mm'])} | "
              f"{_f(r['pitch_u_mm'])} | {_f(r['pitch_within_u'], True)} | "
              f"{r['violations']} | {r['inspect_cpu_s']:.1f} | {r['why'] or '-'} | {describe(r['condition'])} |")
    msgs = [(r["seed"], r["outcome"], r["message"]) for r in rows if r["message"]]
    if msgs:
        print()
        for s, o, m in msgs:
            print(f"- seed {s} {o}: {m}")
    vk = [(r["seed"], r["viol_kinds"]) for r in rows if r["viol_kinds"]]
    if vk:
        print("\nviolations on clean sheets: " + "; ".join(f"seed {s}: {k}" for s, k in vk))

    ok = [r for r in rows if r["outcome"] == "ok"]
    n = len(rows)
    tp, nt, nd = (sum(r[k] for r in ok) for k in ("tp", "n_true", "n_det"))
    kinds = Counter(k for r in rows for k in r["why"].split(",") if k)
    failed = sum(1 for r in rows if r["why"])
    silent = sum(1 for r in rows if r["why"] and r["outcome"] == "ok")
    print(f"\n{n} scenes (seeds {a.seeds}): {n - failed} meet the bar, {failed} fail "
          f"({100 * failed / max(1, n):.0f} %): {silent} read with a wrong or inexact result, "
          f"{kinds.get('refused', 0)} refused, {kinds.get('error', 0)} crashed")
    print("failure kinds (a scene can have several): "
          + (", ".join(f"{k} {v}" for k, v in kinds.most_common()) or "none"))
    inexact = [r for r in rows if "inexact" in r["why"]]
    if inexact:
        covered = sum(r["pitch_within_u"] >= 0.95 for r in inexact)
        print(f"inexact scenes whose pitch errors lie within the uncertainty the tool states for them (k = 2) on "
              f">= 95 % of pitches: {covered} of {len(inexact)} (the others understate it: silently inexact)")
    cov = [r["pitch_within_u"] for r in ok if not math.isnan(r["pitch_within_u"])]
    if cov:
        print(f"pitches within their stated uncertainty: median {100 * float(np.median(cov)):.1f} % per scene, "
              f"lowest {100 * min(cov):.1f} %")
    rms = [r["rms_mm"] for r in ok if not math.isnan(r["rms_mm"])]
    p95 = [r["pitch_p95_mm"] for r in ok if not math.isnan(r["pitch_p95_mm"])]
    nan = float("nan")
    print(f"pooled over the {len(ok)} scenes read: recall {_f(tp / nt if nt else nan, True)}, "
          f"precision {_f(tp / nd if nd else nan, True)}, median rms {_f(float(np.median(rms)) if rms else nan)} mm, "
          f"median pitch p95 {_f(float(np.median(p95)) if p95 else nan)} mm, "
          f"false violations {sum(r['violations'] for r in ok)} on {sum(r['violations'] > 0 for r in ok)} sheets")
    render_cpu, inspect_cpu = sum(r["render_s"] for r in rows), sum(r["inspect_cpu_s"] for r in rows)
    print(f"time: render CPU {render_cpu:.0f} s, inspect CPU {inspect_cpu:.0f} s (median "
          f"{np.median([r['inspect_cpu_s'] for r in rows]):.1f} s per scene), wall {wall:.0f} s with --jobs {a.jobs}")
    if failed:
        print("\nwhat the failures share (failure rate by parameter value, bins with >= 3 scenes, worst first):")
        print("| parameter | value | scenes | failed | rate |")
        print("|---|---|---|---|---|")
        for p, b, cnt, f, rate in shared(rows):
            if cnt >= 3 and f > 0 and rate > failed / n:
                print(f"| {p} | {b} | {cnt} | {f} | {100 * rate:.0f} % |")
    if a.csv:
        with open(a.csv, "w", newline="") as fh:
            cols = ["seed", "outcome", "why", "recall", "precision", "rms_mm", "pitch_p95_mm", "pitch_u_mm",
                    "pitch_within_u", "violations",
                    "viol_kinds", "stray", "px_per_mm", "share", "render_s", "inspect_s", "inspect_cpu_s", "message"]
            params = list(SC.Condition().as_dict())
            w = csv.DictWriter(fh, fieldnames=cols + params)
            w.writeheader()
            for r in rows:
                w.writerow({**{k: r.get(k, "") for k in cols}, **r["condition"].as_dict()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
