"""The PSF fitted on the dots' pooled edge profiles (braillecheck.dots.base_circle.fit_psf): its edge model in
closed form against the model integrated numerically on a fine grid, its Jacobian against finite differences, and
the fit recovering a known PSF from profiles rendered with it."""

import numpy as np
import pytest

from braillecheck.dots import base_circle as bc


def _basis_by_grid(t, sigma_px, defocus_px, motion_px, motion_rad, theta, h=0.002):
    """The shading's basis (1, s, s^2 inside the edge, blurred) by the grid projections of psf_projections
    (at `h` px) and a trapezoidal integral: an implementation independent of psf_edge_basis."""
    u, k = bc.psf_projections(sigma_px, defocus_px, motion_px, motion_rad, theta, h=h)
    out = np.zeros(t.shape + (3,))
    for d in range(len(theta)):
        s = t[d][:, None] - u[None, :]  # the shading's argument at each kernel point
        inside = s < 0
        for j in range(3):
            out[d, :, j] = np.trapezoid(np.where(inside, s ** j, 0.0) * k[d][None, :], u, axis=1)
    return out


@pytest.mark.parametrize("psf", [(0.8, 0.0, 0.0, 0.0), (0.6, 3.0, 0.0, 0.0), (0.7, 0.0, 6.0, 0.5),
                                 (1.1, 2.5, 4.0, 2.0)])
def test_the_edge_model_in_closed_form_is_the_blurred_shading(psf):
    sigma, rho, length, phi = psf
    theta = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    t = np.broadcast_to(np.arange(-5.0, 4.0, 0.5), (12, 18)) + 0.1 * np.cos(theta)[:, None]
    closed = bc.psf_edge_basis(t, sigma, rho, np.abs(length * np.cos(theta - phi)))[0]
    grid = _basis_by_grid(t, sigma, rho, length, phi, theta)
    scale = np.abs(grid).max(axis=(0, 1))
    assert np.all(np.abs(closed - grid).max(axis=(0, 1)) < 1e-3 * scale), (np.abs(closed - grid).max(axis=(0, 1)),
                                                                          scale)


def test_the_fits_jacobian_is_the_residuals_derivative():
    rng = np.random.default_rng(1)
    theta = np.linspace(0, 2 * np.pi, 10, endpoint=False)
    x = np.arange(-5.0, 4.5, 0.5)
    profiles = rng.normal(size=(10, len(x))) * 0.05 + (x < 0)
    p = np.array([0.2, -0.1, 0.15, 0.9, 2.0, 3.0, 0.7])
    r, jac = bc._psf_residuals(p, x, theta, profiles)
    for i in range(7):
        e = np.zeros(7)
        e[i] = 1e-6
        num = (bc._psf_residuals(p + e, x, theta, profiles)[0] - bc._psf_residuals(p - e, x, theta, profiles)[0]) / 2e-6
        assert np.abs(jac[:, i] - num).max() < 1e-5 * max(1.0, np.abs(num).max()), i


@pytest.mark.parametrize("psf", [(0.8, 3.0, 0.0, 0.0), (0.7, 0.4, 5.0, 0.5)])
def test_the_fit_recovers_a_known_psf_from_its_edges(psf):
    """Profiles rendered with a known PSF on the grid model (a shading ramp stopping at the edge, each direction its
    own, the edge 0.3 px off its measured place), 16 directions at 11 px/mm: the fit finds the disc or the streak."""
    sigma, rho, length, phi = psf
    px_per_mm = 11.0
    theta = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    x = np.arange(-0.45 * px_per_mm, 0.4 * px_per_mm + 1e-9, 0.5)
    t = np.broadcast_to(x, (16, len(x))) - 0.3 * np.cos(theta)[:, None]
    coef = np.stack([np.full(16, 0.6), -0.08 * (1 + 0.3 * np.cos(theta)), np.full(16, -0.004)], axis=1)
    profiles = np.einsum("dnj,dj->dn", _basis_by_grid(t, sigma, rho, length, phi, theta, h=0.01), coef)
    got = bc.fit_psf(x, theta, profiles, 0.5, px_per_mm, motion_start_rad=0.3)
    assert abs(got["defocus_px"] - rho) < 0.25 + 0.1 * rho, got
    assert abs(got["motion_px"] - length) < 0.3 + 0.1 * length, got
    assert abs(got["sigma_px"] - sigma) < 0.15, got
    if length:
        assert abs((got["motion_rad"] - phi + np.pi / 2) % np.pi - np.pi / 2) < np.radians(5), got


@pytest.mark.parametrize("shape", [(69, 52), (60, 81), (70, 70)])
def test_the_wiener_deconvolution_is_the_filter_in_double_precision(shape):
    """OpenCV's packed float32 spectra (odd and even sizes: the packing differs) give numpy's complex float64 Wiener
    filter's image, and bring a blurred disc nearer its sharp self."""
    import cv2

    kernel = bc.psf_kernel(dict(sigma_px=0.9, defocus_px=3.3, motion_px=3.6, motion_rad=1.6), 0.5)
    yy, xx = np.mgrid[:shape[0], :shape[1]]
    sharp = ((yy - shape[0] / 2) ** 2 + (xx - shape[1] / 2) ** 2 < 12 ** 2).astype(np.float32)
    img = cv2.filter2D(sharp, -1, kernel, borderType=cv2.BORDER_CONSTANT)
    k = kernel.shape[0]
    fh, fw = cv2.getOptimalDFTSize(shape[0] + k), cv2.getOptimalDFTSize(shape[1] + k)
    psf = np.roll(np.pad(kernel.astype(np.float64), ((0, fh - k), (0, fw - k))), (-(k // 2), -(k // 2)), axis=(0, 1))
    f = np.fft.rfft2(psf)
    ref = np.fft.irfft2(np.fft.rfft2(img, s=(fh, fw)) * np.conj(f) / (np.abs(f) ** 2 + bc.WIENER_NSR), s=(fh, fw))
    out = bc.wiener_deconvolve(img, kernel)
    assert np.abs(out - ref[:shape[0], :shape[1]]).max() < 1e-4
    assert np.abs(out - sharp).mean() < 0.85 * np.abs(img - sharp).mean()  # (nsr 1e-3: the edges ring)
