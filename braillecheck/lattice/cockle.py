"""Cockled paper: a sheet with many small bends (waviness), its height fitted as a smooth field and the dots
measured on the paper.

A sheet that lies on the calibrated plane but cockles (after embossing, in humid air: bumps of a few tenths of a
millimetre, 20-40 mm apart) is seen raised where it bulges: a dot at height h over the plane point P is seen where
the camera's ray through it meets the plane, moved away from the camera's foot C by ``h / (H - h) (Q - C)``, H the
camera's height (the parallax ``r h / D``). No cylinder (:mod:`.curl`) follows it. The printed lattice is regular on
the paper, so the height is fitted as a smooth scalar field h(x, y) beside the linear lattice (its origin and four
steps, :func:`.curl._design`): every dot's plane point is ``P = A B + (h(P) / H) (P - C)``, linear in the lattice B
and the field's coefficients, so one robust (IRLS, soft-L1 then Tukey) penalised least squares fits both.

The field is a tensor-product cubic B-spline on knots :data:`KNOT_MM` apart over the dots' extent, its second
differences penalised (a thin plate's bending, discretely); the penalty's weight is chosen from the data by
generalised cross-validation over :data:`LAMBDAS` (the scale of the bending it follows). A height field moves each
dot along its ray only (radially from the camera's foot), by an amount that varies smoothly over tens of
millimetres: one displaced dot (a step of one dot), one shifted line (a step across the lines, with no matching
stretch along it) are no such field, and the robust weights leave them in the residuals.

The field is fitted only where the flat lattice's residuals are spatially coherent: each dot's residual less its
nearest neighbours' median (:data:`NEIGHBOURS`) has at most :data:`COHERENCE` of the residuals' own robust scale
(independent errors give about 1.1); it is taken where it lowers the robust residual by :data:`GAIN` and by
:data:`MIN_GAIN_MM`, and the field's effective parameters stay under :data:`MAX_DOF_SHARE` of the dots; else the
sheet is measured on the plane as before (a flat sheet: one neighbour query). Where the residuals are coherent and
large but the field does not take them off (the bending too strong or too fine for the knots, or the dots too few)
:attr:`CockleFit.warning` says so, with what to try.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: the B-spline's knot spacing (mm): a cockle of period L = 25 mm is about 3 knots
KNOT_MM = 8.0
#: the second-difference penalty's weights tried (times the data's own normal-equation scale); GCV picks one
LAMBDAS = (0.03, 0.1, 0.3, 1.0, 3.0)
#: a dot's nearest this many neighbours give its local residual (their median; the coherence test)
NEIGHBOURS = 4
#: the residuals are coherent (a smooth field) where a dot's less its neighbours' median has at most this share of
#: their robust scale (independent errors: about sqrt(1 + 1.57 / k), 1.2)
COHERENCE = 0.95
#: the field must take this share off the flat lattice's robust residual ...
GAIN = 0.4
#: ... and this much (mm)
MIN_GAIN_MM = 0.005
#: the field's effective number of parameters (the hat matrix's trace) stays under this share of the dots
MAX_DOF_SHARE = 0.25
#: fewest placed dots to fit a field
MIN_DOTS = 60
#: a residual robust scale (mm) above which coherent residuals the field does not take off are warned
WARN_MM = 0.03
#: soft-L1 scale (mm) and Tukey's cut-off (mm) of the robust fit
F_SCALE_MM = 0.05
TUKEY_MM = 0.25


@dataclass
class CockleFit:
    """The cockled sheet's fitted height field (see the module's docstring)."""

    found: bool = False
    coherence: float = float("nan")
    residual_flat_mm: float = float("nan")
    residual_mm: float = float("nan")
    height_range_mm: tuple = (0.0, 0.0)
    global_share: float = float("nan")  # the share of the fitted field's variance a quadratic over the text holds
    dof: float = 0.0
    lam: float = float("nan")
    n_dots: int = 0
    warning: str | None = None
    centre_mm: np.ndarray = field(default=None, repr=False)
    _coef: np.ndarray = field(default=None, repr=False)
    _grid: tuple = field(default=None, repr=False)

    def height_mm(self, plane_xy_mm: np.ndarray) -> np.ndarray:
        """The paper's fitted height over the plane (mm) at plane points (N, 2)."""
        P = np.asarray(plane_xy_mm, float).reshape(-1, 2)
        if self._coef is None:
            return np.zeros(len(P))
        return _basis(P, self._grid) @ self._coef

    def unroll(self, plane_xy_mm: np.ndarray) -> np.ndarray:
        """Plane points (N, 2; mm) -> the paper's points under them (the ray's point at the paper's height, mm)."""
        P = np.asarray(plane_xy_mm, float).reshape(-1, 2)
        if not self.found:
            return P.copy()
        C = np.asarray(self.centre_mm, float)
        return P + (self.height_mm(P) / abs(C[2]))[:, None] * (C[:2] - P)

    def surface_scale(self, plane_xy_mm: np.ndarray) -> np.ndarray:
        """Per point: how many times larger a length on the paper reads on the plane (H / (H - h))."""
        P = np.asarray(plane_xy_mm, float).reshape(-1, 2)
        if not self.found:
            return np.ones(len(P))
        H = abs(float(np.asarray(self.centre_mm)[2]))
        return H / (H - np.clip(self.height_mm(P), -0.2 * H, 0.2 * H))

    def as_dict(self) -> dict:
        """For summary.json (``surface.<side>.cockle``)."""
        r = lambda v, n=4: None if v is None or not np.isfinite(v) else round(float(v), n)  # noqa: E731
        return {"found": bool(self.found), "coherence": r(self.coherence, 3),
                "residual_flat_mm": r(self.residual_flat_mm), "residual_mm": r(self.residual_mm),
                "height_min_mm": r(self.height_range_mm[0], 3) if self.found else None,
                "height_max_mm": r(self.height_range_mm[1], 3) if self.found else None,
                "field_dof": r(self.dof, 1), "global_share": r(self.global_share, 3), "dots": int(self.n_dots),
                "warning": self.warning}


