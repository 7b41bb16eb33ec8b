"""Dot detection on DSBI: real 200 dpi scans of double-sided embossed Braille.

    python benchmarks/dsbi.py [DSBI_FOLDER] [--side recto|verso|both] [--light top] [--min-strength S] [--pages N]
                              [--csv out.csv] [--detector threshold] [--crops DIR]
                              [--batch [--jobs N] [--no-shared-light]]
    python benchmarks/dsbi.py --cross-face

Per page and overall: precision, recall and F1 of the dots of the chosen side (a
detection matches an annotation within 0.6 mm, one to one), how many of the other
side's dots were reported as this side's, the median measured dot, cell and line
pitch against the annotation grid's, and the time per page.

What the raw match misses is broken down: near misses (a detection and an annotation,
both unmatched, 0.6-1.2 mm apart), annotations with no detection within 1.2 mm, and
detections with no annotation within 1.2 mm. With --crops DIR a sample of each kind is
written as a montage of zoomed crops (annotations +, detections o) to judge by eye which
of the two is on the dot.
With --batch the pages are inspected as one batch (run_batch, as `braillecheck inspect` runs a
folder), where a page whose light's sign is a guess (one kind of dot) borrows the light of the
pages that decided it; the per-page lines then say which pages were weak and which borrowed.
Default folder: ../shared/datasets/dsbi-train next to the repository.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DEFAULT = REPO.parent / "shared" / "datasets" / "dsbi-train"
DPI = 200.0
PX_PER_MM = DPI / 25.4
MATCH_MM = 0.6


def _affine(w, h, angle_deg):
    import cv2

    a = math.radians(angle_deg)
    W2 = h * abs(math.sin(a)) + w * abs(math.cos(a))
    H2 = w * abs(math.sin(a)) + h * abs(math.cos(a))
    M = cv2.getRotationMatrix2D((w / 2, h / 2), angle_deg, 1)
    M[0, 2] += round((W2 - w) / 2)
    M[1, 2] += round((H2 - h) / 2)
    return cv2.invertAffineTransform(M)


def load_annotation(path: Path, image_size) -> dict:
    """Dots (N, 2) in the original scan's pixels, with line/cell/dot, and the grid pitches (px)."""
    lines = path.read_text().splitlines()
    out = {"xy": np.zeros((0, 2)), "line": np.zeros(0, int), "cell": np.zeros(0, int), "dot": np.zeros(0, int),
           "grid": None, "grid_col": np.zeros(0, int), "grid_row": np.zeros(0, int)}
    if len(lines) < 3 or not lines[1].strip():
        return out
    angle = float(lines[0])
    v = np.array(lines[1].split(), float)
    h = np.array(lines[2].split(), float)
    pts, meta = [], []
    for row in lines[3:]:
        if not row.strip():
            continue
        a = list(map(int, row.split()))
        r, c = a[0], a[1]
        for k in range(6):
            if a[2 + k]:
                pts.append((v[2 * (c - 1) + (k >= 3)], h[3 * (r - 1) + k % 3]))
                meta.append((r - 1, c - 1, k + 1, 2 * (c - 1) + (k >= 3), 3 * (r - 1) + k % 3))
    if not pts:
        return out
    Mi = _affine(image_size[0], image_size[1], angle)
    p = np.asarray(pts, float)
    xy = p @ Mi[:, :2].T + Mi[:, 2]
    meta = np.asarray(meta)
    return {"xy": xy, "line": meta[:, 0], "cell": meta[:, 1], "dot": meta[:, 2], "grid": (v, h),
            "grid_col": meta[:, 3], "grid_row": meta[:, 4]}


def grid_pitches_mm(ann) -> dict:
    """Pitches of the annotation grid over the grid lines that carry annotated dots: within a
    cell (x pairs, y triples), cell to cell and line to line between neighbours that both do.
    (The annotators' grids run on past the text with regular filler lines, 78 px apart on some
    pages whose text lines are 86 px apart.) The grid lines are integer pixels, so a median of
    their differences is an integer or a half (0.064 mm steps); the mean of the middle 80 %
    is not quantised and still leaves out odd gaps."""
    from scipy.stats import trim_mean

    def typical(x):
        return trim_mean(np.ravel(x), 0.1)

    v, h = ann["grid"]
    v = v.reshape(-1, 2)
    h = h.reshape(-1, 3)
    lines = np.unique(ann["line"])
    cells = np.unique(ann["cell"])
    lines, cells = lines[lines < len(h)], cells[cells < len(v)]
    nxt_l = lines[np.isin(lines + 1, lines)]
    nxt_c = cells[np.isin(cells + 1, cells)]
    return {"dot_horizontal": float(typical(v[cells, 1] - v[cells, 0])) / PX_PER_MM,
            "dot_vertical": float(typical(np.diff(h[lines], axis=1))) / PX_PER_MM,
            "cell": float(typical(v[nxt_c + 1, 0] - v[nxt_c, 0])) / PX_PER_MM if len(nxt_c) else float("nan"),
            "line": float(typical(h[nxt_l + 1, 0] - h[nxt_l, 0])) / PX_PER_MM if len(nxt_l) else float("nan")}


