"""The light's sign on one-kind scans from the glass: the even part of a dot's image, measured.

    python benchmarks/sign_glass.py [DSBI_FOLDER] [--detected] [--paper] [--no-dsbi] [--no-synth] [--seeds 1,2]

On a flatbed the scanned face lies on the glass. A bump (recto) points into it: its top touches
the glass and the paper around it is held off; a pit's floor lies away from the glass while the
paper around it lies on it. A scanner's illumination and focus depend on the distance to the
glass, so the light-direction-independent (point-symmetric, "even") part of a dot's image might
differ in sign between bumps and pits: a bump's centre brighter and sharper than its paper, a
pit's darker and blurrier. First-order shading (a pit lit from l is a bump lit from -l) is odd
about the dot's centre and drops out of every number here.

Per DSBI page and kind (the annotations say which dot is which; patches about the annotated
centres, sampled with sub-pixel precision from the grey scan), all relative to the paper ring
(1.15-1.45 mm from the centre) and in units of the template's odd amplitude (the RMS of
(T - T turned 180 deg) / 2 inside 1.1 mm), so pages of different contrast compare:

- ``even_c``: the even part (T + T turned) / 2 of the median patch T, mean over r < 0.3 mm;
- ``even_m``: the same over the ring 0.3-0.65 mm (the dot's slopes);
- ``disk``: the median over dots of each patch's mean over r < 1.0 mm (a symmetric region: the
  odd part cancels there whatever the light, and to first order whatever the centring);
- ``sharp``: the paper texture's high-frequency energy (grey minus its Gaussian blur of 0.13 mm,
  its variance over the dots at each pixel, so the deterministic dot shading drops out) at
  r < 0.3 mm over that in the paper ring (1: as sharp as the paper);
- ``sharp_m``: the same at 0.3-0.65 mm.

Each about the annotated centres, about the same moved by the median patch's gradient-energy
centroid (a centre found without knowing the kind), and with --detected about the dots the
inspection found under --light top (the centres a cue in the pipeline would see). With --paper,
per page, the paper texture's sharpness among the dots over that in the margins.
Result on DSBI: nothing separates bumps from pits (benchmarks/README.md, session 13, "from the
glass"); the annotated centres' apparent separation is the annotations' offset.

Rendered scenes (synth's nominal sheet, seen from the front and from its back) are measured the
same way about their true centres, for sanity: the renderer has no glass.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

#: radii of the measuring regions, mm
CENTRE_MM = 0.3
SLOPE_MM = 0.65
DISK_MM = 1.0
PAPER_MM = (1.15, 1.45)
HALF_MM = 1.6
#: the high-pass's Gaussian, mm (one pixel at 200 dpi)
HIGHPASS_MM = 0.127
MIN_DOTS = 40


def patches(grey: np.ndarray, xy: np.ndarray, half_px: int) -> np.ndarray:
    """(N, 2h+1, 2h+1) patches of `grey` centred (bilinear, sub-pixel) on the points `xy`."""
    size = 2 * half_px + 1
    g = np.arange(-half_px, half_px + 1, dtype=np.float32)
    out = np.empty((len(xy), size, size), np.float32)
    for i, (x, y) in enumerate(xy):
        mx = (g[None, :] + np.float32(x)).repeat(size, 0)
        my = (g[:, None] + np.float32(y)).repeat(size, 1)
        out[i] = cv2.remap(grey, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    return out


def cues(grey: np.ndarray, xy: np.ndarray, px_per_mm: float, recentre: int = 0) -> dict | None:
    """The even-part and sharpness cues of the dots at `xy` (see the module's note)."""
    half = int(np.ceil(HALF_MM * px_per_mm))
    h, w = grey.shape
    inside = (xy[:, 0] > half + 2) & (xy[:, 1] > half + 2) & (xy[:, 0] < w - half - 3) & (xy[:, 1] < h - half - 3)
    xy = xy[inside]
    if len(xy) < MIN_DOTS:
        return None
    yy, xx = np.mgrid[-half:half + 1, -half:half + 1]
    r_mm = np.hypot(xx, yy) / px_per_mm
    centre, slope = r_mm < CENTRE_MM, (r_mm >= CENTRE_MM) & (r_mm < SLOPE_MM)
    disk, paper = r_mm < DISK_MM, (r_mm >= PAPER_MM[0]) & (r_mm < PAPER_MM[1])
    p = patches(grey, xy, half)
    t = np.median(p, axis=0)
    t = t - np.median(t[paper])
    shift = np.zeros(2)
    for _ in range(recentre):
        # the template's centre by a rule that does not know the kind of dot: the centroid of its
        # gradient energy (turning the image by 180 deg turns the centroid with it)
        g = cv2.GaussianBlur(t, (0, 0), HIGHPASS_MM * px_per_mm)
        energy = (cv2.Sobel(g, cv2.CV_32F, 1, 0) ** 2 + cv2.Sobel(g, cv2.CV_32F, 0, 1) ** 2) * (r_mm < 1.3)
        step = np.array([(energy * xx).sum(), (energy * yy).sum()]) / energy.sum()
        shift += step
        p = patches(grey, xy + shift, half)
        t = np.median(p, axis=0)
        t = t - np.median(t[paper])
    even, odd = (t + t[::-1, ::-1]) / 2, (t - t[::-1, ::-1]) / 2
    odd_rms = float(np.sqrt(np.mean(odd[r_mm < 1.1] ** 2)))
    per_dot = p - np.median(p[:, paper], axis=1)[:, None, None]
    disk_mean = np.median(per_dot[:, disk].mean(axis=1))
    sigma_px = HIGHPASS_MM * px_per_mm
    hp = grey - cv2.GaussianBlur(grey, (0, 0), sigma_px)
    q = patches(hp, xy + shift, half)
    var = q.var(axis=0)
    return {"dots": int(len(xy)), "odd_rms": odd_rms, "shift_px": shift,
            "even_c": float(even[centre].mean()) / odd_rms, "even_m": float(even[slope].mean()) / odd_rms,
            "disk": float(disk_mean) / odd_rms,
            "sharp": float(var[centre].mean() / var[paper].mean()),
            "sharp_m": float(var[slope].mean() / var[paper].mean())}


def colour_cues(bgr: np.ndarray, xy: np.ndarray, px_per_mm: float, recentre: int = 0) -> dict | None:
    """:func:`cues` in the blue and the red channel: ``br_even_c`` and ``br_disk``, the blue
    channel's `even_c` and `disk` minus the red's (each in its own channel's odd amplitude), and
    ``odd_b_over_r``, the blue channel's odd amplitude over the red's. (A lighter, less saturated
    dot on tinted paper raises the blue channel more than the red.)"""
    blue = cues(np.ascontiguousarray(bgr[:, :, 0]), xy, px_per_mm, recentre)
    red = cues(np.ascontiguousarray(bgr[:, :, 2]), xy, px_per_mm, recentre)
    if blue is None or red is None:
        return None
    return {"br_even_c": blue["even_c"] - red["even_c"], "br_disk": blue["disk"] - red["disk"],
            "odd_b_over_r": blue["odd_rms"] / red["odd_rms"]}


def _inspected_dots(img: Path):
    """The dots of a page found by the inspection under --light top (both sides), in the scan's pixels."""
    import pandas as pd
    from dsbi import DPI

    from braillecheck.dots import DotOptions
    from braillecheck.errors import BrailleCheckError
    from braillecheck.pipeline import Inspector

    found = []
    for side in ("both", "recto", "verso"):
        try:
            res = Inspector(dpi=DPI, side=side, dot_options=DotOptions(light="top", mode="embossed")).inspect(img)
        except BrailleCheckError:
            continue
        found.append(res.dots[["x_px", "y_px"]])
        if side == "both":
            break
    return pd.concat(found).to_numpy(float) if found else np.zeros((0, 2))


def dsbi_rows(folder: Path, detected: bool = False):
    """Per page and kind: the cues about the annotated centres, about the same recentred by the
    template's gradient-energy centroid, and (`detected`) about the inspection's own dots that match
    an annotation of that kind within 0.6 mm."""
    from dsbi import MATCH_MM, PX_PER_MM, load_annotation, match, pages

    for img, recto_txt, verso_txt in pages(folder):
        bgr = cv2.imread(str(img)).astype(np.float32)
        grey = cv2.imread(str(img), cv2.IMREAD_GRAYSCALE).astype(np.float32)
        size = (grey.shape[1], grey.shape[0])
        det = _inspected_dots(img) if detected else None
        for kind, txt in (("bump", recto_txt), ("pit", verso_txt)):
            ann = load_annotation(txt, size) if txt.exists() else {"xy": np.zeros((0, 2))}
            if len(ann["xy"]) < MIN_DOTS:
                continue
            centres = {"annotated": (ann["xy"], 0), "recentred": (ann["xy"], 3)}
            if det is not None:
                m = match(det, ann["xy"], MATCH_MM * PX_PER_MM)
                if len(m) >= MIN_DOTS:
                    centres["detected"] = (det[m[:, 0]], 0)
            row = {}
            for mode, (xy, recentre) in centres.items():
                c = cues(grey, xy, PX_PER_MM, recentre)
                colour = colour_cues(bgr, xy, PX_PER_MM, recentre)
                row[mode] = {**c, **colour} if c and colour else None
            yield img.stem, kind, row


def paper_rows(folder: Path):
    """Per page: the paper texture's high-frequency energy (grey minus its Gaussian blur of 0.13 mm,
    over the local brightness, so stains do not count as blur) among the dots (inside the dots'
    bounding box, 1.4 mm or more from every annotated dot of either kind) and in the margins (8 mm
    or more from every dot), both on unstained paper (within 15 % of the page's median brightness).
    A sheet whose bumps face the glass holds its paper off the glass among them; a pits-only sheet
    seen from its back lies on the glass there."""
    from dsbi import PX_PER_MM, load_annotation, pages
    from scipy.ndimage import distance_transform_edt

    border_px = 60
    for img, recto_txt, verso_txt in pages(folder):
        grey = cv2.imread(str(img), cv2.IMREAD_GRAYSCALE).astype(np.float32)
        h, w = grey.shape
        xy = np.concatenate([load_annotation(t, (w, h))["xy"] for t in (recto_txt, verso_txt) if t.exists()])
        if len(xy) < MIN_DOTS:
            continue
        free = np.ones_like(grey, bool)
        ij = np.round(xy).astype(int)
        free[np.clip(ij[:, 1], 0, h - 1), np.clip(ij[:, 0], 0, w - 1)] = False
        dist_mm = distance_transform_edt(free) / PX_PER_MM
        local = cv2.GaussianBlur(grey, (0, 0), 2 * PX_PER_MM)
        hp = (grey - cv2.GaussianBlur(grey, (0, 0), HIGHPASS_MM * PX_PER_MM)) / np.maximum(local, 1)
        energy = cv2.GaussianBlur(hp ** 2, (0, 0), 1.0)
        (x0, y0), (x1, y1) = xy.min(0), xy.max(0)
        yy, xx = np.mgrid[0:h, 0:w]
        inbox = (xx > x0) & (xx < x1) & (yy > y0) & (yy < y1)
        inner = (xx > border_px) & (xx < w - border_px) & (yy > border_px) & (yy < h - border_px)
        clean = inner & (local > 0.85 * np.median(local[inner]))
        among = float(np.sqrt(np.median(energy[inbox & (dist_mm > 1.4) & clean])))
        margin = float(np.sqrt(np.median(energy[~inbox & (dist_mm > 8) & clean])))
        yield img.stem, among, margin


def synth_rows(seeds):
    from braillecheck import scenes

    for seed in seeds:
        for face in ("front", "back"):
            for elevation_deg in (25.0, 35.0, 45.0):
                cond = scenes.NOMINAL.replace(name=f"{face}_{elevation_deg:.0f}", face=face,
                                              light_elevation_deg=elevation_deg)
                scene = scenes.render_condition(cond, seed=seed)
                grey = scene.image.astype(np.float32)
                if grey.ndim == 3:
                    grey = cv2.cvtColor(grey, cv2.COLOR_BGR2GRAY)
                xy = np.array([[d["x_px"], d["y_px"]] for d in scene.truth["dots"] if d.get("in_frame", True)])
                px_per_mm = float(scene.truth["px_per_mm"])
                yield (f"synth s{seed} el{elevation_deg:.0f}", "pit" if face == "back" else "bump",
                       {"annotated": cues(grey, xy, px_per_mm), "recentred": cues(grey, xy, px_per_mm, recentre=3)})


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", nargs="?", default=str(Path(__file__).resolve().parents[2] / "shared" / "datasets"
                                                         / "dsbi-train"))
    ap.add_argument("--no-dsbi", action="store_true")
    ap.add_argument("--no-synth", action="store_true")
    ap.add_argument("--seeds", default="1")
    ap.add_argument("--detected", action="store_true", help="also about the dots an inspection (--light top) found")
    ap.add_argument("--paper", action="store_true", help="also the paper's sharpness among the dots and in the margins")
    a = ap.parse_args()
    keys = ("even_c", "even_m", "disk", "sharp", "sharp_m", "br_even_c", "br_disk", "odd_b_over_r")
    rows = []
    if not a.no_dsbi:
        rows += list(dsbi_rows(Path(a.folder), a.detected))
    if not a.no_synth:
        rows += list(synth_rows([int(s) for s in a.seeds.split(",")]))
    if a.paper and not a.no_dsbi:
        print("| page | paper texture among the dots (relative rms) | in the margins | among / margins |")
        print("|---|---|---|---|")
        for page, among, margin in paper_rows(Path(a.folder)):
            print(f"| {page} | {among:.4f} | {margin:.4f} | {among / margin:.3f} |")
    modes = [m for m in ("annotated", "recentred", "detected") if any(row.get(m) for _, _, row in rows)]
    for mode in modes:
        print(f"\n### centres: {mode}\n")
        print("| page | kind | dots | shift x, y px | odd rms (grey) | " + " | ".join(keys) + " |")
        print("|---" * (5 + len(keys)) + "|")
        for page, kind, row in rows:
            c = row.get(mode)
            if c:
                print(f"| {page} | {kind} | {c['dots']} | {c['shift_px'][0]:+.2f}, {c['shift_px'][1]:+.2f} | "
                      f"{c['odd_rms']:.1f} | " + " | ".join(f"{c[k]:+.3f}" if k in c else "" for k in keys) + " |")
        for group in ("dsbi", "synth"):
            sel = [(k, row[mode]) for p, k, row in rows
                   if p.startswith("synth") == (group == "synth") and row.get(mode)]
            if not sel:
                continue
            print(f"\n{group}, {mode}: bumps' range | pits' range | margin (smallest bump - largest pit; "
                  f"smallest pit - largest bump)")
            for key in keys:
                b = np.array([c[key] for k, c in sel if k == "bump" and key in c])
                p = np.array([c[key] for k, c in sel if k == "pit" and key in c])
                if len(b) and len(p):
                    print(f"  {key}: {b.min():+.3f}..{b.max():+.3f} | {p.min():+.3f}..{p.max():+.3f} | "
                          f"{b.min() - p.max():+.3f}; {p.min() - b.max():+.3f}")


if __name__ == "__main__":
    main()
