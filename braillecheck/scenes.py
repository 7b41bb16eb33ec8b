"""Capture conditions: synthetic camera photos of a braille sheet as a user takes them, with exact truth.

A :class:`Condition` names one way of taking the photo (how much of the frame the sheet fills
and where it lies, the table under it, the light, the lens, the sensor, the paper, which face
is up, page curl, ...). :func:`render_condition` renders it and returns the image and the truth:
every dot's true position on the sheet (mm, the sheet frame of :mod:`braillecheck.synth`: x
along the lines, y down the page, origin at dot 1 of cell 0 of line 0), its side, line, cell,
dot and diameter, where the camera sees it (pixels), the camera and its plane, and the defects.
:func:`capture_matrix` is the list of conditions the benchmark ``benchmarks/capture_matrix.py``
runs: one factor at a time from :data:`NOMINAL`, plus a few combined hard ones.

How a scene is rendered (built on synth's primitives: the same camera, dot shading and
sensor constants):

* every pixel's ray (the exact inverse of the lens distortion, cached per camera) is
  intersected with the sheet's surface (a plane, or a cylinder for page curl) and with the
  table plane under it;
* paper, fibres, tint, the table and the illumination are evaluated once per pixel; the dots
  are shaded on a 3 x 3 sub-pixel grid in a box around each dot only (the sheet coordinates of
  the sub-samples come from bilinear interpolation of the per-pixel map, which is exact to
  2e-4 mm for these smooth maps, the worst in the corners at k1 -0.4), and each pixel's dot shading is multiplied in;
* the sensor adds blur (optics, defocus, motion), vignetting, noise, 8-bit quantisation and
  JPEG compression.
A 2 MP scene renders in about 2 s of CPU.

The image is rendered in grey: a paper tint is its luminance (ITU-R BT.601); with ``colour`` the same
scene is rendered in colour (BGR): each albedo's colour (the paper's tint, the desk's) times the grey
scene's light and dot shading, a hot spot white, the sensor's noise per channel. Its luminance is the
grey scene's.
Light azimuth is measured on the sheet, clockwise: 0 deg light from the top of the page (from
-y), 90 deg from the right (+x), 180 from the bottom.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import synth as S
from .errors import BrailleCheckError

#: paper colours (sRGB, 0-1) -> grey albedo by their luminance
TINTS = {"white": (1.0, 1.0, 1.0), "cream": (1.0, 0.96, 0.84), "pink": (1.0, 0.84, 0.87), "grey": (0.72, 0.72, 0.72)}
#: further paper colours, not drawn by capture_random's seeds (TINTS is, in its order): ivory is as bright as
#: a white desk (a 0.1 % luminance step), only its colour tells them apart
MORE_TINTS = {"ivory": (1.0, 0.98, 0.88), "blue": (0.86, 0.92, 1.0)}
ALL_TINTS = {**TINTS, **MORE_TINTS}
PAPER_ALBEDO = 0.95  # white paper; the sensor's white level sets the exposure
BACKGROUNDS = ("dark", "light", "wood", "mat", "sheet")
#: tables lighter than tinted paper (a white laminate desk: cream, pink and grey paper are darker than
#: it; the sheet is not the brightest thing in view), drawn by capture_random --lighter-table
LIGHTER_BACKGROUNDS = ("white",)
#: more desks (drawn by capture_random --desks): a beige laminate (albedo 0.78: between the light table and
#: tinted paper) and a brown hardboard clipboard (0.33)
DESKS = ("beige", "clipboard")
#: each background's colour (sRGB, 0-1, luminance 1: its grey albedo times this is its colour); for a second
#: sheet the paper's own tint, on the table around it this
BACKGROUND_RGB = {"dark": (1.0, 1.0, 1.0), "light": (1.0, 1.0, 1.0), "white": (1.0, 1.0, 1.0),
                  "wood": (1.32, 0.95, 0.62), "mat": (0.55, 1.22, 0.95), "sheet": (1.05, 1.0, 0.9),
                  "beige": (1.12, 0.99, 0.78), "clipboard": (1.36, 0.92, 0.6)}
PAPER_SIZE_MM = (150.0, 110.0)  # the paper around DEFAULT_TEXT's 116.5 x 65 mm block
PAPER_THICKNESS_MM = 0.15  # casts the thin shadow beside the sheet's edge


@dataclass(frozen=True)
class Condition:
    """One way of photographing a sheet. Lengths in mm, angles in degrees.

    Frame and placement: ``share`` is the paper's area over the frame's (>= 1: the paper
    covers the frame) and sets the scale, unless ``px_per_mm`` is given; ``place`` is
    ``centre``, ``corner`` (touching the top-left corner of the frame) or ``cut`` (the paper,
    and the last cells of its text, run past the right edge of the frame).
    """

    name: str = "nominal"
    width_px: int = 1600
    height_px: int = 1200
    share: float = 0.7
    px_per_mm: float | None = None
    place: str = "centre"
    rotation_deg: float = 1.5  # the sheet on the table
    tilt_deg: tuple = (3.0, -2.0)  # the table plane against the camera (about x, about y)
    k1: float = -0.12
    f_rel: float = 1.1  # focal length over the frame width
    background: str = "dark"
    light_azimuth_deg: float = 0.0
    light_elevation_deg: float = 35.0
    ambient: float = 0.3
    gradient: float = 1.0  # brightest : darkest across the sheet (along the light)
    vignetting: float = 0.15  # relative fall-off at the frame's corner
    hotspot: float = 0.0  # peak of a specular highlight, relative to the paper's white
    blur_px: float = 0.55  # the optics' Gaussian blur (sigma)
    defocus_mm: float = 0.0  # radius of the defocus disc, on the sheet
    motion_mm: float = 0.0  # length of the motion blur, on the sheet
    noise: float = 1.0  # times synth's read and shot noise
    jpeg: int | None = None  # JPEG quality; None: lossless
    tint: str = "white"  # TINTS or MORE_TINTS
    colour: bool = False  # render a colour (BGR) image (else grey)
    fibres: float = 0.0  # contrast of albedo fibres (0.05: visible)
    texture: float = 0.02  # synth's smooth albedo texture
    face: str = "front"  # front: the bumps; back: a one-sided sheet seen from its back (pits only)
    interpoint: bool = False  # a second text embossed from the back (pits between the bumps)
    ink: bool = False
    print_contrast: float = 0.0  # printed ink on the paper (text and rules, synth.print_layer): its contrast; 0: none
    print_size_mm: float = 3.0  # the print's cap height
    print_place: str = "under"  # under: across the braille lines (embossed over); beside: between them
    print_lines: int = 0  # braille lines with print (0: all)
    print_colour: str = "black"  # synth.PRINT_COLOURS
    curl_radius_mm: float | None = None  # the sheet bent on a cylinder (axis along the page's y)
    cockle_mm: float = 0.0  # cockled paper: the flat sheet's height h = A sin(2 pi x / L + p) sin(2 pi y / L + q), A mm
    cockle_period_mm: float = 30.0  # ... its period L (mm); the phases p, q from the seed (their own generator)
    calibrated: bool = True  # False: inspected with the scale at the frame's centre only
    line_shift_mm: float = 0.0  # sd of a random shift of each line across itself
    line_skew_deg: float = 0.0  # sd of a random turn of each line about its first cell
    diameter_jitter_mm: float | None = None  # twice the sd of the dots' true diameters (None: synth's 0.03)
    defects: tuple = ()  # synth defect specs, e.g. ("displaced_dot", "shifted_line:line=2,dy_mm=0.5")
    expect: str = "ok"  # ok: braille must be read; refuse: a clear refusal is the right answer
    refusal_names: str = ""  # a right refusal's message names this (e.g. "light"), case-insensitive
    clean: bool = True  # the sheet is within the standard's tolerances (0 violations expected)
    text: str = S.DEFAULT_TEXT
    # a dark area over part of the sheet (:func:`occlusion`; new user 24: a hand, a ruler, a shadow, a lid's band):
    # "" none; right / left / top / bottom: from that side of the frame to its border; band: a stripe
    # occluder_width_mm wide across the frame (a ruler, a shadow's band); blob: an ellipse occluder_width_mm across
    # (a hand); its border at occluder_at of the text's extent (x; y for top / bottom)
    occluder: str = ""
    occluder_level: float = 0.0  # the share of the light left under it (0: a black object; 0.05-0.3: a shadow)
    occluder_at: float = 0.6
    occluder_width_mm: float = 30.0
    occluder_snap: str = ""  # "dot": its border through a dot column's centre (dots cut); "gap": between two cells
    occluder_soft_mm: float = 0.0  # its border's half-shadow (mm)
    # an object lying on the text (:data:`OBJECTS`, session 26: new user 25's label and coin): "label" a rectangle
    # occluder_width_mm wide and occluder_height_mm tall (0: 0.55 of its width), "coin" a disc occluder_width_mm
    # across; its centre at occluder_at of the text's x extent and occluder_at_y of its y extent; occluder_level its
    # surface's level as a share of the paper's (1.2: a white label brighter than the paper; 0.6: a grey coin): it
    # replaces the paper and the dots under it (no shading), its edge anti-aliased over occluder_soft_mm
    occluder_height_mm: float = 0.0
    occluder_at_y: float = 0.5

    def replace(self, **kw) -> "Condition":
        return dataclasses.replace(self, **kw)

    def as_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d.pop("text")
        if not d["cockle_mm"]:  # (a flat sheet's truth as before cockle was an option)
            d.pop("cockle_mm"), d.pop("cockle_period_mm")
        if d["occluder"] not in OBJECTS:  # (the truth as before objects on the text were an option)
            d.pop("occluder_height_mm"), d.pop("occluder_at_y")
        return d


NOMINAL = Condition()
HANDHELD = dict(width_px=1024, height_px=768, px_per_mm=5.0, jpeg=80, gradient=1.6, vignetting=0.35, k1=-0.05,
                tilt_deg=(9.0, 5.0), calibrated=False, noise=1.5, blur_px=0.7)
DEFECTS = ("displaced_dot", "shifted_line", "shifted_cells", "undersized_dot")


def capture_matrix() -> list[Condition]:
    """The benchmark's conditions: one factor at a time from NOMINAL, then combined hard ones."""
    n = NOMINAL
    c = [
        n,
        n.replace(name="share_20", width_px=2400, height_px=1800, share=0.2),
        n.replace(name="share_40", width_px=2400, height_px=1800, share=0.4),
        n.replace(name="share_100", share=1.0),
        n.replace(name="corner", share=0.5, place="corner"),
        n.replace(name="cut_by_edge", place="cut"),
        n.replace(name="bg_light", background="light"),
        n.replace(name="bg_wood", background="wood"),
        n.replace(name="bg_mat", background="mat"),
        n.replace(name="bg_sheet", share=0.5, background="sheet"),
        n.replace(name="light_az_40", light_azimuth_deg=40.0),
        n.replace(name="light_az_90", light_azimuth_deg=90.0),
        n.replace(name="light_az_150", light_azimuth_deg=150.0),
        n.replace(name="light_az_180", light_azimuth_deg=180.0),
        n.replace(name="light_az_250", light_azimuth_deg=250.0),
        n.replace(name="elevation_15", light_elevation_deg=15.0),
        n.replace(name="elevation_60", light_elevation_deg=60.0),
        n.replace(name="gradient_2to1", gradient=2.0),
        n.replace(name="vignetting", vignetting=0.5),
        n.replace(name="hotspot", hotspot=0.25),  # the paper stays below white; the bumps' highlights clip
        n.replace(name="defocus", defocus_mm=0.2),
        n.replace(name="motion_blur", motion_mm=0.3),
        n.replace(name="noise_x4", noise=4.0),
        n.replace(name="jpeg_70", jpeg=70),
        n.replace(name="jpeg_95", jpeg=95),
        n.replace(name="k1_-0.05", k1=-0.05),
        n.replace(name="k1_-0.4", k1=-0.4),
        n.replace(name="tilt_15", tilt_deg=(12.0, 9.0)),
        n.replace(name="rotated_25", rotation_deg=25.0),
        n.replace(name="upside_down", rotation_deg=181.5),
        n.replace(name="tint_cream", tint="cream"),
        n.replace(name="tint_pink", tint="pink"),
        n.replace(name="tint_grey", tint="grey"),
        n.replace(name="fibres", fibres=0.06),
        n.replace(name="back_face", face="back"),
        n.replace(name="interpoint", interpoint=True),
        n.replace(name="curl_300", curl_radius_mm=300.0),
        n.replace(name="curl_150", curl_radius_mm=150.0),
        n.replace(name="perspective_uncal", tilt_deg=(12.0, 9.0), calibrated=False),
        n.replace(name="line_shift_skew", line_shift_mm=0.1, line_skew_deg=0.15, clean=False),
        n.replace(name="defects", defects=DEFECTS, clean=False),
        n.replace(name="handheld", **HANDHELD),
        n.replace(name="flat_light", light_elevation_deg=90.0, ambient=0.9, expect="refuse",
                  refusal_names="light"),
        # combined
        n.replace(name="hard_wide_dark", width_px=2400, height_px=1800, share=0.33, k1=-0.35, jpeg=92),
        n.replace(name="hard_uneven", light_azimuth_deg=200.0, light_elevation_deg=22.0, gradient=2.0, hotspot=0.4,
                  tint="pink", fibres=0.05, jpeg=80, background="wood"),
        n.replace(name="hard_interpoint_back", face="back", interpoint=True, light_azimuth_deg=120.0,
                  background="light", k1=-0.3),
        n.replace(name="hard_handheld_curl", **{**HANDHELD, "curl_radius_mm": 250.0, "background": "wood"}),
        n.replace(name="hard_handheld_defects", **HANDHELD, defects=DEFECTS, clean=False),
    ]
    names = [x.name for x in c]
    assert len(set(names)) == len(names), names
    return c