def register_grid_lines(det: np.ndarray, ann: dict, reach_px: float, min_dots: int = 3) -> np.ndarray:
    """The annotations with each grid column moved by the median x offset, and each grid row by
    the median y offset, of its dots' nearest detections within reach (lines with fewer than
    min_dots such dots stay). The annotators drew one grid line per dot column and row, and
    some lines lie half a dot off the dots they carry; a detector's own errors are per dot, and
    a line's median over tens of dots does not absorb them."""
    from scipy.spatial import cKDTree

    xy = ann["xy"].copy()
    if len(det) == 0 or len(xy) == 0:
        return xy
    for _ in range(2):
        d, j = cKDTree(det).query(xy)
        near = d < reach_px
        off = det[j] - xy
        for key, axis in (("grid_col", 0), ("grid_row", 1)):
            g = ann[key]
            for line in np.unique(g[near]):
                mine = g == line
                on = near & mine
                if on.sum() >= min_dots:
                    xy[mine, axis] += np.median(off[on, axis])
    return xy


def match(det: np.ndarray, truth: np.ndarray, tol_px: float):
    """One-to-one matching within tol, greedily by distance. Returns matched (det, truth) index pairs."""
    from scipy.spatial import cKDTree

    if len(det) == 0 or len(truth) == 0:
        return np.zeros((0, 2), int)
    pairs = cKDTree(det).query_ball_tree(cKDTree(truth), tol_px)
    rows, cols, d = [], [], []
    for i, js in enumerate(pairs):
        for j in js:
            rows.append(i)
            cols.append(j)
            d.append(np.hypot(*(det[i] - truth[j])) + 1e-6)
    if not rows:
        return np.zeros((0, 2), int)
    # with dots >= 1 mm apart and a tolerance of 0.6 mm conflicts are rare
    order = np.argsort(d)
    used_i, used_j, out = set(), set(), []
    for k in order:
        i, j = rows[k], cols[k]
        if i in used_i or j in used_j:
            continue
        used_i.add(i)
        used_j.add(j)
        out.append((i, j))
    return np.asarray(out, int)


NEAR_MM = 1.2


def breakdown(det: np.ndarray, truth: np.ndarray, m: np.ndarray, all_det: np.ndarray | None = None) -> dict:
    """What the raw match leaves over, by kind (index arrays): `near` pairs (det, truth) of an
    unmatched detection and an unmatched annotation within NEAR_MM, one to one; `missed_far`
    annotations with no detection (of any kind, all_det) within NEAR_MM; `false_far` detections
    with no annotation within NEAR_MM."""
    from scipy.spatial import cKDTree

    fn = np.setdiff1d(np.arange(len(truth)), m[:, 1] if len(m) else [])
    fp = np.setdiff1d(np.arange(len(det)), m[:, 0] if len(m) else [])
    near = match(det[fp], truth[fn], NEAR_MM * PX_PER_MM) if len(fn) and len(fp) else np.zeros((0, 2), int)
    near = np.stack([fp[near[:, 0]], fn[near[:, 1]]], 1) if len(near) else np.zeros((0, 2), int)
    fn_rest = np.setdiff1d(fn, near[:, 1])
    fp_rest = np.setdiff1d(fp, near[:, 0])
    pool = det if all_det is None else all_det
    far_t = (cKDTree(pool).query(truth[fn_rest])[0] >= NEAR_MM * PX_PER_MM) if len(pool) and len(fn_rest) else \
        np.ones(len(fn_rest), bool)
    far_d = (cKDTree(truth).query(det[fp_rest])[0] >= NEAR_MM * PX_PER_MM) if len(truth) and len(fp_rest) else \
        np.ones(len(fp_rest), bool)
    return {"near": near, "missed_far": fn_rest[far_t], "false_far": fp_rest[far_d]}


