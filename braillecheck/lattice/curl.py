"""Page curl: the sheet's surface fitted as a cylinder, and the dots measured along it.

A camera inspection measures the dots on the calibrated plane (the table). A sheet that does not
lie flat but is curled (the usual page curl: bent about an axis in the table's plane, rising
away from the line it touches the table along) is seen through the camera at the wrong height:
positions come out up to millimetres off and pitches by tenths of a millimetre. The printed
lattice, though, is regular along the paper's own surface. So the surface is fitted: a cylinder
of curvature kappa (1 / radius), its axis at angle theta in the plane and touching the plane
along the line ``x . n = a0`` (n the unit normal of the axis in the plane), whose unrolled dot
positions form the most regular lattice.

Each dot's camera ray (from the camera's centre through the dot's point on the plane) is
intersected with the cylinder; the point's arc length across the axis (from the line of contact)
and its coordinate along the axis are its position on the unrolled paper, in the plane's frame
(mm; on the line of contact the two coincide). The lattice is a linear one in the dots' labels
(an origin and one free 2-D vector each for the cell, dot-across, line and dot-down steps), so a
uniform scale, shear or a turn of the lattice is no curl; a cylinder's effect is not linear in the
position (the arc against its projection grows with the cube of the distance from the line of
contact, the height with its square), so neither does it absorb a real pitch error. The fit is
robust (soft-L1, 0.05 mm), so shifted lines or displaced dots stay deviations.

The dots are detected on the image rectified onto the flat plane, before the curl is known, where a
dot on the raised paper is seen magnified (nearer the camera; and foreshortened where the paper is
tilted): by 2-7 % at the text's edges on capture_random's curled sheets (radius 290-530 mm, the
camera 180-240 mm high). The detector's template is the nominal dot's, and a dot seen larger than
it has its centre lean along the light (the mechanism :mod:`braillecheck.dots.lean` measures
between dots of one sheet, which share a magnification there): 0.3-0.6 mm per unit of
magnification, so 0.01-0.03 mm more at the edges than at the contact line. The lean grows with the
square of the distance from the contact line, as the paper's height does, and the cylinder took it
for height: its radius came out about 1 % short (session 16; benchmarks/README.md, session 17).
Where the light's direction on the plane is known, the fit therefore models it as its own term: each
dot's plane point is taken back along the light by ``lean_mm * (m - 1)``, m the paper's magnification
on the plane there under the current cylinder (:meth:`CurlFit.surface_scale`'s), ``lean_mm`` one
free number per sheet fitted with the cylinder (within :data:`MAX_LEAN_MM`), and the unrolled
positions are the leaned-back ones'. The term's shape is fixed by the cylinder and the light, so the
cylinder's own terms (the height's parallax along and across the axis, the arc) still fix the radius;
with the light across the axis a cell pitch drifting along the lines has the lean's shape too, and 95 %
of such a drift stays in the positions (93 % without the term; ``tests/test_curl.py``). It is fitted only
on a sheet found curled without it (flat sheets run the 3-parameter fit alone). The surface is searched only
where a smooth field of displacements (the plane's quadratic and cubic terms beside the lattice) takes
:data:`SMOOTH_SHARE` off the flat lattice's residual: where none does, no cylinder can take :data:`GAIN` off, and a
flat sheet costs one more linear fit instead of the search (its ``sag_mm`` is then not measured: None).

A curl is taken when it lowers the lattice's robust residual by :data:`GAIN` and by
:data:`MIN_GAIN_MM` and lifts the sheet by :data:`MIN_SAG_MM` or more over the dots; the line of
contact lies within the text. Where neither lattice fits (the robust residual stays above
:data:`WEAK_MM`), the sheet does not lie flat in a way a cylinder does not explain, or its
pitches vary: :attr:`CurlFit.warning` says so. The surface is fitted from :data:`MIN_DOTS` placed dots; with fewer
(from :data:`MIN_SCATTER_DOTS`) the flat lattice's scatter alone is measured and warned the same way, so a short
label on a bottle is unrolled or warned, never measured on the plane in silence.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InspectionFailed
from ..lazy_scipy import least_squares

#: a curl must explain this share of the flat lattice's robust residual (a curled sheet's drops to
#: the dots' noise: 0.7 -> 0.02 mm at 150 mm radius, 97 %; a pitch that drifts along the lines,
#: which a cylinder touching the plane at the text's edge mimics in part, by about 40 %; another
#: camera's calibration, 1.39 -> 0.63 mm, by 55 %) ...
GAIN = 0.8
#: ... and by this much (mm) ...
MIN_GAIN_MM = 0.004
#: ... and lift the paper by at least this much (mm) over the dots
MIN_SAG_MM = 0.3
#: robust residual (mm) of the lattice on the surface above which the sheet is warned not flat
WEAK_MM = 0.06
#: a surface rising to this share of the camera's height over the plane is no sheet's
MAX_SAG_SHARE = 0.25
#: a curl may change the lattice's overall scale by this share at most (150 mm radius: 2.1 %, 300 mm:
#: 1.2 %); more is a wrong calibration (another camera's: 20 %), which the scale check reports
MAX_RESCALE = 0.05
#: soft-L1 scale of the fit (mm)
F_SCALE_MM = 0.05
#: fewest placed dots to fit a surface: its 3 parameters (and the lean's) beside the lattice's 10 on 2 N coordinates
#: (a short label on a bottle, 34 dots on a cylinder of radius 50-80 mm, unrolls to 0.017 mm; it was left on the
#: plane at 40, with 4 false violations at 50 mm, nothing said; benchmarks/README.md, session 19)
MIN_DOTS = 20
#: fewest placed dots whose scatter about the lattice is measured (and warned past :data:`WEAK_MM`) where too few
#: for a surface
MIN_SCATTER_DOTS = 8
#: the lattice's parameters per coordinate (an origin and four steps): its residuals are that many short of the
#: dots' own scatter, which the warning's comparison with :data:`WEAK_MM` puts back (sqrt(N / (N - 5)))
LATTICE_PARAMS = 5
#: a curl is sought only where a smooth field of displacements, the lattice plus the plane's quadratic and cubic terms
#: (what a cylinder's parallax and arc are to within a few per cent on the text), takes at least this share off the
#: flat lattice's robust residual: a cylinder takes no more off than that field (capture matrix and curled scenes,
#: radius 150-1000 mm: the field's share 0.04-0.11 against the cylinder's 0.03-0.11; flat sheets 0.95-1.01), and
#: is taken only where it takes :data:`GAIN` off; a flat sheet then skips the surface's search and least squares
#: (the 3 MP camera view's 25 ms of main-thread CPU; benchmarks/README.md, session 20)
SMOOTH_SHARE = 0.4
#: the lean term's bound (mm of lean along the light per unit of magnification; capture_random's curled
#: tuning seeds: -0.85 to +0.41): a lean larger than a dot's diameter per unit is no dot's
MAX_LEAN_MM = 1.5


@dataclass
class CurlFit:
    """The sheet's fitted surface.

    Attributes
    ----------
    found : bool
        A curl was found and the dots are measured along it.
    kappa_per_mm, theta_rad, a0_mm : float
        Curvature (1 / radius), the direction of the axis's normal in the plane, the line of contact.
    sag_mm : float
        The paper's largest height over the plane at the dots, mm.
    residual_flat_mm, residual_curl_mm : float
        Robust rms of the dots about the best linear lattice, on the plane and on the surface, mm.
    n_dots : int
    warning : str or None
        Set when the sheet is not flat in a way the cylinder does not explain.
    """

    found: bool = False
    kappa_per_mm: float = 0.0
    theta_rad: float = 0.0
    a0_mm: float = 0.0
    sag_mm: float = 0.0
    residual_flat_mm: float = float("nan")
    residual_curl_mm: float = float("nan")
    n_dots: int = 0
    warning: str | None = None
    centre_mm: np.ndarray = field(default=None, repr=False)
    #: the fitted lean along the light (mm per unit of magnification) and the light's unit vector on the plane
    lean_mm: float = 0.0
    light_unit: np.ndarray = field(default=None, repr=False)
    #: the surface was searched (False: no smooth field took :data:`SMOOTH_SHARE` off the flat
    #: lattice's residual: no cylinder could, and the sag is not measured)
    fitted: bool = True
    #: a flat sheet's cockle (:mod:`.cockle`): its height field where its residuals are a smooth field (None: not
    #: tested, a curl found or too few dots)
    cockle: object = field(default=None, repr=False)

    @property
    def radius_mm(self) -> float:
        return float(1 / self.kappa_per_mm) if self.kappa_per_mm > 0 else float("inf")

    def as_dict(self) -> dict:
        """For summary.json."""
        axis_deg = float(np.degrees(self.theta_rad) + 90) % 180
        return {"found": bool(self.found), "radius_mm": round(self.radius_mm, 1) if self.found else None,
                "axis_deg": round(axis_deg, 2) if self.found else None,
                "contact_offset_mm": round(float(self.a0_mm), 2) if self.found else None,
                "sag_mm": round(float(self.sag_mm), 3) if self.fitted else None,
                "residual_flat_mm": round(float(self.residual_flat_mm), 4),
                "residual_curl_mm": round(float(self.residual_curl_mm), 4), "dots": int(self.n_dots),
                "lean_mm_per_magnification": round(float(self.lean_mm), 3) if self.found else None,
                "warning": self.warning, "cockle": self.cockle.as_dict() if self.cockle is not None else None}

    def unroll(self, plane_xy_mm: np.ndarray, lean: bool = True) -> np.ndarray:
        """Plane points (N, 2; mm) -> their points on the unrolled paper (N, 2; mm); detected centres'
        `lean` with the magnification taken off first (False: the points as they are)."""
        if not self.found:
            if self.cockle is not None and self.cockle.found:
                return self.cockle.unroll(plane_xy_mm)
            return np.asarray(plane_xy_mm, float).copy()
        P = np.asarray(plane_xy_mm, float).reshape(-1, 2)
        if lean and self.lean_mm and self.light_unit is not None:
            P = P - self.lean_mm * (self.surface_scale(P) - 1)[:, None] * self.light_unit[None, :]
        return unroll(P, self.centre_mm, self.kappa_per_mm, self.a0_mm, self.theta_rad)[0]

    def surface_scale(self, plane_xy_mm: np.ndarray, step_mm: float = 0.2) -> np.ndarray:
        """Per point: the mean of the two principal scales (plane mm per paper mm) of the map from
        the paper to the plane there; a length on the paper reads this many times longer on the plane."""
        xy = np.asarray(plane_xy_mm, float).reshape(-1, 2)
        if not self.found and self.cockle is not None and self.cockle.found:
            return self.cockle.surface_scale(xy)
        if not self.found or len(xy) == 0:
            return np.ones(len(xy))
        return magnification(xy, self.centre_mm, self.kappa_per_mm, self.a0_mm, self.theta_rad, step_mm)


def magnification(plane_xy_mm: np.ndarray, centre_mm: np.ndarray, kappa: float, a0_mm: float, theta_rad: float,
                  step_mm: float = 0.2) -> np.ndarray:
    """Per plane point (N, 2): the mean of the two principal scales (plane mm per paper mm) of the map
    from the cylinder's paper to the plane there (:meth:`CurlFit.surface_scale`)."""
    xy = np.asarray(plane_xy_mm, float).reshape(-1, 2)
    u0 = unroll(xy, centre_mm, kappa, a0_mm, theta_rad)[0]
    jx = (unroll(xy + [step_mm, 0.0], centre_mm, kappa, a0_mm, theta_rad)[0] - u0) / step_mm
    jy = (unroll(xy + [0.0, step_mm], centre_mm, kappa, a0_mm, theta_rad)[0] - u0) / step_mm
    J = np.stack([jx, jy], -1)  # paper per plane
    sv = np.linalg.svd(J, compute_uv=False)
    return (1 / sv[:, 0] + 1 / sv[:, 1]) / 2  # the principal scales of the inverse map, plane per paper