def condition_by_name(name: str) -> Condition:
    for c in capture_matrix():
        if c.name == name:
            return c
    raise BrailleCheckError(f"unknown capture condition '{name}' "
                            f"(known: {', '.join(x.name for x in capture_matrix())})")


# ----------------------------------------------------------------------------- geometry


@dataclass
class Scene:
    """A rendered condition: the 8-bit image and its truth (see render_condition)."""

    condition: Condition
    image: np.ndarray
    truth: dict
    camera: S.SynthCamera = field(repr=False)
    #: the frame's pixels that show paper (bool, the image's shape): the sheet finder's truth
    paper_mask: np.ndarray | None = field(default=None, repr=False)

    def camera_model(self):
        """The true camera with the table plane as its inspection plane (what a perfect calibration gives)."""
        from .camera import CameraModel

        c = self.camera
        return CameraModel(c.width_px, c.height_px, c.K, c.D, np.asarray(self.truth["plane_rvec"]),
                           np.asarray(self.truth["plane_tvec"]), source=f"true camera of {self.condition.name}")


class _Geometry:
    """The sheet's surface in the table plane's frame, and rays to it.

    Sheet-local frame: origin on the table at the paper's centre, a along the sheet's x, b along
    its y, c up towards the camera (the table plane's -z). A flat sheet is c = 0; a curled one
    lies on the cylinder a^2 + (c - R)^2 = R^2 (axis along b, touching the table along b).
    """

    def __init__(self, cond: Condition, centre_sheet_mm, rvec, tvec):
        self.cond = cond
        self.centre = np.asarray(centre_sheet_mm, float)  # sheet-frame point at the local origin
        th = math.radians(cond.rotation_deg)
        self.a_hat = np.array([math.cos(th), math.sin(th), 0.0])
        self.b_hat = np.array([-math.sin(th), math.cos(th), 0.0])
        self.c_hat = np.array([0.0, 0.0, -1.0])
        self.rvec, self.tvec = np.asarray(rvec, float), np.asarray(tvec, float)
        self.R = S._rodrigues(rvec)
        self.Rc = cond.curl_radius_mm
        self.cockle = None  # (A, L, p, q): the cockled sheet's height field (:meth:`height`)

    def height(self, a, b):
        """A cockled sheet's height over the table (mm) at sheet-local (a, b), and its slopes dh/da, dh/db."""
        A, L, p, q = self.cockle
        k = 2 * math.pi / L
        sa, ca, sb, cb = np.sin(k * a + p), np.cos(k * a + p), np.sin(k * b + q), np.cos(k * b + q)
        return A * sa * sb, A * k * ca * sb, A * k * sa * cb

    def height_only(self, a, b):
        """:meth:`height`'s height alone, the same floats (without the slopes' two sines and cosines: the ray's
        fixed point in :meth:`intersect` takes it six times over every pixel, #17)."""
        A, L, p, q = self.cockle
        k = 2 * math.pi / L
        return A * np.sin(k * a + p) * np.sin(k * b + q)

    def to_plane3(self, a, b, c):
        """Sheet-local (a, b, c) -> table-plane frame 3D points (..., 3)."""
        return a[..., None] * self.a_hat + b[..., None] * self.b_hat + c[..., None] * self.c_hat

    def surface(self, x_mm, y_mm):
        """Sheet-frame (x, y) -> sheet-local (a, b, c) and the bend angle phi."""
        s = np.asarray(x_mm, float) - self.centre[0]
        b = np.asarray(y_mm, float) - self.centre[1]
        if self.Rc is None:
            return s, b, (self.height_only(s, b) if self.cockle else np.zeros_like(s)), np.zeros_like(s)
        phi = s / self.Rc
        return self.Rc * np.sin(phi), b, self.Rc * (1 - np.cos(phi)), phi

    def sheet_points_3d(self, xy_mm):
        xy = np.asarray(xy_mm, float).reshape(-1, 2)
        a, b, c, _ = self.surface(xy[:, 0], xy[:, 1])
        return self.to_plane3(a, b, c)

    def project_sheet(self, camera, xy_mm):
        import cv2

        P = self.sheet_points_3d(xy_mm)
        px, _ = cv2.projectPoints(P, self.rvec, self.tvec, camera.K, camera.D)
        return px.reshape(-1, 2)

    def rays(self, n):
        """Normalised ray coordinates (H, W, 2) -> origin and directions in the sheet-local frame."""
        Oc = -self.R.T @ self.tvec
        d = np.stack([n[..., 0], n[..., 1], np.ones(n.shape[:2])], -1) @ self.R  # = (R^T v) per pixel
        basis = np.stack([self.a_hat, self.b_hat, self.c_hat], 1)  # plane -> local
        o = Oc @ basis
        return o, d @ basis

    def intersect(self, n):
        """Per pixel: sheet-frame (x, y) on the sheet's surface, bend angle, a hit mask, and the
        sheet-local (a, b) of the table point under the ray."""
        o, d = self.rays(n)
        da, db, dc = d[..., 0], d[..., 1], d[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            tt = -o[2] / dc
        ta, tb = o[0] + tt * da, o[1] + tt * db
        table_ok = tt > 0
        if self.Rc is None and self.cockle:  # the ray's point at the paper's height there (a fixed point: the
            # slope times the ray's lean, < 0.1, is its rate of convergence)
            t = tt
            for _ in range(6):
                t = (self.height_only(o[0] + t * da, o[1] + t * db) - o[2]) / dc
            return o[0] + t * da + self.centre[0], o[1] + t * db + self.centre[1], np.zeros_like(ta), table_ok, (ta, tb)
        if self.Rc is None:
            return ta + self.centre[0], tb + self.centre[1], np.zeros_like(ta), table_ok, (ta, tb)
        R = self.Rc
        oc = o[2] - R
        A = da * da + dc * dc
        B = 2 * (o[0] * da + oc * dc)
        C = o[0] ** 2 + oc**2 - R * R
        disc = B * B - 4 * A * C
        sq = np.sqrt(np.clip(disc, 0, None))
        best = np.full(da.shape, np.inf)
        for t in ((-B - sq) / (2 * A), (-B + sq) / (2 * A)):
            cz = o[2] + t * dc
            ok = (disc >= 0) & (t > 0) & (cz < R)
            best = np.where(ok & (t < best), t, best)
        hit = np.isfinite(best)
        t = np.where(hit, best, 0.0)
        a, b, c = o[0] + t * da, o[1] + t * db, o[2] + t * dc
        phi = np.arctan2(a, R - c)
        hit &= np.abs(phi) < math.pi / 2
        return self.centre[0] + R * phi, self.centre[1] + b, phi, hit, (ta, tb)


def _light_local(cond: Condition, phi: float = 0.0) -> tuple[float, float, float]:
    """Unit vector towards the light in the tangent frame of the sheet (x, y, normal) at bend angle phi."""
    az, el = math.radians(cond.light_azimuth_deg), math.radians(cond.light_elevation_deg)
    L = np.array([math.sin(az) * math.cos(el), -math.cos(az) * math.cos(el), math.sin(el)])  # local (a, b, c)
    if phi == 0.0:
        return tuple(L)
    eu = np.array([math.cos(phi), 0.0, math.sin(phi)])
    nn = np.array([-math.sin(phi), 0.0, math.cos(phi)])
    return (float(L @ eu), float(L[1]), float(L @ nn))


def _light_cockled(cond: Condition, ha: float, hb: float) -> tuple[float, float, float]:
    """Unit vector towards the light in the tangent frame (x, y, normal) of a cockled sheet where its slopes are
    (ha, hb): the frame's x along the paper's x (tilted by ha), y the normal's cross x."""
    L = np.array(_light_local(cond))
    eu = np.array([1.0, 0.0, ha]) / math.hypot(1.0, ha)
    nn = np.array([-ha, -hb, 1.0]) / math.sqrt(1 + ha * ha + hb * hb)
    ev = np.cross(nn, eu)
    return (float(L @ eu), float(L @ ev), float(L @ nn))


def _pose(cond: Condition, camera: S.SynthCamera, px_per_mm: float, centre_px) -> tuple[np.ndarray, np.ndarray]:
    """Pose of the table plane: its origin seen at the ideal image point centre_px, at the distance
    that gives px_per_mm there."""
    dist = camera.fx / px_per_mm
    ox = (centre_px[0] - camera.cx) / camera.fx * dist
    oy = (centre_px[1] - camera.cy) / camera.fy * dist
    return S.look_at_pose(camera, (0.0, 0.0), cond.tilt_deg[0], cond.tilt_deg[1], 0.0, dist, (ox, oy))


def scale_for(cond: Condition) -> float:
    """The scale on the sheet (px/mm) the condition asks for."""
    if cond.px_per_mm is not None:
        return float(cond.px_per_mm)
    W, H = cond.width_px, cond.height_px
    pw, ph = PAPER_SIZE_MM
    if cond.share >= 1:
        return 1.03 * max(W / pw, H / ph)
    return math.sqrt(cond.share * W * H / (pw * ph))


# ----------------------------------------------------------------------------- textures


def _fibres(extent, rng, amp: float, res_mm: float = 0.05):
    """Albedo fibres: short thin random strokes, lighter and darker, over the sheet-frame extent."""
    import cv2

    (x0, y0), (x1, y1) = extent
    nx, ny = int((x1 - x0) / res_mm) + 2, int((y1 - y0) / res_mm) + 2
    grid = np.zeros((ny, nx), np.float32)
    n = int((x1 - x0) * (y1 - y0) * 1.5)
    cx, cy = rng.uniform(0, nx, n), rng.uniform(0, ny, n)
    ang = rng.uniform(0, math.pi, n)
    ln = rng.uniform(0.4, 2.0, n) / res_mm / 2
    sign = rng.choice([-1.0, 1.0], n, p=[0.7, 0.3])
    p0 = np.stack([cx - ln * np.cos(ang), cy - ln * np.sin(ang)], 1)
    p1 = np.stack([cx + ln * np.cos(ang), cy + ln * np.sin(ang)], 1)
    for sgn in (-1.0, 1.0):
        sel = sign == sgn
        segs = np.stack([p0[sel], p1[sel]], 1).round().astype(np.int32)
        layer = np.zeros_like(grid)
        cv2.polylines(layer, list(segs), False, 1.0, 1)
        grid += sgn * layer
    grid = cv2.GaussianBlur(grid, (0, 0), 0.6)
    grid = grid / (np.abs(grid).max() + 1e-9)
    return 1.0 + amp * grid, (x0, y0), res_mm


def _background(kind: str, ta, tb, paper_albedo: float, rng) -> np.ndarray:
    """Albedo of the table (or what lies under the sheet) at sheet-local table coordinates (mm)."""
    ext = ((float(np.nanmin(ta)) - 5, float(np.nanmin(tb)) - 5), (float(np.nanmax(ta)) + 5, float(np.nanmax(tb)) + 5))
    if (ext[1][0] - ext[0][0]) * (ext[1][1] - ext[0][1]) > 4e6:  # the table seen to the horizon: keep the grid small
        ext = ((-1000.0, -1000.0), (1000.0, 1000.0))
    tex = S._sample_texture(S._paper_texture(ext, rng, res_mm=1.0, amp=1.0), ta, tb) - 1.0
    if kind == "dark":
        return 0.08 * (1 + 0.1 * tex)
    if kind == "light":
        return 0.8 * (1 + 0.02 * tex)
    if kind == "white":
        return 0.93 * (1 + 0.015 * tex)
    if kind == "beige":
        return 0.78 * (1 + 0.02 * tex)
    if kind == "clipboard":
        return 0.33 * (1 + 0.04 * tex)
    if kind == "wood":
        u = ta * math.cos(0.35) + tb * math.sin(0.35)
        v = -ta * math.sin(0.35) + tb * math.cos(0.35)
        grain = np.sin(2 * math.pi * (v + 4 * np.sin(u / 35.0) + 3 * tex) / 3.2)
        return 0.42 + 0.07 * grain + 0.05 * tex
    if kind == "mat":
        out = 0.30 * (1 + 0.02 * tex)
        for step, width, level in ((10.0, 0.35, 0.55), (50.0, 0.8, 0.6)):
            du = np.abs((ta + 3.0) % step - step / 2) - (step / 2 - width / 2)
            dv = np.abs((tb + 7.0) % step - step / 2) - (step / 2 - width / 2)
            out = np.where((du > 0) | (dv > 0), level, out)
        return out
    if kind == "sheet":
        # a second, blank A4 sheet under this one, turned by 9 deg and pushed to the lower right
        th = math.radians(9.0)
        u = (ta - 35) * math.cos(th) + (tb - 40) * math.sin(th)
        v = -(ta - 35) * math.sin(th) + (tb - 40) * math.cos(th)
        on = (np.abs(u) < 105) & (np.abs(v) < 148.5)
        return np.where(on, paper_albedo * (1 + 0.02 * tex), 0.25 * (1 + 0.05 * tex))
    raise BrailleCheckError(f"unknown background '{kind}' "
                            f"(known: {', '.join(BACKGROUNDS + LIGHTER_BACKGROUNDS + DESKS)})")


# ----------------------------------------------------------------------------- rendering


def sheet_truth_dots(cond: Condition, rng) -> tuple[list[dict], dict]:
    """The sheet's dots in the sheet frame (synth.sheet_dots), with per-line shifts and skews applied."""
    defects = [S.parse_defect(d) for d in cond.defects]
    if cond.face == "back":
        # a one-sided sheet seen from its back: its text is the back page, its dots pits
        spec = S.SheetSpec(pages_text="", back_text=cond.text, defects=[])
        if defects:
            raise BrailleCheckError(f"{cond.name}: defects are injected on the front face only")
    else:
        spec = S.SheetSpec(pages_text=cond.text, back_text=S.DEFAULT_BACK_TEXT if cond.interpoint else "",
                           defects=defects)
    if cond.face == "back" and cond.interpoint:
        spec = S.SheetSpec(pages_text=S.DEFAULT_BACK_TEXT, back_text=cond.text)  # the other text is the bumps
    if cond.diameter_jitter_mm is not None:
        spec = dataclasses.replace(spec, diameter_jitter_mm=cond.diameter_jitter_mm)
    dots = S.sheet_dots(spec, rng)
    geometry = {}
    if cond.line_shift_mm or cond.line_skew_deg:
        for side in ("recto", "verso"):
            lines = sorted({d["line"] for d in dots if d["side"] == side})
            for li in lines:
                dy = float(rng.normal(0, cond.line_shift_mm)) if cond.line_shift_mm else 0.0
                sk = float(rng.normal(0, cond.line_skew_deg)) if cond.line_skew_deg else 0.0
                mine = [d for d in dots if d["side"] == side and d["line"] == li]
                x0 = min(d["x_mm"] for d in mine)
                for d in mine:
                    d["y_mm"] += dy + (d["x_mm"] - x0) * math.tan(math.radians(sk))
                geometry[f"{side}:{li}"] = {"side": side, "line": li, "shift_mm": dy, "skew_deg": sk}
    return dots, {"spec": spec, "defects": defects, "line_geometry": list(geometry.values())}


_HOOKS = (S._dot_z, S._cast_by)  # the renderer's own dot shape (_may_reach knows its reach)


def _may_reach(box, d: dict, z_min: float, shadow: float, light) -> bool:
    """Whether dot d's base (`shadow` 0) or its cast shadow (1) can reach a sample in `box` (x min, x max, y min,
    y max in mm; the samples' heights >= z_min; None: may): False only where synth._dot_z finds no sample inside its
    base, or synth._cast_by none in its shadow, so that skipping it changes no value (the renders' speed, #17). A shadow
    is cast from the solid above the paper (within max(a, R) of the centre, at most h over the paper) along the
    light: a sample it covers lies within that of the segment from the centre back along the light's x, y for
    the rise from z_min to h."""
    if box is None:
        return True
    a = d["diameter_mm"] / 2
    x0 = x1 = d["x_mm"]
    y0 = y1 = d["y_mm"]
    if shadow:
        if light[2] <= 0:
            return True
        h = d.get("dome_height_mm", d["height_mm"])
        R = (a * a + h * h) / (2 * h)
        a = max(a, R)
        t = (h - z_min) / light[2] * (1 + 1e-6)
        x0, x1 = sorted((x0, x0 - t * light[0]))
        y0, y1 = sorted((y0, y0 - t * light[1]))
    a += 1e-6
    return not (box[1] < x0 - a or box[0] > x1 + a or box[3] < y0 - a or box[2] > y1 + a)


def _bilinear(grids, gy, gx) -> list:
    """Each of `grids` (2-D float64) at the points (`gy`, `gx`) (rows, columns; every point inside the grid's
    first and last rows and columns: no edge mode), linearly interpolated: the same floats as
    ``scipy.ndimage.map_coordinates(grid, (gy, gx), order=1)`` (its weights ``1 - t`` and ``1 - (1 - t)``, its
    sum ``(v * wy) * wx`` over the four neighbours in row-major order) without its generic per-sample spline
    loop, both grids' weights and indices once (#17, the renders)."""
    fy, fx = np.floor(gy), np.floor(gx)
    wy0, wx0 = 1.0 - (gy - fy), 1.0 - (gx - fx)
    wy1, wx1 = 1.0 - wy0, 1.0 - wx0
    iy, ix = fy.astype(np.intp), fx.astype(np.intp)
    out = []
    for g in grids:
        v = 0.0 + g[iy, ix] * wy0 * wx0
        v += g[iy, ix + 1] * wy0 * wx1
        v += g[iy + 1, ix] * wy1 * wx0
        v += g[iy + 1, ix + 1] * wy1 * wx1
        out.append(v)
    return out


def render_condition(cond: Condition, seed: int = 0, ss: int = 3) -> Scene:
    """Render one capture condition. Returns the 8-bit grey image and its truth.

    Parameters
    ----------
    cond : the condition
    seed : seeds every random part (jitter of the dots, textures, noise)
    ss : sub-samples per pixel and axis for the dots

    Returns
    -------
    Scene with ``truth``: ``dots`` (list of dicts: side, line, cell, dot, x_mm, y_mm in the sheet
    frame, diameter_mm, height_mm, x_px, y_px where the camera sees the dot's centre,
    scale_px_per_mm there, in_frame: the whole base lies inside the frame with 0.2 mm to spare),
    ``defects`` (with the violation kind each must produce), ``line_geometry`` (per-line
    shift_mm and skew_deg), ``camera``, ``plane_rvec`` / ``plane_tvec`` (the table plane),
    ``px_per_mm`` (at the paper's centre), ``paper_share`` (the frame's share that shows paper),
    ``paper_mm`` (the paper's rectangle in the sheet frame), ``light`` (the local light vector).
    """
    import cv2

    if cond.place not in ("centre", "corner", "cut"):
        raise BrailleCheckError(f"{cond.name}: place '{cond.place}' (use centre, corner or cut)")
    if cond.tint not in ALL_TINTS:
        raise BrailleCheckError(f"{cond.name}: unknown tint '{cond.tint}' (known: {', '.join(ALL_TINTS)})")
    rng = np.random.default_rng(seed)
    W, H = cond.width_px, cond.height_px
    camera = S.SynthCamera(cond.name, W, H, cond.f_rel * W, cond.f_rel * W * 1.0008, (W - 1) / 2 + 0.011 * W,
                           (H - 1) / 2 - 0.008 * H, (cond.k1, 0.0, 0.0, 0.0, 0.0), 0.0)
    s = scale_for(cond)
    dots, extra = sheet_truth_dots(cond, rng)
    xy = np.array([[d["x_mm"], d["y_mm"]] for d in dots])
    centre_sheet = (xy.min(0) + xy.max(0)) / 2
    pw, ph = PAPER_SIZE_MM
    paper = (centre_sheet[0] - pw / 2, centre_sheet[1] - ph / 2, centre_sheet[0] + pw / 2, centre_sheet[1] + ph / 2)
    # where the paper's centre is seen (ideal pixels)
    th = math.radians(cond.rotation_deg)
    half = 0.5 * s * np.array([abs(math.cos(th)) * pw + abs(math.sin(th)) * ph,
                               abs(math.sin(th)) * pw + abs(math.cos(th)) * ph])
    if cond.place == "centre":
        centre_px = (camera.cx, camera.cy)
    elif cond.place == "corner":
        centre_px = (half[0] + 0.01 * W, half[1] + 0.01 * H)
    else:
        centre_px = (W - half[0] * 2 * 0.35, camera.cy)
    rvec, tvec = _pose(cond, camera, s, centre_px)
    geo = _Geometry(cond, centre_sheet, rvec, tvec)
    if cond.cockle_mm:
        if cond.curl_radius_mm is not None:
            raise BrailleCheckError(f"{cond.name}: a cockled sheet is rendered flat on the table (no curl_radius_mm)")
        if not cond.cockle_period_mm > 0:
            raise BrailleCheckError(f"{cond.name}: cockle_period_mm must be positive, not {cond.cockle_period_mm}")
        p, q = np.random.default_rng([seed, 21]).uniform(0, 2 * math.pi, 2)  # (the scene's generator untouched)
        geo.cockle = (float(cond.cockle_mm), float(cond.cockle_period_mm), float(p), float(q))

    # -- per pixel: sheet and table coordinates
    n = S._sample_rays(camera, 1)
    X, Y, phi, hit, (ta, tb) = geo.intersect(n)
    on_paper = hit & (X >= paper[0]) & (X <= paper[2]) & (Y >= paper[1]) & (Y <= paper[3])
    Xs, Ys = np.where(hit, X, centre_sheet[0]), np.where(hit, Y, centre_sheet[1])
    ta = np.where(np.isfinite(ta), ta, 0.0)
    tb = np.where(np.isfinite(tb), tb, 0.0)
    # -- paper albedo: tint, smooth texture, fibres
    r_, g_, b_ = ALL_TINTS[cond.tint]
    tint = PAPER_ALBEDO * (0.299 * r_ + 0.587 * g_ + 0.114 * b_)
    ext = ((paper[0] - 2, paper[1] - 2), (paper[2] + 2, paper[3] + 2))
    albedo = tint * S._sample_texture(S._paper_texture(ext, rng, amp=cond.texture), Xs, Ys)
    if cond.fibres:
        albedo = albedo * S._sample_texture(_fibres(ext, rng, cond.fibres), Xs, Ys)
    print_rgb = None
    if cond.print_contrast > 0:  # the print's letters from their own generator: the rest of the scene as without
        layer = S.print_layer(dots, np.random.default_rng([seed, 19]), cond.print_size_mm, cond.print_place,
                              cond.print_lines)
        print_rgb = S.print_factor(np.where(hit, S._sample_texture(layer, Xs, Ys), 0.0), cond.print_contrast,
                                   cond.print_colour)
        print_lum = print_rgb @ np.float32([0.299, 0.587, 0.114])
        albedo = albedo * print_lum
        print_rgb = print_rgb / print_lum[..., None]
    amb = cond.ambient
    L0 = _light_local(cond)
    if cond.curl_radius_mm is not None:
        az, el = math.radians(cond.light_azimuth_deg), math.radians(cond.light_elevation_deg)
        La, Lc = math.sin(az) * math.cos(el), math.sin(el)
        ndl = np.clip(-np.sin(phi) * La + np.cos(phi) * Lc, 0, None)
        albedo = albedo * (amb + (1 - amb) * ndl) / (amb + (1 - amb) * Lc)
    if geo.cockle:  # each facet lit by the light's cosine on its normal, the flat sheet's paper as before
        _, ha, hb = geo.height(Xs - centre_sheet[0], Ys - centre_sheet[1])
        La, Lb, Lc = L0
        ndl = np.clip((-ha * La - hb * Lb + Lc) / np.sqrt(1 + ha * ha + hb * hb), 0, None)
        albedo = albedo * (amb + (1 - amb) * ndl) / (amb + (1 - amb) * Lc)
    # -- the table, with the sheet's edge shadow
    bg = _background(cond.background, ta, tb, tint, rng)
    bg_albedo = bg if cond.colour else None  # (before the edge's shadow: where the second sheet lies)
    Lxy = np.array(L0[:2])
    if np.linalg.norm(Lxy) > 1e-6 and cond.light_elevation_deg < 89:
        w = PAPER_THICKNESS_MM / math.tan(math.radians(cond.light_elevation_deg))
        sa = ta + centre_sheet[0] + Lxy[0] / np.linalg.norm(Lxy) * w
        sb = tb + centre_sheet[1] + Lxy[1] / np.linalg.norm(Lxy) * w
        shadow = (sa >= paper[0]) & (sa <= paper[2]) & (sb >= paper[1]) & (sb <= paper[3])
        bg = np.where(shadow, bg * amb, bg)
    rad = np.where(on_paper, albedo, bg)
    # -- uneven light across the sheet, along the light's direction
    if cond.gradient != 1.0:
        u = Lxy / (np.linalg.norm(Lxy) or 1.0) if np.linalg.norm(Lxy) > 1e-6 else np.array([1.0, 0.0])
        proj = (np.where(on_paper, Xs, ta + centre_sheet[0]) - centre_sheet[0]) * u[0] + \
               (np.where(on_paper, Ys, tb + centre_sheet[1]) - centre_sheet[1]) * u[1]
        span = abs(u[0]) * pw + abs(u[1]) * ph
        tpos = np.clip(0.5 - proj / span, -0.5, 1.5)  # 0 at the lamp's side of the paper, 1 at the far side
        rad = rad * np.clip(1 - (1 - 1 / cond.gradient) * tpos, 0.2, 1.5)
    # -- dots: shaded on sub-samples in a box around each
    shade = np.ones((H, W), np.float64)
    px = geo.project_sheet(camera, xy)
    pdx = geo.project_sheet(camera, xy + [0.05, 0.0])
    pdy = geo.project_sheet(camera, xy + [0.0, 0.05])
    scale = np.maximum(np.linalg.norm(pdx - px, axis=1), np.linalg.norm(pdy - px, axis=1)) / 0.05
    offs = (np.arange(ss) + 0.5) / ss - 0.5
    el_r = math.radians(cond.light_elevation_deg)
    # every dot's box (its base and cast shadow); each pixel is shaded once, by the dot whose box it lies deepest in,
    # with every dot whose box reaches it: a neighbour's shadow on a dot is tested at that dot's height
    # (synth._cast_by), not multiplied onto its lit side as a shadow on the paper would be
    drawn, owner, depth = [], np.full((H, W), -1, np.int32), np.full((H, W), np.inf)
    for k, (d, c, sc) in enumerate(zip(dots, px, scale)):
        d["x_px"], d["y_px"], d["scale_px_per_mm"] = float(c[0]), float(c[1]), float(sc)
        r = d["diameter_mm"] / 2
        reach = r + 0.3 + (0 if cond.ink else d["height_mm"] / max(math.tan(el_r), 0.05))
        rp = reach * sc * 1.15 + 1
        x0, x1 = max(1, int(c[0] - rp)), min(W - 1, int(c[0] + rp) + 2)
        y0, y1 = max(1, int(c[1] - rp)), min(H - 1, int(c[1] + rp) + 2)
        if x1 <= x0 or y1 <= y0:
            continue
        if not hit[y0 - 1:y1 + 1, x0 - 1:x1 + 1].all():
            continue  # a dot at the curled sheet's silhouette: not rendered (out of the paper anyway)
        yy, xx = np.mgrid[y0:y1, x0:x1]
        score = np.maximum(np.abs(xx - c[0]), np.abs(yy - c[1])) / rp
        mine = score < depth[y0:y1, x0:x1]
        depth[y0:y1, x0:x1] = np.where(mine, score, depth[y0:y1, x0:x1])
        owner[y0:y1, x0:x1] = np.where(mine, k, owner[y0:y1, x0:x1])
        drawn.append((k, (y0, y1, x0, x1), rp))
        d["in_frame"] = bool(c[0] - (r + 0.2) * sc >= -0.5 and c[0] + (r + 0.2) * sc <= W - 0.5
                             and c[1] - (r + 0.2) * sc >= -0.5 and c[1] + (r + 0.2) * sc <= H - 0.5)
    if drawn:
        from scipy.spatial import cKDTree

        ids = np.array([k for k, _, _ in drawn])
        tree = cKDTree(px[ids])
        rp_max = max(rp for _, _, rp in drawn)
    for k, (y0, y1, x0, x1), rp in drawn:
        d = dots[k]
        iy, ix = np.nonzero(owner[y0:y1, x0:x1] == k)
        if not len(iy):
            continue
        iy, ix = iy + y0, ix + x0
        gy = np.repeat(iy[:, None] + offs[None, :], ss, axis=1)  # sub-sample (a, b) of a pixel at column a * ss + b
        gx = np.tile(ix[:, None] + offs[None, :], (1, ss))
        sx, sy = _bilinear((X, Y), gy, gx)
        near = [dots[ids[j]] for j in tree.query_ball_point(px[k], math.sqrt(2) * (rp + rp_max))]
        if cond.ink:
            val = np.ones(sx.shape)
            for e in near:
                re_ = e["diameter_mm"] / 2
                val = np.where((sx - e["x_mm"]) ** 2 + (sy - e["y_mm"]) ** 2 < re_ * re_, 0.12, val)
        else:
            dphi = (d["x_mm"] - centre_sheet[0]) / cond.curl_radius_mm if cond.curl_radius_mm else 0.0
            light = _light_local(cond, dphi)
            if geo.cockle:
                _, ha, hb = geo.height(d["x_mm"] - centre_sheet[0], d["y_mm"] - centre_sheet[1])
                light = _light_cockled(cond, float(ha), float(hb))
            val = np.full(sx.shape, amb + (1 - amb))
            z = np.zeros(sx.shape)
            # (a speed-up; not where a test has put its own dot shape into the hooks)
            box = (float(sx.min()), float(sx.max()), float(sy.min()), float(sy.max())) \
                if (S._dot_z, S._cast_by) == _HOOKS else None
            for e in near:
                if not _may_reach(box, e, 0.0, 0.0, light):  # no sample in its base: nothing to do
                    continue
                inside, ze = S._dot_z(sx, sy, e["x_mm"], e["y_mm"], e)
                if inside.any():
                    own = S._shade_dot(sx, sy, e["x_mm"], e["y_mm"], e["diameter_mm"] / 2, e["height_mm"], light, amb,
                                       pit=(e["side"] == "verso"))
                    val = np.where(inside, own, val)
                    z = np.where(inside, ze, z)
            z_min = float(min(z.min(), 0.0))
            for e in near:
                if e["side"] == "recto" and _may_reach(box, e, z_min, 1.0, light):
                    val = np.where(S._cast_by(sx, sy, z, e["x_mm"], e["y_mm"], e, light), amb, val)
        shade[iy, ix] = np.where(on_paper[iy, ix], val.mean(axis=1), 1.0)
    for d in dots:
        d.setdefault("in_frame", False)
    rad = rad * shade
    # -- image-space light: vignetting and a specular hot spot
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
    r2 = ((xx - W / 2) ** 2 + (yy - H / 2) ** 2) / ((W / 2) ** 2 + (H / 2) ** 2)
    rad = rad * (1 - cond.vignetting * r2)
    hot = 0.0
    if cond.hotspot:
        sig = 0.12 * math.hypot(W, H)
        hot = cond.hotspot * PAPER_ALBEDO * np.exp(-((xx - 0.38 * W) ** 2 + (yy - 0.42 * H) ** 2) / (2 * sig * sig))
    occluded = None
    if cond.occluder in OBJECTS:  # an object on the text: its own surface (the paper's median radiance times its
        # level) over the paper and the dots; a lamp's hot spot reflects off it as off the paper
        cover = object_cover(cond, dots, (H, W), s)
        rad = rad * (1 - cover) + cover * (cond.occluder_level * float(np.median(rad[on_paper])))
        occluded = 1 - cover
    elif cond.occluder:
        occluded = occlusion(cond, dots, (H, W), s)
        rad = rad * occluded
        hot = hot * occluded
    if cond.colour:
        # each channel: the grey radiance (light and shading) times the albedo's colour, the hot spot white
        chroma = _colours(cond, on_paper, bg_albedo, (r_, g_, b_))
        if print_rgb is not None:
            chroma = chroma * np.where(on_paper[..., None], print_rgb, 1.0)
        img = np.stack([_sensor((rad * chroma[..., c] + hot).astype(np.float32), cond, s, rng) for c in (2, 1, 0)],
                       axis=2)
    else:
        img = _sensor((rad + hot).astype(np.float32), cond, s, rng)
    if cond.jpeg:
        ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, int(cond.jpeg)])
        img = cv2.imdecode(buf, cv2.IMREAD_COLOR if cond.colour else cv2.IMREAD_GRAYSCALE)
    truth = {
        "condition": cond.as_dict(), "seed": seed, "camera": camera.to_dict(),
        "plane_rvec": np.asarray(rvec, float).tolist(), "plane_tvec": np.asarray(tvec, float).tolist(),
        "px_per_mm": s, "paper_mm": list(map(float, paper)), "paper_share": float(on_paper.mean()),
        "light": list(L0), "dots": dots, "line_geometry": extra["line_geometry"],
        "defects": [{**df, "violation_kind": S.DEFECT_KINDS[df["kind"]][0]} for df in extra["defects"]],
        "sides": sorted({d["side"] for d in dots}),
    }
    if occluded is not None:
        truth["occluder"] = (occluder_truth(dots, occluded, 0.0) | {"level": float(cond.occluder_level)}
                             if cond.occluder in OBJECTS else occluder_truth(dots, occluded, cond.occluder_level))
    return Scene(cond, img, truth, camera, on_paper)