#: a fitted field more than this share of whose variance over the dots is a quadratic (a bowl, a tilt) is not taken
#: for a cockle (a cockle 25-35 mm apart over a 100-200 mm text: under 0.2)
MAX_GLOBAL_SHARE = 0.5


def _bspline(t: np.ndarray) -> np.ndarray:
    """The uniform cubic B-spline kernel at t (knot units)."""
    a = np.abs(t)
    return np.where(a < 1, 2 / 3 - a * a + a ** 3 / 2, np.where(a < 2, (2 - a) ** 3 / 6, 0.0))


def _grid(P: np.ndarray) -> tuple:
    lo = P.min(0) - KNOT_MM
    n = np.ceil((P.max(0) + KNOT_MM - lo) / KNOT_MM).astype(int) + 1
    return lo, n


def _basis(P: np.ndarray, grid) -> np.ndarray:
    lo, (nx, ny) = grid
    tx = (P[:, 0] - lo[0]) / KNOT_MM
    ty = (P[:, 1] - lo[1]) / KNOT_MM
    bx = _bspline(tx[:, None] - np.arange(nx)[None, :])
    by = _bspline(ty[:, None] - np.arange(ny)[None, :])
    return (bx[:, :, None] * by[:, None, :]).reshape(len(P), nx * ny)


def _penalty(grid) -> np.ndarray:
    """Second differences of the coefficients along both axes, and a tiny ridge (the field's mean and tilt, which
    the lattice's scale partly absorbs, stay determined)."""
    _, (nx, ny) = grid

    def d2(n):
        return np.diff(np.eye(n), 2, axis=0) if n > 2 else np.zeros((0, n))

    Dx = np.kron(d2(nx), np.eye(ny))
    Dy = np.kron(np.eye(nx), d2(ny))
    return Dx.T @ Dx + Dy.T @ Dy + 1e-4 * np.eye(nx * ny)


def _robust_scale(r: np.ndarray) -> float:
    return float(1.4826 * np.median(np.abs(r)) * np.sqrt(2)) if len(r) else float("nan")