def write_crops(out_dir: Path, items: list, side: str, per_kind: int = 24, seed: int = 0, half_mm: float = 4.0,
                zoom: int = 5):
    """Montages of zoomed crops, one per kind of leftover: the annotations of this side (green +),
    of the other side (blue x), detections placed on the lattice (red o) and not (yellow o); the
    item itself circled. items: (kind, page image, point, annotations, other side, dets, placed)."""
    import cv2

    out_dir.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    h = round(half_mm * PX_PER_MM)
    for kind in sorted({it[0] for it in items}):
        mine = [it for it in items if it[0] == kind]
        pick = rng.choice(len(mine), min(per_kind, len(mine)), replace=False)
        tiles, cache = [], {}
        for n, k in enumerate(sorted(pick)):
            _, img, (pt_t, pt_d), ann, other, dets, placed = mine[k]
            if img not in cache:
                cache = {img: cv2.imread(str(img), cv2.IMREAD_GRAYSCALE)}
            im = cache[img]
            c0 = pt_t if pt_t is not None else pt_d
            x, y = round(float(c0[0])), round(float(c0[1]))
            crop = im[max(0, y - h):y + h, max(0, x - h):x + h]
            if crop.shape != (2 * h, 2 * h):
                continue
            crop = cv2.normalize(crop, None, 0, 255, cv2.NORM_MINMAX)
            t = cv2.cvtColor(cv2.resize(crop, None, fx=zoom, fy=zoom, interpolation=cv2.INTER_CUBIC),
                             cv2.COLOR_GRAY2BGR)

            def at(p, x=x, y=y):
                return int((p[0] - x + h) * zoom), int((p[1] - y + h) * zoom)

            def inside(p, x=x, y=y):
                u, v = at(p, x, y)
                return 0 <= u < 2 * h * zoom and 0 <= v < 2 * h * zoom

            for p in ann:
                if inside(p):
                    cv2.drawMarker(t, at(p), (0, 200, 0), cv2.MARKER_CROSS, 12, 1)
            for p in other:
                if inside(p):
                    cv2.drawMarker(t, at(p), (255, 100, 0), cv2.MARKER_TILTED_CROSS, 10, 1)
            for p, ok in zip(dets, placed):
                if inside(p):
                    cv2.circle(t, at(p), 4, (0, 0, 255) if ok else (0, 255, 255), 1)
            if pt_t is not None:
                cv2.circle(t, at(pt_t), 22, (0, 200, 0), 1)
            if pt_d is not None:
                cv2.circle(t, at(pt_d), 26, (0, 0, 255), 1)
            cv2.putText(t, f"{n} {Path(img).stem}", (3, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 255, 255), 1)
            tiles.append(t)
        if not tiles:
            continue
        while len(tiles) % 6:
            tiles.append(np.zeros_like(tiles[0]))
        sheet = np.vstack([np.hstack(tiles[i:i + 6]) for i in range(0, len(tiles), 6)])
        path = out_dir / f"{side}_{kind}.png"
        cv2.imwrite(str(path), sheet)
        print(f"  {len(mine)} {kind}: {min(per_kind, len(mine))} of them in {path}")


def pages(folder: Path):
    listing = folder / "train.txt"
    names = [line.strip() for line in listing.read_text().splitlines() if line.strip()] if listing.exists() else \
        sorted(str(p.relative_to(folder)) for p in folder.glob("*/*.jpg"))
    for n in names:
        img = Path(n) if Path(n).is_absolute() else folder / n
        yield img, img.with_name(img.stem + "+recto.txt"), img.with_name(img.stem + "+verso.txt")


class _Found:
    """A page's result read back from a batch's sheet folder (dots.csv, summary.json), as an
    InspectionResult is used here."""

    def __init__(self, folder: Path):
        import json

        import pandas as pd

        self.dots = pd.read_csv(folder / "dots.csv")
        self.summary = json.loads((folder / "summary.json").read_text())


def run_as_batch(folder: Path, side: str, limit: int | None, opts, jobs: int = 1, shared_light: bool = True,
                 verbose: bool = True) -> dict:
    """Every page in one batch, as `braillecheck inspect FOLDER... --dpi 200` runs it (run_batch: the
    sheets whose light's sign is a guess borrow the light of the pages that decided it). Returns
    {page stem: (_Found or the error's reason, seconds, batch record)} and batch.json's shared_light."""
    import json
    import tempfile

    from braillecheck.batch import run_batch
    from braillecheck.options import InspectSettings, Side

    imgs = [img for k, (img, _, _) in enumerate(pages(folder)) if limit is None or k < limit]
    settings = InspectSettings(dpi=DPI, dot_options=opts, side=Side.parse(side, "side"))
    with tempfile.TemporaryDirectory(prefix="dsbi-batch-") as tmp:
        out = Path(tmp) / "out"
        lines = []
        run_batch(imgs, settings, out, jobs=jobs, echo=lines.append, err=lines.append, shared_light=shared_light)
        if verbose:
            print("\n".join(ln for ln in lines if "light" in ln or ln.startswith("braillecheck: error")))
        batch = json.loads((out / "batch.json").read_text())
        found = {}
        for rec in batch["sheets"]:
            res = _Found(Path(rec["outdir"])) if rec.get("outdir") else rec.get("reason", "")
            # a page inspected again with the batch's light cost both inspections
            seconds = rec.get("seconds", float("nan")) + (rec.get("first_pass_seconds") or 0.0)
            found[Path(rec["path"]).stem] = (res, seconds, rec)
    return found, batch.get("shared_light")