#: occluder kinds (:class:`Condition`'s ``occluder``)
OCCLUDERS = ("right", "left", "top", "bottom", "band", "blob")
#: objects lying on the text (:class:`Condition`'s ``occluder`` too: :func:`object_cover`)
OBJECTS = ("label", "coin")


def object_cover(cond, dots: list[dict], shape: tuple, px_per_mm: float) -> np.ndarray:
    """The share of each pixel (float32, `shape`) that `cond`'s object on the text covers (:data:`OBJECTS`): a
    label (a rectangle ``occluder_width_mm`` by ``occluder_height_mm``) or a coin (a disc ``occluder_width_mm``
    across), centred at ``occluder_at`` / ``occluder_at_y`` of the text's extent (the recto dots' x_px, y_px), its
    edge linear over ``occluder_soft_mm`` (at least a pixel)."""
    if cond.occluder not in OBJECTS:
        raise BrailleCheckError(f"{cond.name}: occluder '{cond.occluder}' is no object (use {', '.join(OBJECTS)})")
    H, W = shape
    xy = np.array([(d["x_px"], d["y_px"]) for d in dots if d.get("side", "recto") == "recto"], float)
    (x0, y0), (x1, y1) = xy.min(0), xy.max(0)
    cx, cy = x0 + cond.occluder_at * (x1 - x0), y0 + cond.occluder_at_y * (y1 - y0)
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
    half_w = cond.occluder_width_mm * px_per_mm / 2
    if cond.occluder == "label":
        half_h = (cond.occluder_height_mm or 0.55 * cond.occluder_width_mm) * px_per_mm / 2
        dist = np.minimum(half_w - np.abs(xx - cx), half_h - np.abs(yy - cy))
    else:
        dist = half_w - np.hypot(xx - cx, yy - cy)
    soft = max(cond.occluder_soft_mm * px_per_mm, 0.5)
    return np.clip(dist / (2 * soft) + 0.5, 0, 1).astype(np.float32)