def coherence(P: np.ndarray, r: np.ndarray) -> float:
    """The robust scale of each residual vector less its nearest neighbours' median (:data:`NEIGHBOURS`), against
    the residuals' own (:data:`COHERENCE`)."""
    from scipy.spatial import cKDTree

    if len(P) <= NEIGHBOURS:
        return float("nan")
    _, idx = cKDTree(P).query(P, NEIGHBOURS + 1)
    d = r - np.median(r[idx[:, 1:]], axis=1)
    return _robust_scale(np.hypot(*d.T)) / max(_robust_scale(np.hypot(*r.T)), 1e-9)


def fit_cockle(plane_xy_mm: np.ndarray, A: np.ndarray, flat_residuals: np.ndarray, centre_mm: np.ndarray
               ) -> CockleFit:
    """Fit the cockled sheet's height field (see the module's docstring).

    Parameters
    ----------
    plane_xy_mm : numpy.ndarray
        (N, 2) the placed dots on the plane, mm.
    A : numpy.ndarray
        (N, 5) the linear lattice's design (:func:`.curl._design`).
    flat_residuals : numpy.ndarray
        (N, 2) the dots' residuals about the robust flat lattice, mm.
    centre_mm : numpy.ndarray
        (3,) the camera's centre in the plane's frame.
    """
    P = np.asarray(plane_xy_mm, float).reshape(-1, 2)
    C = np.asarray(centre_mm, float)
    out = CockleFit(n_dots=len(P), centre_mm=C)
    r0 = np.asarray(flat_residuals, float)
    out.residual_flat_mm = _robust_scale(np.hypot(*r0.T))
    if len(P) < MIN_DOTS:
        return out
    # the flat lattice by the field's own robust scheme (soft-L1, then Tukey's biweight): a shifted line's or
    # cells' dots, which tilt a soft-L1 lattice (a flat sheet's 0.015 mm to 0.025), do not pull it, and the field
    # is measured against it
    w = np.ones(len(P))
    for it in range(4):
        sw = np.sqrt(w)[:, None]
        B, *_ = np.linalg.lstsq(A * sw, P * sw, rcond=None)
        r0 = P - A @ B
        rr = np.hypot(*r0.T)
        w2 = np.clip(1 - (rr / TUKEY_MM) ** 2, 0, None) ** 2
        w = 1 / np.sqrt(1 + (rr / F_SCALE_MM) ** 2) if it < 2 or w2.sum() < 0.5 * len(P) else w2
    out.residual_flat_mm = flat = _robust_scale(np.hypot(*r0.T))
    out.coherence = coherence(P, r0)
    if not out.coherence <= COHERENCE:
        return out
    H = abs(float(C[2]))
    grid = _grid(P)
    Phi = _basis(P, grid)
    keep = Phi.sum(0) > 0.05  # the B-splines the dots reach (the others only carry the penalty)
    Phi = Phi[:, keep]
    K = Phi.shape[1]
    n = len(P)
    # the design on the stacked (x then y) coordinates: the lattice's 5 + 5 columns, then the field's K
    Z = np.zeros_like(A)
    ray = (P - C[:2]) / H
    from scipy import sparse

    # (the field's columns are sparse: 16 B-splines reach a point; the normal equations are built on them)
    M = sparse.bmat([[sparse.csr_matrix(A), sparse.csr_matrix(Z), sparse.csr_matrix(ray[:, :1] * Phi)],
                     [sparse.csr_matrix(Z), sparse.csr_matrix(A), sparse.csr_matrix(ray[:, 1:] * Phi)]]).tocsr()
    MT = M.T.tocsr()
    b = np.concatenate([P[:, 0], P[:, 1]])
    R = np.zeros((10 + K, 10 + K))
    R[10:, 10:] = _penalty(grid)[np.ix_(keep, keep)]
    # the field's mean over the dots is nought: a uniform height is a uniform magnification, which the lattice's
    # steps take (and a calibrated camera's scale says the paper lies on the plane on the whole)
    mean_row = Phi.mean(0)
    R[10:, 10:] += 1e3 * np.outer(mean_row, mean_row) / max(float(mean_row @ mean_row), 1e-12)

    def solve(w, lam):
        ww = np.concatenate([w, w])
        MtW = MT @ sparse.diags(ww)
        N_ = (MtW @ M).toarray()
        scale = float(np.trace(N_[10:, 10:])) / K
        G = N_ + lam * scale * R
        sol = np.linalg.solve(G, MtW @ b)
        return sol, G, N_

    def residuals(sol):
        e = b - M @ sol
        return np.column_stack([e[:n], e[n:]])

    # the robust weights from the fit at the middle penalty, then the penalty by GCV with those weights (among those
    # whose field stays under MAX_DOF_SHARE of the dots)
    w = np.ones(n)
    for it in range(4):
        sol, G, N_ = solve(w, LAMBDAS[len(LAMBDAS) // 2])
        rr = np.hypot(*residuals(sol).T)
        if it < 2:
            w = 1 / np.sqrt(1 + (rr / F_SCALE_MM) ** 2)
        else:
            w2 = np.clip(1 - (rr / TUKEY_MM) ** 2, 0, None) ** 2
            w = w2 if w2.sum() >= 0.5 * n else w
    best = None
    m = 2 * float(w.sum())
    for lam in LAMBDAS:
        sol, G, N_ = solve(w, lam)
        dof = float(np.trace(np.linalg.solve(G, N_)))  # the hat matrix's trace: the lattice's 10 and the field's
        if dof - 10 > MAX_DOF_SHARE * n:
            continue
        rr = np.hypot(*residuals(sol).T)
        gcv = m * float((w * rr ** 2).sum()) / max(m - dof, 1.0) ** 2
        if best is None or gcv < best[0]:
            best = (gcv, lam, sol, dof - 10)
    if best is None:
        best = (np.nan, lam, sol, dof - 10)
    _, lam, sol, dof = best
    res = _robust_scale(np.hypot(*residuals(sol).T))
    out.residual_mm, out.dof, out.lam = res, dof, lam
    coef = sol[10:]
    h = Phi @ coef
    # a field whose variation is mostly a bowl or a tilt over the whole text (a quadratic in x, y) is no cockle: a wrong
    # camera model's distortion (another lens's) is radial as a raised paper's parallax is and was taken for a height
    # bowl, hiding the scale check's warning (tests/test_sanity.py: 7-12 % -> 3.5-4 %); it is left to the calibration's
    # checks and the curl
    Q = np.column_stack([np.ones(n), P[:, 0], P[:, 1], P[:, 0] ** 2, P[:, 0] * P[:, 1], P[:, 1] ** 2])
    low = Q @ np.linalg.lstsq(Q, h, rcond=None)[0]
    out.global_share = float(np.var(low) / max(float(np.var(h)), 1e-18))
    if out.global_share > MAX_GLOBAL_SHARE:
        return out
    ok = res < flat * (1 - GAIN) and res < flat - MIN_GAIN_MM and dof < MAX_DOF_SHARE * n
    if ok:
        out.found = True
        # (the height is known up to the lattice's scale: a uniform height is a uniform magnification, which the
        # lattice takes; its range over the dots is what is told)
        full = np.zeros(keep.size)
        full[keep] = coef
        out._coef, out._grid = full, grid
        out.height_range_mm = (float(h.min()), float(h.max()))
    if (not ok or res > WARN_MM) and flat > WARN_MM:
        left = res if ok else flat
        out.warning = (f"the dots' positions deviate from the most regular lattice by {left:.3f} mm (robust rms) in a "
                       f"smooth pattern over the sheet (coherence {out.coherence:.2f}): the paper is cockled (wavy) "
                       f"or bent more strongly or finely than a smooth height field over {KNOT_MM:.0f} mm knots "
                       f"{'takes off' if ok else 'explains'}; positions and pitches may be off by that much: flatten "
                       f"the sheet (under a glass plate) or photograph it with a longer lens from further away "
                       f"(the parallax of raised paper falls with the camera's distance)")
    return out


def cockle_message(side: str, ck: CockleFit) -> str:
    """The warning for a sheet found cockled (stderr, summary.json)."""
    lo, hi = ck.height_range_mm
    return (f"{side}: the paper is cockled (wavy: its fitted height varies by {hi - lo:.2f} mm over the text): "
            f"positions, pitches and diameters are measured on the paper, the parallax of its bumps taken off "
            f"(the dots scatter by {ck.residual_mm:.3f} mm about the lattice on it, {ck.residual_flat_mm:.3f} mm on "
            f"the plane). Flatten the sheet (under a glass plate) for the best accuracy")
