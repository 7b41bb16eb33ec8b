"""Marks on the paper that are not dots, for the synthetic sheets: pen and pencil strokes, handwriting,
a stain's tide ring, dust and fibres. Laid out in the sheet frame (mm) round the braille text; every
parameter in mm (or a contrast, the mark's luminance contrast against the paper: 0.8 a dark pen, 0.25 a
pencil). Drawn into the paper's albedo by :func:`braillecheck.scenes.render_condition` (``Condition.marks``).

A mark is given as ``kind:key=value,...`` (:func:`parse_mark`), e.g. ``pen:width_mm=0.5,contrast=0.8``,
``note`` (handwriting in the bottom margin), ``ring:radius_mm=25,depth=0.35``, ``dust:count=150``.
"""

from __future__ import annotations

import numpy as np

from .errors import BrailleCheckError

#: each kind's parameters and their defaults. place: ``over`` (across the text's lines), ``margin`` (below the
#: last line, none over a dot), ``beside`` (between the lines)
MARK_KINDS = {
    # a ballpoint or felt pen's wavy strokes: `strokes` of them, `amplitude_mm` waves of `period_mm` (over the text:
    # 0.6-1 times it, at random), the strokes 3 mm apart from 8 mm below the last line (margin) or between the lines
    "pen": dict(width_mm=0.5, contrast=0.8, strokes=3, amplitude_mm=4.0, period_mm=75.0, place="over"),
    # a pencil's: lighter, thinner, grainy (the graphite on the paper's tooth)
    "pencil": dict(width_mm=0.3, contrast=0.3, strokes=3, amplitude_mm=4.0, period_mm=75.0, place="over"),
    # handwriting: `lines` lines of cursive loops `height_mm` tall, `length_mm` long, `gap_mm` apart, the first
    # `below_mm` below the last braille line (place margin), or across the text (place over)
    "note": dict(width_mm=0.5, contrast=0.75, lines=3, height_mm=3.0, length_mm=60.0, gap_mm=4.0, below_mm=9.0,
                 place="margin"),
    # a dried stain: its disc `depth` darker at the rim (the tide ring, `rim_mm` wide), half that inside;
    # `arc_deg` of the ring drawn (360: whole); centred on the text's centre offset by (dx_mm, dy_mm)
    "ring": dict(radius_mm=25.0, depth=0.35, rim_mm=1.0, inner=0.5, arc_deg=360.0, dx_mm=0.0, dy_mm=0.0),
    # dust and fibres lying on the paper: `count` specks of `size_mm` and a fifth as many fibres `fibre_mm` long
    "dust": dict(count=150.0, size_mm=0.15, contrast=0.5, fibre_mm=2.0),
}
MARK_PLACES = ("over", "margin", "beside")
#: the layer's grid, mm a pixel, and its margin round the text (the paper's 150 x 110 mm round the 116.5 x 65 text)
MARK_RES_MM = 0.05
MARK_MARGIN_MM = 25.0


def parse_mark(spec: str) -> dict:
    """'pen' or 'pen:width_mm=0.8,contrast=0.55' -> dict (kind and every parameter)."""
    kind, _, rest = spec.partition(":")
    kind = kind.strip()
    if kind not in MARK_KINDS:
        raise BrailleCheckError(f"unknown mark '{kind}' (known: {', '.join(MARK_KINDS)})")
    params = dict(MARK_KINDS[kind])
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, value = item.partition("=")
        if not eq or key not in params:
            raise BrailleCheckError(f"mark '{spec}': unknown parameter '{key}' (known: {', '.join(params)})")
        if key == "place":
            if value not in MARK_PLACES:
                raise BrailleCheckError(f"mark '{spec}': place '{value}' (use {', '.join(MARK_PLACES)})")
            params[key] = value
            continue
        try:
            params[key] = float(value)
        except ValueError:
            raise BrailleCheckError(f"mark '{spec}': {key}={value!r} is not a number") from None
        if not np.isfinite(params[key]) or (key not in ("dx_mm", "dy_mm") and params[key] < 0):
            raise BrailleCheckError(f"mark '{spec}': {key}={value!r} must be a finite number >= 0")
    return {"kind": kind, **params}


