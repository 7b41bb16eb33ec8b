"""Writing one inspection's files: dots.csv, measurements.csv, violations.csv,
summary.json, overlay.png. Every file is written atomically."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .fileio import write_csv, write_image, write_text
from .pipeline import InspectionResult


def overlay_image(result: InspectionResult, max_side_px: int = 2400) -> np.ndarray:
    """The rectified sheet with every dot marked (green; the other side's dots orange)
    and the dots of every violation circled in red and labelled."""
    import cv2

    r = result.rectifier
    img = np.clip(result.rectified * 255, 0, 255).astype(np.uint8)
    scale = min(1.0, max_side_px / max(img.shape))
    if scale < 1:
        img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    vis = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)

    def to_vis(plane_xy):
        p = r.plane_to_rect_px(plane_xy)
        return np.round((p + 0.5) * scale - 0.5).astype(int)

    rad = max(2, int(0.8 * r.px_per_mm * scale))
    inspected = {"recto", "verso"} if result.summary["side"] == "both" else {result.summary["side"]}
    d = result.all_dots
    if len(d):
        for (x, y), side in zip(to_vis(d[["plane_x_mm", "plane_y_mm"]].to_numpy()), d["side"]):
            colour = (0, 170, 0) if side in inspected else (0, 140, 230)
            cv2.circle(vis, (int(x), int(y)), rad if side in inspected else max(1, rad // 2), colour, 1, cv2.LINE_AA)
    plane = result.dot_plane
    labelled = set()
    for row in result.violations.itertuples(index=False):
        for dot_id in (row.id_a, row.id_b):
            if dot_id in plane.index:
                x, y = to_vis(plane.loc[[dot_id]].to_numpy())[0]
                cv2.circle(vis, (int(x), int(y)), rad + 3, (0, 0, 255), 2, cv2.LINE_AA)
        key = (row.kind, row.line, row.cell)
        if key not in labelled and row.id_a in plane.index:
            labelled.add(key)
            x, y = to_vis(plane.loc[[row.id_a]].to_numpy())[0]
            cv2.putText(vis, f"{row.kind} L{row.line} C{row.cell}", (int(x) + rad + 4, int(y) - rad - 2 - 10 * (len(labelled) % 2)),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 255), 1, cv2.LINE_AA)
    return vis


def write_result(result: InspectionResult, outdir: str | Path, overlay: bool = True) -> Path:
    """Write a sheet's dots.csv, measurements.csv, violations.csv, summary.json (and overlay.png).

    Parameters
    ----------
    result : InspectionResult
    outdir : str or pathlib.Path
        The sheet's output folder (made if missing); every file is written to a temporary name
        and renamed.
    overlay : bool
        Also write overlay.png.

    Returns
    -------
    pathlib.Path
        `outdir`.
    """
    outdir = Path(outdir)
    write_csv(outdir / "dots.csv", result.dots)
    write_csv(outdir / "measurements.csv", result.measurements)
    write_csv(outdir / "violations.csv", result.violations)
    if overlay:
        write_image(outdir / "overlay.png", overlay_image(result))
    write_text(outdir / "summary.json", json.dumps(result.summary, indent=2, default=_default) + "\n")
    return outdir


def _default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.bool_):
        return bool(o)
    raise TypeError(type(o))