def occlusion(cond, dots: list[dict], shape: tuple, px_per_mm: float) -> np.ndarray:
    """The share of the light that reaches each pixel under `cond`'s occluder (float32, `shape`): 1 off it,
    ``occluder_level`` under it, a linear half-shadow ``occluder_soft_mm`` wide at its border. Its border lies at
    ``occluder_at`` of the text's extent (the dots' x_px, y_px), moved to the nearest dot column's centre
    (``occluder_snap`` "dot") or midway between two cells' columns ("gap"). Also for a scan's image
    (:func:`occlude`)."""
    if cond.occluder not in OCCLUDERS:
        raise BrailleCheckError(f"{cond.name}: occluder '{cond.occluder}' (use {', '.join(OCCLUDERS)})")
    H, W = shape
    xy = np.array([(d["x_px"], d["y_px"]) for d in dots if d.get("side", "recto") == "recto"], float)
    vertical = cond.occluder in ("top", "bottom")
    k = 1 if vertical else 0
    lo, hi = xy[:, k].min(), xy[:, k].max()
    at = lo + cond.occluder_at * (hi - lo)
    if cond.occluder_snap and not vertical:  # on the text's middle line: its cells' dot columns (x_px)
        rec = [d for d in dots if d.get("side", "recto") == "recto"]
        mid_line = sorted({d["line"] for d in rec})[len({d["line"] for d in rec}) // 2]
        col = {}
        for d in rec:
            if d["line"] == mid_line:
                col.setdefault((d["cell"], (d["dot"] - 1) // 3), []).append(d["x_px"])
        cells = sorted({c for c, _ in col})
        if cond.occluder_snap == "dot":
            xs = np.array([np.mean(v) for v in col.values()])
        else:  # midway between a cell's right column and the next cell's left one (the next cell's x less 1 pitch)
            xs = np.array([np.mean(col[(c, 1)] if (c, 1) in col else np.array(col[(c, 0)]) + 2.5 * px_per_mm)
                           + 1.75 * px_per_mm for c in cells])
        at = float(xs[np.argmin(np.abs(xs - at))])
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
    half_w = cond.occluder_width_mm * px_per_mm / 2
    if cond.occluder == "right":
        dist = xx - at  # (> 0 under it)
    elif cond.occluder == "left":
        dist = at - xx
    elif cond.occluder == "bottom":
        dist = yy - at
    elif cond.occluder == "top":
        dist = at - yy
    elif cond.occluder == "band":
        dist = half_w - np.abs(xx - at)
    else:  # blob: an ellipse, 1.4 times as tall as wide, its centre at `at` and the text's middle
        cy = (xy[:, 1].min() + xy[:, 1].max()) / 2
        dist = half_w * (1 - np.sqrt(((xx - at) / half_w) ** 2 + ((yy - cy) / (1.4 * half_w)) ** 2))
    soft = max(cond.occluder_soft_mm * px_per_mm, 0.5)
    t = np.clip(dist / (2 * soft) + 0.5, 0, 1).astype(np.float32)
    return (1 - t * (1 - cond.occluder_level)).astype(np.float32)


def occluder_truth(dots: list[dict], light: np.ndarray, level: float) -> dict:
    """The occluder's truth: each recto dot's share of its light (at its centre), which dots it hides (under the
    half-way level), how many, and their lines and cells (0-based) and region (the sheet frame, mm)."""
    H, W = light.shape
    hidden = []
    for d in dots:
        x, y = int(round(d["x_px"])), int(round(d["y_px"]))
        on = light[min(max(y, 0), H - 1), min(max(x, 0), W - 1)]
        d["occluded"] = bool(0 <= x < W and 0 <= y < H and on < (1 + level) / 2)
        if d["occluded"]:
            hidden.append(d)
    out = {"level": float(level), "dots": len(hidden), "image_share": float((light < (1 + level) / 2).mean())}
    if hidden:
        out.update(lines=sorted({int(d["line"]) for d in hidden}), cells=[min(int(d["cell"]) for d in hidden),
                                                                           max(int(d["cell"]) for d in hidden)],
                   region_mm=[round(f(d[k] for d in hidden), 2) for f, k in ((min, "x_mm"), (min, "y_mm"),
                                                                             (max, "x_mm"), (max, "y_mm"))])
    return out


def occlude(img: np.ndarray, dots: list[dict], cond, px_per_mm: float, rng=None) -> tuple[np.ndarray, dict]:
    """A rendered 8-bit image (a scan's: its dots' x_px, y_px) with `cond`'s occluder over it (the image's light
    scaled, its noise kept: a new noise draw added under it where `rng`), and the occluder's truth. An object on the
    text (:data:`OBJECTS`) replaces the image under it by its level times the image's median (the page's paper)."""
    if cond.occluder in OBJECTS:
        cover = object_cover(cond, dots, img.shape[:2], px_per_mm)
        c = cover if img.ndim == 2 else cover[..., None]
        out = img.astype(np.float32) * (1 - c) + c * (cond.occluder_level * float(np.median(img)))
        if rng is not None:
            out = out + rng.standard_normal(out.shape).astype(np.float32) * 0.8 * c
        truth = occluder_truth(dots, 1 - cover, 0.0) | {"level": float(cond.occluder_level)}
        return np.clip(np.round(out), 0, 255).astype(np.uint8), truth
    light = occlusion(cond, dots, img.shape[:2], px_per_mm)
    out = img.astype(np.float32) * (light if img.ndim == 2 else light[..., None])
    if rng is not None:
        out = out + rng.standard_normal(out.shape).astype(np.float32) * 0.8 * (1 - (light if img.ndim == 2
                                                                                   else light[..., None]))
    return np.clip(np.round(out), 0, 255).astype(np.uint8), occluder_truth(dots, light, cond.occluder_level)


def _colours(cond: Condition, on_paper: np.ndarray, bg_albedo: np.ndarray, paper_rgb) -> np.ndarray:
    """Each pixel's albedo colour over its luminance (H, W, 3; RGB, BT.601 luminance 1): the paper's tint on
    the paper, the background's colour (:data:`BACKGROUND_RGB`) off it (a second sheet: the paper's tint)."""

    def unit(rgb):
        rgb = np.asarray(rgb, np.float32)
        return rgb / float(0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2])

    paper = unit(paper_rgb)
    desk = unit(BACKGROUND_RGB[cond.background])
    out = np.empty(on_paper.shape + (3,), np.float32)
    out[:] = desk
    if cond.background == "sheet":  # the second sheet is of the paper's albedo, the table round it 0.25
        lum = PAPER_ALBEDO * float(np.dot((0.299, 0.587, 0.114), paper_rgb))
        out[bg_albedo > (lum + 0.25) / 2] = paper
    out[on_paper] = paper
    return out


def _sensor(rad: np.ndarray, cond: Condition, px_per_mm: float, rng) -> np.ndarray:
    import cv2

    img = rad
    if cond.blur_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), cond.blur_px)
    if cond.defocus_mm > 0:
        rp = cond.defocus_mm * px_per_mm
        k = int(math.ceil(rp)) * 2 + 1
        yy, xx = np.mgrid[0:k, 0:k] - k // 2
        # a pillbox, its edge anti-aliased by sub-sampling
        sub = np.linspace(-0.5, 0.5, 9)[1::2]
        ker = np.zeros((k, k), np.float32)
        for oy in sub:
            for ox in sub:
                ker += ((xx + ox) ** 2 + (yy + oy) ** 2 <= rp * rp)
        img = cv2.filter2D(img, -1, ker / ker.sum(), borderType=cv2.BORDER_REPLICATE)
    if cond.motion_mm > 0:
        lp = cond.motion_mm * px_per_mm
        k = int(math.ceil(lp)) * 2 + 1
        ker = np.zeros((k * 4, k * 4), np.float32)
        ang = math.radians(30.0)
        c = (k * 4 - 1) / 2
        dx, dy = math.cos(ang) * lp * 2, math.sin(ang) * lp * 2
        cv2.line(ker, (int(round((c - dx) * 16)), int(round((c - dy) * 16))),
                 (int(round((c + dx) * 16)), int(round((c + dy) * 16))), 1.0, 1, cv2.LINE_AA, shift=4)
        ker = cv2.resize(ker, (k, k), interpolation=cv2.INTER_AREA)
        img = cv2.filter2D(img, -1, ker / ker.sum(), borderType=cv2.BORDER_REPLICATE)
    base = S.SensorModel()
    img = img * base.white_level
    noise = cond.noise * np.sqrt(base.read_noise**2 + base.shot_noise**2 * np.clip(img, 0, None) / base.white_level)
    img = img + rng.standard_normal(img.shape).astype(np.float32) * noise
    return np.clip(np.round(img * 255), 0, 255).astype(np.uint8)


