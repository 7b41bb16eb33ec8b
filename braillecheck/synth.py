"""Synthetic scenes with exact ground truth.

Everything is rendered through a known pinhole camera with Brown-Conrady
distortion (k1, k2, p1, p2, k3): every sub-pixel sample of the sensor is mapped
to its ideal ray through the inverse of the distortion model (iterated to 1e-10 px
on knots 8 px apart, interpolated between them within 1e-8 px), intersected with the
plane of the object (checkerboard or sheet), and
the scene is evaluated there analytically. Nothing is approximated by a
homography of the distorted image.

Scene model of a sheet (all lengths in mm, in the sheet frame: x along the
lines to the right, y down the page, origin at dot 1 of cell 0 of line 0):

* embossed dots are spherical caps (base diameter d, height h) shaded by a
  raking light (Lambert + ambient) with attached and cast shadows computed
  exactly by ray-sphere intersection;
* interpoint pits are the same caps pushed into the paper from the back;
* ink dots are flat dark discs;
* the paper has a smooth albedo texture.
The sensor adds blur, vignetting, shot and read noise, 8-bit quantisation and
optionally JPEG compression.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from .braille import cell_dots, parse_brf
from .errors import BrailleCheckError
from .geometry import board_object_points, rotation_2d
from .options import LIGHT_DIRECTIONS as OPTION_LIGHT_DIRECTIONS

# ----------------------------------------------------------------------------- camera


@dataclass(frozen=True)
class SynthCamera:
    name: str
    width_px: int
    height_px: int
    fx: float
    fy: float
    cx: float
    cy: float
    dist: tuple  # k1, k2, p1, p2, k3
    sheet_distance_mm: float  # distance at which a sheet is photographed

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    @property
    def D(self) -> np.ndarray:
        return np.array(self.dist, dtype=np.float64)

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "image_width": self.width_px,
            "image_height": self.height_px,
            "camera_matrix": self.K.tolist(),
            "distortion_coefficients": list(self.dist),
            "sheet_distance_mm": self.sheet_distance_mm,
        }


#: Presets, as (focal length / width, distortion, sheet distance in mm).
#: Both view about 160 x 120 mm of the sheet at ~10 px/mm for a 1600 px wide sensor.
CAMERA_PRESETS = {
    "bench": dict(f_rel=1.6, dist=(-0.16, 0.11, 0.0006, -0.0004, 0.0), sheet_distance_mm=256.0),
    "wide": dict(f_rel=0.75, dist=(-0.32, 0.12, 0.0010, -0.0008, -0.02), sheet_distance_mm=120.0),
}


def make_camera(preset: str = "bench", width_px: int = 1600, height_px: int = 1200) -> SynthCamera:
    if preset not in CAMERA_PRESETS:
        raise BrailleCheckError(f"unknown camera preset '{preset}' (known: {', '.join(CAMERA_PRESETS)})")
    if width_px < 64 or height_px < 48:
        raise BrailleCheckError(f"image size {width_px}x{height_px} is too small for a synthetic scene")
    p = CAMERA_PRESETS[preset]
    f = p["f_rel"] * width_px
    # a slightly off-centre principal point and a tiny aspect difference, as real cameras have
    return SynthCamera(preset, width_px, height_px, f, f * 1.0008, (width_px - 1) / 2 + 0.013 * width_px,
                       (height_px - 1) / 2 - 0.009 * height_px, p["dist"], p["sheet_distance_mm"])


#: The sample rays are interpolated (a quintic spline in both directions) from the exact inverse
#: of the distortion on knots this many pixels apart, and checked against the exact inverse at
#: samples between the knots (RAY_TOLERANCE_PX); where that fails the knots are put closer.
RAY_KNOT_PX = 8.0
#: How far (px, the normalised coordinates times the focal length) an interpolated ray may be from
#: the iterated inverse (which stops at 1e-10 px); measured: 1.2e-10 px (bench), 1.4e-9 px (wide).
RAY_TOLERANCE_PX = 1e-8
_RAY_CRITERIA = (3, 200, 1e-10)  # cv2 COUNT + EPS: 200 iterations, 1e-10 px


def _undistort(camera: SynthCamera, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    """Ideal normalised coordinates of the pixels (gx, gy) (same shape): (*shape, 2), iterated."""
    import cv2

    pts = np.stack([gx, gy], -1).reshape(-1, 1, 2).astype(np.float64)
    return cv2.undistortPoints(pts, camera.K, camera.D, criteria=_RAY_CRITERIA).reshape(*np.shape(gx), 2)


@lru_cache(maxsize=4)
def _sample_rays(camera: SynthCamera, ss: int) -> np.ndarray:
    """Ideal normalised coordinates of every sub-pixel sample: (H*ss, W*ss, 2) float64.

    Pixel (i, j) covers [j-0.5, j+0.5] x [i-0.5, i+0.5]; samples at the centres of an
    ss x ss sub-grid. The distortion is inverted to convergence (criteria 200 it., 1e-10 px)
    on knots RAY_KNOT_PX apart and the samples interpolated between them (a quintic spline:
    the inverse is smooth), within RAY_TOLERANCE_PX of the iterated inverse at every sample
    (checked at a sub-grid of samples; about 1 s instead of 4-9 s for 1600 x 1200 at ss 3).
    """
    from scipy.interpolate import RectBivariateSpline

    W, H = camera.width_px, camera.height_px
    offs = (np.arange(ss) + 0.5) / ss - 0.5
    xs = (np.arange(W)[:, None] + offs[None, :]).ravel()
    ys = (np.arange(H)[:, None] + offs[None, :]).ravel()
    # a sub-grid of the samples to check against the iterated inverse (2 % of them): every 7th, at
    # every phase between the knots, and the last; the spline must be within half the tolerance there
    cx = np.unique(np.r_[xs[::7], xs[-1]])
    cy = np.unique(np.r_[ys[::7], ys[-1]])
    exact = _undistort(camera, *np.meshgrid(cx, cy))
    f_px = max(camera.fx, camera.fy)
    knot = RAY_KNOT_PX
    k = 5
    while knot >= 0.5:
        pad = k * knot  # whole spline pieces beyond the outermost samples
        xk = np.arange(xs[0] - pad, xs[-1] + pad + knot, knot)
        yk = np.arange(ys[0] - pad, ys[-1] + pad + knot, knot)
        nk = _undistort(camera, *np.meshgrid(xk, yk))
        splines = [RectBivariateSpline(yk, xk, nk[..., c], kx=k, ky=k, s=0) for c in range(2)]
        err = max(float(np.abs(sp(cy, cx, grid=True) - exact[..., c]).max()) for c, sp in enumerate(splines))
        if err * f_px <= RAY_TOLERANCE_PX / 2:
            n = np.empty((len(ys), len(xs), 2))
            for c, sp in enumerate(splines):
                n[..., c] = sp(ys, xs, grid=True)
            break
        knot /= 2
    else:  # no spline within the tolerance: every sample iterated
        n = _undistort(camera, *np.meshgrid(xs, ys))
    n.setflags(write=False)
    return n


def _rodrigues(rvec) -> np.ndarray:
    import cv2

    R, _ = cv2.Rodrigues(np.asarray(rvec, dtype=np.float64).reshape(3, 1))
    return R


def plane_coords(camera: SynthCamera, rvec, tvec, ss: int, rows: slice | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Plane (X, Y) in mm hit by every sample ray, and a validity mask (plane in front);
    `rows`: only those rows of samples."""
    n = _sample_rays(camera, ss)
    if rows is not None:
        n = n[rows]
    R = _rodrigues(rvec)
    t = np.asarray(tvec, dtype=np.float64).reshape(3)
    H = np.column_stack([R[:, 0], R[:, 1], t])  # [X, Y, 1] -> camera point
    Hi = np.linalg.inv(H)
    x, y = n[..., 0], n[..., 1]
    w = Hi[2, 0] * x + Hi[2, 1] * y + Hi[2, 2]
    X = (Hi[0, 0] * x + Hi[0, 1] * y + Hi[0, 2]) / w
    Y = (Hi[1, 0] * x + Hi[1, 1] * y + Hi[1, 2]) / w
    # depth along the ray: lambda = 1 / w (ray = (x, y, 1)); in front when positive
    valid = w > 0
    return X, Y, valid