def evaluate(folder: Path, side: str = "recto", limit: int | None = None, light: str = "auto", verbose=True,
             min_strength: float | None = None, crops: list | None = None, detector: str = "auto",
             batch: bool = False, jobs: int = 1, shared_light: bool = True):
    """One row per page. `crops`: a list to which every leftover of the raw match is appended
    for write_crops. `batch`: the pages inspected as one batch (run_as_batch), with `jobs`
    processes and the shared light unless `shared_light` is False."""
    import cv2

    from braillecheck.dots import DotOptions
    from braillecheck.errors import BrailleCheckError
    from braillecheck.pipeline import Inspector

    opts = DotOptions(light=light, mode="embossed")
    if min_strength is not None:
        opts.min_strength = min_strength
    opts.detector = detector
    ins = Inspector(dpi=DPI, side=side, dot_options=opts)
    batched = None
    if batch:
        batched, shared = run_as_batch(folder, side, limit, opts, jobs, shared_light, verbose)
        if verbose and shared:
            print(f"shared light: lent {shared['lent']}" + (f" by {len(shared['lenders'])} pages, from "
                  f"{shared['direction_deg']:.1f} deg (within {shared['agreement_deg']:.2f} deg of each other)"
                  if shared["lent"] else f" ({shared['reason']})") + f"; weak-sign pages: {shared['weak']}")
    # one untimed inspection first: the first call in a process also pays for imports and
    # start-up (bench_inspect.py times a whole process), which is not a page's own time
    first = next(iter(pages(folder)), None)
    if first is not None and not batch:
        t = time.perf_counter()
        try:
            ins.inspect(first[0])
        except BrailleCheckError:
            pass
        if verbose:
            print(f"warm-up (first call in the process, not counted): {time.perf_counter() - t:.2f} s")
    rows = []
    scored = ("recto", "verso") if side == "both" else (side,)
    for k, (img, rec, ver) in enumerate(pages(folder)):
        if limit is not None and k >= limit:
            break
        im = cv2.imread(str(img), cv2.IMREAD_GRAYSCALE)
        size = (im.shape[1], im.shape[0])
        t = time.perf_counter()
        rec_b = {}
        try:
            if batched is not None:
                res, dt_b, rec_b = batched[img.stem]
                if isinstance(res, str):
                    raise BrailleCheckError(res)
            else:
                res = ins.inspect(img)
            page_dots, measured = res.dots, res.summary["measured"]
            notes = _sign_notes(res.summary.get("detection", {}))
        except BrailleCheckError as exc:
            page_dots, measured = None, {}
            notes = _sign_notes(getattr(exc, "detection", None) or {})  # how its light was found, where it says
            if verbose:
                print(f"{img.name}: {exc}", file=sys.stderr)
        dt = batched[img.stem][1] if batched is not None else time.perf_counter() - t
        if rec_b:  # how the page's light was found in the batch, and whether it was borrowed
            notes["light_sign"] = (rec_b.get("light") or {}).get("sign", "")  # borrowed: weak in the first pass
            notes["borrowed"] = bool((rec_b.get("shared_light") or {}).get("borrowed"))
            notes["light_deg"] = (rec_b.get("light") or {}).get("direction_deg")
        for s_side in scored:  # (--side both: each side scored against its own annotation)
            this = load_annotation(rec if s_side == "recto" else ver, size)
            other = load_annotation(ver if s_side == "recto" else rec, size)
            if page_dots is not None:
                # dots the lattice could not place (line -1: stray marks, stains) are not reported as braille
                d_side = page_dots if side != "both" else page_dots[page_dots["side"] == s_side]
                placed = d_side["line"].to_numpy() >= 0
                all_det = d_side[["x_px", "y_px"]].to_numpy()
                det = all_det[placed]
                # dots.lean's measured lean of the centres with the dots' width (t; taken off at |t| >= 5)
                lean = res.summary.get("detection", {}).get("centre_lean", {}).get(s_side, {})
                notes.update(lean_t=lean.get("t"), lean_applied=lean.get("applied_mm_per_mm"))
            else:
                det, all_det, placed = np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, bool)
            m_side = {} if side == "both" else measured  # (summary.json's pitches are both sides' together)
            tol = MATCH_MM * PX_PER_MM
            m = match(det, this["xy"], tol)
            tp = len(m)
            unmatched = np.setdiff1d(np.arange(len(det)), m[:, 0] if len(m) else [])
            wrong_side = len(match(det[unmatched], other["xy"], tol)) if len(unmatched) else 0
            n_t = len(this["xy"])
            prec = tp / len(det) if len(det) else (1.0 if n_t == 0 else 0.0)
            rec_ = tp / n_t if n_t else (1.0 if len(det) == 0 else float("nan"))
            # the same after registering the annotations onto the detections (rotation, translation and
            # scale, cv2.estimateAffinePartial2D with LMedS over nearest pairs within 1.5 mm): separates
            # the detector's errors from annotation grids that are shifted or turned against the page
            reg_tp = tp
            if tp >= 10 and n_t:
                from scipy.spatial import cKDTree

                d_nn, j_nn = cKDTree(det).query(this["xy"])
                near = d_nn < 1.5 * PX_PER_MM
                if near.sum() >= 10:
                    A, _ = cv2.estimateAffinePartial2D(this["xy"][near].astype(np.float32),
                                                       det[j_nn[near]].astype(np.float32), method=cv2.LMEDS)
                    if A is not None:
                        moved = this["xy"] @ A[:, :2].T + A[:, 2]
                        reg_tp = len(match(det, moved, tol))
            # the same after moving each annotation grid column and row onto its dots (register_grid_lines)
            grid_tp = len(match(det, register_grid_lines(det, this, 1.0 * PX_PER_MM), tol)) if tp else 0
            off = (np.median(det[m[:, 0]] - this["xy"][m[:, 1]], axis=0) / PX_PER_MM if tp
                   else np.array([np.nan, np.nan]))
            left = breakdown(det, this["xy"], m, all_det)
            row = {"page": img.stem, "side": s_side, "truth": n_t, "detected": len(det), "tp": tp, "precision": prec,
                   "recall": rec_,
                   "other_side_as_this": wrong_side, "tp_registered": reg_tp, "tp_grid_lines": grid_tp, "seconds": dt,
                   "offset_x_mm": off[0], "offset_y_mm": off[1], "near_misses": len(left["near"]),
                   "missed_far": len(left["missed_far"]), "false_far": len(left["false_far"])}
            row.update(notes)
            if crops is not None:
                ctx = (this["xy"], other["xy"], all_det, placed)
                crops += [("near_miss", img, (this["xy"][j], det[i])) + ctx for i, j in left["near"]]
                crops += [("missed_far", img, (this["xy"][j], None)) + ctx for j in left["missed_far"]]
                crops += [("false_far", img, (None, det[i])) + ctx for i in left["false_far"]]
            if this["grid"] is not None and m_side:
                g = grid_pitches_mm(this)
                for kind in ("dot_horizontal", "dot_vertical", "cell", "line"):
                    if m_side.get(kind):
                        row[f"{kind}_mm"] = m_side[kind]["median_mm"]
                        row[f"{kind}_grid_mm"] = g[kind]
            rows.append(row)
            if verbose:
                sign = notes.get("light_sign", "")
                tag = f"{img.stem} {s_side}" if side == "both" else img.stem
                print(f"{tag:>10}: truth {n_t:5d} det {len(det):5d} P {prec * 100:6.2f} R {rec_ * 100:6.2f} "
                      f"other-side-as-this {wrong_side:3d} registered R {reg_tp / max(n_t, 1) * 100:6.2f} "
                      f"grid-lines R {grid_tp / max(n_t, 1) * 100:6.2f} offset ({off[0]:+.2f}, {off[1]:+.2f}) mm "
                      f"{dt:.2f} s" + (" light's sign a guess -> borrowed the batch's" if notes.get("borrowed")
                                       else f" light {sign}" if sign and sign != "decided" else ""))
    return rows