# ----------------------------------------------------------------------------- scoring

MATCH_MM = 0.6  # a detection matches a true dot within this distance (one to one)
PITCH_KINDS = ("dot_horizontal", "dot_vertical", "cell", "line")


def inspector_for(scene: Scene, **kw):
    """The Inspector a user of this capture would run: the true camera with the table plane as the
    calibration (calibrated conditions; what a perfect calibration gives, without rendering and
    solving calibration views), else only the scale at the paper's centre (``--px-per-mm``).
    Both sides are inspected on an interpoint sheet, the verso (``--side verso``: its pits) on a
    one-sided sheet photographed from its back."""
    from .pipeline import Inspector

    cond = scene.condition
    kw.setdefault("side", "both" if cond.interpoint else "verso" if cond.face == "back" else "recto")
    if cond.calibrated:
        return Inspector(calibration=scene.camera_model(), **kw)
    return Inspector(px_per_mm=round(scene.truth["px_per_mm"], 3), **kw)


def _fit(a: np.ndarray, b: np.ndarray, similarity: bool) -> np.ndarray:
    """Residuals (mm) of the best rotation + translation (+ scale when similarity) taking a onto b."""
    ca, cb = a.mean(0), b.mean(0)
    A, B = a - ca, b - cb
    U, S_, Vt = np.linalg.svd(A.T @ B)
    D = np.diag([1.0, np.sign(np.linalg.det(U @ Vt))])
    R = (U @ D @ Vt).T
    k = (S_ * np.diag(D)).sum() / (A**2).sum() if similarity else 1.0
    return k * A @ R.T + cb - b