def marks_layer(dots: list[dict], rng: np.random.Generator, marks, res_mm: float = MARK_RES_MM):
    """The paper's reflectance factor under the marks `marks` (specs, :func:`parse_mark`), in the sheet frame:
    (grid float32 in (0, 1], origin mm, res mm) for :func:`braillecheck.synth._sample_texture` (1 off every mark;
    the grid's border is 1, which its sampling carries on beyond it)."""
    import cv2

    xy = np.array([[d["x_mm"], d["y_mm"]] for d in dots])
    (tx0, ty0), (tx1, ty1) = xy.min(0), xy.max(0)
    x0, y0 = tx0 - MARK_MARGIN_MM, ty0 - MARK_MARGIN_MM
    nx = int((tx1 - tx0 + 2 * MARK_MARGIN_MM) / res_mm) + 2
    ny = int((ty1 - ty0 + 2 * MARK_MARGIN_MM) / res_mm) + 2
    factor = np.ones((ny, nx), np.float32)
    recto = [d for d in dots if d["side"] == "recto"] or dots
    lines_y = sorted(float(np.mean([d["y_mm"] for d in recto if d["line"] == li])) for li in {d["line"] for d in recto})

    def to_px(pts_mm):
        return np.round((np.asarray(pts_mm) - [x0, y0]) / res_mm * 16).astype(np.int32)  # 4 fractional bits

    def stroke(pts_mm, width_mm, contrast, grain=False):
        cover = np.zeros((ny, nx), np.uint8)
        cv2.polylines(cover, [to_px(pts_mm)], False, 255, max(1, int(round(width_mm / res_mm))), cv2.LINE_AA,
                      shift=4)
        c = cover.astype(np.float32) / 255
        if grain:  # graphite on the paper's tooth: 40-100 % of the stroke's cover, in 0.1 mm grains
            g = cv2.GaussianBlur(rng.random((ny, nx)).astype(np.float32), (0, 0), 0.1 / res_mm)
            g = (g - g.min()) / (np.ptp(g) + 1e-9)
            c *= 0.4 + 0.6 * g
        factor[:] *= 1 - contrast * c

    for spec in marks:
        m = parse_mark(spec) if isinstance(spec, str) else dict(spec)
        kind = m["kind"]
        if kind in ("pen", "pencil"):
            n = max(1, int(m["strokes"]))
            for k in range(n):
                xs = np.linspace(tx0 - 3, tx1 + 3, 400)
                if m["place"] == "margin":
                    base = ty1 + 8 + 3 * k
                elif m["place"] == "beside":
                    gaps = [(a + b) / 2 for a, b in zip(lines_y[:-1], lines_y[1:])] or [ty1 + 5]
                    base = gaps[k % len(gaps)]
                else:
                    base = ty0 + (k + 0.5) / n * (ty1 - ty0)
                phase = rng.uniform(0, 2 * np.pi)
                amp = m["amplitude_mm"] * (rng.uniform(0.6, 1.0) if m["place"] == "over" else 1.0)
                ys = base + amp * np.sin(2 * np.pi * xs / max(m["period_mm"], 1e-3) + phase) \
                    + rng.normal(0, 0.05, xs.size).cumsum() * 0.2
                stroke(np.stack([xs, ys], 1), m["width_mm"], m["contrast"], grain=kind == "pencil")
        elif kind == "note":
            n = max(1, int(m["lines"]))
            for k in range(n):
                base = (ty1 + m["below_mm"] + k * m["gap_mm"] if m["place"] == "margin"
                        else ty0 + (k + 0.5) / n * (ty1 - ty0))
                # cursive: a prolate cycloid (loops) with a letter-to-letter wander of height and pitch
                t = np.linspace(0, m["length_mm"], int(m["length_mm"] * 20))
                w = 2 * np.pi / (0.7 * m["height_mm"])
                h = m["height_mm"] / 2 * (0.7 + 0.3 * np.sin(t / 3.1 + rng.uniform(0, 6)))
                xs = tx0 + t + 0.45 * m["height_mm"] * np.cos(w * t)
                ys = base - h * np.sin(w * t) - h
                word_breaks = np.cumsum(rng.uniform(8, 16, 20))
                for a, b in zip(np.r_[0, word_breaks[:-1] + 1.5], word_breaks):
                    sel = (t >= a) & (t < min(b, m["length_mm"]))
                    if sel.sum() > 3:
                        stroke(np.stack([xs[sel], ys[sel]], 1), m["width_mm"], m["contrast"])
        elif kind == "ring":
            gx = x0 + (np.arange(nx) + 0.5) * res_mm
            gy = y0 + (np.arange(ny) + 0.5) * res_mm
            cx, cy = (tx0 + tx1) / 2 + m["dx_mm"], (ty0 + ty1) / 2 + m["dy_mm"]
            X, Y = np.meshgrid(gx - cx, gy - cy)
            r = np.hypot(X, Y)
            R = m["radius_mm"]
            rim = np.exp(-0.5 * ((r - R + 1.5 * m["rim_mm"]) / max(m["rim_mm"] / 2, 1e-3)) ** 2)
            dark = np.where(r < R, m["inner"] + (1 - m["inner"]) * rim, 0.0)
            if m["arc_deg"] < 360:  # part of a ring only (a stain cut by the paper's edge, a cup's partial print)
                ang = np.degrees(np.arctan2(Y, X)) % 360
                dark = np.where(((ang - rng.uniform(0, 360)) % 360) < m["arc_deg"], (1 - m["inner"]) * rim, 0.0)
            factor *= (1 - m["depth"] * dark).astype(np.float32)
        elif kind == "dust":
            n = int(m["count"])
            px = rng.uniform(tx0 - 10, tx1 + 10, n)
            py = rng.uniform(ty0 - 10, ty1 + 10, n)
            cover = np.zeros((ny, nx), np.uint8)
            for x, y, s in zip(px, py, rng.uniform(0.5, 1.5, n) * m["size_mm"]):
                c = to_px([[x, y]])[0]
                cv2.circle(cover, (int(c[0]), int(c[1])), max(1, int(round(s / 2 / res_mm * 16))), 255, -1,
                           cv2.LINE_AA, shift=4)
            factor *= 1 - m["contrast"] * cover.astype(np.float32) / 255
            for _ in range(max(0, n // 5)):  # fibres: short curved threads, thinner and fainter
                L = rng.uniform(0.3, 1.0) * m["fibre_mm"]
                a0, bend = rng.uniform(0, 2 * np.pi), rng.normal(0, 1.0)
                s = np.linspace(0, L, 20)
                ang = a0 + bend * s / max(L, 1e-3)
                fx = rng.uniform(tx0 - 10, tx1 + 10) + np.cumsum(np.cos(ang)) * L / 20
                fy = rng.uniform(ty0 - 10, ty1 + 10) + np.cumsum(np.sin(ang)) * L / 20
                stroke(np.stack([fx, fy], 1), 0.05, 0.6 * m["contrast"])
    factor[0, :] = factor[-1, :] = factor[:, 0] = factor[:, -1] = 1.0
    return np.clip(factor, 0.02, 1.0), (x0, y0), res_mm


def under_marks(layer, dots: list[dict], reach_mm: float = 0.2, level: float = 0.97) -> np.ndarray:
    """Which dots (sheet frame x_mm, y_mm, diameter_mm) have a mark within their base radius + `reach_mm`: the
    layer's factor under `level` somewhere there (a truth flag for the benchmarks)."""
    from .synth import _sample_texture

    ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    out = np.zeros(len(dots), bool)
    for i, d in enumerate(dots):
        rr = np.linspace(0, d["diameter_mm"] / 2 + reach_mm, 5)
        X = d["x_mm"] + rr[:, None] * np.cos(ang)[None]
        Y = d["y_mm"] + rr[:, None] * np.sin(ang)[None]
        out[i] = bool(_sample_texture(layer, X, Y).min() < level)
    return out