def _sign_notes(detection: dict) -> dict:
    """The light's sign cues of one page, for the CSV: the template-width ratio (bumps' RMS radius
    over pits'), the reading-direction score where the sign was a guess, and whether a given light
    was doubted."""
    cue = detection.get("sign_cue") or {}
    reading = detection.get("light_sign_reading") or {}
    glass = detection.get("glass_sign") or {}
    return {"width_ratio": cue.get("ratio"), "bump_rms_radius_px": cue.get("bump_rms_radius_px"),
            "pit_rms_radius_px": cue.get("pit_rms_radius_px"), "bumps_learned": cue.get("bumps_learned"),
            "pits_learned": cue.get("pits_learned"), "light_sign": detection.get("light_sign", ""),
            "reading_score": reading.get("score"), "reading": reading.get("reading", ""),
            "glass_call": glass.get("call", ""), "glass_br_even_c": glass.get("br_even_c"),
            "glass_br_disk": glass.get("br_disk"), "glass_turned": glass.get("turned"),
            "light_doubted": any(w.startswith("the light was given as") for w in detection.get("warnings", []))}


def mirror_fit(src: np.ndarray, dst: np.ndarray, max_shift_mm: float = 15.0) -> np.ndarray:
    """src mirrored left to right and mapped onto dst: a coarse search (turn within 2 deg in
    0.5 deg steps, shift from the peak of the nearest-neighbour offsets), then an affine fit to
    nearest pairs within 0.6 mm, repeated (cv2.estimateAffine2D, LMedS). Returns src mapped."""
    import cv2
    from scipy.spatial import cKDTree

    tree = cKDTree(dst)
    m = src * [-1.0, 1.0]
    best = None
    reach = max_shift_mm * PX_PER_MM
    for ang in np.arange(-2.0, 2.01, 0.5):
        t = math.radians(ang)
        R = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
        cand = (m - m.mean(0)) @ R.T + dst.mean(0)
        d, j = tree.query(cand, distance_upper_bound=reach)
        ok = np.isfinite(d)
        if ok.sum() < 10:
            continue
        off = dst[j[ok]] - cand[ok]
        H, xe, ye = np.histogram2d(off[:, 0], off[:, 1], bins=120, range=[[-reach, reach]] * 2)
        k = np.unravel_index(H.argmax(), H.shape)
        if best is None or H[k] > best[0]:
            best = (H[k], cand + [(xe[k[0]] + xe[k[0] + 1]) / 2, (ye[k[1]] + ye[k[1] + 1]) / 2])
    if best is None:
        return np.full_like(src, np.nan)
    cur = best[1]
    for _ in range(8):
        d, j = tree.query(cur)
        ok = d < MATCH_MM * PX_PER_MM
        if ok.sum() < 10:
            break
        A, _ = cv2.estimateAffine2D(cur[ok].astype(np.float32), dst[j[ok]].astype(np.float32), method=cv2.LMEDS)
        if A is None:
            break
        cur = cur @ A[:, :2].T + A[:, 2]
    return cur


