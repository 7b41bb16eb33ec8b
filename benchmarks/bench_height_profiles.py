"""The model fit (height_fit.py) on dots that are not spherical caps.

The fit renders spherical caps, as synth draws them, so bench_height.py cannot show what
a dot of another shape costs. Here one dot at a time (base radius 0.725 mm, heights
0.5-0.9 mm) is drawn with the profile z = h (1 - r^2 / a^2)^k (k = 0.5: a half ellipsoid,
its wall vertical at the base; k = 1: a paraboloid) by its own renderer: Lambert shading
from the exact normal, ambient 0.3, cast shadows by marching towards each light, 3x3
sub-pixel samples at 10 px/mm, a 0.6 px blur and 1 % noise; four lights (top, left,
bottom, right) at 35 deg. The fit starts from h = 0.5 mm, a = 0.8 mm and a centre 0.3 px
off.

    python benchmarks/bench_height_profiles.py [--seed 3]

Prints per profile and true height the fitted height's error and the fitted base radius,
and the error of integrating the normals (height.py) on the same images.
"""

from __future__ import annotations

import argparse

import cv2
import numpy as np

from braillecheck import height as HT
from braillecheck.height_fit import fit_dot_heights
from braillecheck.lights import light_matrix, parse_lights

S_PX_PER_MM, SS, A_MM, N_PX = 10.0, 3, 0.725, 70


def profile(r, h, k):
    return h * np.clip(1 - (r / A_MM) ** 2, 0, None) ** k


def render(h, k, L, rng):
    g = ((np.arange(N_PX * SS) + 0.5) / SS - 0.5 - N_PX / 2) / S_PX_PER_MM  # pixel j's centre at (j - N/2) / s
    X, Y = np.meshgrid(g, g)
    r = np.hypot(X, Y)
    z = profile(r, h, k)
    e = 1e-4
    rm = np.maximum(r - e, 0)
    dzr = np.where(r < A_MM, (profile(r + e, h, k) - profile(rm, h, k)) / (r + e - rm), 0.0)
    rr = np.maximum(r, 1e-9)
    n = np.stack([-dzr * X / rr, -dzr * Y / rr, np.ones_like(r)], -1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    out = []
    for lv in L:
        img = 0.3 + 0.7 * np.clip(n @ lv, 0, None) / lv[2]
        u = lv[:2] / np.hypot(*lv[:2])
        tan = lv[2] / np.hypot(*lv[:2])
        shadow = np.zeros(X.shape, bool)
        for t in np.arange(0.01, 1.6, 0.01):
            shadow |= profile(np.hypot(X + t * u[0], Y + t * u[1]), h, k) > z + t * tan + 1e-6
        img = np.where(shadow, 0.3, img).reshape(N_PX, SS, N_PX, SS).mean((1, 3))
        img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), 0.6)
        out.append(img + rng.normal(0, 0.01, img.shape))
    return np.stack(out)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=3)
    a = ap.parse_args(argv)
    rng = np.random.default_rng(a.seed)
    L = light_matrix(parse_lights("top,left,bottom,right"))
    print("profile z = h (1 - r^2/a^2)^k, a = 0.725 mm; per true height: fitted height - true (mm), fitted radius")
    for k, name in ((0.5, "half ellipsoid"), (1.0, "paraboloid")):
        cells = []
        for h in (0.5, 0.6, 0.7, 0.8, 0.9):
            obs = render(h, k, L, rng)
            c = np.array([[N_PX / 2, N_PX / 2]]) + rng.normal(0, 0.3, 2)
            got = fit_dot_heights(obs, L, 0.3, c, S_PX_PER_MM, np.array([0.8]), np.array([0.5]))
            # integrating the normals, as height.py does, for comparison
            nrm, ok, _ = HT.normals(obs, L, 0.3)
            p, q = HT.gradients(nrm, ok)
            hi = HT.dot_heights(HT.integrate(p, q, S_PX_PER_MM), c, S_PX_PER_MM, np.array([2 * A_MM]))["height_mm"][0]
            cells.append(f"{h:.1f}: fit {got.height_mm[0] - h:+.3f} (a {got.radius_mm[0]:.3f}"
                         f"{'' if got.ok[0] else ', not ok'}), integrated {hi - h:+.3f}")
        print(f"{name} (k={k:g})")
        for cell in cells:
            print("  " + cell)


if __name__ == "__main__":
    main()
