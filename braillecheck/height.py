"""Dot height by photometric stereo: normals, a height map, per-dot height and shape.

Model (per pixel, per light k, for a matte sheet): the image divided by the local paper
level (dots.local_contrast + 1, which takes out the illumination's fall-off and the
paper's albedo at the scale of millimetres) is

    r_k = rho * (a + (1 - a) * (n . l_k) / l_kz)

with n the surface normal, l_k the unit vector towards light k, a the ambient share of
the light reaching flat paper (the level of a cast shadow) and rho the residual albedo
of this pixel (1 on average). With 3 or more lights that see the pixel lit the three
numbers rho*(a + (1-a) n_z), rho*(1-a) n_x, rho*(1-a) n_y follow by linear least
squares, and unit length of n then gives rho and n exactly (albedo taken out per pixel).
With only 2 lit lights rho is taken as 1 and n is where the two planes n . l_k = const
meet the unit sphere (the solution nearer the sheet's normal). Pixels that a light sees
in shadow (attached or cast: r_k near a) are left out of that light's equation.

The gradients p = -n_x / n_z, q = -n_y / n_z are integrated by the least-squares
(Poisson) solution with Neumann boundaries, by a discrete cosine transform (Simchony,
Chellappa & Shao 1990; the DCT form of Frankot-Chellappa without its periodic
wrap-around). A dot's height is then the top of the map over the dot minus the local
paper plane, fitted to the ring of paper around it.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .errors import BrailleCheckError

#: A light counts as shadowing a pixel when its direct share there is below this
#: fraction of what flat paper gets (r_k - a < SHADOW_SHARE * (1 - a)).
SHADOW_SHARE = 0.12


def estimate_ambient(ratios: np.ndarray, valid: np.ndarray | None = None) -> float:
    """Ambient share a from the cast shadows: the median level of the darkest pixels.

    Parameters
    ----------
    ratios : (N, H, W) images divided by their local paper level (1 on paper).
    valid : (H, W) bool, the sheet.

    Returns
    -------
    float in [0, 0.9]: the share of flat paper's brightness that a shadow keeps.
    """
    v = ratios[:, valid] if valid is not None else ratios.reshape(len(ratios), -1)
    v = v[:, :: max(1, v.shape[1] // 400_000)].ravel()
    v = v[np.isfinite(v)]
    if v.size == 0:
        raise BrailleCheckError("no sheet pixels to measure the ambient light on")
    lo = float(np.percentile(v, 0.05))
    # the shadow level is a cluster at the low end: the pixels within 15 % of (1 - lo) of it
    sel = v[v < lo + 0.15 * (1 - lo)]
    a = float(np.median(sel)) if sel.size else lo
    return float(np.clip(a, 0.0, 0.9))


def normals(ratios: np.ndarray, lights: np.ndarray, ambient: float, valid: np.ndarray | None = None,
            usable: np.ndarray | None = None, attached: np.ndarray | None = None):
    """Surface normals from N >= 2 images under known lights.

    Parameters
    ----------
    ratios : (N, H, W) float, each image divided by its local paper level (1 on flat paper).
    lights : (N, 3) unit vectors towards the lights (x right, y down, z out of the sheet).
    ambient : the ambient share a (see estimate_ambient).
    valid : (H, W) bool, pixels to solve (others get the sheet's normal).
    usable : (N, H, W) bool, False where an image cannot be used (saturated: a clipped
        highlight is no measurement); such a light is left out there, as a shadow is.
    attached : (H, W) bool, the dots: where only 2 lights see a pixel lit, a dark light there
        is an attached shadow (the surface faces away from it), which picks one of the two
        normals the 2 lights allow; off the dots a dark light is a cast shadow.

    Returns
    -------
    n : (H, W, 3) float32 unit normals; ok : (H, W) bool, where at least 2 lights saw the
    pixel lit (elsewhere n is the sheet's normal (0, 0, 1)); albedo : (H, W) float32 (1 where
    fewer than 3 lights saw the pixel lit).
    """
    N, H, W = ratios.shape
    L = np.asarray(lights, dtype=np.float64)
    if L.shape != (N, 3):
        raise BrailleCheckError(f"{N} images but {len(L)} lights")
    a = float(ambient)
    if not 0 <= a < 0.95:
        raise BrailleCheckError(f"ambient share {a} must be in [0, 0.95)")
    r = ratios.reshape(N, -1).astype(np.float64)
    m = np.ones(H * W, bool) if valid is None else valid.ravel().copy()
    lit = (r - a) > SHADOW_SHARE * (1 - a) * 1.0
    lit &= np.isfinite(r)
    if usable is not None:
        lit &= usable.reshape(N, -1)
    out = np.zeros((H * W, 3))
    out[:, 2] = 1.0
    albedo = np.ones(H * W)
    ok = np.zeros(H * W, bool)
    # design rows: r_k = X + Y * lx/lz + Z * ly/lz with X = rho (a + (1-a) n_z), (Y, Z) = rho (1-a) (n_x, n_y)
    M = np.column_stack([np.ones(N), L[:, 0] / L[:, 2], L[:, 1] / L[:, 2]])
    beta = a / (1 - a)
    # group the pixels by which lights see them lit: one least-squares solve per pattern
    codes = (lit * (1 << np.arange(N))[:, None]).sum(0)
    for code in np.unique(codes[m]):
        idx = np.nonzero(m & (codes == code))[0]
        use = [(code >> k) & 1 == 1 for k in range(N)]
        k_used = int(sum(use))
        if k_used < 2:
            continue
        Mu = M[use]
        if k_used >= 3 and np.linalg.matrix_rank(Mu, tol=1e-6) == 3:
            sol, *_ = np.linalg.lstsq(Mu, r[use][:, idx], rcond=None)  # (3, n)
            X, Y, Z = sol
            S = Y * Y + Z * Z
            # (1 - beta^2) u^2 + 2 beta X u - (X^2 + S) = 0 for u = rho (1 - a) > 0
            A2 = 1 - beta * beta
            disc = np.maximum(beta * beta * X * X + A2 * (X * X + S), 0)
            u = (-beta * X + np.sqrt(disc)) / A2 if abs(A2) > 1e-12 else (X * X + S) / np.maximum(2 * beta * X, 1e-9)
            u = np.maximum(u, 1e-6)
            nx, ny = Y / u, Z / u
            nz = X / u - beta
            n = np.stack([nx, ny, nz], 1)
            n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-9)
            out[idx] = n
            albedo[idx] = u / (1 - a)
            ok[idx] = True
        else:
            # two lights: n . l_k = (r_k - a) l_kz / (1 - a), rho = 1; line meets the unit sphere
            k1, k2 = [k for k in range(N) if use[k]][:2]
            l1, l2 = L[k1], L[k2]
            b1 = (r[k1, idx] - a) * l1[2] / (1 - a)
            b2 = (r[k2, idx] - a) * l2[2] / (1 - a)
            d = np.cross(l1, l2)
            dd = d @ d
            if dd < 1e-6:
                continue
            # the point of the line nearest the origin: n0 = c1 l1 + c2 l2
            g = np.array([[l1 @ l1, l1 @ l2], [l1 @ l2, l2 @ l2]])
            c = np.linalg.solve(g, np.stack([b1, b2]))
            n0 = np.outer(c[0], l1) + np.outer(c[1], l2)
            t = np.sqrt(np.maximum(1 - (n0 * n0).sum(1), 0) / dd)
            na = n0 + t[:, None] * d
            nb = n0 - t[:, None] * d
            # Of the two: on a dot (`attached`), where a dark light is an attached shadow, the
            # one that does not face that light; elsewhere a dark light is a cast shadow, which
            # says nothing about the slope: for two lights facing each other (the two differ only
            # in the sign of the slope across them) that component is left at 0, otherwise the
            # one nearer the sheet's normal is taken.
            opposite = abs(d[2]) < 0.2 * np.sqrt(dd)
            n = n0 if opposite else np.where((na[:, 2] >= nb[:, 2])[:, None], na, nb)
            dark = [k for k in range(N) if not use[k]]
            if dark and attached is not None:
                on = attached.ravel()[idx]
                thr = 2 * SHADOW_SHARE * L[dark, 2][None, :]
                va = (na @ L[dark].T > thr).any(1)
                vb = (nb @ L[dark].T > thr).any(1)
                n = np.where((on & va & ~vb)[:, None], nb, np.where((on & vb & ~va)[:, None], na, n))
            n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-9)
            out[idx] = n
            ok[idx] = True
    out[:, 2] = np.maximum(out[:, 2], 0.05)  # a surface facing away from the camera is not seen
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    return out.reshape(H, W, 3).astype(np.float32), ok.reshape(H, W), albedo.reshape(H, W).astype(np.float32)


def gradients(n: np.ndarray, ok: np.ndarray | None = None, max_slope: float = 8.0):
    """Surface gradients (dz/dx, dz/dy), dimensionless, from unit normals; where `ok` is False
    they are filled from the neighbours (a harmonic fill)."""
    nz = np.maximum(n[..., 2], 1e-3)
    p = np.clip(-n[..., 0] / nz, -max_slope, max_slope).astype(np.float32)
    q = np.clip(-n[..., 1] / nz, -max_slope, max_slope).astype(np.float32)
    if ok is not None and (~ok).any() and ok.any():
        p, q = _diffuse_fill(p, ok), _diffuse_fill(q, ok)
    return p, q


def _diffuse_fill(g: np.ndarray, ok: np.ndarray, iterations: int = 40) -> np.ndarray:
    """g where ok; elsewhere the mean of the neighbours, repeated (Jacobi steps of Laplace's
    equation, started from the normalised blur of the known values)."""
    import cv2

    w = ok.astype(np.float32)
    known = np.where(ok, g, 0).astype(np.float32)
    est = cv2.GaussianBlur(known, (0, 0), 3) / np.maximum(cv2.GaussianBlur(w, (0, 0), 3), 1e-6)
    out = np.where(ok, g, est).astype(np.float32)
    k = np.array([[0, 0.25, 0], [0.25, 0, 0.25], [0, 0.25, 0]], np.float32)
    for _ in range(iterations):
        out = np.where(ok, g, cv2.filter2D(out, -1, k, borderType=cv2.BORDER_REPLICATE))
    return out.astype(np.float32)


def integrate(p: np.ndarray, q: np.ndarray, px_per_mm: float) -> np.ndarray:
    """Height map (mm) from gradients: least squares with Neumann boundaries by DCT.

    Parameters
    ----------
    p, q : (H, W) dz/dx and dz/dy (dimensionless; x along columns, y along rows).
    px_per_mm : sampling of the grid.

    Returns
    -------
    (H, W) float32 height in mm, up to a constant (its mean is 0).
    """
    from .lazy_scipy import settled

    settled()  # (scipy.fft is imported by the preload's scipy.optimize too: not beside it)
    from scipy.fft import dctn, idctn

    h_mm = 1.0 / px_per_mm
    H, W = p.shape
    # least squares of z[i+1] - z[i] = h (p[i] + p[i+1]) / 2 (and likewise down the rows):
    # the normal equations are the 5-point Laplacian of z = the divergence of those targets,
    # with no target beyond the border (Neumann)
    p64, q64 = p.astype(np.float64), q.astype(np.float64)
    gx = np.zeros((H, W + 1))
    gy = np.zeros((H + 1, W))
    gx[:, 1:-1] = h_mm * (p64[:, 1:] + p64[:, :-1]) / 2
    gy[1:-1, :] = h_mm * (q64[1:, :] + q64[:-1, :]) / 2
    div = (gx[:, 1:] - gx[:, :-1]) + (gy[1:, :] - gy[:-1, :])
    f = dctn(div, type=2, norm="ortho")
    yy = np.arange(H)[:, None]
    xx = np.arange(W)[None, :]
    # the normal equations of z[i+1] - z[i] = h (p[i] + p[i+1]) / 2 (and likewise in y): the
    # 5-point Laplacian of z equals that divergence; its DCT-II eigenvalues
    den = -4 * (np.sin(np.pi * xx / (2 * W)) ** 2 + np.sin(np.pi * yy / (2 * H)) ** 2)
    den[0, 0] = 1.0
    z = f / den
    z[0, 0] = 0.0
    return idctn(z, type=2, norm="ortho").astype(np.float32)


def dot_heights(height_mm: np.ndarray, centres_px: np.ndarray, px_per_mm: float, base_diameter_mm: np.ndarray,
                nominal_diameter_mm: float = 1.45, ring_mm: tuple = (0.35, 0.85), valid: np.ndarray | None = None):
    """Per-dot height over the local paper plane, and the dot's radial profile.

    Parameters
    ----------
    height_mm : (H, W) height map (mm, any offset).
    centres_px : (N, 2) dot centres in the map's pixels (x, y; pixel centres at integers).
    px_per_mm : the map's scale.
    base_diameter_mm : (N,) measured base diameters (NaN: the nominal is used).
    ring_mm : the paper ring used for the local plane, from base radius + ring_mm[0] to
        base radius + ring_mm[1] (it stays clear of the neighbours at >= 2.2 mm pitch).
    valid : (H, W) bool, where the map may be used.

    Returns
    -------
    DataFrame with height_mm (top of the dot over the paper plane), profile (list of the
    mean height over the plane at r = 0, 0.25, 0.5, 0.75 of the base radius) and
    paper_rms_mm (the ring's spread around its plane: a quality figure).
    """
    H, W = height_mm.shape
    rows = []
    for (cx, cy), d in zip(np.asarray(centres_px, float), np.asarray(base_diameter_mm, float)):
        d = d if np.isfinite(d) and d > 0.3 else nominal_diameter_mm
        a = d / 2
        R = (a + ring_mm[1]) * px_per_mm
        x0, x1 = int(np.floor(cx - R)), int(np.ceil(cx + R)) + 1
        y0, y1 = int(np.floor(cy - R)), int(np.ceil(cy + R)) + 1
        if x0 < 0 or y0 < 0 or x1 > W or y1 > H:
            rows.append((np.nan, [np.nan] * 4, np.nan))
            continue
        patch = height_mm[y0:y1, x0:x1].astype(np.float64)
        yy, xx = np.mgrid[y0:y1, x0:x1]
        dx, dy = (xx - cx) / px_per_mm, (yy - cy) / px_per_mm
        rr = np.hypot(dx, dy)
        ring = (rr >= a + ring_mm[0]) & (rr <= a + ring_mm[1])
        if valid is not None:
            ring &= valid[y0:y1, x0:x1]
        if ring.sum() < 12:
            rows.append((np.nan, [np.nan] * 4, np.nan))
            continue
        A = np.column_stack([np.ones(ring.sum()), dx[ring], dy[ring]])
        z = patch[ring]
        coef, *_ = np.linalg.lstsq(A, z, rcond=None)
        res = z - A @ coef
        # one robust pass: the ring may catch a neighbour's foot or a stain
        keep = np.abs(res) < 3 * max(1.4826 * np.median(np.abs(res)), 1e-4)
        if keep.sum() >= 12:
            coef, *_ = np.linalg.lstsq(A[keep], z[keep], rcond=None)
            res = z[keep] - A[keep] @ coef
        rel = patch - (coef[0] + coef[1] * dx + coef[2] * dy)
        inner = rr <= 0.5 * a
        top = float(np.max(rel[inner])) if inner.any() else np.nan
        prof = []
        for f in (0.0, 0.25, 0.5, 0.75):
            band = np.abs(rr - f * a) <= max(0.75 / px_per_mm, 0.08 * a)
            prof.append(float(np.mean(rel[band])) if band.any() else np.nan)
        rows.append((top, prof, float(np.sqrt(np.mean(res**2)))))
    return pd.DataFrame(rows, columns=["height_mm", "profile", "paper_rms_mm"])


#: Radial profile of a spherical cap at r = 0.5 of its base radius, as a share of its top:
#: between 0.75 (a flat cap) and 0.87 (a hemisphere).
DOME_HALF_RADIUS_SHARE = (0.70, 0.90)


def dot_shape(profile, height_mm: float, min_height_mm: float = 0.08) -> str:
    """'domed', 'flat' (flat-topped), 'burst' (a crater in the top) or '' (too low to tell).

    From the radial profile (mean height at r = 0, 1/4, 1/2, 3/4 of the base radius): a dome
    keeps 0.70-0.90 of its top at half the radius; a flat top keeps more than 0.90 of it; a
    burst dot's centre lies below its rim (the ring at 1/4-1/2 radius stands over 5 % of the
    height above the centre; a dome's centre is its top).
    """
    if not np.isfinite(height_mm) or height_mm < min_height_mm:
        return ""
    p0, p25, p50, _ = profile
    if not np.all(np.isfinite([p0, p25, p50])):
        return ""
    if max(p25, p50) > p0 + 0.05 * height_mm:
        return "burst"
    share = p50 / max(p0, 1e-6)
    if share > DOME_HALF_RADIUS_SHARE[1]:
        return "flat"
    return "domed"
