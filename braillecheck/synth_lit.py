"""Synthetic photometric-stereo captures: one sheet, N images under known lights.

* Camera: the sheet lies still on the calibrated plane of a synthetic camera
  (synth.generate makes the calibration views and the reference view); it is rendered
  once per light with the same dots and the same paper albedo, fresh sensor noise each
  time. The lights are distant and given in the plane frame (= the rectified image).
* Scanner: a flatbed with a fixed lamp; the sheet is turned between scans (by 90 deg
  and a small jitter of angle and position, as a hand places it) and each scan is
  rendered in the scanner's own frame. The light each scan saw, in the first scan's
  frame, is in the truth.

truth.json gets a ``lit`` entry: the lights, the files and every dot with its true
height_mm (top of the dot over the paper) and shape (dome, flat, burst).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import synth as S
from .lights import Light


def _place_on_plane(camera, prvec, ptvec, spec, dots, shift_mm=(0.0, 0.0)):
    th = math.radians(spec.rotation_deg)
    Rs = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    xy = np.array([[d["x_mm"], d["y_mm"]] for d in dots])
    mid = (xy.min(0) + xy.max(0)) / 2
    centre = S._pixel_to_plane_exact(camera, prvec, ptvec, ((camera.width_px - 1) / 2, (camera.height_px - 1) / 2))
    origin = centre - Rs @ mid + np.asarray(shift_mm, float)
    out = []
    for d in dots:
        p = origin + Rs @ np.array([d["x_mm"], d["y_mm"]])
        out.append({**d, "plane_x_mm": float(p[0]), "plane_y_mm": float(p[1])})
    px = S.project(camera, prvec, ptvec, np.array([[d["plane_x_mm"], d["plane_y_mm"]] for d in out]))
    for d, p in zip(out, px):
        d["x_px"], d["y_px"] = float(p[0]), float(p[1])
    return out, origin


def render_lit_camera(outdir, spec: S.SheetSpec, lights: list[Light], *, seed: int = 0, preset: str = "bench",
                      width_px: int = 1600, height_px: int = 1200, n_views: int = 0, plane_tilt_deg=(4.0, -3.0),
                      sensor: S.SensorModel | None = None, ss: int = 3, name: str = "sheet",
                      moved: dict | None = None) -> dict:
    """Render a calibration (n_views views, a reference view) and one sheet under each light.

    Parameters
    ----------
    lights : the lights, in the plane frame.
    moved : {image index: (dx_mm, dy_mm)}: the sheet shifted on the plane for that image
        (a sheet that moved between shots).

    Returns
    -------
    The truth (also written to outdir/truth.json); ``truth["camera_model"]`` is the exact
    camera with its plane, for tests that skip calibrating.
    """
    outdir = Path(outdir)
    # exposed for photometry: paper at half scale, so that a flank facing a light does not clip
    sensor = sensor or S.SensorModel(white_level=0.5)
    truth = S.generate(outdir, seed=seed, preset=preset, width_px=width_px, height_px=height_px, n_views=n_views,
                       sheets=[], plane_tilt_deg=plane_tilt_deg, sensor=sensor, ss=ss)
    rng = np.random.default_rng(seed + 1000)
    camera = S.make_camera(preset, width_px, height_px)
    prvec, ptvec = np.array(truth["reference"]["rvec"]), np.array(truth["reference"]["tvec"])
    dots = S.sheet_dots(spec, rng)
    placed, origin = _place_on_plane(camera, prvec, ptvec, spec, dots)
    X, Y, valid = S.plane_coords(camera, prvec, ptvec, ss)
    ext = ((float(X[valid].min()) - 2, float(Y[valid].min()) - 2),
           (float(X[valid].max()) + 2, float(Y[valid].max()) + 2))
    tex = S._paper_texture(ext, rng, amp=spec.paper_texture)
    el_min = min(lt.elevation_deg for lt in lights)
    ext_name = ".jpg" if sensor.jpeg_quality else ".png"
    files = []
    still = None  # the albedo of the sheet where it lies still: sampled once (1 s a 1600 x 1200 image at ss 3)
    for k, lt in enumerate(lights):
        shift = (moved or {}).get(k)
        these = placed if shift is None else _place_on_plane(camera, prvec, ptvec, spec, dots, shift)[0]
        # the albedo moves with the sheet
        if shift is None and still is not None:
            albedo = still
        else:
            Xa, Ya = (X, Y) if shift is None else (X - shift[0], Y - shift[1])
            albedo = S._sample_texture(tex, np.where(valid, Xa, 0.0), np.where(valid, Ya, 0.0))
            still = albedo if shift is None else still
        img = S.render_sheet(camera, prvec, ptvec, spec, these, sensor, rng, ss, light=lt.vector, albedo=albedo,
                             elevation_deg=el_min, coords=(X, Y, valid))
        fname = f"{name}_{k + 1}{ext_name}"
        S.encode(img, outdir / fname, sensor.jpeg_quality)
        files.append(fname)
    truth["lit"] = {"name": name, "mode": "camera", "files": files, "lights": [lt.as_dict() for lt in lights],
                    "lights_arg": ",".join(f"{lt.azimuth_deg:g}:{lt.elevation_deg:g}" for lt in lights),
                    "ambient": spec.ambient, "origin_plane_mm": origin.tolist(),
                    "defects": [{**df, "violation_kind": S.DEFECT_KINDS[df["kind"]][0]} for df in spec.defects],
                    "dots": placed}
    S.write_truth(outdir / "truth.json", truth)
    from .camera import CameraModel

    c = truth["camera"]
    truth["camera_model"] = CameraModel(c["image_width"], c["image_height"], np.array(c["camera_matrix"]),
                                        np.array(c["distortion_coefficients"]), prvec, ptvec, source="synthetic truth")
    return truth


def render_lit_scanner(outdir, spec: S.SheetSpec, *, lamp: Light | None = None, turns_deg=(0, 90, 180, 270),
                       dpi: float = 200.0, seed: int = 0, jitter_deg: float = 0.8, jitter_mm: float = 1.5,
                       margin_mm: float = 10.0, sensor: S.SensorModel | None = None, ss: int = 3,
                       name: str = "scan") -> dict:
    """Scans of one sheet turned by turns_deg (plus a random jitter) under a fixed lamp.

    Returns the truth (written to outdir/truth.json): per scan the file, the sheet's turn and
    every dot's pixel position in that scan; ``lights`` are the lamp as each scan saw it, in
    the first scan's frame (what ``--lights`` should say); ``dots`` carry the heights and the
    positions in the first scan.
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    lamp = lamp or Light(270.0, 35.0, "top")
    sensor = sensor or S.SensorModel(vignetting=0.0, blur_sigma_px=0.7, white_level=0.5)
    rng = np.random.default_rng(seed)
    dots = S.sheet_dots(spec, rng)
    xy = np.array([[d["x_mm"], d["y_mm"]] for d in dots])
    mid = (xy.min(0) + xy.max(0)) / 2
    half = float(np.linalg.norm(xy - mid, axis=1).max()) + margin_mm
    s = dpi / 25.4
    side = int(2 * half * s)
    offs = (np.arange(ss) + 0.5) / ss
    g = ((np.arange(side)[:, None] + offs[None, :]).ravel()) / s
    X, Y = np.meshgrid(g, g)
    step = 1 / (s * ss)
    # the paper's albedo, in the sheet's frame (it turns with the sheet)
    tex = S._paper_texture(((-half - 5, -half - 5), (half + 5, half + 5)), rng, amp=spec.paper_texture)
    scans, lights = [], []
    ext_name = ".jpg" if sensor.jpeg_quality else ".png"
    th0 = None
    for k, turn in enumerate(turns_deg):
        th_deg = spec.rotation_deg + turn + (rng.uniform(-jitter_deg, jitter_deg) if k else 0.0)
        th = math.radians(th_deg)
        Rs = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
        shift = rng.uniform(-jitter_mm, jitter_mm, 2) if k else np.zeros(2)
        origin = np.array([half, half]) + shift - Rs @ mid
        these = []
        for d in dots:
            p = origin + Rs @ np.array([d["x_mm"], d["y_mm"]])
            these.append({**d, "plane_x_mm": float(p[0]), "plane_y_mm": float(p[1]),
                          "x_px": float(p[0] * s - 0.5), "y_px": float(p[1] * s - 0.5)})
        # sheet coordinates (centred on the text block) of every sample, for the albedo
        Xs = Rs[0, 0] * (X - origin[0]) + Rs[1, 0] * (Y - origin[1]) - mid[0]
        Ys = Rs[0, 1] * (X - origin[0]) + Rs[1, 1] * (Y - origin[1]) - mid[1]
        albedo = S._sample_texture(tex, Xs, Ys)
        boxes = []
        for d in these:
            reach = S._dot_reach_mm(spec, d, lamp.elevation_deg) / step
            ci, cj = d["plane_y_mm"] / step, d["plane_x_mm"] / step
            boxes.append((int(ci - reach), int(ci + reach + 2), int(cj - reach), int(cj + reach + 2)))
        img = S._shade_samples(X, Y, np.ones(X.shape, bool), spec, these, boxes, sensor, rng, ss,
                               light=lamp.vector, albedo=albedo)
        fname = f"{name}_{k + 1}{ext_name}"
        S.encode(img, outdir / fname, sensor.jpeg_quality)
        th0 = th_deg if th0 is None else th0
        # the lamp seen from the first scan's frame: turned back by the sheet's turn
        lights.append(Light((lamp.azimuth_deg - (th_deg - th0)) % 360, lamp.elevation_deg, ""))
        scans.append({"file": fname, "turn_deg": th_deg - th0, "shift_mm": shift.tolist(),
                      "dots_px": [[d["x_px"], d["y_px"]] for d in these]})
        if k == 0:
            first = these
    truth = {"lit": {"name": name, "mode": "scanner", "dpi": dpi, "files": [sc["file"] for sc in scans],
                     "scans": scans, "lights": [lt.as_dict() for lt in lights],
                     "lights_nominal_arg": ",".join(f"{(lamp.azimuth_deg - t) % 360:g}:{lamp.elevation_deg:g}"
                                                    for t in turns_deg),
                     "ambient": spec.ambient,
                     "defects": [{**df, "violation_kind": S.DEFECT_KINDS[df["kind"]][0]} for df in spec.defects],
                     "dots": first}}
    S.write_truth(outdir / "truth.json", truth)
    return truth