def cross_face(folder: Path, light: str = "top", limit: int | None = None):
    """The same physical dots on both scans of a sheet: page 2k-1's bumps are page 2k's pits of
    the same book, and the other way round. Each page is inspected once with side both; one face's
    lattice-placed bumps, mirrored, are mapped onto the other face's pits by an affine fit, and the
    pairs within 0.6 mm give the residual: our bump error minus our pit error, plus whatever the
    sheet changed between the scans. No annotation takes part in that. One row per pair of faces.

    The recto annotations' near misses on the bump page (a detection and an annotation 0.6-1.2 mm
    apart, see breakdown) are then looked up on the other scan: `near_misses_confirmed` counts
    those whose detection the other scan's pit confirms within 0.2 mm, i.e. two independent scans
    agree on where the dot is and the annotation does not; the pit page's verso near misses are
    checked the same way against the bumps."""
    import re

    import cv2
    from scipy.spatial import cKDTree

    from braillecheck.dots import DotOptions
    from braillecheck.errors import BrailleCheckError
    from braillecheck.pipeline import Inspector

    ins = Inspector(dpi=DPI, side="both", dot_options=DotOptions(light=light, mode="embossed"))
    found = {}
    annotated, annotated_v = {}, {}
    for k, (img, rec, ver) in enumerate(pages(folder)):
        if limit is not None and k >= limit:
            break
        try:
            d = ins.inspect(img).dots
        except BrailleCheckError:
            continue
        d = d[d["line"] >= 0]
        found[img.stem] = {s: d.loc[d["side"] == s, ["x_px", "y_px"]].to_numpy() for s in ("recto", "verso")}
        if rec.exists():
            h, w = cv2.imread(str(img), cv2.IMREAD_GRAYSCALE).shape
            annotated[img.stem] = load_annotation(rec, (w, h))["xy"]
            if ver.exists():
                annotated_v[img.stem] = load_annotation(ver, (w, h))["xy"]
    rows = []
    for name, faces in found.items():
        mm = re.fullmatch(r"(.*\+)(\d+)", name)
        if not mm:
            continue
        n = int(mm.group(2))
        other = f"{mm.group(1)}{n + 1 if n % 2 else n - 1}"
        if other not in found:
            continue
        bumps, pits = faces["recto"], found[other]["verso"]
        if len(bumps) < 50 or len(pits) < 50:
            continue
        moved = mirror_fit(bumps, pits)
        d, j = cKDTree(pits).query(moved)
        ok = d < MATCH_MM * PX_PER_MM
        r = (pits[j[ok]] - moved[ok]) / PX_PER_MM
        ann = annotated.get(name, np.zeros((0, 2)))
        near = (breakdown(bumps, ann, match(bumps, ann, MATCH_MM * PX_PER_MM))["near"] if len(ann)
                else np.zeros((0, 2), int))
        confirmed = int((d[near[:, 0]] < 0.2 * PX_PER_MM).sum()) if len(near) else 0
        # and the other way: the pit page's verso near misses, confirmed by a bump mapped onto them
        ann_v = annotated_v.get(other, np.zeros((0, 2)))
        near_v = breakdown(pits, ann_v, match(pits, ann_v, MATCH_MM * PX_PER_MM))["near"] if len(ann_v) else \
            np.zeros((0, 2), int)
        confirmed_v = int((cKDTree(moved).query(pits[near_v[:, 0]])[0] < 0.2 * PX_PER_MM).sum()) if len(near_v) else 0
        rows.append({"bumps_of": name, "pits_of": other, "bumps": len(bumps), "pits": len(pits), "pairs": int(ok.sum()),
                     "rms_x_mm": float(np.sqrt(np.mean(r[:, 0] ** 2))),
                     "rms_y_mm": float(np.sqrt(np.mean(r[:, 1] ** 2))),
                     "median_mm": float(np.median(np.hypot(r[:, 0], r[:, 1]))), "near_misses": len(near),
                     "near_misses_confirmed": confirmed, "verso_near_misses": len(near_v),
                     "verso_near_misses_confirmed": confirmed_v})
    return rows


