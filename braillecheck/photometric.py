"""One sheet, N images under known lights: registration, normals, heights, inspection.

Camera (``--calibration``): the camera and the sheet stay put; every image is rectified
with the same maps. The dots are detected on each image (with that image's light) only
to check that they line up: a sheet that moved between shots is refused.

Scanner (``--dpi``/``--px-per-mm``): the lamp is fixed and the sheet is turned between
scans. Each scan's dots are detected (with the first light's direction: the lamp, as the
scanner sees it), matched to the first scan's under a turn of 0, 90, 180 or 270 deg and
a similarity fitted to them (OpenCV, RANSAC); each scan is warped onto the first. The
light a scan saw, in the first scan's frame, is the lamp turned by the registration's
angle: that angle is used (an entry of ``--lights`` more than 20 deg from it is an
error).

Then (height.py) the normals from all N, the height map, and each dot's height and
shape; dots of FIT_MIN_HEIGHT_MM and up (turned scans: FIT_MIN_HEIGHT_SCAN_MM) are
measured instead by fitting a rendered cap to the N images (height_fit.py), which sees
the rise no light shades in its cast shadows. For turned scans the fit first measures
each scan's residual shift from the tallest dots' shadows.

The dots themselves are found, as for one image, on an image relit from the normals:
lit from the first light's azimuth at RELIGHT_ELEVATION_DEG, with no cast shadows
and no albedo (ink, stains and paper texture do not show), so that a low dot
shades about as clearly as a tall one.
"""

from __future__ import annotations

import dataclasses
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from .errors import BrailleCheckError, InspectionFailed
from .lights import Light
from .options import DotSettings, InspectSettings

#: The relit detection image's light elevation: low, so that a 0.1 mm dot's slopes shade
#: strongly while a tall dot's far side saturates to the ambient level.
RELIGHT_ELEVATION_DEG = 15.0
#: On the relit image (no albedo, no cast shadows, the noise of N images averaged) a dot is
#: kept down to this share of the sheet's typical dot (one image: DotOptions.min_strength),
#: so that low, flattened and burst dots are found and measured.
LIT_MIN_STRENGTH = 0.15
#: A sheet that moved between camera shots by more than this (at any dot) is refused.
MAX_MOVE_MM = 0.1
#: The dots' discs where a dark light counts as an attached shadow: base radius plus this.
ATTACHED_MARGIN_MM = 0.0
#: Image values at or above this (full scale 1) are taken as clipped.
SATURATED = 0.985
#: After registration, scans whose matched dots still disagree by more than this (rms) are refused.
MAX_REGISTRATION_RMS_MM = 0.12
#: Dots whose integrated height is at least this are measured by the model fit
#: (height_fit.py) instead. Camera: below it integration is as good (measured on tuning
#: seeds) and the fit costs time. Turned scans: every dot, since the normals of scans
#: registered by their dot centres mix slightly shifted scans (about 0.04 mm, the lean of
#: each scan's centres towards its light), which costs integration 0.01 mm already at 0.2 mm,
#: while the fit sees the scans moved by the measured shifts.
FIT_MIN_HEIGHT_MM = 0.3
FIT_MIN_HEIGHT_SCAN_MM = 0.05
#: Turned scans: how many of the tallest dots measure each scan's residual shift (0: none).
FIT_SHIFT_DOTS = 6
#: check_elevation: the dots it uses, and the offset over which it adds a note.
ELEVATION_DOTS = 6
ELEVATION_NOTE_DEG = 3.0


def _detect(rect, valid, px_per_mm, opts, light: str, diameters: list | None = None):
    """The dots' centres (N, 2) detected on one image under its light, rectified pixels; `diameters` gets the
    (N,) base diameters (mm) that image reads, as one image's inspection (``inspect --light``) measures them."""
    from .dots import detect_dots

    o = dataclasses.replace(opts, light=light, mode="embossed", detector="matched", centre="circle")
    # (the centres register the views by their lean towards each light: read as the height fit models them, not
    # below the highlights' clipping level: test_height's turned scans' tall dots 0.02 -> 0.039 mm rms with it)
    found, _ = detect_dots(rect, valid, px_per_mm, o, sides=("recto",), ceiling=False)
    if diameters is not None:
        diameters.append(found["diameter_mm"].to_numpy(np.float64))
    return found[["x_rect_px", "y_rect_px"]].to_numpy(np.float64)