def render_cap_row(heights_mm, rng: np.random.Generator, lights: str = "top,left,bottom,right",
                   px_per_mm: float = 10.0, ss: int = 3, radius_mm: float = 0.725, noise: float = 0.01,
                   centre_jitter_px: float = 0.3):
    """A row of spherical-cap dots (one per height, 5 mm apart, base radius `radius_mm`) drawn
    by synth's renderer under each light (ambient 0.3), with `ss` x `ss` sub-pixel sampling, a
    0.6 px blur and Gaussian noise: a small exact scene for the tall-dot fit.

    Returns (images (N, H, W), the lights' unit vectors (N, 3), the dots' centres in px with
    `centre_jitter_px` of noise, as a detector would give them)."""
    import cv2

    from .lights import light_matrix, parse_lights

    s = px_per_mm
    L = light_matrix(parse_lights(lights))
    cen_mm = np.array([[3.0 + 5.0 * k, 3.5] for k in range(len(heights_mm))])
    H, W = 70, int(5 * s * len(heights_mm)) + 10
    g = (np.arange(W * ss) + 0.5) / (s * ss) - 0.5 / s, (np.arange(H * ss) + 0.5) / (s * ss) - 0.5 / s
    X, Y = np.meshgrid(*g)
    obs = []
    for lv in L:
        img = np.ones(X.shape)
        for (cx, cy), h in zip(cen_mm, heights_mm):
            d = S._shade_dot(X, Y, cx, cy, radius_mm, h, tuple(lv), 0.3, pit=False)
            img = np.where(np.abs(d - 1) > np.abs(img - 1), d, img)
        img = cv2.GaussianBlur(img.reshape(H, ss, W, ss).mean((1, 3)).astype(np.float32), (0, 0), 0.6)
        obs.append(img + rng.normal(0, noise, img.shape))
    return np.stack(obs), L, cen_mm * s + rng.normal(0, centre_jitter_px, cen_mm.shape)