def project(camera: SynthCamera, rvec, tvec, xy_mm: np.ndarray) -> np.ndarray:
    import cv2

    xy = np.asarray(xy_mm, dtype=np.float64).reshape(-1, 2)
    obj = np.concatenate([xy, np.zeros((len(xy), 1))], 1)
    px, _ = cv2.projectPoints(obj, np.asarray(rvec, float), np.asarray(tvec, float), camera.K, camera.D)
    return px.reshape(-1, 2)


def _block_mean(rows) -> np.ndarray:
    """The mean of an ss x ss block of samples given as its ss rows of ss (arrays of one shape): each
    row summed left to right, the row sums top to bottom, over ss * ss. The order of numpy's
    `mean(axis=(1, 3))` over the (H, ss, W, ss) samples (the same floats, bit for bit, in a third of
    its CPU: it walks the samples of each row in strides)."""
    acc = None
    for row in rows:
        s = row[0].copy()
        for v in row[1:]:
            s += v
        if acc is None:
            acc = s
        else:
            acc += s
    acc /= len(rows) * len(rows)
    return acc


def _downsample(samples: np.ndarray, ss: int) -> np.ndarray:
    """Each pixel the mean of its ss x ss samples (`samples` (H*ss, W*ss)): (H, W)."""
    H, W = samples.shape[0] // ss, samples.shape[1] // ss
    v = samples.reshape(H, ss, W, ss)
    return _block_mean([[v[:, i, :, j] for j in range(ss)] for i in range(ss)])


# ----------------------------------------------------------------------------- sensor


@dataclass
class SensorModel:
    white_level: float = 0.82  # paper white in full scale
    blur_sigma_px: float = 0.55
    vignetting: float = 0.18  # relative fall-off at the image corner
    read_noise: float = 0.004  # full scale
    shot_noise: float = 0.006  # full scale at white
    jpeg_quality: int | None = None


@lru_cache(maxsize=4)
def _corner_distance2(H: int, W: int) -> np.ndarray:
    """Each pixel's squared distance from the image centre over the corner's (float32, read-only): the
    vignetting's fall-off, the same for every image of a camera."""
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
    r2 = ((xx - W / 2) ** 2 + (yy - H / 2) ** 2) / ((W / 2) ** 2 + (H / 2) ** 2)
    r2.setflags(write=False)
    return r2


def _sensor(radiance: np.ndarray, sensor: SensorModel, rng: np.random.Generator) -> np.ndarray:
    import cv2

    img = radiance.astype(np.float32)
    if sensor.blur_sigma_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), sensor.blur_sigma_px)
    r2 = _corner_distance2(*img.shape)
    img = img * (1 - sensor.vignetting * r2) * sensor.white_level
    noise = np.sqrt(sensor.read_noise**2 + sensor.shot_noise**2 * np.clip(img, 0, None) / sensor.white_level)
    img = img + rng.standard_normal(img.shape).astype(np.float32) * noise
    return np.clip(np.round(img * 255), 0, 255).astype(np.uint8)


def encode(img: np.ndarray, path: Path, jpeg_quality: int | None = None) -> None:
    from .fileio import write_image

    write_image(path, img, jpeg_quality or 92)


# ----------------------------------------------------------------------------- board


@dataclass(frozen=True)
class Board:
    cols: int = 9  # inner corners along X
    rows: int = 6  # inner corners along Y
    square_mm: float = 12.0

    def object_points(self) -> np.ndarray:
        return board_object_points(self.cols, self.rows, self.square_mm)[:, :2]

    @property
    def centre_mm(self) -> np.ndarray:
        return np.array([(self.cols - 1) / 2, (self.rows - 1) / 2]) * self.square_mm

    def outline_mm(self, margin_sq: float = 1.6) -> np.ndarray:
        s = self.square_mm
        x0, y0 = -margin_sq * s, -margin_sq * s
        x1, y1 = (self.cols - 1 + margin_sq) * s, (self.rows - 1 + margin_sq) * s
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])