def _match(det_px: np.ndarray, true_px: np.ndarray, radius_px: np.ndarray) -> list[tuple[int, int]]:
    """One-to-one matches (detection, truth), nearest first, within each truth dot's radius."""
    from scipy.spatial import cKDTree

    if len(det_px) == 0 or len(true_px) == 0:
        return []
    tree = cKDTree(det_px)
    cand = []
    for j, (p, r) in enumerate(zip(true_px, radius_px)):
        for i in tree.query_ball_point(p, r):
            cand.append((float(np.hypot(*(det_px[i] - p))), i, j))
    cand.sort()
    used_d, used_t, out = set(), set(), []
    for _, i, j in cand:
        if i not in used_d and j not in used_t:
            used_d.add(i)
            used_t.add(j)
            out.append((i, j))
    return out


def defect_violations(viol, defect: dict):
    """The rows of `viol` that report the injected `defect` (a truth entry of synth's defects) where it
    was put: a shifted line by its line pitch to the line above, shifted cells by the cell pitch
    into their first cell, a displaced or small dot by its own row."""
    rows = viol[viol["kind"] == defect["violation_kind"]]
    if "side" in rows:
        rows = rows[rows["side"] == "recto"]
    if defect["kind"] == "shifted_line":
        return rows[(rows["line"] == defect["line"]) | (rows["line"] == defect["line"] - 1)]
    if defect["kind"] == "shifted_cells":
        return rows[(rows["line"] == defect["line"]) & (rows["cell"] == defect["cell"] - 1)]
    return rows[(rows["line"] == defect["line"]) & (rows["cell"] == defect["cell"]) & (rows["dot_a"] == defect["dot"])]


