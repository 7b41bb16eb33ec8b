"""Writing one inspection's files: dots.csv, measurements.csv, violations.csv,
findings.csv, summary.json, overlay.png and crops/ (a zoomed crop of each finding).
Every file is written atomically.

The overlay stays legible on a full page: every dot is a thin green circle, each
finding a red frame around the dots it concerns with one numbered label (the row
of findings.csv), labels placed where they overlap neither each other nor the
frames; a dot the job expects but the sheet lacks is a dashed magenta circle; a
legend and a 10 mm scale bar sit in a corner."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .fileio import json_text, write_bytes, write_csv, write_image, write_text, written_together
from .lazy_pandas import pd
from .pipeline import InspectionResult

RED = (0, 0, 220)
GREEN = (0, 170, 0)
ORANGE = (0, 140, 230)
MAGENTA = (200, 0, 200)
BLUE = (220, 110, 0)  # the verso's dots (pits) where both sides are inspected
#: Crops of this many findings at most are written: the ones the overlay frames (see `shown_findings`).
MAX_CROPS = 40
#: findings framed and labelled on the overlay: those explaining most violations (all are in findings.csv)
MAX_FRAMED = 40


def shown_findings(findings: pd.DataFrame, max_n: int = MAX_FRAMED) -> pd.DataFrame:
    """The findings the overlay frames and the crops show: all of them when there are at most
    `max_n`, else the `max_n` explaining the most violations; in reading (finding number) order."""
    if len(findings) <= max_n:
        return findings
    top = findings.sort_values(["violations", "finding"], ascending=[False, True]).head(max_n)
    return top.sort_values("finding")


@dataclass
class OverlayLayout:
    """What the overlay shows, in overlay pixels (for tests and the report)."""
    scale: float  # overlay px per rectified px
    labels: list = field(default_factory=list)  # (finding number, text, (x0, y0, x1, y1))
    frames: dict = field(default_factory=dict)  # finding number -> (x0, y0, x1, y1)
    framed_ids: dict = field(default_factory=dict)  # finding number -> set of dot ids inside its frame
    missing_px: list = field(default_factory=list)  # (x, y) of expected but missing dots
    not_framed: int = 0  # findings left off (more than MAX_FRAMED)


def _sheet_to_rect(result: InspectionResult):
    """Affine map sheet frame (mm) -> rectified px, fitted to the inspected dots."""
    d = result.dots[result.dots["line"] >= 0]
    if len(d) < 3:
        return None
    r = result.rectifier
    plane = result.dot_plane.loc[d["dot_id"]].to_numpy()
    px = r.plane_to_rect_px(plane)
    A = np.c_[d[["x_mm", "y_mm"]].to_numpy(), np.ones(len(d))]
    M, *_ = np.linalg.lstsq(A, px, rcond=None)
    return lambda xy: np.c_[np.asarray(xy, float).reshape(-1, 2), np.ones(len(np.asarray(xy).reshape(-1, 2)))] @ M


def _short(text: str, n: int = 44) -> str:
    t = text.split(" (")[0]
    return t if len(t) <= n else t[: n - 1] + "..."


def _overlaps(a, b, pad=2):
    return not (a[2] + pad <= b[0] or b[2] + pad <= a[0] or a[3] + pad <= b[1] or b[3] + pad <= a[1])


def _place(box_w, box_h, frame, taken, W, H):
    """A label position next to `frame` that overlaps no box in `taken` and stays inside the image."""
    x0, y0, x1, y1 = frame
    cands = []
    for dy in (0, 1, 2, 3, 4, 6, 8, 11, 15, 20, 26, 34):
        step = dy * (box_h + 3)
        cands += [(x1 + 4, y0 - box_h - 2 - step), (x0, y0 - box_h - 4 - step), (x0, y1 + 4 + step),
                  (x1 + 4, y1 + 4 + step), (x0 - box_w - 4, y0 - step), (x1 + 4, y0 + step)]
    for cx, cy in cands:
        b = (int(cx), int(cy), int(cx + box_w), int(cy + box_h))
        if b[0] < 0 or b[1] < 0 or b[2] >= W or b[3] >= H:
            continue
        if not any(_overlaps(b, t) for t in taken):
            return b
    return None


def overlay_layout_image(result: InspectionResult, findings: pd.DataFrame | None = None, max_side_px: int = 2400
                         ) -> tuple[np.ndarray, OverlayLayout]:
    """The overlay image (BGR) and its layout."""
    import cv2

    findings = result.findings if findings is None else findings
    r = result.rectifier
    img = np.clip(result.rectified * 255, 0, 255).astype(np.uint8)
    scale = min(1.0, max_side_px / max(img.shape))
    if scale < 1:
        img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    vis = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    H, W = vis.shape[:2]
    lay = OverlayLayout(scale)
    s_mm = r.px_per_mm * scale  # overlay px per mm

    def to_vis(plane_xy):
        p = r.plane_to_rect_px(plane_xy)
        return (p + 0.5) * scale - 0.5

    rad = max(2, int(round(0.8 * s_mm)))
    inspected = {"recto", "verso"} if result.summary["side"] == "both" else {result.summary["side"]}
    d = result.all_dots
    if d is not None and len(d):
        both = len(inspected) == 2
        for (x, y), side in zip(to_vis(d[["plane_x_mm", "plane_y_mm"]].to_numpy()), d["side"]):
            own = side in inspected
            colour = (BLUE if both and side == "verso" else GREEN) if own else ORANGE
            cv2.circle(vis, (int(round(x)), int(round(y))), rad if own else max(1, rad // 2), colour, 1, cv2.LINE_AA)
    sheet_to_rect = _sheet_to_rect(result)

    def sheet_vis(xy):
        return (sheet_to_rect(xy) + 0.5) * scale - 0.5

    dots_vis = {}
    if len(result.dots):
        pv = to_vis(result.dot_plane.loc[result.dots["dot_id"]].to_numpy())
        dots_vis = dict(zip(result.dots["dot_id"].astype(int), map(tuple, pv)))
    # expected but missing dots: dashed magenta circles where the lattice puts them
    if findings is not None and sheet_to_rect is not None:
        for f in findings[findings["cause"] == "dot_missing"].itertuples():
            (x, y), = sheet_vis([[f.x_mm, f.y_mm]])
            lay.missing_px.append((float(x), float(y)))
            for a0 in range(0, 360, 45):
                cv2.ellipse(vis, (int(round(x)), int(round(y))), (rad, rad), 0, a0, a0 + 25, MAGENTA, 2, cv2.LINE_AA)
    taken = []
    frames = []
    ringed = False
    if findings is not None:
        lay.not_framed = max(0, len(findings) - MAX_FRAMED)  # a page of hundreds: the weightiest
        findings = shown_findings(findings, MAX_FRAMED)
        pad = max(3, int(round(1.0 * s_mm)))
        for f in findings.itertuples():
            ids = [int(i) for i in str(f.dot_ids).split()] if isinstance(f.dot_ids, str) and f.dot_ids else []
            pts = np.array([dots_vis[i] for i in ids if i in dots_vis]) if ids else np.zeros((0, 2))
            if f.cause == "dot_missing" and sheet_to_rect is not None:
                pts = sheet_vis([[f.x_mm, f.y_mm]])
            if len(pts) == 0:
                continue
            if f.cause == "sheet_scale" or (f.cause in ("small_dot", "large_dot") and len(pts) > 1):
                # a finding about the whole sheet: its dots circled, the label at the sheet's corner
                ringed = True
                for x, y in pts:
                    cv2.circle(vis, (int(round(x)), int(round(y))), rad + 2, RED, 1, cv2.LINE_AA)
                box = (int(pts[:, 0].min()), int(pts[:, 1].min()), int(pts[:, 0].min()) + 1, int(pts[:, 1].min()) + 1)
            else:
                box = (int(pts[:, 0].min()) - pad, int(pts[:, 1].min()) - pad, int(pts[:, 0].max()) + pad,
                       int(pts[:, 1].max()) + pad)
                cv2.rectangle(vis, box[:2], box[2:], RED, 2, cv2.LINE_AA)
            lay.frames[int(f.finding)] = box
            lay.framed_ids[int(f.finding)] = set(ids)
            frames.append((int(f.finding), f.description, box))
            taken.append(box)
    # legend and scale bar first: labels keep clear of them
    font, fs, th = cv2.FONT_HERSHEY_SIMPLEX, max(0.4, min(0.7, H / 1600)), 1
    (tw, tht), base = cv2.getTextSize("Xg", font, fs, th)
    lh = tht + base + 4
    others = d is not None and len(d) and not d["side"].isin(list(inspected)).all()
    if len(inspected) == 2:
        legend = [("recto dot found (bump)", GREEN, "circle"), ("verso dot found (pit)", BLUE, "circle")]
    else:
        legend = [(f"dot found ({'verso: pit' if 'verso' in inspected else 'recto: bump'})", GREEN, "circle")]
    legend += [("other side's dot", ORANGE, "small")] if others else []
    if frames:
        legend.append(("finding N (see findings table)", RED, "box"))
    if ringed:
        legend.append(("dot of a sheet-wide finding (ringed)", RED, "ring"))
    if lay.missing_px:
        legend.append(("expected dot missing", MAGENTA, "dash"))
    if lay.not_framed:
        legend.append((f"{lay.not_framed} smaller findings not framed (findings.csv)", RED, "none"))
    lw = max(cv2.getTextSize(t, font, fs, th)[0][0] for t, *_ in legend) + 3 * lh
    bar_mm = 10
    bar_px = int(round(bar_mm * s_mm))
    lx0, ly0 = 6, H - 6 - lh * (len(legend) + 1) - 6
    if ly0 > 0 and lw + 12 < W:
        box = (lx0, ly0, lx0 + max(lw, bar_px + 60) + 6, H - 6)
        cv2.rectangle(vis, box[:2], box[2:], (255, 255, 255), -1)
        cv2.rectangle(vis, box[:2], box[2:], (0, 0, 0), 1)
        for k, (text, colour, shape) in enumerate(legend):
            cy = ly0 + 4 + lh * k + lh // 2
            cx = lx0 + lh
            if shape == "circle":
                cv2.circle(vis, (cx, cy), lh // 3, colour, 1, cv2.LINE_AA)
            elif shape == "small":
                cv2.circle(vis, (cx, cy), max(1, lh // 6), colour, 1, cv2.LINE_AA)
            elif shape == "ring":
                cv2.circle(vis, (cx, cy), lh // 3 + 2, colour, 1, cv2.LINE_AA)
            elif shape == "box":
                cv2.rectangle(vis, (cx - lh // 3, cy - lh // 3), (cx + lh // 3, cy + lh // 3), colour, 2)
            elif shape == "dash":
                for a0 in range(0, 360, 45):
                    cv2.ellipse(vis, (cx, cy), (lh // 3, lh // 3), 0, a0, a0 + 25, colour, 2)
            cv2.putText(vis, text, (lx0 + 2 * lh, cy + tht // 2), font, fs, (0, 0, 0), th, cv2.LINE_AA)
        by = H - 6 - lh // 2 - 3
        cv2.line(vis, (lx0 + lh // 2, by), (lx0 + lh // 2 + bar_px, by), (0, 0, 0), 3)
        cv2.putText(vis, f"{bar_mm} mm", (lx0 + lh + bar_px, by + tht // 2), font, fs, (0, 0, 0), th, cv2.LINE_AA)
        taken.append(box)
    for n, text, frame in frames:
        label = f"{n}: {_short(text)}"
        (w, h), b = cv2.getTextSize(label, font, fs, th)
        bw, bh = w + 6, h + b + 4
        pos = _place(bw, bh, frame, taken, W, H)
        if pos is None:  # no room next to its frame: the number only, wherever it fits
            label = str(n)
            (w, h), b = cv2.getTextSize(label, font, fs, th)
            bw, bh = w + 6, h + b + 4
            pos = _place(bw, bh, frame, taken, W, H)
            if pos is None:
                continue
        _leader(vis, pos, frame, max(6, int(round(2.0 * s_mm))))
        cv2.rectangle(vis, pos[:2], pos[2:], (255, 255, 255), -1)
        cv2.rectangle(vis, pos[:2], pos[2:], RED, 1)
        cv2.putText(vis, label, (pos[0] + 3, pos[3] - b - 2), font, fs, RED, th, cv2.LINE_AA)
        taken.append(pos)
        lay.labels.append((n, label, pos))
    return vis, lay


def _leader(vis, label, frame, near_px: int) -> None:
    """A thin line from a label to its frame where the label could not sit beside it (farther than `near_px`)."""
    import cv2

    lx0, ly0, lx1, ly1 = label
    fx0, fy0, fx1, fy1 = frame
    # the frame's point nearest the label's centre, and the label's point nearest that
    cx, cy = (lx0 + lx1) / 2, (ly0 + ly1) / 2
    fx, fy = min(max(cx, fx0), fx1), min(max(cy, fy0), fy1)
    lx, ly = min(max(fx, lx0), lx1), min(max(fy, ly0), ly1)
    if np.hypot(fx - lx, fy - ly) > near_px:
        cv2.line(vis, (int(round(lx)), int(round(ly))), (int(round(fx)), int(round(fy))), RED, 1, cv2.LINE_AA)


def overlay_image(result: InspectionResult, max_side_px: int = 2400) -> np.ndarray:
    """The overlay (BGR): the rectified sheet, every dot, the findings framed and labelled."""
    return overlay_layout_image(result, max_side_px=max_side_px)[0]


def finding_crops(result: InspectionResult, findings: pd.DataFrame | None = None, max_n: int = MAX_CROPS,
                  margin_mm: float = 4.0, zoom_px: int = 320) -> dict:
    """JPEG bytes of a zoomed crop around each finding (full resolution of the rectified image), by number."""
    import cv2

    findings = result.findings if findings is None else findings
    out = {}
    if findings is None or findings.empty:
        return out
    f2r = _sheet_to_rect(result)
    if f2r is None:
        return out
    r = result.rectifier
    img = np.clip(result.rectified * 255, 0, 255).astype(np.uint8)
    H, W = img.shape
    pv = {}
    if len(result.dots):
        pv = dict(zip(result.dots["dot_id"].astype(int),
                      map(tuple, r.plane_to_rect_px(result.dot_plane.loc[result.dots["dot_id"]].to_numpy()))))
    for f in shown_findings(findings, max_n).itertuples():
        if not np.isfinite(f.x0_mm) and not np.isfinite(f.x_mm):
            continue
        if f.cause == "sheet_scale" or (f.cause in ("small_dot", "large_dot") and len(str(f.dot_ids).split()) > 1):
            ids = [int(i) for i in str(f.dot_ids).split()][:1]  # a sheet-wide finding: one example
            corners = np.array([pv[i] for i in ids if i in pv])
        elif np.isfinite(f.x0_mm):
            corners = f2r([[f.x0_mm, f.y0_mm], [f.x1_mm, f.y1_mm]])
        else:
            corners = f2r([[f.x_mm, f.y_mm]])
        if not len(corners):
            continue
        m = margin_mm * r.px_per_mm
        x0, y0 = np.maximum(corners.min(0) - m, 0).astype(int)
        x1, y1 = np.minimum(corners.max(0) + m, [W - 1, H - 1]).astype(int)
        # a long finding (a whole line) is cropped to its first 60 mm
        x1 = min(x1, x0 + int(60 * r.px_per_mm))
        if x1 - x0 < 4 or y1 - y0 < 4:
            continue
        crop = img[y0:y1, x0:x1]
        z = max(1.0, min(6.0, zoom_px / max(crop.shape)))
        big = cv2.resize(crop, None, fx=z, fy=z, interpolation=cv2.INTER_CUBIC)
        big = cv2.cvtColor(big, cv2.COLOR_GRAY2BGR)
        ids = [int(i) for i in str(f.dot_ids).split()] if isinstance(f.dot_ids, str) else []
        rad = max(3, int(0.9 * r.px_per_mm * z))
        for i in ids:
            if i in pv:
                x, y = (np.array(pv[i]) - [x0, y0] + 0.5) * z - 0.5
                cv2.circle(big, (int(round(x)), int(round(y))), rad, RED, 1, cv2.LINE_AA)
        if f.cause == "dot_missing":
            (x, y), = (f2r([[f.x_mm, f.y_mm]]) - [x0, y0] + 0.5) * z - 0.5
            for a0 in range(0, 360, 45):
                cv2.ellipse(big, (int(round(x)), int(round(y))), (rad, rad), 0, a0, a0 + 25, MAGENTA, 2, cv2.LINE_AA)
        bar = int(round(2 * r.px_per_mm * z))  # 2 mm
        cv2.line(big, (5, big.shape[0] - 6), (5 + bar, big.shape[0] - 6), (0, 0, 0), 2)
        cv2.putText(big, "2 mm", (8 + bar, big.shape[0] - 3), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (0, 0, 0), 1,
                    cv2.LINE_AA)
        ok, buf = cv2.imencode(".jpg", big, [cv2.IMWRITE_JPEG_QUALITY, 85])
        if ok:
            out[int(f.finding)] = buf.tobytes()
    return out


def write_result(result: InspectionResult, outdir: str | Path, overlay: bool = True, meta: dict | None = None) -> Path:
    """Write a sheet's dots.csv, measurements.csv, violations.csv, findings.csv, summary.json,
    the finding crops and overlay.png into `outdir`.

    Parameters
    ----------
    result : InspectionResult
    outdir : str or pathlib.Path
        The sheet's output folder (made if missing); every file is written to a temporary name
        and renamed (a batch also writes the folder under a temporary name, see
        :func:`~braillecheck.batch.run_batch`).
    overlay : bool
        Also write overlay.png.
    meta : dict, optional
        Input path, job, operator and the like: written into summary.json.

    Returns
    -------
    pathlib.Path
        `outdir`.
    """
    from .findings import find_findings

    outdir = Path(outdir)
    findings = result.findings
    if findings is None:
        findings, _ = find_findings(result.dots, result.measurements, result.violations, result.summary)
        result.findings = findings
        result.summary["counts"]["findings"] = int(len(findings))
    if (outdir / "crops").is_dir():  # an older result's crops would pass for this one's
        import shutil

        shutil.rmtree(outdir / "crops")
    # and an older result's summary for this one's files, were a file below not written (review 17: a rewrite that
    # failed left the old summary, 32 dots, beside the new measurements of 340)
    (outdir / "summary.json").unlink(missing_ok=True)
    # the files written and flushed to the disk in threads, the overlay's PNG encoded there beside the CSVs
    # (issue #17: 0.12 s of CPU that holds no GIL, deflated in bands on threads of their own: 0.07 s of wall
    # on two cores); the block ends with every file in place
    with written_together():
        if overlay:
            write_image(outdir / "overlay.png", overlay_image(result), banded=True)
        write_csv(outdir / "dots.csv", result.dots)
        write_csv(outdir / "measurements.csv", result.measurements)
        write_csv(outdir / "violations.csv", result.violations)
        write_csv(outdir / "findings.csv", findings)
        if overlay:
            for n, jpg in finding_crops(result, findings).items():
                write_bytes(outdir / "crops" / f"finding-{n:03d}.jpg", jpg)
        summary = dict(result.summary)
        if meta:
            own = ("input", "sheet_id", "input_path", "input_sha256")
            summary.update({k: v for k, v in meta.items() if k in own})
            extra = {k: v for k, v in meta.items() if k not in own and v is not None}
            if extra:
                summary["meta"] = extra
    # summary.json last, once every other file is in place: a folder with a summary holds a whole result (where
    # one file could not be written, the block raised above and no summary.json vouches for the others)
    write_text(outdir / "summary.json", json_text(summary) + "\n")
    return outdir

