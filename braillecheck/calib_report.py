"""Calibration report: per-view errors, corner coverage, distortion field, worst views."""

from __future__ import annotations

import html
import sys
from pathlib import Path

import numpy as np

from .errors import BrailleCheckError
from .fileio import write_bytes, write_text
from .geometry import board_object_points
from .plots import data_uri, figure, png_bytes


def calibration_plots(result) -> dict[str, bytes]:
    import cv2

    cam = result.camera
    W, H = cam.image_size
    used = [v for v in result.views if v.used]
    plots = {}
    fig, ax = figure(6, 2.8)
    ax.bar(range(len(used)), [v.rms_px for v in used], color="tab:blue")
    ax.axhline(cam.rms_px, color="k", lw=0.8, label=f"overall RMS {cam.rms_px:.3f} px")
    ax.set_xticks(range(len(used)))
    ax.set_xticklabels([Path(v.path).name for v in used], rotation=70, fontsize=6)
    ax.set_ylabel("RMS (px)", fontsize=8)
    ax.legend(fontsize=7)
    plots["per_view_errors.png"] = png_bytes(fig)
    fig, ax = figure(4.5, 3.4)
    im = ax.imshow(result.coverage, cmap="Blues", extent=(0, W, H, 0))
    for v in used:
        ax.plot(v.corners_px[:, 0], v.corners_px[:, 1], ".", ms=1, color="tab:orange")
    fig.colorbar(im, ax=ax, label="corners per cell")
    ax.set_title("corner coverage (10 x 10 grid of the frame)", fontsize=9)
    plots["coverage.png"] = png_bytes(fig)
    # distortion field: where the lens moves an ideal point, in px
    gx, gy = np.meshgrid(np.linspace(0, W - 1, 24), np.linspace(0, H - 1, 18))
    pts = np.stack([gx.ravel(), gy.ravel()], 1)
    und = cam.undistort_normalized(pts)
    K = cam.camera_matrix
    ideal = np.stack([und[:, 0] * K[0, 0] + K[0, 2], und[:, 1] * K[1, 1] + K[1, 2]], 1)
    d = pts - ideal
    fig, ax = figure(5.5, 4.0)
    mag = np.hypot(d[:, 0], d[:, 1]).reshape(gx.shape)
    c = ax.contourf(gx, gy, mag, levels=20, cmap="magma")
    ax.quiver(ideal[:, 0], ideal[:, 1], d[:, 0], d[:, 1], angles="xy", scale_units="xy", scale=1, color="w",
              width=0.002)
    ax.set_xlim(0, W)
    ax.set_ylim(H, 0)
    fig.colorbar(c, ax=ax, label="distortion (px)")
    ax.set_title("lens distortion field", fontsize=9)
    plots["distortion.png"] = png_bytes(fig)
    worst = sorted(used, key=lambda v: -v.rms_px)[:2]
    obj = board_object_points(*result.pattern, result.square_mm)
    for i, v in enumerate(worst):
        ok, rv, tv = cv2.solvePnP(obj, v.corners_px.reshape(-1, 1, 2), K, cam.dist_coeffs)
        proj, _ = cv2.projectPoints(obj, rv, tv, K, cam.dist_coeffs)
        proj = proj.reshape(-1, 2)
        fig, ax = figure(5, 3.8)
        e = (v.corners_px - proj) * 50
        ax.plot(v.corners_px[:, 0], v.corners_px[:, 1], "+", color="tab:blue", label="detected")
        ax.quiver(proj[:, 0], proj[:, 1], e[:, 0], e[:, 1], angles="xy", scale_units="xy", scale=1, color="tab:red",
                  width=0.003, label="residual x50")
        ax.set_xlim(0, W)
        ax.set_ylim(H, 0)
        ax.set_title(f"{Path(v.path).name}: RMS {v.rms_px:.3f} px", fontsize=9)
        ax.legend(fontsize=7)
        plots[f"worst_view_{i + 1}.png"] = png_bytes(fig)
    return plots


def no_plane_note(output) -> str:
    """What a calibration without a reference view lacks, and what to do (stderr and the report say it)."""
    return (f"no --reference view: {output} holds the lens only, no inspection plane, and inspect needs one: "
            f"calibrate with --reference REF.jpg (the board lying where the sheets lie), or add the plane later "
            f"with --intrinsics {output} --reference REF.jpg")