#: a dot of the relit image takes an image's diameter from that image's detection within this share of the
#: nominal dot radius (the centres lean towards each light by up to a few hundredths of a mm)
DIAMETER_MATCH_RADII = 0.5


#: fewest dots read on both the relit image and the images alone to measure the relit image's diameter bias
RELIT_BIAS_MIN_DOTS = 10


def image_diameters(points_px: list, diameters: list, centres_px: np.ndarray, px_per_mm: float,
                    nominal_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """(the median diameter over the images, mm, NaN where no image measured it; how many images did) for the dots
    at `centres_px` (N, 2, the first image's rectified pixels): each image's detections `points_px[k]` (in that frame)
    with their diameters `diameters[k]`, matched to the nearest within DIAMETER_MATCH_RADII nominal radii.

    The relit detection image (:func:`inspect_lit`) is shaded as no photo is (a 15 deg light without cast shadows,
    the normals' own smoothing): its base circles read a nominal 1.45 mm dot 0.2 mm small. Each image alone is a
    photo under one light, whose diameters the single-light path measures (new user 23's H3)."""
    from scipy.spatial import cKDTree

    n = len(centres_px)
    got = np.full((len(points_px), n), np.nan)
    for k, (pts, dia) in enumerate(zip(points_px, diameters)):
        if not len(pts) or not n:
            continue
        dist, j = cKDTree(pts).query(centres_px)
        near = dist <= DIAMETER_MATCH_RADII * nominal_mm / 2 * px_per_mm
        got[k, near] = dia[j[near]]
    seen = np.isfinite(got).sum(0)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        med = np.nanmedian(got, axis=0) if len(points_px) else np.full(n, np.nan)
    return med, seen


def register_dots(ref_px: np.ndarray, mov_px: np.ndarray, px_per_mm: float, turns_deg=(0,), centre=None,
                  match_mm: float = 0.6):
    """Similarity taking the dots `mov_px` onto `ref_px` (both (N, 2) px).

    Tries each turn in turns_deg (about `centre`), finds the translation by voting on all
    pairwise differences (0.25 mm bins), then refines a similarity on the nearest pairs
    within match_mm (cv2.estimateAffinePartial2D, RANSAC). Returns (2x3 matrix,
    matched share of the smaller set, rms residual in mm, turn in deg of the fitted
    matrix).
    """
    import cv2
    from scipy.spatial import cKDTree

    if len(ref_px) < 6 or len(mov_px) < 6:
        raise InspectionFailed(f"too few dots to register the images ({len(ref_px)} and {len(mov_px)}): they "
                               f"could not be read as braille")
    centre = np.zeros(2) if centre is None else np.asarray(centre, float)
    tree = cKDTree(ref_px)
    best = None
    tol = match_mm * px_per_mm
    for turn in turns_deg:
        a = np.radians(turn)
        R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        m = (mov_px - centre) @ R.T + centre
        sub_r = ref_px[:: max(1, len(ref_px) // 600)]
        sub_m = m[:: max(1, len(m) // 600)]
        diff = (sub_r[:, None, :] - sub_m[None, :, :]).reshape(-1, 2)
        b = 0.25 * px_per_mm
        key = np.round(diff / b).astype(np.int64)
        uniq, counts = np.unique(key, axis=0, return_counts=True)
        t0 = uniq[np.argmax(counts)] * b
        M = np.hstack([R, (centre - R @ centre + t0)[:, None]])
        for _ in range(3):
            moved = mov_px @ M[:, :2].T + M[:, 2]
            dist, idx = tree.query(moved, distance_upper_bound=tol)
            ok = np.isfinite(dist)
            if ok.sum() < 6:
                break
            M2, inl = cv2.estimateAffinePartial2D(mov_px[ok], ref_px[idx[ok]], method=cv2.RANSAC,
                                                  ransacReprojThreshold=0.25 * px_per_mm)
            if M2 is None:
                break
            M = M2
        moved = mov_px @ M[:, :2].T + M[:, 2]
        dist, idx = tree.query(moved, distance_upper_bound=tol)
        ok = np.isfinite(dist)
        # each reference dot counts once, however many moved dots landed on it
        share = len(np.unique(idx[ok])) / min(len(ref_px), len(mov_px))
        rms = float(np.sqrt(np.mean(dist[ok] ** 2)) / px_per_mm) if ok.any() else np.inf
        if best is None or share > best[1] + 1e-9:
            best = (M, float(share), rms, float(np.degrees(np.arctan2(M[1, 0], M[0, 0]))))
    return best


#: an image whose shading points further than this from its --lights entry's direction is said to disagree with it
#: (a named light's axis is measured within 20 deg of it elsewhere: dots.light.light_direction)
LIGHT_DISAGREE_DEG = 45.0


def _lights_disagree(rects, valid, px_per_mm: float, lights, labels, nominal_diameter_mm: float) -> str:
    """Each image's light as its own shading shows it (the dots' axis, its sign by the majority of the dots: bumps)
    against its --lights entry: the entries that disagree, named with the light their image shows, or ''. Only for
    images whose dots show one clear axis (20 or more strong responses, coherence 0.5 or more)."""
    from .dots import local_contrast
    from .dots.light import light_direction

    named = {0: "right", 90: "bottom", 180: "left", 270: "top"}
    wrong = []
    for i, (r, lt, lab) in enumerate(zip(rects, lights, labels)):
        ev: dict = {}
        u, _, _ = light_direction(local_contrast(r, valid, px_per_mm), px_per_mm, nominal_diameter_mm, "auto", ev)
        if ev.get("peaks", 0) < 20 or ev.get("coherence", 0) < 0.5:
            continue
        seen = float(np.degrees(np.arctan2(u[1], u[0]))) % 360
        if abs(_angle_diff(seen, lt.azimuth_deg)) > LIGHT_DISAGREE_DEG:
            side = named.get(int(round(seen / 90)) * 90 % 360)
            wrong.append(f"entry {i + 1} ({lt.label or f'{lt.azimuth_deg:g}'}) for {lab}, whose shading shows its "
                         f"light from {seen:.0f} deg (about {side})")
    if not wrong:
        return ""
    return (f"--lights {'; '.join(wrong)}: the wrong light makes its dots' shading lean another way, which reads as "
            "a move; give each image's own light, in the images' order")


def _angle_diff(a: float, b: float) -> float:
    return float((a - b + 180) % 360 - 180)


def inspect_lit(inspector, images, lights: list[Light], name: str | None = None, names=None,
                check_elevation: bool = False):
    """Inspect one sheet from N images under known lights; returns an InspectionResult with
    height_mm and shape in its dots, dot_height rows in its measurements, and
    ``result.height_map`` (the rectified height map, mm over the paper).

    Parameters
    ----------
    inspector : pipeline.Inspector (its scale, profile and dot options are used).
    images : N image files (or float arrays in [0, 1]), one per light.
    lights : N lights (lights.parse_lights), in the rectified (camera) or first scan's frame.
    check_elevation : also measure how far the lights' elevation is off, from the tallest
        dots (height_fit.estimate_elevation_offset; tens of CPU seconds): in
        ``summary["photometric"]["elevation_offset_deg"]``, and a note when over
        ELEVATION_NOTE_DEG.
    """
    import cv2

    from . import height as HT
    from . import height_fit as HF
    from .dots import local_contrast, paper_mask
    from .fileio import read_gray

    t0 = time.perf_counter()
    if len(images) != len(lights):
        from .words import counted

        raise BrailleCheckError(f"{counted(len(images), 'image')} but --lights has "
                                f"{counted(len(lights), 'entry', 'entries')}: give one light "
                                "per image, in the same order")
    labels = names or [str(p) if isinstance(p, (str, Path)) else f"image {i + 1}" for i, p in enumerate(images)]
    imgs = []
    for p, _lab in zip(images, labels):
        img = read_gray(p, "sheet image") if isinstance(p, (str, Path)) else np.asarray(p, np.float32)
        if img.max() > 1.5:
            img = img / 255.0
        imgs.append(img.astype(np.float32))
    name = name or (Path(images[0]).stem if isinstance(images[0], (str, Path)) else "sheet")
    camera = inspector.camera is not None
    if camera:
        for img, lab in zip(imgs[1:], labels[1:]):
            if img.shape != imgs[0].shape:
                raise BrailleCheckError(f"{lab}: is {img.shape[1]}x{img.shape[0]} px but {labels[0]} is "
                                        f"{imgs[0].shape[1]}x{imgs[0].shape[0]} px: the images of one sheet "
                                        "come from one camera")
    rectifier, note = inspector.rectifier_for(imgs[0].shape[1], imgs[0].shape[0])
    s = rectifier.px_per_mm
    rects, valid = [], None
    for img in imgs:
        if camera:
            r, v = rectifier.rectify(img)
        else:
            r, v = img, np.ones(img.shape, bool)
        rects.append(r)
        valid = v if valid is None else valid
    # --- registration / the sheet did not move
    opts = inspector.dot_options
    registration = []
    image_dia: list = []  # each image's diameters (one image's inspection), for the relit image's dots
    ref = _detect(rects[0], valid, s, opts, lights[0].detector_light, image_dia)
    image_pts = [ref]  # each image's detections in the first image's frame
    used_lights = [lights[0]]
    for k in range(1, len(rects)):
        lt = lights[k]
        if camera:
            mov = _detect(rects[k], valid, s, opts, lt.detector_light, image_dia)
            M, share, rms, turn = register_dots(ref, mov, s, (0,))
            image_pts.append(mov)  # (the camera and the sheet stay put: the frame is the first image's)
            # how far the fitted motion moves the dots of the sheet
            moved = ref @ M[:, :2].T + M[:, 2] - ref
            worst = float(np.abs(np.hypot(*moved.T)).max() / s) if len(ref) else 0.0
            if share < 0.8 or worst > MAX_MOVE_MM:
                wrong = _lights_disagree(rects, valid, s, lights, labels, inspector.profile.dot_diameter_mm.nominal)
                if wrong:  # (new user 24: one wrong --lights entry was blamed on the sheet or the camera moving)
                    raise BrailleCheckError(f"{labels[k]}: the dots do not line up with {labels[0]}'s (moved by up to "
                                            f"{worst:.2f} mm): {wrong}")
                raise BrailleCheckError(f"{labels[k]}: the dots do not line up with {labels[0]}'s (moved by up to "
                                        f"{worst:.2f} mm, {share:.0%} of the dots matched): the sheet or the camera "
                                        "moved between shots; take the images again without touching either")
            registration.append({"image": labels[k], "matched_share": round(share, 4), "moved_mm": round(worst, 4)})
            used_lights.append(lt)
        else:
            mov = _detect(rects[k], np.ones(rects[k].shape, bool), s, opts, lights[0].detector_light, image_dia)
            c = np.array([rects[k].shape[1] - 1, rects[k].shape[0] - 1]) / 2
            M, share, rms, turn = register_dots(ref, mov, s, (0, 90, 180, 270), centre=c)
            image_pts.append(mov @ M[:, :2].T + M[:, 2])  # warped onto the first scan as the scan is below
            if share < 0.6 or rms > MAX_REGISTRATION_RMS_MM:
                why = (f"only {share:.0%} of the dots matched" if share < 0.6 else
                       f"{share:.0%} matched, but {rms:.2f} mm rms after registration, above "
                       f"{MAX_REGISTRATION_RMS_MM:g} mm")
                raise BrailleCheckError(f"{labels[k]}: its dots do not match {labels[0]}'s ({why}): not the same "
                                        "sheet, or it moved or bent during the scan")
            expect = _angle_diff(lt.azimuth_deg, lights[0].azimuth_deg)
            if abs(_angle_diff(turn, expect)) > 20:
                raise BrailleCheckError(f"{labels[k]}: the sheet is turned by {turn:.0f} deg against {labels[0]}, "
                                        f"but --lights says its light comes from {lt.label} ({expect:.0f} deg from "
                                        "the first): with a fixed lamp the two must agree")
            rects[k] = cv2.warpAffine(rects[k], M, (rects[0].shape[1], rects[0].shape[0]), flags=cv2.INTER_CUBIC,
                                      borderMode=cv2.BORDER_REPLICATE)
            cover = cv2.warpAffine(np.ones(imgs[k].shape, np.uint8), M, (rects[0].shape[1], rects[0].shape[0]),
                                   flags=cv2.INTER_NEAREST, borderValue=0)
            valid = valid & (cover > 0)
            used_lights.append(Light((lights[0].azimuth_deg + turn) % 360, lt.elevation_deg, lt.label))
            registration.append({"image": labels[k], "matched_share": round(share, 4), "rms_mm": round(rms, 4),
                                 "turn_deg": round(turn, 3), "shift_px": [round(float(M[0, 2]), 2),
                                                                          round(float(M[1, 2]), 2)]})
    t_reg = time.perf_counter() - t0
    # --- normals and the height map
    t = time.perf_counter()
    sheet = paper_mask(rects[0], valid, s)
    ratios = np.stack([local_contrast(r, valid, s) + 1.0 for r in rects])
    ambient = HT.estimate_ambient(ratios, sheet)
    L = np.array([lt.vector for lt in used_lights])
    # a clipped highlight is no measurement: those pixels (and their neighbours, which the
    # rectification's interpolation mixed with them) are left out for that light
    kernel = np.ones((3, 3), np.uint8)
    usable = np.stack([cv2.dilate((r >= SATURATED).astype(np.uint8), kernel) == 0 for r in rects])
    saturated_share = [round(float(1 - u[sheet].mean()), 5) if sheet.any() else 0.0 for u in usable]
    n, ok, albedo = HT.normals(ratios, L, ambient, valid, usable)
    t_height = time.perf_counter() - t
    # --- the dots, found on the relit image
    az = np.radians(used_lights[0].azimuth_deg)
    e = np.radians(RELIGHT_ELEVATION_DEG)
    lv = np.array([np.cos(e) * np.cos(az), np.cos(e) * np.sin(az), np.sin(e)])
    relit = 0.3 + 0.7 * np.clip(n @ lv, 0, None) / lv[2]
    relit = np.where(valid, 0.75 * relit / max(float(np.median(relit[sheet])) if sheet.any() else 1.0, 1e-6), 0.3)
    relit = relit.astype(np.float32)
    ins = inspector
    saved = ins.dot_options, ins.dot_settings
    ins.dot_options = dataclasses.replace(saved[0], light=f"{used_lights[0].azimuth_deg:g}", mode="embossed",
                                          min_strength=min(saved[0].min_strength, LIT_MIN_STRENGTH))
    ins.dot_settings = DotSettings.parse(ins.dot_options)
    lit_info: dict = {}

    def as_one_image(dots):  # the relit image's dots get the diameters the images themselves read
        centres_px = rectifier.plane_to_rect_px(dots[["plane_x_mm", "plane_y_mm"]].to_numpy())
        med, seen = image_diameters(image_pts, image_dia, centres_px, s, ins.profile.dot_diameter_mm.nominal)
        relit_mm = dots["diameter_mm"].to_numpy(np.float64)
        # a dot no image detects alone (a low dot, found on the relit image only) keeps its relit diameter, less the
        # relit image's bias measured on the dots both read (their median difference)
        both = np.isfinite(med) & np.isfinite(relit_mm)
        bias = float(np.median(relit_mm[both] - med[both])) if both.sum() >= RELIT_BIAS_MIN_DOTS else None
        lit_info.update(relit_median_mm=float(np.nanmedian(relit_mm)) if np.isfinite(relit_mm).any() else None,
                        images_median_mm=float(np.nanmedian(med)) if np.isfinite(med).any() else None,
                        relit_bias_mm=bias, from_relit=int((seen == 0).sum()))
        dots["diameter_mm"] = np.where(np.isfinite(med), med, relit_mm - (bias or 0.0))

    ins.__dict__["_lit_diameters"] = as_one_image
    try:
        res = ins.inspect(None, name=name, rectified=(relit, valid, rectifier, note))
    except BrailleCheckError as exc:  # the relit image's light is the first --lights entry's, which the user gave as
        # that, not as light= (new user 24: --side verso with --lights was told "under the light given (--light 270)")
        first = f"the first --lights entry's light ({lights[0].label or f'{lights[0].azimuth_deg:g}'})"
        given = f"{used_lights[0].azimuth_deg:g}"
        why = (str(exc).replace(f"under the light given (light={given})", f"under {first}")
               .replace(f"under the light given (--light {given})", f"under {first}")
               .replace("check also light= (where the light comes from)", "check also --lights' entries")
               .replace("check also --light (where the light comes from)", "check also --lights' entries"))
        if why == str(exc):
            raise
        said = type(exc)(why)
        said.__dict__.update(exc.__dict__)  # (its param, the detection a batch reads)
        raise said from None
    finally:
        ins.dot_options, ins.dot_settings = saved
        ins.__dict__.pop("_lit_diameters", None)
    # --- the normals again, now that the dots are known (a light that leaves a pixel on a dot
    # dark is an attached shadow there, which tells which way the surface faces), and the map
    t = time.perf_counter()
    attached = np.zeros(valid.shape, np.uint8)
    if len(res.all_dots):
        cen = rectifier.plane_to_rect_px(res.all_dots[["plane_x_mm", "plane_y_mm"]].to_numpy())
        dia = res.all_dots["diameter_mm"].to_numpy(float)
        dia = np.where(np.isfinite(dia), dia, ins.profile.dot_diameter_mm.nominal)
        for (x, y), dd in zip(cen, dia):
            # inside the base only: just outside it a dark light is the dot's own cast shadow
            cv2.circle(attached, (int(round(x)), int(round(y))),
                       max(1, int(round((dd / 2 + ATTACHED_MARGIN_MM) * s))), 1, -1)
    plane = res.dot_plane.loc[res.dots["dot_id"]].to_numpy()
    centres = rectifier.plane_to_rect_px(plane)
    diam = res.dots["diameter_mm"].to_numpy()

    def integrated(ratios, usable):
        n, ok, albedo = HT.normals(ratios, L, ambient, valid, usable, attached.astype(bool))
        ok &= valid
        p, q = HT.gradients(n, ok)
        p[~valid], q[~valid] = 0.0, 0.0
        hmap = HT.integrate(p, q, s)
        hd = HT.dot_heights(hmap, centres, s, diam, ins.profile.dot_diameter_mm.nominal, valid=sheet)
        return ok, albedo, hmap, hd

    ok, albedo, hmap, hd = integrated(ratios, usable)
    # --- turned scans: the registration by dot centres leaves each scan off by the lean of
    # its centres towards its light; the tall dots' shadows measure it, and the fit sees the
    # scans moved by it (the normals keep the unmoved scans: resampling them again costs
    # the low dots more than the shift does)
    shifts = np.zeros((len(L), 2))
    fit_ratios = ratios
    if not camera and len(res.dots) and FIT_SHIFT_DOTS:
        shifts = HF.image_shifts(ratios, L, ambient, centres, s, diam / 2,
                                 hd["height_mm"].to_numpy(), n_dots=FIT_SHIFT_DOTS, valid=sheet)
        from scipy.ndimage import shift as nd_shift

        fit_ratios = np.stack([r if k == 0 else nd_shift(r, (-shifts[k, 1] * s, -shifts[k, 0] * s), order=1,
                                                          mode="nearest") for k, r in enumerate(ratios)])
    t_height += time.perf_counter() - t
    # --- per-dot heights: integrated, or (taller dots, whose steepest rise no light sees)
    # fitted as a rendered cap to the N images. The fit sees the images as they are (over
    # the local paper level), not divided by the photometric albedo: that albedo is what
    # makes the images agree with the normals, errors and all, so dividing by it would
    # hand the fit the integration's own error. A dot whose radial profile is not a dome
    # (flat-topped, burst) is no cap: it keeps its integrated height.
    t = time.perf_counter()
    h_int = hd["height_mm"].to_numpy()
    method = np.where(np.isfinite(h_int), "integrated", "")
    shapes = [HT.dot_shape(pr, h) for pr, h in zip(hd["profile"], hd["height_mm"])]
    domed = np.array([sh in ("domed", "") for sh in shapes], bool)
    tall = np.isfinite(h_int) & domed & (h_int >= (FIT_MIN_HEIGHT_MM if camera else FIT_MIN_HEIGHT_SCAN_MM))
    if tall.any():
        fitted = HF.fit_dot_heights(fit_ratios, L, ambient, centres, s, diam / 2, h_int,
                                    fit=tall, valid=sheet, usable=usable)
        use = tall & fitted["ok"].to_numpy(bool)
        hd.loc[use, "height_mm"] = fitted["height_mm"].to_numpy()[use]
        method = np.where(use, "fitted", method)
    elevation_offset = None
    if check_elevation and len(res.dots):
        elevation_offset, _ = HF.estimate_elevation_offset(fit_ratios, L, ambient,
                                                           centres, s, diam / 2, hd["height_mm"].to_numpy(),
                                                           n_dots=ELEVATION_DOTS, valid=sheet)
    t_fit = time.perf_counter() - t
    res.dots["height_mm"] = hd["height_mm"].to_numpy()
    res.dots["height_method"] = method
    res.dots["shape"] = shapes
    from .height_check import add_height_rows

    add_height_rows(res, ins.profile)
    res.summary["photometric"] = {
        "images": labels, "mode": "camera" if camera else "scanner",
        "lights": [lt.as_dict() for lt in used_lights],
        "lights_given": [lt.as_dict() for lt in lights],
        "ambient_share": round(ambient, 4),
        "registration": registration,
        "detection_image": (f"relit from the normals: light from {used_lights[0].azimuth_deg:g} deg at "
                            f"{RELIGHT_ELEVATION_DEG:g} deg elevation, no shadows, no albedo"),
        "saturated_share": saturated_share,
        "normals_solved_share": round(float(ok[sheet].mean()) if sheet.any() else 0.0, 4),
        "paper_rms_mm_median": (round(float(np.nanmedian(hd["paper_rms_mm"])), 5) if len(hd) else None),
        "image_shifts_mm": np.round(shifts, 4).tolist(),
        "fitted_dots": int((method == "fitted").sum()),
        "diameters": dict(source="each image's own detection under its light, the median over the images (the relit "
                                 "image's base circles are no photo's); a dot no image detects alone: its relit "
                                 "diameter less the relit image's bias (relit_bias_mm)",
                          **{k: (round(v, 4) if isinstance(v, float) else v) for k, v in lit_info.items()}),
        "elevation_offset_deg": None if elevation_offset is None else round(elevation_offset, 2),
        "timings_s": {"register": round(t_reg, 3), "normals_and_height_map": round(t_height, 3),
                      "fit": round(t_fit, 3),
                      "total": round(time.perf_counter() - t0, 3)},
    }
    if elevation_offset is not None and abs(elevation_offset) > ELEVATION_NOTE_DEG:
        res.summary["notes"].append(f"the tallest dots' shading and shadows fit best with every light's elevation "
                                    f"{elevation_offset:+.1f} deg from --lights: measure the elevations again "
                                    "(README: measuring the elevation)")
    worst = max(saturated_share)
    if worst > 0.005:
        res.summary["notes"].append(f"{worst:.1%} of the sheet is clipped white in at least one image: those pixels "
                                    "lose that light; expose so that the brightest flank stays below full scale")
    res.height_map = hmap
    res.height_valid = sheet

    res.relit = relit
    return res


def height_map_image(result, max_mm: float | None = None) -> np.ndarray:
    """The rectified height map over the local paper as a colour image (BGR, viridis, 0 to
    max_mm, default the tallest dot), for height_map.png."""
    import cv2
    from scipy.ndimage import median_filter

    h = result.height_map
    f = max(1, int(round(result.rectifier.px_per_mm / 2)))  # the paper level at ~2 px/mm
    small = cv2.resize(h, (max(1, h.shape[1] // f), max(1, h.shape[0] // f)), interpolation=cv2.INTER_AREA)
    paper = median_filter(small, size=int(round(6 * result.rectifier.px_per_mm / f)) | 1)
    rel = h - cv2.resize(paper, (h.shape[1], h.shape[0]), interpolation=cv2.INTER_LINEAR)
    top = max_mm or max(float(np.nanmax(result.dots["height_mm"])) if len(result.dots) else 0.0, 0.1)
    g = np.clip(rel / top * 255, 0, 255).astype(np.uint8)
    img = cv2.applyColorMap(g, cv2.COLORMAP_VIRIDIS)
    img[~result.height_valid] = 0
    return img


def run_lit(paths, settings: InspectSettings, lights_spec: str, out, *, report=None, pdf=None, meta=None,
            echo=print, err=None, check_elevation: bool = False) -> int:
    """The CLI's `inspect --lights`: the images are one sheet. Writes OUT/<sheet id>/ (the id
    from the first image's path, as a batch names it) with the usual files (dots.csv gains
    height_mm and shape) and height_map.png, complete or not at all (a temporary folder,
    renamed); returns the exit code (0 pass, 1 violations)."""
    import shutil

    from .batch import _commit, _partial_dir
    from .fileio import write_image
    from .lights import parse_lights
    from .output import write_result
    from .pipeline import user_warnings
    from .sheet_id import sheet_ids

    lights = parse_lights(lights_spec)
    if len(paths) != len(lights):
        from .words import counted

        raise BrailleCheckError(f"{counted(len(paths), 'image')} but --lights has "
                                f"{counted(len(lights), 'entry', 'entries')}: with --lights the "
                                "images are one sheet, one image per light, in the same order")
    err = err or (lambda m: print(m, file=sys.stderr))
    ins = settings.inspector()
    if ins.auto_scale:
        raise BrailleCheckError("--lights needs a known scale (--calibration, --dpi or --px-per-mm with a number): "
                                "heights are measured in mm, and --px-per-mm auto measures no absolute size")
    sid = sheet_ids([paths[0]])[0]
    t_start = time.perf_counter()
    res = inspect_lit(ins, [str(p) for p in paths], lights, name=sid, check_elevation=check_elevation)
    if getattr(settings, "messages", "library") == "cli":  # summary.json in the command line's words
        from .flags import summary_as_flags

        summary_as_flags(res.summary)
    out = Path(out)
    tmp = _partial_dir(out, sid)
    try:
        write_result(res, tmp, meta={**(meta or {}), "input": str(paths[0]), "sheet_id": sid})
        write_image(tmp / "height_map.png", height_map_image(res))
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    rec = {"id": sid, "path": str(paths[0]), "tmp": str(tmp)}
    _commit(rec, out)
    if rec.get("state") == "error":
        raise BrailleCheckError(rec["reason"])
    outdir = Path(rec["outdir"])
    for w in user_warnings(res.summary) + rec.get("warnings", []):
        err(f"braillecheck: warning: {paths[0]}: {w}")
    h = res.summary["height"]
    med = f"{h['median_mm']:.3f} mm" if h["median_mm"] is not None else "none"
    verdict = (res.summary.get("verdict") or ("pass" if res.passed else "fail")).upper()
    echo(f"{paths[0]} (+{len(paths) - 1} images): {verdict}  "
         f"{time.perf_counter() - t_start:.1f} s  ({len(res.dots)} dots, "
         f"height median {med}, {len(h['low_dots'])} below {h['low_limit_mm']:g} mm, "
         f"{len(res.violations)} violations) -> {outdir}")
    if report or pdf:
        from .report import write_report

        meta_r = {k: v for k, v in (meta or {}).items() if v}
        write_report([outdir], report, meta=meta_r or None, pdf_path=pdf)
        echo(", ".join(f"{k}: {v}" for k, v in (("report", report), ("PDF", pdf)) if v))
    return 0 if res.passed else 1
