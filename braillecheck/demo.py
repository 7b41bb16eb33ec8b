"""`braillecheck demo`: calibrate the bundled camera, inspect the sample sheets, write the report."""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def bundled_paths():
    cal = REPO / "calibration"
    samples = REPO / "sample_data"
    views = cal / "views"
    ref = next(iter(sorted(cal.glob("reference.*"))), None)
    sheets = sorted(p for p in samples.glob("*") if p.suffix.lower() in (".png", ".jpg", ".jpeg"))
    if views.is_dir() and ref is not None and sheets:
        return views, ref, sheets
    return None


def run_demo(outdir: Path, progress=None, echo=print, err=None) -> int:
    from .batch import run_batch
    from .calibration import calibrate
    from .options import DotOptions, InspectSettings

    outdir = Path(outdir)
    try:  # before the long work: a folder that cannot be made fails at once
        outdir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        from .errors import BrailleCheckError

        raise BrailleCheckError(f"{outdir}: cannot create output folder ({exc.strerror})") from None
    found = bundled_paths()
    if found is None:
        echo("bundled calibration/ and sample_data/ not found next to the package (installed without the "
             "repository?); rendering a synthetic set with `synth` instead")
        from . import synth as S

        gen = outdir / "generated"
        S.generate(gen, seed=7, n_views=12, sheets=[
            ("sheet-clean", S.SheetSpec(pages_text=S.DEFAULT_TEXT)),
            ("sheet-defects", S.SheetSpec(pages_text=S.DEFAULT_TEXT, defects=[
                S.parse_defect(k) for k in ("displaced_dot", "shifted_line", "shifted_cells", "undersized_dot")])),
        ])
        found = (gen / "views", gen / "reference.png", [gen / "sheet-clean.png", gen / "sheet-defects.png"])
    views, ref, sheets = found
    meta = _board_of(views.parent)
    echo(f"1/3 calibrating from {views} (board {meta[0]}x{meta[1]}, {meta[2]} mm squares), reference {ref.name}")
    result = calibrate([views], (meta[0], meta[1]), meta[2], reference=ref)
    cam_path = outdir / "camera.yaml"
    result.camera.save(cam_path)
    s = result.summary()
    echo(f"    RMS {s['rms_px']:.3f} px from {s['views_used']} views; "
         f"plane tilt {result.reference['tilt_deg']:.2f} deg, "
         f"{result.reference['px_per_mm_centre']:.2f} px/mm -> {cam_path}")
    # the sample sheets were photographed lit from the top (sample_data/truth.json), as a user
    # of a fixed rig knows their light: one kind of dot alone does not tell the light's sign
    echo(f"2/3 inspecting {len(sheets)} sample sheets against marburg-medium (lit from the top: --light top)")
    report = outdir / "qa-report.html"
    settings = InspectSettings(calibration=str(cam_path), standard="marburg-medium",
                               dot_options=DotOptions(light="top"))
    code = run_batch(sheets, settings, outdir, report=report, progress=progress,
                     echo=lambda m: None if m.startswith("report:") else echo("    " + m), err=err)
    echo(f"3/3 report: {report}")
    echo(f"demo done: open {report}; each sheet's measurements and violations are CSV files in "
         f"{outdir}/<sheet>/ (the defective sample is meant to fail)")
    return 0 if code in (0, 1) else code


def _board_of(folder: Path):
    """Board geometry from calibration/board.txt ('9x6 12.0'), else the synth default."""
    f = folder / "board.txt"
    if f.exists():
        parts = f.read_text().split()
        from .calibration import parse_board

        cols, rows = parse_board(parts[0])
        return cols, rows, float(parts[1])
    return 9, 6, 12.0