def main():
    import pandas as pd

    ap = argparse.ArgumentParser()
    ap.add_argument("folder", nargs="?", default=str(DEFAULT))
    ap.add_argument("--side", default="recto", choices=["recto", "verso", "both"],
                    help="both: each page inspected once with --side both (an interpoint sheet's bumps and pits "
                         "together, as `braillecheck inspect --side both`), each side scored on its own annotation")
    ap.add_argument("--pages", type=int, default=None)
    ap.add_argument("--light", default="auto")
    ap.add_argument("--min-strength", type=float, default=None)
    ap.add_argument("--csv", default=None)
    ap.add_argument("--detector", default="auto", choices=["auto", "matched", "threshold"],
                    help="threshold: the original method's (Otsu on the contrast, components, centroids)")
    ap.add_argument("--crops", default=None, metavar="DIR",
                    help="write montages of a sample of each kind of leftover of the raw match here")
    ap.add_argument("--batch", action="store_true",
                    help="inspect the pages as one batch (as `braillecheck inspect FOLDER --dpi 200` does): pages "
                         "whose light's sign is a guess borrow the light of those that decided it")
    ap.add_argument("--jobs", type=int, default=1, help="with --batch: worker processes")
    ap.add_argument("--no-shared-light", action="store_true", help="with --batch: lend no light")
    ap.add_argument("--cross-face", action="store_true",
                    help="instead: how well the two scans of each sheet agree on its dots (no annotations)")
    a = ap.parse_args()
    folder = Path(a.folder)
    if not folder.is_dir():
        sys.exit(f"{folder}: DSBI folder not found")
    if a.cross_face:
        cf = pd.DataFrame(cross_face(folder, "top" if a.light == "auto" else a.light, a.pages))
        if cf.empty:
            sys.exit("no pair of faces of one sheet among these pages")
        print(cf.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
        w = cf.pairs / cf.pairs.sum()
        print(f"\ncross-face, {len(cf)} pairs of faces, {cf.pairs.sum()} dots seen as bumps on one scan "
              "and pits on the other: "
              f"RMS difference across the page {np.sqrt((w * cf.rms_x_mm ** 2).sum()):.3f} mm, down the page "
              f"{np.sqrt((w * cf.rms_y_mm ** 2).sum()):.3f} mm (the light comes from the top); "
              f"{cf.pairs.sum() / cf[['bumps', 'pits']].min(axis=1).sum() * 100:.1f} % of the dots paired "
              f"within {MATCH_MM} mm")
        print(f"recto annotations 0.6-1.2 mm from our bump (near misses): {cf.near_misses.sum()}; "
              "of these the other scan's "
              f"pit confirms our position within 0.2 mm for {cf.near_misses_confirmed.sum()}; "
              "verso annotations 0.6-1.2 mm "
              f"from our pit: {cf.verso_near_misses.sum()}, confirmed by the other scan's bump for "
              f"{cf.verso_near_misses_confirmed.sum()}")
        if a.csv:
            cf.to_csv(a.csv, index=False)
        return
    crops = [] if a.crops else None
    df = df_all = pd.DataFrame(evaluate(folder, a.side, a.pages, a.light, min_strength=a.min_strength, crops=crops,
                                        detector=a.detector, batch=a.batch, jobs=a.jobs,
                                        shared_light=not a.no_shared_light))
    for s_side in (("recto", "verso") if a.side == "both" else (a.side,)):
        if a.side == "both":
            df = df_all[df_all.side == s_side]
        tp, det, tru = df.tp.sum(), df.detected.sum(), df.truth.sum()
        P, R = tp / det, tp / tru
        print(f"\n{s_side}: {len(df)} pages, {tru} annotated dots, {det} detected: precision {P * 100:.2f} %, "
              f"recall {R * 100:.2f} %, F1 {2 * P * R / (P + R) * 100:.2f} %; other side reported as {s_side}: "
              f"{df.other_side_as_this.sum()}; {df.seconds.median():.2f} s per page (median), "
              f"{df.seconds.max():.2f} s max")
        if "borrowed" in df:
            weak = df[df.light_sign.isin(["weak", "borrowed", "confirmed"])].page.tolist()
            print(f"  pages whose light's sign was a guess: {', '.join(sorted(set(weak))) or 'none'}; borrowed the "
                  f"batch's light: {', '.join(df[df.borrowed].page) or 'none'}; confirmed by it: "
                  f"{', '.join(df[df.light_sign == 'confirmed'].page) or 'none'}")
        if "glass_call" in df and (df.glass_call.fillna("") != "").any():  # one-kind pages: the scan's colour's call
            g = df[df.glass_call.fillna("") != ""]
            print("  the scan's colour on the one-kind pages: " + "; ".join(
                f"{r.page} {r.glass_call}" + (" (turned the guess round)" if r.glass_turned is True else "")
                + f", br_even_c {r.glass_br_even_c:+.3f}, br_disk {r.glass_br_disk:+.3f}"
                if r.glass_br_even_c is not None and np.isfinite(r.glass_br_even_c) else f"{r.page} {r.glass_call}"
                for r in g.itertuples()))
        tpr = df.tp_registered.sum()
        Pr, Rr = tpr / det, tpr / tru
        print(f"  after registering each page's annotations onto its detections: precision {Pr * 100:.2f} %, "
              f"recall {Rr * 100:.2f} %, F1 {2 * Pr * Rr / (Pr + Rr) * 100:.2f} %")
        tpg = df.tp_grid_lines.sum()
        Pg, Rg = tpg / det, tpg / tru
        print(f"  after moving each annotation grid line onto its dots: precision {Pg * 100:.2f} %, "
              f"recall {Rg * 100:.2f} %, F1 {2 * Pg * Rg / (Pg + Rg) * 100:.2f} %")
        nm, mf, ff = df.near_misses.sum(), df.missed_far.sum(), df.false_far.sum()
        print(f"  left over by the raw match: {nm} near misses (a detection and an annotation 0.6-{NEAR_MM} mm "
              f"apart, {nm / tru * 100:.2f} % of the annotations), {mf} annotations with no detection within "
              f"{NEAR_MM} mm ({mf / tru * 100:.2f} %), {ff} detections with no annotation within {NEAR_MM} mm "
              f"({ff / det * 100:.2f} %)")
        for kind in ("dot_horizontal", "dot_vertical", "cell", "line"):
            if f"{kind}_mm" in df:
                d = (df[f"{kind}_mm"] - df[f"{kind}_grid_mm"]).abs()
                print(f"  {kind:15s} measured median {df[f'{kind}_mm'].median():.3f} mm, "
                      f"grid {df[f'{kind}_grid_mm'].median():.3f} mm,"
                      f" |difference| median {d.median():.3f} mm, max {d.max():.3f} mm")
        both = df.detected + df.truth
        worst = df.assign(f1=np.where(both > 0, 2 * df.tp / both.clip(lower=1), 1.0)).sort_values("f1").head(5)
        print("worst pages:\n" + worst[["page", "truth", "detected", "tp", "tp_registered", "tp_grid_lines",
                                        "precision", "recall", "other_side_as_this"]].to_string(index=False))
    if a.csv:
        df_all.to_csv(a.csv, index=False)
    if crops:
        write_crops(Path(a.crops), crops, a.side)


if __name__ == "__main__":
    main()