def _defects_found(viol, defects) -> int:
    return sum(len(defect_violations(viol, d)) >= 1 for d in defects)


def _cells_read(ds, ts, matches) -> tuple[int, int]:
    """Cells read right: (count, of the true cells wholly in the frame). A cell is read right when
    each of its dots is found with the right dot number, in the same reported cell, at the
    line / cell offset most matched dots share (the report numbers from its first line and cell),
    and that reported cell holds no other dot. A sheet turned the wrong way reads no cell right."""
    from collections import Counter

    if not matches:
        return 0, int(ts.loc[ts["in_frame"], ["line", "cell"]].drop_duplicates().shape[0])
    dl, dc, dd = (ds[k].to_numpy() for k in ("line", "cell", "dot"))
    tl, tc, td = (ts[k].to_numpy() for k in ("line", "cell", "dot"))
    off = Counter((int(dl[i] - tl[j]), int(dc[i] - tc[j])) for i, j in matches).most_common(1)[0][0]
    found = {j: i for i, j in matches}
    per_cell = Counter(zip(dl.tolist(), dc.tolist()))
    whole = ts.groupby(["line", "cell"])["in_frame"].all()
    ok = 0
    for (li, ci), idx in ts.groupby(["line", "cell"]).indices.items():
        if not whole[(li, ci)]:
            continue
        want = (li + off[0], ci + off[1])
        good = all(j in found and (dl[found[j]], dc[found[j]]) == want and dd[found[j]] == td[j] for j in idx)
        ok += good and per_cell[want] == len(idx)
    return ok, int(whole.sum())


