"""Report figures for dot heights: a map of every dot's height and a histogram with the limits."""

from __future__ import annotations

import html

import numpy as np
import pandas as pd

from .plots import data_uri, figure, png_bytes, sheet_map_png


def height_map_png(dots: pd.DataFrame, lo_mm: float | None = None) -> bytes | None:
    d = dots[(dots["line"] >= 0) & np.isfinite(dots["height_mm"])]
    if d.empty:
        return None
    fig, ax = figure(6.0, 3.4)
    sc = ax.scatter(d["x_mm"], d["y_mm"], c=d["height_mm"], s=12, cmap="viridis", vmin=0,
                    vmax=max(float(d["height_mm"].max()), 0.1))
    if lo_mm:
        low = d[d["height_mm"] < lo_mm]
        ax.scatter(low["x_mm"], low["y_mm"], s=60, facecolors="none", edgecolors="tab:red", lw=1,
                   label=f"below {lo_mm:g} mm")
        if len(low):
            ax.legend(fontsize=7)
    return sheet_map_png(fig, ax, sc, "dot height over the paper (mm)")


def height_hist_png(dots: pd.DataFrame, limits: dict | None, rules: list) -> bytes | None:
    v = dots.loc[(dots["line"] >= 0) & np.isfinite(dots["height_mm"]), "height_mm"].to_numpy()
    if v.size == 0:
        return None
    fig, ax = figure(4.6, 2.6)
    right = max(v.max(), (limits or {}).get("max_mm") or 0) * 1.1 + 0.05
    ax.hist(v, bins=np.linspace(0, right, 60), color="tab:blue")
    if limits:
        lo, hi = limits.get("min_mm") or 0.0, limits.get("max_mm")
        ax.axvspan(lo, hi if hi is not None else right, color="tab:green", alpha=0.15, label="per-dot limits")
        ax.axvline(limits["nominal_mm"], color="tab:green", lw=1)
    for r in rules:
        ax.axvline(r["min"], color="tab:red", ls="--", lw=1, label=f"at most {r['percent']:g} % below {r['min']:g} mm")
    ax.set_title(f"dot height (n={v.size})", fontsize=9)
    ax.set_xlabel("mm", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.legend(fontsize=6)
    return png_bytes(fig)


def report_section(sheet: dict) -> str:
    """HTML for one sheet's heights ('' when the sheet has none)."""
    dots, sm = sheet["dots"], sheet["summary"]
    if "height_mm" not in dots.columns or "height" not in sm:
        return ""
    h = sm["height"]
    parts = ["<h3>Dot height</h3>"]
    ph = sm.get("photometric", {})
    lights = ", ".join(f"{lt['azimuth_deg']:g} deg at {lt['elevation_deg']:g} deg" for lt in ph.get("lights", []))
    parts.append(f"<p>{h['n']} dots, median {h['median_mm']:.3f} mm, {h['min_mm']:.3f}-{h['max_mm']:.3f} mm; "
                 f"from {len(ph.get('lights', []))} images ({html.escape(lights)}); ambient share "
                 f"{ph.get('ambient_share', float('nan')):.3f}. Shapes: {html.escape(str(h.get('shapes', {})))}</p>")
    m = height_map_png(dots, h.get("low_limit_mm"))
    if m:
        parts.append(f"<img alt='height map' src='{data_uri(m)}'>")
    g = height_hist_png(dots, h.get("limits"), h.get("percentile_rules", []))
    if g:
        parts.append(f"<img alt='height histogram' src='{data_uri(g)}'>")
    low = h.get("low_dots", [])  # (summary.json's lines and cells from 0, the report's from 1 as people count)
    parts.append(f"<p>{len(low)} dot(s) below {h.get('low_limit_mm', 0):g} mm"
                 + (": " + ", ".join(f"line {d['line'] + 1} cell {d['cell'] + 1} dot {d['dot']} "
                                     f"({d['height_mm']:.3f} mm)" for d in low[:200]) if low else "") + "</p>")
    return "\n".join(parts)