def camera_centre_mm(camera) -> np.ndarray:
    """The camera's centre in the inspection plane's frame (mm; x, y on the plane, z off it)."""
    R, t = camera._plane_rt()
    return -R.T @ np.asarray(t, float)


def unroll(plane_xy_mm: np.ndarray, centre_mm: np.ndarray, kappa: float, a0_mm: float, theta_rad: float):
    """Dots seen at plane points `plane_xy_mm` (N, 2) from a camera at `centre_mm` (3,), on the
    cylinder (kappa, a0, theta): their unrolled paper positions (N, 2; mm) and heights (N,; mm)."""
    P = np.asarray(plane_xy_mm, float).reshape(-1, 2)
    C = np.asarray(centre_mm, float)
    H = abs(C[2])
    n = np.array([np.cos(theta_rad), np.sin(theta_rad)])
    aP = P @ n - a0_mm
    aC = C[:2] @ n - a0_mm
    g = (aC - aP) / H
    if abs(kappa) < 1e-12:
        return P.copy(), np.zeros(len(P))
    # the ray's point at height h is P + h / H (C - P); its a is aP + h g. On the cylinder
    # a^2 + h^2 - 2 h / kappa = 0: kappa (g^2 + 1) h^2 + 2 (kappa aP g - 1) h + kappa aP^2 = 0
    b = 1 - kappa * aP * g
    disc = np.clip(b * b - kappa * kappa * aP * aP * (g * g + 1), 0, None)
    h = kappa * aP * aP / (b + np.sqrt(disc))
    Q = P + (h / H)[:, None] * (C[:2] - P)
    aQ = aP + h * g
    s = np.arcsin(np.clip(kappa * aQ, -1, 1)) / kappa
    return Q + ((s - aQ)[:, None] * n), h