def board_radiance(board: Board, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    s = board.square_mm
    u, v = X / s, Y / s
    # square (floor(u), floor(v)) within -1..cols-1 x -1..rows-1, and black where their sum is
    # even (in floats: the same squares as integer floors, without the int64 casts and modulo)
    inside = (u >= -1) & (u < board.cols) & (v >= -1) & (v < board.rows)
    black = (np.fmod(np.floor(u) + np.floor(v), 2.0) == 0) & inside
    margin = (X > -1.6 * s) & (X < (board.cols - 1 + 1.6) * s) & (Y > -1.6 * s) & (Y < (board.rows - 1 + 1.6) * s)
    out = np.where(margin, 0.95, 0.45)  # white board on a grey table
    out = np.where(black, 0.06, out)
    return out


#: pixels of a board view within this many pixels of a pixel whose centre sees another radiance
#: (a square's edge or corner, the board's outline) get all ss x ss samples; the others see one
#: radiance at every sample (a 5 x 5 neighbourhood of centres leaves no wedge wider than 33 deg unseen
#: from any sample; a square's corner is 2 atan(cos tilt) wide or more: 79 deg at a 35 deg tilt)
BOARD_EDGE_REACH_PX = 2


def _plane_xy(Hi: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plane point (mm) of the normalised ray (x, y) through the inverse homography Hi, and whether
    the plane lies in front (the arithmetic of plane_coords, sample by sample)."""
    w = Hi[2, 0] * x + Hi[2, 1] * y + Hi[2, 2]
    X = (Hi[0, 0] * x + Hi[0, 1] * y + Hi[0, 2]) / w
    Y = (Hi[1, 0] * x + Hi[1, 1] * y + Hi[1, 2]) / w
    return X, Y, w > 0


def _board_samples(board: Board, Hi: np.ndarray, n: np.ndarray) -> np.ndarray:
    X, Y, valid = _plane_xy(Hi, n[..., 0], n[..., 1])
    return np.where(valid, board_radiance(board, X, Y), 0.3)


def render_board(camera: SynthCamera, board: Board, rvec, tvec, sensor: SensorModel, rng, ss: int = 3) -> np.ndarray:
    """A view of the board: each pixel the mean of its ss x ss samples' radiance. The board is flat
    squares: a pixel whose neighbourhood's centres (BOARD_EDGE_REACH_PX) all see one radiance sees it at
    every sample, so only the pixels near an edge are sampled ss x ss times; the others' mean is that
    of ss x ss copies of their centre sample's radiance, in the same arithmetic (the same samples and the
    same mean, byte for byte, as sampling every pixel, in a fraction of the time)."""
    import cv2

    n = _sample_rays(camera, ss)
    R = _rodrigues(rvec)
    t = np.asarray(tvec, dtype=np.float64).reshape(3)
    Hi = np.linalg.inv(np.column_stack([R[:, 0], R[:, 1], t]))
    c = ss // 2
    centre = _board_samples(board, Hi, n[c::ss, c::ss])  # (H, W): a sample of each pixel
    if ss == 1:
        return _sensor(centre, sensor, rng)
    rad = _block_mean([[centre] * ss] * ss)
    k = 2 * BOARD_EDGE_REACH_PX + 1
    kernel = np.ones((k, k), np.uint8)
    lo = cv2.erode(centre, kernel, borderType=cv2.BORDER_REPLICATE)
    hi = cv2.dilate(centre, kernel, borderType=cv2.BORDER_REPLICATE)
    edge = lo != hi
    b = BOARD_EDGE_REACH_PX  # the frame's border: no neighbours beyond it to see an edge
    edge[:b], edge[-b:], edge[:, :b], edge[:, -b:] = True, True, True, True
    iy, ix = np.nonzero(edge)
    # every sample of the pixels near an edge, in chunks (temporaries of a few MB)
    step = 1 << 16
    for k0 in range(0, len(iy), step):
        py, px = iy[k0:k0 + step], ix[k0:k0 + step]
        s = _board_samples(board, Hi, n[py[:, None, None] * ss + np.arange(ss)[None, :, None],
                                        px[:, None, None] * ss + np.arange(ss)[None, None, :]])
        rad[py, px] = _block_mean([[s[:, i, j] for j in range(ss)] for i in range(ss)])
    return _sensor(rad, sensor, rng)


def look_at_pose(camera: SynthCamera, centre_mm, tilt_x_deg, tilt_y_deg, roll_deg, distance_mm, offset_xy=(0.0, 0.0)):
    """Pose (rvec, tvec) that puts plane point `centre_mm` at camera point (ox, oy, distance)."""
    import cv2

    ax, ay, az = (math.radians(v) for v in (tilt_x_deg, tilt_y_deg, roll_deg))
    Rx = np.array([[1, 0, 0], [0, math.cos(ax), -math.sin(ax)], [0, math.sin(ax), math.cos(ax)]])
    Ry = np.array([[math.cos(ay), 0, math.sin(ay)], [0, 1, 0], [-math.sin(ay), 0, math.cos(ay)]])
    Rz = np.array([[math.cos(az), -math.sin(az), 0], [math.sin(az), math.cos(az), 0], [0, 0, 1]])
    R = Rx @ Ry @ Rz
    c = np.array([centre_mm[0], centre_mm[1], 0.0])
    t = np.array([offset_xy[0], offset_xy[1], distance_mm]) - R @ c
    rvec, _ = cv2.Rodrigues(R)
    return rvec.ravel(), t


def calibration_poses(camera: SynthCamera, board: Board, n_views: int, rng, max_tilt_deg: float = 35.0):
    """Varied board poses fully inside the frame: tilts up to +-max_tilt, varied distance and position."""
    poses = []
    W, H = camera.width_px, camera.height_px
    z0 = camera.sheet_distance_mm
    span = board.outline_mm(1.1)
    tries = 0
    while len(poses) < n_views:
        tries += 1
        if tries > 20000:
            raise BrailleCheckError("could not place the board in the frame; use a smaller --square or fewer corners")
        k = len(poses)
        # alternate the dominant tilt axis and sign so the set is well conditioned
        tx = rng.uniform(-max_tilt_deg, max_tilt_deg)
        ty = rng.uniform(-max_tilt_deg, max_tilt_deg)
        if k % 4 == 0:
            tx = math.copysign(rng.uniform(0.6, 1.0) * max_tilt_deg, tx)
        elif k % 4 == 1:
            ty = math.copysign(rng.uniform(0.6, 1.0) * max_tilt_deg, ty)
        roll = rng.uniform(-25, 25)
        dist = z0 * rng.uniform(0.85, 1.6)
        # aim at a random point of the frame so corners reach the image border
        u = rng.uniform(0.15, 0.85) * W
        v = rng.uniform(0.15, 0.85) * H
        ox = (u - camera.cx) / camera.fx * dist
        oy = (v - camera.cy) / camera.fy * dist
        rvec, tvec = look_at_pose(camera, board.centre_mm, tx, ty, roll, dist, (ox, oy))
        R = _rodrigues(rvec)
        cam_pts = (R[:, :2] @ span.T).T + tvec
        if np.any(cam_pts[:, 2] < 0.3 * z0):
            continue
        px = project(camera, rvec, tvec, span)
        if np.any(px[:, 0] < 2) or np.any(px[:, 0] > W - 3) or np.any(px[:, 1] < 2) or np.any(px[:, 1] > H - 3):
            continue
        # inner corners must be at least ~12 px apart to be detectable
        corners = project(camera, rvec, tvec, board.object_points())
        g = corners.reshape(board.rows, board.cols, 2)
        step = min(np.linalg.norm(np.diff(g, axis=1), axis=2).min(), np.linalg.norm(np.diff(g, axis=0), axis=2).min())
        if step < 12:
            continue
        poses.append((rvec, tvec))
    return poses


# ----------------------------------------------------------------------------- sheet


@dataclass
class SheetSpec:
    """A braille sheet: geometry (mm) and how it is printed."""

    pages_text: str = ""  # BRF of the front side
    back_text: str = ""  # BRF of the back side (interpoint pits), optional
    dot_pitch_mm: float = 2.5
    cell_pitch_mm: float = 6.0
    line_pitch_mm: float = 10.0
    dot_diameter_mm: float = 1.45
    dot_height_mm: float = 0.45
    back_height_mm: float | None = None  # depth of the interpoint pits (default: dot_height_mm)
    diameter_jitter_mm: float = 0.03
    height_jitter_mm: float = 0.03
    position_jitter_mm: float = 0.005
    ink: bool = False
    light: str = "top"  # where the raking light comes from, in the sheet frame
    light_elevation_deg: float = 35.0
    ambient: float = 0.3
    rotation_deg: float = 1.5  # sheet rotation on the plane
    paper_texture: float = 0.02  # relative amplitude of the paper's albedo texture
    defects: list = field(default_factory=list)
    print_contrast: float = 0.0  # printed ink (text and rules, :func:`print_layer`): its contrast; 0: none
    print_size_mm: float = 3.0  # the print's cap height
    print_place: str = "under"  # under: across the braille lines; beside: between them
    print_lines: int = 0  # braille lines with print (0: all)


DEFECT_KINDS = {
    # kind: (violation kind it must produce, default parameters)
    # (defaults fit DEFAULT_TEXT: each names a dot that exists, and a pitch that can be measured)
    "displaced_dot": ("position", dict(line=1, cell=4, dot=1, dx_mm=0.35, dy_mm=0.0)),
    "shifted_line": ("line", dict(line=2, dy_mm=0.5)),
    "shifted_cells": ("cell", dict(line=4, cell=6, dx_mm=0.45)),
    "missing_dot": ("missing_dot", dict(line=1, cell=1, dot=1)),
    "undersized_dot": ("dot_diameter", dict(line=3, cell=0, dot=1, diameter_mm=0.9)),
    "extra_dot": ("extra_dot", dict(line=1, cell=1, dot=4)),
    # height defects (seen with several lights, braillecheck.height): a low dot, a dot pressed
    # flat (a spherical cap of the sheet's height cut off at height_mm), a burst dot (a crater
    # of depth_share of its height in its top) and a dot that barely rose from the paper
    "low_dot": ("dot_height", dict(line=2, cell=2, dot=1, height_mm=0.12)),
    "flat_dot": ("dot_shape", dict(line=3, cell=3, dot=1, height_mm=0.3)),
    "burst_dot": ("dot_shape", dict(line=4, cell=2, dot=1, depth_share=0.35)),
    "missing_height": ("dot_height", dict(line=5, cell=1, dot=1, height_mm=0.07)),
}
HEIGHT_DEFECTS = ("low_dot", "flat_dot", "burst_dot", "missing_height")
#: defect parameters that are sizes: above 0
POSITIVE_PARAMS = ("diameter_mm", "height_mm")


def parse_defect(spec: str) -> dict:
    """'displaced_dot' or 'displaced_dot:line=1,cell=3,dot=4,dx_mm=0.3' -> dict."""
    kind, _, rest = spec.partition(":")
    kind = kind.strip()
    if kind not in DEFECT_KINDS:
        raise BrailleCheckError(f"unknown defect '{kind}' (known: {', '.join(DEFECT_KINDS)})")
    params = dict(DEFECT_KINDS[kind][1])
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, value = item.partition("=")
        if not eq or key not in params:
            raise BrailleCheckError(f"defect '{spec}': unknown parameter '{key}' (known: {', '.join(params)})")
        try:
            params[key] = int(value) if isinstance(params[key], int) else float(value)
        except ValueError:
            raise BrailleCheckError(f"defect '{spec}': {key}={value!r} is not a number") from None
        if not np.isfinite(params[key]):
            raise BrailleCheckError(f"defect '{spec}': {key}={value!r} is not a finite number")
        if key in POSITIVE_PARAMS and not params[key] > 0:
            raise BrailleCheckError(f"defect '{spec}': {key}={value!r} must be above 0")
        if key == "depth_share" and not 0 < params[key] < 1:
            raise BrailleCheckError(f"defect '{spec}': {key}={value!r} is a share of the dot's height, between "
                                    "0 and 1")
    return {"kind": kind, **params}


LIGHT_DIRECTIONS = OPTION_LIGHT_DIRECTIONS  # the same sides as the inspection's light="top" etc.


def check_sheet(spec: SheetSpec) -> None:
    """Raise BrailleCheckError when the sheet cannot be laid out (a defect the text has no
    place for), before anything is rendered or written."""
    sheet_dots(spec, np.random.default_rng(0))


def sheet_dots(spec: SheetSpec, rng: np.random.Generator) -> list[dict]:
    """All dots of a sheet in the sheet frame (mm), with defects applied."""
    front = parse_brf(spec.pages_text)[0] if spec.pages_text else []
    back = parse_brf(spec.back_text)[0] if spec.back_text else []
    dp, cp, lp = spec.dot_pitch_mm, spec.cell_pitch_mm, spec.line_pitch_mm
    dots = []
    defects = [dict(d) for d in spec.defects]
    missing = {(d["line"], d["cell"], d["dot"]) for d in defects if d["kind"] == "missing_dot"}
    extra = [(d["line"], d["cell"], d["dot"]) for d in defects if d["kind"] == "extra_dot"]

    def add(side, line, cell, dot, x, y):
        dots.append(dict(side=side, line=line, cell=cell, dot=dot, x_mm=x, y_mm=y,
                         diameter_mm=(spec.dot_diameter_mm + rng.normal(0, spec.diameter_jitter_mm / 2)
                                      if spec.diameter_jitter_mm else spec.dot_diameter_mm),
                         height_mm=(spec.back_height_mm if side == "verso" and spec.back_height_mm is not None
                                    else spec.dot_height_mm) + rng.uniform(-1, 1) * spec.height_jitter_mm,
                         shape="dome"))

    present = set()
    for li, line in enumerate(front):
        for ci, cell in enumerate(line):
            for d in cell_dots(cell):
                present.add((li, ci, d))
    for df in defects:
        k = df["kind"]
        where = f"defect {k} at line {df['line']}"
        if (k in ("displaced_dot", "missing_dot", "undersized_dot") + HEIGHT_DEFECTS
                and (df["line"], df["cell"], df["dot"]) not in present):
            raise BrailleCheckError(f"{where}, cell {df['cell']}: the text has no dot {df['dot']} there")
        if k == "extra_dot" and (df["line"], df["cell"], df["dot"]) in present:
            raise BrailleCheckError(f"{where}, cell {df['cell']}: dot {df['dot']} is already printed there")
        if k == "shifted_line" and not any(p[0] == df["line"] for p in present):
            raise BrailleCheckError(f"{where}: the line has no dots")
        if k == "shifted_cells" and not any(p[0] == df["line"] and p[1] >= df["cell"] for p in present):
            raise BrailleCheckError(f"{where}: no dots from cell {df['cell']} on")
    for key in extra:
        present.add(key)
    for (li, ci, d) in sorted(present):
        if (li, ci, d) in missing:
            continue
        col, row = (d - 1) // 3, (d - 1) % 3
        add("recto", li, ci, d, ci * cp + col * dp, li * lp + row * dp)
    ncols = max((len(line) for line in front), default=0)
    ncols = max(ncols, max((len(line) for line in back), default=0))
    for li, line in enumerate(back):
        for ci, cell in enumerate(line):
            for d in cell_dots(cell):
                col, row = (d - 1) // 3, (d - 1) % 3
                # mirrored: the back page seen from the front, offset by half a dot pitch
                x = dp / 2 + (ncols - 1 - ci) * cp + (1 - col) * dp
                y = dp / 2 + li * lp + row * dp
                add("verso", li, ci, d, x, y)
    for d in dots:
        d["x_mm"] += rng.normal(0, spec.position_jitter_mm) if spec.position_jitter_mm else 0.0
        d["y_mm"] += rng.normal(0, spec.position_jitter_mm) if spec.position_jitter_mm else 0.0
    for df in defects:
        for d in dots:
            if d["side"] != "recto":
                continue
            k = df["kind"]
            if k == "displaced_dot" and (d["line"], d["cell"], d["dot"]) == (df["line"], df["cell"], df["dot"]):
                d["x_mm"] += df["dx_mm"]
                d["y_mm"] += df["dy_mm"]
            elif k == "shifted_line" and d["line"] == df["line"]:
                d["y_mm"] += df["dy_mm"]
            elif k == "shifted_cells" and d["line"] == df["line"] and d["cell"] >= df["cell"]:
                d["x_mm"] += df["dx_mm"]
            elif k == "undersized_dot" and (d["line"], d["cell"], d["dot"]) == (df["line"], df["cell"], df["dot"]):
                d["diameter_mm"] = df["diameter_mm"]
            elif k in HEIGHT_DEFECTS and (d["line"], d["cell"], d["dot"]) == (df["line"], df["cell"], df["dot"]):
                _height_defect(d, df)
    return dots


def _height_defect(d: dict, df: dict) -> None:
    """Apply a height defect to one dot: its truth height_mm is the top of the dot over the paper."""
    k = df["kind"]
    d["dome_height_mm"] = d["height_mm"]
    if k in ("low_dot", "missing_height"):
        d["height_mm"] = df["height_mm"]
    elif k == "flat_dot":
        # pressed flat: a cap 1.6 times as high as what is left, cut off at height_mm
        d["shape"] = "flat"
        d["height_mm"] = df["height_mm"]
        d["dome_height_mm"] = 1.6 * df["height_mm"]
    elif k == "burst_dot":
        d["shape"] = "burst"
        d["crater_share"] = df["depth_share"]
        d["height_mm"] = _burst_top(d["diameter_mm"] / 2, d["dome_height_mm"], df["depth_share"])


def _burst_profile(r, a, h0, depth_share):
    """Height and slope d z / d r of a burst dot: a cap (base radius a, height h0) with a crater
    of depth depth_share * h0 and radius 0.4 a in its top."""
    R = (a * a + h0 * h0) / (2 * h0)
    s = np.sqrt(np.clip(R * R - r * r, 1e-12, None))
    z = s - (R - h0)
    dz = -r / s
    rc, D = 0.4 * a, depth_share * h0
    u = np.clip(1 - (r / rc) ** 2, 0, None)
    return z - D * u * u, dz + D * 4 * u * r / (rc * rc)


def _burst_top(a, h0, depth_share) -> float:
    r = np.linspace(0, a, 2001)
    return float(_burst_profile(r, a, h0, depth_share)[0].max())


def _shade_shaped_dot(X, Y, cx, cy, d, light, ambient):
    """Relative radiance of a flat-topped or burst bump (see _height_defect) and its cast shadow.

    Attached shading from the exact normal; the cast shadow on the paper is that of the solid
    (a flat dot: the sphere cut at its top; a burst dot: its uncut sphere, the crater's rim
    being nearly as high). Shadows the crater casts into itself are not modelled."""
    a, h0 = d["diameter_mm"] / 2, d["dome_height_mm"]
    R = (a * a + h0 * h0) / (2 * h0)
    dx, dy = X - cx, Y - cy
    r = np.sqrt(dx * dx + dy * dy)
    inside = r < a
    lx, ly, lz = light
    if d["shape"] == "flat":
        s = np.sqrt(np.clip(R * R - r * r, 1e-12, None))
        dz = np.where(s - (R - h0) > d["height_mm"], 0.0, -r / s)
        top = d["height_mm"]
    else:
        dz = _burst_profile(r, a, h0, d["crater_share"])[1]
        top = h0
    rr = np.maximum(r, 1e-9)
    nx, ny = -dz * dx / rr, -dz * dy / rr
    ndotl = (nx * lx + ny * ly + lz) / np.sqrt(1 + dz * dz)
    cap = ambient + (1 - ambient) * np.clip(ndotl, 0, None) / lz
    cz = -(R - h0)
    qx, qy, qz = dx, dy, -cz
    b = qx * lx + qy * ly + qz * lz
    c = qx * qx + qy * qy + qz * qz - R * R
    disc = b * b - c
    sq = np.sqrt(np.clip(disc, 0, None))
    t1, t2 = -b - sq, -b + sq
    # the ray from the paper towards the light meets the solid if it is inside the sphere
    # somewhere below the solid's top
    shadow = (~inside) & (disc > 0) & (t2 > 0) & (np.maximum(t1, 0) * lz < top)
    out = np.where(shadow, ambient, 1.0)
    return np.where(inside, cap, out)


def _paper_texture(extent_mm, rng, res_mm: float = 0.25, amp: float = 0.02):
    """A smooth random albedo field over the plane region, as (grid, origin, res)."""
    import cv2

    (x0, y0), (x1, y1) = extent_mm
    nx = int((x1 - x0) / res_mm) + 3
    ny = int((y1 - y0) / res_mm) + 3
    field_ = rng.standard_normal((ny, nx)).astype(np.float32)
    fine = cv2.GaussianBlur(field_, (0, 0), 1.2)
    coarse = cv2.GaussianBlur(rng.standard_normal((ny, nx)).astype(np.float32), (0, 0), 25)
    tex = fine / (fine.std() + 1e-9) * 0.6 + coarse / (coarse.std() + 1e-9) * 0.4
    return 1.0 + amp * tex, (x0, y0), res_mm


#: the printed ink's colours: how much it takes of each channel (RGB), scaled to the luminance contrast asked for
#: (blue ink takes red and green, red ink green and blue)
PRINT_COLOURS = {"black": (1.0, 1.0, 1.0), "blue": (1.5, 1.1, 0.3), "red": (0.3, 1.4, 1.3)}
#: where the print lies: across the braille lines (printed first, embossed over) or between them
PRINT_PLACES = ("under", "beside")
#: a text line's letters: its stroke is this share of the cap height (a regular sans serif's 0.12-0.16)
PRINT_STROKE_SHARE = 0.14


def print_layer(dots: list[dict], rng: np.random.Generator, size_mm: float = 3.0, place: str = "under",
                lines: int = 0, rule_mm: float = 0.3, res_mm: float = 0.05):
    """Printed ink on the sheet, in the sheet frame (mm): text-like strokes (random letters of cap height
    `size_mm`, OpenCV's Hershey font) and a rule `rule_mm` wide under each text line, as ink coverage in
    [0, 1] (grid, origin, res; :func:`_sample_texture`). `place` ``under``: each text line centred on a
    braille line's dots (a carton's text, embossed over); ``beside``: between the braille lines. `lines`:
    how many braille lines get print (0: all)."""
    import cv2

    if place not in PRINT_PLACES:
        raise BrailleCheckError(f"print place '{place}' (use {' or '.join(PRINT_PLACES)})")
    xy = np.array([[d["x_mm"], d["y_mm"]] for d in dots])
    (x0, y0), (x1, y1) = xy.min(0) - 8, xy.max(0) + 8
    nx, ny = int((x1 - x0) / res_mm) + 2, int((y1 - y0) / res_mm) + 2
    grid = np.zeros((ny, nx), np.uint8)
    rows = sorted({(d["side"], d["line"]) for d in dots if d["side"] == "recto"} or
                  {(d["side"], d["line"]) for d in dots})
    centres = [float(np.mean([d["y_mm"] for d in dots if (d["side"], d["line"]) == r])) for r in rows]
    if place == "beside":
        centres = [(a + b) / 2 for a, b in zip(centres[:-1], centres[1:])]
    if lines:
        centres = centres[:lines]
    font = cv2.FONT_HERSHEY_SIMPLEX
    (_, cap_px), _ = cv2.getTextSize("H", font, 1.0, 1)
    scale = size_mm / res_mm / cap_px
    thick = max(1, int(round(PRINT_STROKE_SHARE * size_mm / res_mm)))
    letters = "ABCDEFGHKLMNOPRSTUVWXYZabcdeghkmnopqrstuvwxyz0123456789"
    for yc in centres:
        x, base = x0 + 2, yc + size_mm / 2
        while x < x1 - 2:
            word = "".join(rng.choice(list(letters), int(rng.integers(2, 9))))
            org = (int((x - x0) / res_mm), int((base - y0) / res_mm))
            cv2.putText(grid, word, org, font, scale, 255, thick, cv2.LINE_AA)
            (w_px, _), _ = cv2.getTextSize(word, font, scale, thick)
            x += w_px * res_mm + size_mm * 0.6
        if rule_mm > 0:
            yr = base + 0.6 * size_mm
            r0, r1 = int((yr - rule_mm / 2 - y0) / res_mm), max(int((yr + rule_mm / 2 - y0) / res_mm), 1)
            grid[max(r0, 0):r1 + (r1 == r0), int(2 / res_mm):nx - int(2 / res_mm)] = 255
    return grid.astype(np.float32) / 255, (x0, y0), res_mm


def print_factor(cover: np.ndarray, contrast: float, colour: str = "black") -> np.ndarray:
    """The paper's reflectance under ink coverage `cover`, per RGB channel ((..., 3): the ink's luminance
    1 - `contrast` of the paper's, its colour :data:`PRINT_COLOURS`)."""
    if colour not in PRINT_COLOURS:
        raise BrailleCheckError(f"print colour '{colour}' (known: {', '.join(PRINT_COLOURS)})")
    rgb = np.asarray(PRINT_COLOURS[colour], np.float32)
    rgb = rgb / float(np.dot((0.299, 0.587, 0.114), rgb))
    ink = np.clip(1 - contrast * rgb, 0.02, 1.0)
    return 1 - cover[..., None] * (1 - ink)


#: samples a texture is sampled at per call of map_coordinates (_sample_texture)
_TEXTURE_CHUNK = 1 << 20


def _sample_texture(tex, X, Y):
    from scipy.ndimage import map_coordinates

    grid, (x0, y0), res = tex
    # in chunks of rows: each sample's value is its own (order 1, no prefilter), so the same floats as one call over
    # all of them, without the (2, H, W) coordinates of a whole camera view's 17 M samples (277 MB) made and stacked
    X, Y = np.asarray(X), np.asarray(Y)
    if X.ndim < 2 or X.size <= _TEXTURE_CHUNK:
        coords = np.stack([(Y - y0) / res, (X - x0) / res])
        return map_coordinates(grid, coords.reshape(2, -1), order=1, mode="nearest").reshape(X.shape)
    step = max(1, _TEXTURE_CHUNK // int(np.prod(X.shape[1:])))
    parts = []
    for i in range(0, X.shape[0], step):
        xs, ys = X[i:i + step], Y[i:i + step]
        coords = np.stack([(ys - y0) / res, (xs - x0) / res])
        parts.append(map_coordinates(grid, coords.reshape(2, -1), order=1, mode="nearest").reshape(xs.shape))
    return np.concatenate(parts)


def _shade_dot(X, Y, cx, cy, radius, height, light, ambient, pit: bool):
    """Relative radiance (flat paper = 1) of one spherical cap and its cast shadow."""
    a, h = radius, height
    R = (a * a + h * h) / (2 * h)
    dx, dy = X - cx, Y - cy
    r2 = dx * dx + dy * dy
    inside = r2 < a * a
    lx, ly, lz = light
    flat = ambient + (1 - ambient)
    out = np.full(X.shape, flat)
    s = np.sqrt(np.clip(R * R - r2, 1e-12, None))
    if not pit:
        # bump: z = s - (R - h); outward normal (dx, dy, s) / R
        ndotl = (dx * lx + dy * ly + s * lz) / R
        lit = np.clip(ndotl, 0, None) / lz
        cap = ambient + (1 - ambient) * lit
        # cast shadow on the flat paper around the bump (ray towards the light hits the sphere above z = 0)
        cz = -(R - h)
        qx, qy, qz = dx, dy, -cz  # q - C with q on the paper
        b = qx * lx + qy * ly + qz * lz
        c = qx * qx + qy * qy + qz * qz - R * R
        disc = b * b - c
        t2 = -b + np.sqrt(np.clip(disc, 0, None))
        shadow = (~inside) & (disc > 0) & (t2 > 0)
        out = np.where(shadow, ambient, out)
        out = np.where(inside, cap, out)
    else:
        # pit: z = (R - h) - s; upward normal points to the sphere centre: (-dx, -dy, s) / R
        ndotl = (-dx * lx - dy * ly + s * lz) / R
        cz = R - h
        qz = (cz - s) - cz  # q_z - C_z = -s
        qx, qy = dx, dy
        tstar = -2 * (qx * lx + qy * ly + qz * lz)
        zhit = (cz - s) + tstar * lz
        shadowed = (ndotl <= 0) | ((tstar > 0) & (zhit < 0))
        lit = np.where(shadowed, 0.0, np.clip(ndotl, 0, None) / lz)
        cap = ambient + (1 - ambient) * lit
        out = np.where(inside, cap, out)
    return out


def _dot_z(X, Y, cx, cy, d) -> tuple[np.ndarray, np.ndarray]:
    """(inside, z): the samples inside dot d's base and its surface's height there (mm over the paper; a pit's
    floor negative): where a neighbour's cast shadow is tested (see _cast_by)."""
    a = d["diameter_mm"] / 2
    dx, dy = X - cx, Y - cy
    r2 = dx * dx + dy * dy
    inside = r2 < a * a
    if d["side"] == "verso":
        h = d["height_mm"]
        R = (a * a + h * h) / (2 * h)
        return inside, np.where(inside, np.sqrt(np.clip(R * R - r2, 1e-12, None)) - R, 0.0)
    h0 = d.get("dome_height_mm", d["height_mm"])
    R = (a * a + h0 * h0) / (2 * h0)
    if d.get("shape", "dome") == "burst":
        z = _burst_profile(np.sqrt(r2), a, h0, d["crater_share"])[0]
    else:
        z = np.sqrt(np.clip(R * R - r2, 1e-12, None)) - (R - h0)
        if d.get("shape", "dome") == "flat":
            z = np.minimum(z, d["height_mm"])
    return inside, np.where(inside, z, 0.0)


def _cast_by(X, Y, Z, cx, cy, d, light) -> np.ndarray:
    """The samples at heights Z (mm over the paper) outside bump d's base that its cast shadow covers: the ray
    from each towards the light meets the solid above the paper (a flat-topped dot: below its top).

    On the paper (Z = 0) this is _shade_dot's own test. A neighbour's surface is tested at its own height: under a
    10 deg light a dot's shadow on the paper reaches 2.6 mm, over the next dot's lit side, but at that dot's height
    it ends 0.1 mm up its wall: the lit side stays lit, only the paper between the two is in shadow."""
    a, h0 = d["diameter_mm"] / 2, d.get("dome_height_mm", d["height_mm"])
    R = (a * a + h0 * h0) / (2 * h0)
    dx, dy = X - cx, Y - cy
    lx, ly, lz = light
    cz = -(R - h0)
    qz = Z - cz
    b = dx * lx + dy * ly + qz * lz
    c = dx * dx + dy * dy + qz * qz - R * R
    disc = b * b - c
    sq = np.sqrt(np.clip(disc, 0, None))
    t2 = -b + sq
    hit = (dx * dx + dy * dy >= a * a) & (disc > 0) & (t2 > 0) & (Z + t2 * lz > 0)
    if d.get("shape", "dome") != "dome":
        top = d["height_mm"] if d["shape"] == "flat" else h0
        hit &= Z + np.maximum(-b - sq, 0) * lz < top
    return hit


def _light_vector(spec: SheetSpec) -> tuple[float, float, float]:
    """Unit vector towards the light, in the plane frame."""
    th = math.radians(spec.rotation_deg)
    lx_s, ly_s = LIGHT_DIRECTIONS[spec.light]
    lxy = rotation_2d(th) @ np.array([lx_s, ly_s])
    el = math.radians(spec.light_elevation_deg)
    return (lxy[0] * math.cos(el), lxy[1] * math.cos(el), math.sin(el))


def _dot_reach_mm(spec: SheetSpec, d: dict, elevation_deg: float | None = None) -> float:
    """How far from its centre a dot changes the image (base radius plus cast shadow)."""
    r = d["diameter_mm"] / 2
    el = spec.light_elevation_deg if elevation_deg is None else elevation_deg
    shadow = 0.0 if spec.ink else d.get("dome_height_mm", d["height_mm"]) / math.tan(math.radians(el))
    return r + shadow + 0.3


def _shade_samples(X, Y, valid, spec: SheetSpec, dots: list[dict], boxes, sensor, rng, ss: int,
                   light=None, albedo=None) -> np.ndarray:
    """Radiance of paper, dots and pits at every sample; `boxes` bounds each dot in sample indices.
    `light`: unit vector towards the light in the plane frame (default: the spec's raking light);
    `albedo`: the paper's albedo at every sample (default: a new texture from rng)."""
    # (a view whose every sample sees the plane, as a scan's and most camera views': X, Y as they are, and the
    # extent's min and max over all of them, not over copies of the valid ones: the same floats, ~0.5 s less a view)
    every = bool(valid.all())
    if albedo is None:
        Xv, Yv = (X, Y) if every else (X[valid], Y[valid])
        ext = ((float(Xv.min()) - 2, float(Yv.min()) - 2), (float(Xv.max()) + 2, float(Yv.max()) + 2))
        del Xv, Yv
    if not every:
        X = np.where(valid, X, 0.0)
        Y = np.where(valid, Y, 0.0)
    if albedo is None:
        albedo = _sample_texture(_paper_texture(ext, rng, amp=spec.paper_texture), X, Y)
    if spec.print_contrast > 0:
        albedo = albedo * _print_on_plane(X, Y, spec, dots, rng)
    shade = np.ones_like(X)
    # the ink's factor (0.12 inside an ink dot, 1 elsewhere) only where a sheet has ink dots: elsewhere it is 1
    # at every sample, and x * 1.0 is x exactly (two passes over the ~17 M samples less per sheet, the same floats)
    ink = np.ones_like(X) if spec.ink and any(d["side"] == "recto" for d in dots) else None
    light = _light_vector(spec) if light is None else tuple(light)
    Hs, Ws = X.shape
    # each dot's own shading on its base, and its surface's height there; then each bump's cast shadow, tested at
    # the height of what it falls on (the paper, or a neighbour's wall under a low light: _cast_by)
    Z = np.zeros_like(X) if not spec.ink or spec.back_text else None
    embossed = []
    for d, (y0, y1, x0, x1) in zip(dots, boxes):
        y0, x0 = max(0, y0), max(0, x0)
        y1, x1 = min(Hs, y1), min(Ws, x1)
        if x1 <= x0 or y1 <= y0:
            continue
        Xs, Ys = X[y0:y1, x0:x1], Y[y0:y1, x0:x1]
        r = d["diameter_mm"] / 2
        if spec.ink and d["side"] == "recto":
            inside = (Xs - d["plane_x_mm"]) ** 2 + (Ys - d["plane_y_mm"]) ** 2 < r * r
            ink[y0:y1, x0:x1] = np.where(inside, 0.12, ink[y0:y1, x0:x1])
        else:
            if d.get("shape", "dome") != "dome" and d["side"] == "recto":
                s = _shade_shaped_dot(Xs, Ys, d["plane_x_mm"], d["plane_y_mm"], d, light, spec.ambient)
            else:
                s = _shade_dot(Xs, Ys, d["plane_x_mm"], d["plane_y_mm"], r, d["height_mm"], light, spec.ambient,
                               pit=(d["side"] == "verso"))
            inside, z = _dot_z(Xs, Ys, d["plane_x_mm"], d["plane_y_mm"], d)
            shade[y0:y1, x0:x1] = np.where(inside, s, shade[y0:y1, x0:x1])
            Z[y0:y1, x0:x1] = np.where(inside, z, Z[y0:y1, x0:x1])
            if d["side"] == "recto":
                embossed.append((d, (y0, y1, x0, x1)))
    for d, (y0, y1, x0, x1) in embossed:
        cast = _cast_by(X[y0:y1, x0:x1], Y[y0:y1, x0:x1], Z[y0:y1, x0:x1], d["plane_x_mm"], d["plane_y_mm"], d,
                        light)
        shade[y0:y1, x0:x1] = np.where(cast, spec.ambient, shade[y0:y1, x0:x1])
    rad = albedo * shade if ink is None else albedo * shade * ink
    if not every:
        rad = np.where(valid, rad, 0.3)
    return _sensor(_downsample(rad, ss), sensor, rng)


def _print_on_plane(X, Y, spec: SheetSpec, dots: list[dict], rng) -> np.ndarray:
    """The print's factor on the paper's albedo at plane points (X, Y): laid out in the sheet frame, which the
    dots' plane and sheet coordinates give (a rigid map); its random letters from their own generator (the
    sheet's other randomness as without print)."""
    import cv2

    src = np.array([[d["plane_x_mm"], d["plane_y_mm"]] for d in dots], np.float64)
    dst = np.array([[d["x_mm"], d["y_mm"]] for d in dots], np.float64)
    M, _ = cv2.estimateAffinePartial2D(src, dst, method=cv2.LMEDS)
    Xs = M[0, 0] * X + M[0, 1] * Y + M[0, 2]
    Ys = M[1, 0] * X + M[1, 1] * Y + M[1, 2]
    layer = print_layer(dots, np.random.default_rng(int(rng.integers(2**31))), spec.print_size_mm, spec.print_place,
                        spec.print_lines)
    return 1 - spec.print_contrast * _sample_texture(layer, Xs, Ys)


def render_sheet(camera: SynthCamera, rvec, tvec, spec: SheetSpec, dots_plane: list[dict], sensor: SensorModel,
                 rng: np.random.Generator, ss: int = 3, light=None, albedo=None,
                 elevation_deg: float | None = None, coords=None) -> np.ndarray:
    """Render sheet dots (given in plane coordinates) lying on the plane (rvec, tvec). `coords`: that
    plane's plane_coords(camera, rvec, tvec, ss), when the caller has them (several images of one pose)."""
    X, Y, valid = plane_coords(camera, rvec, tvec, ss) if coords is None else coords
    boxes = []
    if dots_plane:
        centres = np.array([[d["plane_x_mm"], d["plane_y_mm"]] for d in dots_plane])
        px = project(camera, rvec, tvec, centres)
        # local sample density (samples per mm) near each dot, from a finite difference
        px_dx = project(camera, rvec, tvec, centres + [1.0, 0.0])
        px_dy = project(camera, rvec, tvec, centres + [0.0, 1.0])
        scale = np.maximum(np.linalg.norm(px_dx - px, axis=1), np.linalg.norm(px_dy - px, axis=1)) * ss
        for d, c, sc in zip(dots_plane, px, scale):
            reach = _dot_reach_mm(spec, d, elevation_deg) * sc * 1.3
            cxs, cys = (c[0] + 0.5) * ss - 0.5, (c[1] + 0.5) * ss - 0.5
            boxes.append((int(cys - reach), int(cys + reach + 2), int(cxs - reach), int(cxs + reach + 2)))
    return _shade_samples(X, Y, valid, spec, dots_plane, boxes, sensor, rng, ss, light, albedo)


# ----------------------------------------------------------------------------- scenes

DEFAULT_TEXT = (
    "  ,BRAILLE ,QUALITY\n"
    ",A SAMPLE SHEET = MEA\n"
    "SUR+ DOT1 CELL & L9E\n"
    "PITCH$ 9 MILLIMETRES4\n"
    "#ABC #DEF #GHI ,XYZ\n"
    "=(_?W]#Y)=%[$+X!&;:4\n"
    ",EMBOSS] BY A TE/ PR\n"
)
DEFAULT_BACK_TEXT = (
    "  ,BACK SIDE ,TEXT\n"
    "9T]POT 9T P\\S SH[ TH\n"
    "OU< Z PITS #ABCD #EF\n"
    ",AN>H] L9E ( DOTS OF\n"
    "=)Y#]W?_(7Z0\\4:;&!X+\n"
    "PAGE TWO SIDE2 ,END4\n"
    "LA/ L9E ON ?E BACK\n"
)


def write_truth(path: Path, truth: dict) -> None:
    from .fileio import write_text

    write_text(path, json.dumps(truth, indent=1, default=_json_default))


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(type(o))


def generate(outdir: str | Path, *, seed: int = 0, preset: str = "bench", width_px: int = 1600,
             height_px: int = 1200, n_views: int = 12, board: Board | None = None,
             sheets: list[tuple[str, SheetSpec]] | None = None, plane_tilt_deg=(4.0, -3.0),
             sensor: SensorModel | None = None, ss: int = 3, progress=None) -> dict:
    """Render calibration views, a reference view and sheets; write truth.json. Returns the truth."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    camera = make_camera(preset, width_px, height_px)
    board = board or Board()
    sensor = sensor or SensorModel()
    if sheets is None:
        sheets = [("sheet", SheetSpec(pages_text=DEFAULT_TEXT))]
    ext = ".jpg" if sensor.jpeg_quality else ".png"
    steps = n_views + 1 + len(sheets)
    done = 0

    def tick(label):
        nonlocal done
        done += 1
        if progress:
            progress(done, steps, label)

    truth: dict = {"seed": seed, "camera": camera.to_dict(), "board": {"cols": board.cols, "rows": board.rows,
                   "square_mm": board.square_mm}, "views": [], "sheets": []}
    (outdir / "views").mkdir(exist_ok=True)
    for i, (rvec, tvec) in enumerate(calibration_poses(camera, board, n_views, rng)):
        img = render_board(camera, board, rvec, tvec, sensor, rng, ss)
        name = f"views/view{i + 1:02d}{ext}"
        encode(img, outdir / name, sensor.jpeg_quality)
        corners = project(camera, rvec, tvec, board.object_points())
        truth["views"].append({"file": name, "rvec": rvec.tolist(), "tvec": list(map(float, tvec)),
                               "corners_px": corners.tolist()})
        tick(name)
    # the inspection plane: the reference board lies flat where the sheets will lie
    prvec, ptvec = look_at_pose(camera, board.centre_mm, plane_tilt_deg[0], plane_tilt_deg[1], 0.0,
                                camera.sheet_distance_mm)
    img = render_board(camera, board, prvec, ptvec, sensor, rng, ss)
    encode(img, outdir / f"reference{ext}", sensor.jpeg_quality)
    truth["reference"] = {"file": f"reference{ext}", "rvec": prvec.tolist(), "tvec": list(map(float, ptvec)),
                          "corners_px": project(camera, prvec, ptvec, board.object_points()).tolist()}
    tick("reference")
    coords = plane_coords(camera, prvec, ptvec, ss) if sheets else None  # every sheet lies there: computed once
    for name, spec in sheets:
        truth["sheets"].append(_render_one_sheet(outdir, name, ext, camera, prvec, ptvec, spec, sensor, rng, ss,
                                                 coords))
        tick(name)
    write_truth(outdir / "truth.json", truth)
    return truth


def _render_one_sheet(outdir, name, ext, camera, prvec, ptvec, spec, sensor, rng, ss, coords=None):
    dots = sheet_dots(spec, rng)
    th = math.radians(spec.rotation_deg)
    Rs = rotation_2d(th)
    # centre the text block on the plane point seen at the image centre
    if dots:
        xy = np.array([[d["x_mm"], d["y_mm"]] for d in dots])
        mid = (xy.min(0) + xy.max(0)) / 2
    else:
        mid = np.zeros(2)
    centre_plane = _pixel_to_plane_exact(camera, prvec, ptvec, ((camera.width_px - 1) / 2, (camera.height_px - 1) / 2))
    origin = centre_plane - Rs @ mid
    for d in dots:
        p = origin + Rs @ np.array([d["x_mm"], d["y_mm"]])
        d["plane_x_mm"], d["plane_y_mm"] = float(p[0]), float(p[1])
    if dots:
        px = project(camera, prvec, ptvec, np.array([[d["plane_x_mm"], d["plane_y_mm"]] for d in dots]))
        for d, p in zip(dots, px):
            d["x_px"], d["y_px"] = float(p[0]), float(p[1])
        outside = [d for d in dots if not (0 <= d["x_px"] < camera.width_px and 0 <= d["y_px"] < camera.height_px)]
        if outside:
            raise BrailleCheckError(f"sheet '{name}': {len(outside)} dots fall outside the image; use a shorter text")
    img = render_sheet(camera, prvec, ptvec, spec, dots, sensor, rng, ss, coords=coords)
    fname = f"{name}{ext}"
    encode(img, outdir / fname, sensor.jpeg_quality)
    from .fileio import write_text

    write_text(outdir / f"{name}.brf", spec.pages_text)
    if spec.back_text:
        write_text(outdir / f"{name}.back.brf", spec.back_text)
    defects = []
    for df in spec.defects:
        defects.append({**df, "violation_kind": DEFECT_KINDS[df["kind"]][0]})
    return {"name": name, "file": fname, "brf": f"{name}.brf", "ink": spec.ink, "light": spec.light,
            "light_elevation_deg": spec.light_elevation_deg,
            "rotation_deg": spec.rotation_deg, "origin_plane_mm": origin.tolist(),
            "dot_pitch_mm": spec.dot_pitch_mm, "cell_pitch_mm": spec.cell_pitch_mm,
            "line_pitch_mm": spec.line_pitch_mm, "dot_diameter_mm": spec.dot_diameter_mm,
            "defects": defects, "dots": dots}


def _pixel_to_plane_exact(camera, rvec, tvec, px):
    import cv2

    n = cv2.undistortPoints(np.array([[px]], dtype=np.float64), camera.K, camera.D, criteria=(3, 200, 1e-12)).reshape(2)
    R = _rodrigues(rvec)
    H = np.column_stack([R[:, 0], R[:, 1], np.asarray(tvec, float)])
    p = np.linalg.solve(H, np.array([n[0], n[1], 1.0]))
    return p[:2] / p[2]


def render_scanner_sheet(outdir: str | Path, name: str, spec: SheetSpec, *, dpi: float = 200.0, seed: int = 0,
                         margin_mm: float = 12.0, sensor: SensorModel | None = None, ss: int = 3) -> dict:
    """A flatbed-scanner view of a sheet: an ideal orthographic camera at `dpi`."""
    rng = np.random.default_rng(seed)
    sensor = sensor or SensorModel(vignetting=0.0, blur_sigma_px=0.7)
    dots = sheet_dots(spec, rng)
    xy = np.array([[d["x_mm"], d["y_mm"]] for d in dots]) if dots else np.zeros((1, 2))
    s = dpi / 25.4
    th = math.radians(spec.rotation_deg)
    Rs = rotation_2d(th)
    turned = xy @ Rs.T  # the page as it lies on the scanner
    W = int((turned[:, 0].max() - turned[:, 0].min() + 2 * margin_mm) * s)
    H = int((turned[:, 1].max() - turned[:, 1].min() + 2 * margin_mm) * s)
    origin = np.array([W / 2 / s, H / 2 / s]) - Rs @ ((xy.min(0) + xy.max(0)) / 2)
    for d in dots:
        p = origin + Rs @ np.array([d["x_mm"], d["y_mm"]])
        d["plane_x_mm"], d["plane_y_mm"] = float(p[0]), float(p[1])
        # pixel centres at (i + 0.5) / s mm
        d["x_px"], d["y_px"] = float(p[0] * s - 0.5), float(p[1] * s - 0.5)
    # an orthographic "camera": plane coordinates of every sample directly
    offs = (np.arange(ss) + 0.5) / ss
    xs = ((np.arange(W)[:, None] + offs[None, :]).ravel()) / s
    ys = ((np.arange(H)[:, None] + offs[None, :]).ravel()) / s
    X, Y = np.meshgrid(xs, ys)
    step = 1 / (s * ss)
    boxes = []
    for d in dots:
        reach = _dot_reach_mm(spec, d) / step
        ci, cj = d["plane_y_mm"] / step, d["plane_x_mm"] / step
        boxes.append((int(ci - reach), int(ci + reach + 2), int(cj - reach), int(cj + reach + 2)))
    img = _shade_samples(X, Y, np.ones(X.shape, bool), spec, dots, boxes, sensor, rng, ss)
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    ext = ".jpg" if sensor.jpeg_quality else ".png"
    encode(img, outdir / f"{name}{ext}", sensor.jpeg_quality)
    return {"name": name, "file": f"{name}{ext}", "dpi": dpi, "ink": spec.ink, "light": spec.light,
            "rotation_deg": spec.rotation_deg, "dots": dots,
            "defects": [{**df, "violation_kind": DEFECT_KINDS[df["kind"]][0]} for df in spec.defects]}