def write_calibration_report(result, html_path=None, plots_dir=None, output="the calibration file") -> None:
    plots = calibration_plots(result)
    if plots_dir:
        for name, data in plots.items():
            write_bytes(Path(plots_dir) / name, data)
    if html_path:
        s = result.summary()
        rows = "".join(f"<tr><td>{'ok' if ok else 'FAIL'}</td><td>{html.escape(d)}</td></tr>"
                       for _, ok, d in result.verdict)
        rej = "".join(f"<li>{html.escape(k)}: {html.escape(v)}</li>"
                      for k, v in s["rejected"].items()) or "<li>none</li>"
        warn = "".join(f"<li>{html.escape(w)}</li>" for w in s["warnings"]) or "<li>none</li>"
        ref = ""
        if result.reference:
            r = result.reference
            ref = (f"<h2>Inspection plane</h2><p>tilt {r['tilt_deg']:.3f} deg to the optical axis, "
                   f"{r['px_per_mm_centre']:.4f} px/mm at the image centre, distance {r['distance_mm']:.1f} mm, "
                   f"reference RMS {r['rms_px']:.3f} px</p>")
        else:  # (a new user: the report showed every check ok, and inspect then refused the file)
            ref = f"<h2>Inspection plane</h2><p><b>None.</b> {html.escape(no_plane_note(output))}.</p>"
        imgs = "".join(f"<h3>{html.escape(n)}</h3><img alt='{html.escape(n)}' src='{data_uri(b)}'>"
                       for n, b in plots.items())
        page = (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>Calibration report</title>"
                f"<style>body{{font-family:sans-serif;margin:2em}}td{{padding:2px 8px}}img{{max-width:100%}}</style>"
                f"</head><body><h1>Calibration report</h1><p>RMS {s['rms_px']:.4f} px from {s['views_used']} of "
                f"{s['views_total']} views; fx {s['fx_px']:.3f}, fy {s['fy_px']:.3f}, cx {s['cx_px']:.3f}, "
                f"cy {s['cy_px']:.3f} px; distortion {', '.join(f'{v:.5f}' for v in s['distortion'])}</p>"
                f"<table>{rows}</table><h2>Views not used</h2><ul>{rej}</ul><h2>Warnings</h2><ul>{warn}</ul>{ref}"
                f"{imgs}</body></html>")
        write_text(html_path, page)


def check_plane_only_options(views, reference, radial, no_tangential, fix_aspect, rational, report, plots) -> None:
    """`calibrate --intrinsics`: the options that make no sense without views are errors."""
    if views:
        raise BrailleCheckError("give either calibration views or --intrinsics FILE (the plane only), not both")
    if reference is None:
        raise BrailleCheckError("--intrinsics needs --reference REF.jpg: a view of the board lying where the sheets "
                                "will lie")
    given = [name for name, v in (("--radial", radial is not None), ("--no-tangential", no_tangential),
                                  ("--fix-aspect", fix_aspect), ("--rational", rational),
                                  ("--report", report is not None), ("--plots", plots is not None)) if v]
    if given:
        raise BrailleCheckError(f"{', '.join(given)}: only with calibration views (--intrinsics keeps the lens model "
                                "as it is)")


def run_plane_only(intrinsics, reference, pattern, square_mm, plane_offset_mm, output, echo) -> int:
    """Compute the plane for existing intrinsics, write the camera YAML; returns the exit code."""
    from .calibration import plane_only

    camera, r = plane_only(intrinsics, reference, pattern, square_mm, plane_offset_mm)
    camera.save(output)
    echo(f"intrinsics from {intrinsics} (fx {camera.camera_matrix[0, 0]:.2f} fy {camera.camera_matrix[1, 1]:.2f} px)"
         + ("; its previous plane was replaced" if r["replaced_plane"] else ""))
    echo(f"inspection plane: tilt {r['tilt_deg']:.2f} deg to the optical axis, {r['px_per_mm_centre']:.3f} px/mm at "
         f"the image centre (reference RMS {r['rms_px']:.3f} px), sheet {plane_offset_mm:+.2f} mm above the board")
    if r["rms_px"] > 1.0:
        sys.stderr.write(f"  warning: the reference view's RMS is {r['rms_px']:.2f} px: are these the intrinsics of "
                         "this camera, at this resolution and focus?\n")
    if not r["intrinsics_covariance"]:
        sys.stderr.write("  note: the intrinsics carry no covariance: measurement uncertainties include the plane's "
                         "but not the lens model's\n")
    echo(f"wrote {output}")
    return 0