def _design(line, cell, dot) -> np.ndarray:
    col, row = (np.asarray(dot) - 1) // 3, (np.asarray(dot) - 1) % 3
    return np.stack([np.ones(len(line)), np.asarray(cell, float), col.astype(float),
                     np.asarray(line, float), row.astype(float)], 1)


def _robust_scale(r: np.ndarray) -> float:
    return float(1.4826 * np.median(np.abs(r)) * np.sqrt(2)) if len(r) else float("nan")


def _weighted_residuals(U: np.ndarray, A: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Residual vectors (N, 2) of the linear lattice U ~ A @ B (B: 5 x 2) fitted with weights w."""
    sw = np.sqrt(w)[:, None]
    B, *_ = np.linalg.lstsq(A * sw, U * sw, rcond=None)
    return U - A @ B


def _soft_l1_weights(r: np.ndarray) -> np.ndarray:
    return 1 / np.sqrt(1 + (np.hypot(*r.T) / F_SCALE_MM) ** 2)


def _lattice_residuals(U: np.ndarray, A: np.ndarray, iterations: int = 4) -> np.ndarray:
    """Per-dot residual vectors (N, 2) of the robust (soft-L1, IRLS) linear lattice U ~ A @ B."""
    w = np.ones(len(U))
    for _ in range(iterations):
        r = _weighted_residuals(U, A, w)
        w = _soft_l1_weights(r)
    return r


def smooth_residual_mm(P: np.ndarray, A: np.ndarray, mid: np.ndarray, half: float) -> float:
    """The robust residual (mm, as :func:`fit_curl`'s flat one) of the plane points `P` (N, 2) about the lattice of
    design `A` plus a smooth field of displacements: the quadratic and cubic terms of the plane's coordinates
    (centred on `mid`, in units of `half`) for each coordinate (:data:`SMOOTH_SHARE`)."""
    x, y = ((P - mid) / half).T
    field = np.stack([x * x, x * y, y * y, x ** 3, x * x * y, x * y * y, y ** 3], 1)
    return _robust_scale(np.hypot(*_lattice_residuals(P, np.hstack([A, field])).T))


def fit_curl(plane_xy_mm: np.ndarray, line, cell, dot, centre_mm: np.ndarray, rotation_deg: float | None = None,
             light_unit=None) -> CurlFit:
    """Fit the sheet's surface as a cylinder to its placed dots (see the module's docstring).

    Parameters
    ----------
    plane_xy_mm : numpy.ndarray
        (N, 2) the placed dots where the camera sees them on the inspection plane, mm.
    line, cell, dot : array_like
        (N,) their labels (line, cell 0-based, dot 1-6) from the lattice.
    centre_mm : numpy.ndarray
        (3,) the camera's centre in the plane's frame (:func:`camera_centre_mm`).
    rotation_deg : float, optional
        Direction of the lines on the plane, deg (the first guesses of the axis: across and along
        them); default: from the dots' labels.
    light_unit : array_like, optional
        (2,) the light's direction on the plane (the detector's ``light_vector``): the centres' lean
        along it with the paper's magnification is fitted as its own term (see the module's
        docstring); None: no lean term.

    Returns
    -------
    CurlFit
    """
    P = np.asarray(plane_xy_mm, float).reshape(-1, 2)
    A = _design(line, cell, dot)
    out = CurlFit(n_dots=len(P), centre_mm=np.asarray(centre_mm, float))
    if len(P) < MIN_SCATTER_DOTS:
        return out
    flat = _robust_scale(np.hypot(*_lattice_residuals(P, A).T))
    out.residual_flat_mm = out.residual_curl_mm = flat
    if len(P) < MIN_DOTS:  # too few for a surface: the lattice's scatter on the plane is still told
        out.warning = _scatter_warning(flat, len(P), None)
        return out
    mid = np.median(P, 0)
    half = max(float(np.ptp(P, 0).max()) / 2, 1.0)
    if smooth_residual_mm(P, A, mid, half) > (1 - SMOOTH_SHARE) * flat:  # flat: no cylinder can take GAIN off
        out.fitted = False
        out.warning = _scatter_warning(flat, len(P), float("nan"))
        return out

    # the contact line is given relative to the dots' middle, and
    # every residual is divided by the lattice's scale against the flat lattice's: a surface that
    # shrinks the dots' pattern towards the camera makes it no more regular
    B_flat, *_ = np.linalg.lstsq(A, P, rcond=None)
    size_flat = float(np.linalg.norm(B_flat[1:]))

    lu = None
    if light_unit is not None and np.all(np.isfinite(light_unit)) and float(np.hypot(*light_unit)) > 0:
        lu = np.asarray(light_unit, float) / float(np.hypot(*light_unit))

    def params(q):
        kappa, delta, theta = q[:3]
        return kappa, float(mid @ [np.cos(theta), np.sin(theta)]) + delta, theta

    def leaned(q):  # the plane points with the lean along the light taken off (q[3]: mm per unit of magnification)
        if len(q) < 4 or q[3] == 0:
            return P
        return P - q[3] * (magnification(P, centre_mm, *params(q)) - 1)[:, None] * lu[None, :]

    def cost_vec(q):
        U, _ = unroll(leaned(q), centre_mm, *params(q))
        return _lattice_residuals(U, A)

    def residuals(q, w):  # the lattice and the surface by weighted least squares, weights fixed
        U, _ = unroll(leaned(q), centre_mm, *params(q))
        sw = np.sqrt(w)[:, None]
        B, *_ = np.linalg.lstsq(A * sw, U * sw, rcond=None)
        return ((U - A @ B) * sw).ravel() * (size_flat / max(float(np.linalg.norm(B[1:])), 1e-9))

    # first guesses: the axis along or across the lines, the contact through the middle, a few radii
    if rotation_deg is None:  # the lines' direction on the plane: the linear lattice's cell step
        rotation_deg = float(np.degrees(np.arctan2(B_flat[1, 1], B_flat[1, 0]))) if np.hypot(*B_flat[1]) > 0 else 0.0
    t0 = np.radians(rotation_deg)
    best = None
    for theta in (t0, t0 + np.pi / 2):
        for kappa in (1 / 600, 1 / 250, 1 / 120):
            for delta in (-half / 3, 0.0, half / 3):
                sc = _robust_scale(np.hypot(*cost_vec((kappa, delta, theta)).T))
                if best is None or sc < best[0]:
                    best = (sc, np.array([kappa, delta, theta]))
    q = best[1]
    # a sheet lying on the plane touches it somewhere under its text: the contact line within the
    # dots' extent across the axis (less a tenth of it at either end)
    pn = P @ [np.cos(q[2]), np.sin(q[2])] - float(mid @ [np.cos(q[2]), np.sin(q[2])])
    span = float(np.ptp(pn))
    lo, hi = [0.0, pn.min() + 0.1 * span, q[2] - 1.0], [1 / 20, pn.max() - 0.1 * span, q[2] + 1.0]
    q[1] = np.clip(q[1], lo[1], hi[1])
    x_scale = [1e-3, 1.0, 0.01]

    def irls(q, passes, lo, hi, x_scale):  # least squares on the soft-L1 weights of the last pass
        for _ in range(passes):
            w = _soft_l1_weights(cost_vec(q))
            q = least_squares(residuals, q, args=(w,), x_scale=x_scale, bounds=(lo, hi)).x
        return q

    def verdict(q):  # the surface's parameters, sag, residual and whether it is taken
        kappa, a0, theta = (float(v) for v in params(q))
        U, h = unroll(leaned(q), centre_mm, kappa, a0, theta)
        curl = _robust_scale(np.hypot(*_lattice_residuals(U, A).T))
        sag = float(h.max()) if len(h) else 0.0
        B_curl, *_ = np.linalg.lstsq(A, U, rcond=None)
        rescale = float(np.linalg.norm(B_curl[1:])) / max(size_flat, 1e-9)
        found = (curl < flat * (1 - GAIN) and curl < flat - MIN_GAIN_MM and MIN_SAG_MM <= sag < MAX_SAG_SHARE * abs(
            float(np.asarray(centre_mm)[2])) and abs(rescale - 1) <= MAX_RESCALE)
        return (kappa, a0, theta), sag, curl, found

    q = irls(q, 3, lo, hi, x_scale)
    (kappa, a0, theta), sag, curl, found = verdict(q)
    if found and lu is not None:  # a curl: the centres' lean with the magnification fitted with it, from none
        q2 = irls(np.append(q, 0.0), 2, lo + [-MAX_LEAN_MM], hi + [MAX_LEAN_MM], x_scale + [0.1])
        p2, sag2, curl2, found2 = verdict(q2)
        if found2:
            (kappa, a0, theta), sag, curl = p2, sag2, curl2
            out.lean_mm, out.light_unit = float(q2[3]), lu
    out.kappa_per_mm, out.a0_mm, out.theta_rad, out.sag_mm = kappa, a0, theta, sag
    out.found = bool(found)
    out.residual_curl_mm = curl if found else flat
    out.warning = _scatter_warning(out.residual_curl_mm, len(P), out.radius_mm if found else float("nan"))
    return out


def _scatter_warning(residual_mm: float, n_dots: int, radius_mm: float | None) -> str | None:
    """The warning for a lattice whose robust residual (`n_dots` dots; taken to the dots' own scatter by
    :data:`LATTICE_PARAMS`) exceeds :data:`WEAK_MM`, or None. `radius_mm`: the cylinder found (NaN: none explains
    it; None: too few dots to fit one)."""
    scatter = residual_mm * np.sqrt(n_dots / max(n_dots - LATTICE_PARAMS, 1))
    if not scatter > WEAK_MM:
        return None
    what = ("no cylinder explains it" if radius_mm is not None and not np.isfinite(radius_mm) else
            f"too few dots, {n_dots}, to fit the sheet's surface ({MIN_DOTS} needed)" if radius_mm is None else
            f"a cylinder of radius {radius_mm:.0f} mm explains part of it")
    return (f"the dots scatter by {scatter:.3f} mm (robust rms) about the most regular lattice ({what}): "
            f"either the sheet does not lie flat (then positions and pitches may be off by that much: "
            f"flatten it, e.g. under a glass plate, and photograph it again), or it lies tilted off the plane where "
            f"the reference board lay (a wedge, a clipboard) or the camera moved since the reference view (then "
            f"take a new reference view: braillecheck calibrate --reference), or its pitches vary")


#: the share of a side's placed dots with clipped highlights from which the cockle is fitted to the others
#: (:func:`unroll_side`)
CLIPPED_OUT_SHARE = 0.1


def unroll_side(plane_xy_mm: np.ndarray, assign, fit, camera, mirrored: bool, prior, turned_deg: int,
                light_unit=None, clipped=None):
    """The curl stage of one side: fit the surface to its placed dots and, where a curl is found,
    place the dots again on the unrolled paper.

    Parameters
    ----------
    plane_xy_mm : numpy.ndarray
        (N, 2) the side's detections on the plane, mm (as seen: not mirrored).
    assign, fit
        :func:`~braillecheck.lattice.fit_oriented`'s assignments and fit for them.
    camera : CameraModel
    mirrored : bool
        The side is seen from the back (its points are mirrored before the lattice is fitted).
    prior : LatticePrior
    turned_deg : int
        The turn the lattice found (kept when the dots are placed again).
    light_unit : array_like, optional
        The light's direction on the plane (:func:`fit_curl`'s: the centres' lean with the magnification).
    clipped : numpy.ndarray, optional
        (N,) bool: the detections on paper clipped at the sensor's white (``pipeline._highlight_clipped``). Their
        centres lean off their dots' (the lit facet's edge cut at white): where they are :data:`CLIPPED_OUT_SHARE` of
        the placed dots or more, the cockle is fitted to the others (:data:`~.cockle.MIN_DOTS` of them at least; new
        user 24: under a hot spot, 181 of 351 dots clipped, their lattice residuals' 90th percentile 0.033 mm against
        the others' 0.024, read as a cockle the field could not take off: "flatten the sheet under a glass plate").

    Returns
    -------
    curl : CurlFit
    surface_xy_mm : numpy.ndarray
        (N, 2) the detections on the unrolled paper, in the plane's frame, mm (the plane points
        where no curl is found).
    refit : tuple or None
        ``(assign, fit, xy)`` of the lattice fitted to the unrolled points, or None.
    """
    from .orientation import fit_oriented

    P = np.asarray(plane_xy_mm, float)
    placed = (assign["line"] >= 0).to_numpy()
    curl = fit_curl(P[placed], assign["line"].to_numpy()[placed], assign["cell"].to_numpy()[placed],
                    assign["dot"].to_numpy()[placed], camera_centre_mm(camera), light_unit=light_unit)
    if not curl.found and placed.sum() >= MIN_DOTS:  # a flat sheet: cockled? (its residuals a smooth field)
        from .cockle import MIN_DOTS as COCKLE_MIN_DOTS
        from .cockle import fit_cockle

        on = placed
        if clipped is not None:  # (the glare's clipped dots out of the cockle's fit: their centres lean)
            clear = placed & ~np.asarray(clipped, bool)
            if clipped[placed].mean() >= CLIPPED_OUT_SHARE and clear.sum() >= COCKLE_MIN_DOTS:
                on = clear
        A = _design(assign["line"].to_numpy()[on], assign["cell"].to_numpy()[on], assign["dot"].to_numpy()[on])
        ck = fit_cockle(P[on], A, _lattice_residuals(P[on], A), camera_centre_mm(camera))
        curl.cockle = ck
        if ck.found or ck.warning:
            curl.warning = ck.warning
    cockled = not curl.found and curl.cockle is not None and curl.cockle.found
    if not curl.found and not cockled:
        return curl, P.copy(), None
    U = curl.unroll(P)
    xy = U * [-1.0, 1.0] if mirrored else U
    try:
        a2, f2, xy2, _, _ = fit_oriented(xy, prior, str(turned_deg))
    except InspectionFailed as exc:  # the unrolled dots form no lattice: the fit was wrong, keep the plane
        if cockled:
            curl.cockle.found = False
            curl.warning = f"a cockle was fitted but its dots form no lattice ({exc}): measured on the plane"
            return curl, P.copy(), None
        curl.found = False
        curl.warning = (f"a curl of radius {curl.radius_mm:.0f} mm was fitted but its unrolled dots form no lattice "
                        f"({exc}): measured on the plane; if the sheet is curled, flatten it")
        return curl, P.copy(), None
    return curl, U, (a2, f2, xy2)


def curl_message(side: str, curl: CurlFit) -> str:
    """The warning for a sheet found curled (stderr, summary.json)."""
    axis = curl.as_dict()["axis_deg"]
    return (f"{side}: the sheet is curled (a cylinder of radius {curl.radius_mm:.0f} mm, axis at {axis:.0f} deg on "
            f"the plane, the paper up to {curl.sag_mm:.1f} mm above it): positions, pitches and diameters are "
            f"measured along the paper's surface (the dots scatter by {curl.residual_curl_mm:.3f} mm about the "
            f"lattice on it, {curl.residual_flat_mm:.3f} mm on the plane). Flatten the sheet for the best accuracy")