def matched_with_clipping(scene: Scene, result):
    """The placed dots of `result` (an InspectionResult of `scene`) matched to the scene's true dots: ``(dots, truth,
    pairs, clipped_share)``: the placed dots (index 0..n-1), the truth as a DataFrame, the (dot row, truth row) pairs
    (:func:`_match`) and each placed dot's ``clipped_share`` (its edge rays blinded at white, from ``all_dots``, the
    detection nearest its rectified centre). The diameter studies of a hot spot (tests, benchmarks) share it."""
    import pandas as pd
    from scipy.spatial import cKDTree

    t = pd.DataFrame(scene.truth["dots"])
    d = result.dots[result.dots["line"] >= 0].reset_index(drop=True)
    pairs = _match(d[["x_px", "y_px"]].to_numpy(), t[["x_px", "y_px"]].to_numpy(),
                   MATCH_MM * t["scale_px_per_mm"].to_numpy())
    rect = result.rectifier.plane_to_rect_px(result.dot_plane.loc[d["dot_id"]].to_numpy())
    _, k = cKDTree(result.all_dots[["x_rect_px", "y_rect_px"]].to_numpy()).query(rect)
    return d, t, pairs, result.all_dots["clipped_share"].to_numpy()[k]


def evaluate(scene: Scene, result) -> dict:
    """Score an InspectionResult against the scene's truth.

    Returns a dict: n_true (dots wholly in the frame), tp, n_det (detections placed on the
    lattice, leaving out those matched to dots cut by the frame's edge), stray (detections not
    placed), recall, precision, position residuals (mm, sheet frame, after a rigid fit, or a
    similarity fit when the scale was not calibrated: the sheet's origin is arbitrary), pitch
    errors (mm: each measured pitch against the true distance of the two true dots it joins),
    violations, defects_found / defects, cells_ok / n_cells (see _cells_read).
    """
    import pandas as pd

    t = pd.DataFrame(scene.truth["dots"])
    dots = result.dots
    if "side" not in dots:  # one side inspected: the summary names it
        dots = dots.assign(side=result.summary.get("side", "recto") if result.summary.get("side") in
                           ("recto", "verso") else "recto")
    placed = dots[dots["line"] >= 0]
    on_paper = result.dot_surface if getattr(result, "dot_surface", None) is not None else result.dot_plane
    plane = on_paper.loc[placed["dot_id"]].to_numpy()
    out = dict(n_true=0, tp=0, n_det=0, stray=int((dots["line"] < 0).sum()), resid=[], pitch_err=[],
               violations=int(len(result.violations)), defects=len(scene.truth["defects"]),
               defects_found=_defects_found(result.violations, scene.truth["defects"]))
    id_to_truth = {}
    for side in ("recto", "verso"):
        ts = t[t["side"] == side] if len(t) else t
        sel = (placed["side"] == side).to_numpy()
        ds = placed[sel]
        out["n_true"] += int(ts["in_frame"].sum()) if len(ts) else 0
        if len(ts) == 0:
            out["n_det"] += len(ds)
            continue
        m = _match(ds[["x_px", "y_px"]].to_numpy(), ts[["x_px", "y_px"]].to_numpy(),
                   MATCH_MM * ts["scale_px_per_mm"].to_numpy())
        in_frame = ts["in_frame"].to_numpy()
        cut = sum(1 for i, j in m if not in_frame[j])
        out["tp"] += sum(1 for i, j in m if in_frame[j])
        out["n_det"] += len(ds) - cut
        if len(m) >= 3:
            ii = np.array([i for i, _ in m])
            jj = np.array([j for _, j in m])
            out["resid"] += list(np.hypot(*_fit(plane[sel][ii], ts[["x_mm", "y_mm"]].to_numpy()[jj],
                                                similarity=not scene.condition.calibrated).T))
        ids = ds["dot_id"].to_numpy()
        txy = ts[["x_mm", "y_mm"]].to_numpy()
        for i, j in m:
            id_to_truth[int(ids[i])] = txy[j]
        c_ok, c_n = _cells_read(ds, ts, m)
        out["cells_ok"] = out.get("cells_ok", 0) + c_ok
        out["n_cells"] = out.get("n_cells", 0) + c_n
    meas = result.measurements
    pm = meas[meas["kind"].isin(PITCH_KINDS)]
    for a, b, v in zip(pm["id_a"], pm["id_b"], pm["value_mm"]):
        if a in id_to_truth and b in id_to_truth:
            out["pitch_err"].append(abs(v - float(np.hypot(*(id_to_truth[a] - id_to_truth[b])))))
    out.setdefault("cells_ok", 0)
    out.setdefault("n_cells", 0)
    out["recall"] = out["tp"] / out["n_true"] if out["n_true"] else float("nan")
    out["precision"] = out["tp"] / out["n_det"] if out["n_det"] else float("nan")
    return out


def write_scene(outdir: str | Path, name: str, seed: int = 0) -> dict:
    """Render the capture condition `name` (see :func:`capture_matrix`) and write it as a user
    would capture it: ``sheet.png`` (8 bit, the condition's JPEG artefacts included),
    ``camera.yaml`` (the true camera and table plane; calibrated conditions only) and
    ``truth.json`` (every dot in mm and px, the condition, the scale).

    Returns
    -------
    dict
        ``image``, ``calibration`` (path or None), ``px_per_mm`` (the scale at the paper's centre)
        and ``dots``: what to pass to ``braillecheck inspect``.
    """
    from .fileio import write_image

    cond = condition_by_name(name)
    outdir = Path(outdir)
    scene = render_condition(cond, seed=seed)
    outdir.mkdir(parents=True, exist_ok=True)
    write_image(outdir / "sheet.png", scene.image)
    calibration = None
    if cond.calibrated:
        calibration = outdir / "camera.yaml"
        scene.camera_model().save(calibration)
    else:  # an earlier condition's calibration beside this photo would be taken for its own
        (outdir / "camera.yaml").unlink(missing_ok=True)
    S.write_truth(outdir / "truth.json", scene.truth)
    return {"image": outdir / "sheet.png", "calibration": calibration, "px_per_mm": float(scene.truth["px_per_mm"]),
            "dots": len(scene.truth["dots"])}
