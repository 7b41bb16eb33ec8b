"""The inspection pipeline as a Python API: image -> rectified -> dots -> lattice ->
measurements -> violations. Returns pandas DataFrames; nothing is written here."""

from __future__ import annotations

import platform
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from . import __version__
from .camera import CameraModel, load_camera
from .check import apply_profile, violations as select_violations
from .dots import DotOptions, detect_dots
from .errors import BrailleCheckError, InspectionFailed
from .fileio import read_gray
from .lattice import LatticePrior, fit_oriented
from .measure import KINDS, measure
from .rectify import Rectifier
from .standards import Profile, load_profile

CONTENT_KINDS = ("missing_dot", "extra_dot", "wrong_job")
DOT_COLUMNS = ["dot_id", "line", "cell", "dot", "x_mm", "y_mm", "x_px", "y_px", "diameter_mm", "deviation_mm"]


@dataclass
class InspectionResult:
    sheet: str
    dots: pd.DataFrame
    measurements: pd.DataFrame
    violations: pd.DataFrame
    summary: dict
    rectified: np.ndarray = field(repr=False, default=None)
    rectifier: Rectifier = field(repr=False, default=None)
    all_dots: pd.DataFrame = field(repr=False, default=None)  # every detection, plane mm, both sides
    dot_plane: pd.DataFrame = field(repr=False, default=None)  # plane mm of the inspected dots, by dot_id

    @property
    def passed(self) -> bool:
        return bool(self.summary["pass"])


class Inspector:
    """Holds what is shared between sheets (camera, rectification maps, profile)."""

    def __init__(self, *, calibration: str | Path | CameraModel | None = None, px_per_mm: float | None = None,
                 dpi: float | None = None, standard: str | Profile = "marburg-medium",
                 dot_options: DotOptions | None = None, side: str = "recto", rectified_px_per_mm: float | None = None,
                 expect: str | Path | None = None, page: int = 1, orientation: str = "auto"):
        given = sum(x is not None for x in (calibration, px_per_mm, dpi))
        if given == 0:
            raise BrailleCheckError("give the scale: --calibration camera.yaml, --dpi N or --px-per-mm N")
        if given > 1:
            raise BrailleCheckError("give only one of --calibration, --dpi and --px-per-mm")
        if dpi is not None:
            if not (dpi > 0):
                raise BrailleCheckError(f"--dpi {dpi}: must be positive")
            px_per_mm = dpi / 25.4
        if px_per_mm is not None and not (px_per_mm > 0 and np.isfinite(px_per_mm)):
            raise BrailleCheckError(f"--px-per-mm {px_per_mm}: must be positive")
        if side not in ("recto", "verso", "both"):
            raise BrailleCheckError(f"--side {side}: use recto, verso or both")
        self.camera = load_camera(calibration) if isinstance(calibration, (str, Path)) else calibration
        if self.camera is not None and not self.camera.has_plane:
            raise BrailleCheckError(f"{self.camera.source or 'calibration'}: has no inspection plane; calibrate with "
                                    "--reference REF.png, or inspect a scan with --dpi / --px-per-mm")
        self.px_per_mm = px_per_mm
        self.profile = standard if isinstance(standard, Profile) else load_profile(standard)
        self.dot_options = dot_options or DotOptions()
        self.dot_options.nominal_diameter_mm = self.profile.dot_diameter_mm.nominal
        self.side = side
        self.orientation = orientation
        self.expect_file = str(expect) if expect is not None else None
        self.expected = None
        if expect is not None:
            from .braille import load_pages

            pages = load_pages(expect)
            if not 1 <= page <= len(pages):
                raise BrailleCheckError(f"{expect}: --page {page} does not exist (the job has {len(pages)} page(s))")
            self.expected = pages[page - 1]
            self.page = page
        self.rectified_px_per_mm = rectified_px_per_mm
        self._rectifiers: dict = {}
        self.notes: list[str] = []

    def rectifier_for(self, width: int, height: int) -> tuple[Rectifier, str]:
        key = (width, height)
        if key in self._rectifiers:
            return self._rectifiers[key]
        note = ""
        if self.camera is None:
            r = Rectifier.for_scanner(width, height, self.px_per_mm)
        else:
            cam = self.camera
            W, H = cam.image_size
            if (width, height) != (W, H):
                fx, fy = width / W, height / H
                exact = abs(fx - fy) < 1e-9 and (abs(fx - round(fx)) < 1e-9 or abs(1 / fx - round(1 / fx)) < 1e-9)
                if not exact:
                    raise BrailleCheckError(f"image is {width}x{height} px but the calibration "
                                            f"{cam.source or ''} is for {W}x{H} px")
                cam = cam.scaled_to(width, height)
                note = f"image is {width}x{height} px, calibration {W}x{H} px: intrinsics scaled by {fx:g}"
            r = Rectifier.for_camera(cam, self.rectified_px_per_mm)
        self._rectifiers[key] = (r, note)
        return r, note

    def inspect(self, image, name: str | None = None) -> InspectionResult:
        t0 = time.perf_counter()
        timings = {}
        if isinstance(image, (str, Path)):
            name = name or Path(image).stem
            img = read_gray(image, "sheet image")
        else:
            img = np.asarray(image, dtype=np.float32)
            if img.max() > 1.5:
                img = img / 255.0
            name = name or "sheet"
        timings["read_s"] = time.perf_counter() - t0
        t = time.perf_counter()
        rectifier, note = self.rectifier_for(img.shape[1], img.shape[0])
        rect, valid = rectifier.rectify(img)
        timings["rectify_s"] = time.perf_counter() - t
        t = time.perf_counter()
        sides = ["recto", "verso"] if self.side == "both" else [self.side]
        found, info = detect_dots(rect, valid, rectifier.px_per_mm, self.dot_options, sides=sides)
        timings["dots_s"] = time.perf_counter() - t
        plane = rectifier.rect_px_to_plane(found[["x_rect_px", "y_rect_px"]].to_numpy())
        found["plane_x_mm"], found["plane_y_mm"] = plane[:, 0], plane[:, 1]
        t = time.perf_counter()
        parts, fits, orientation, absent = [], {}, {}, {}
        for side in sides:
            sel = found[found["side"] == side].copy()
            xy = sel[["plane_x_mm", "plane_y_mm"]].to_numpy()
            if side == "verso":
                xy = xy * [-1.0, 1.0]  # seen from the back: mirrored
            try:
                if len(sel) == 0:
                    raise InspectionFailed(f"no {side} dots found on the sheet")
                assign, fit, xy, turned_deg, how = fit_oriented(xy, self._prior(), self.orientation)
            except InspectionFailed as exc:
                if self.side != "both":
                    raise InspectionFailed(f"{name}: {exc}{self._why(info, found)}") from None
                # --side both on a sheet with one side only: that side's detections (stains, if
                # any) are kept, unassigned, and the other side is measured
                absent[side] = str(exc)
                orientation[side] = {"rotation_deg": None, "how": f"no {side} braille: {exc}"}
                sel = sel.reset_index(drop=True)
                sel[["line", "cell", "dot"]] = -1
                sel["deviation_mm"] = sel["x_mm"] = sel["y_mm"] = np.nan
                sel["side"] = side
                parts.append(sel)
                continue
            orientation[side] = {"rotation_deg": turned_deg, "how": how}
            sel = sel.reset_index(drop=True)
            for c in ("line", "cell", "dot", "deviation_mm"):
                sel[c] = assign[c].to_numpy()
            sheet_xy = fit.to_sheet(xy)
            sel["x_mm"], sel["y_mm"] = sheet_xy[:, 0], sheet_xy[:, 1]
            sel["side"] = side
            fits[side] = fit
            parts.append(sel)
        if len(absent) == len(sides):
            raise InspectionFailed(f"{name}: " + "; ".join(absent.values()) + self._why(info, found))
        dots = pd.concat(parts, ignore_index=True)
        dots = dots.sort_values(["side", "line", "cell", "dot"], kind="stable").reset_index(drop=True)
        dots["dot_id"] = np.arange(len(dots))
        px = rectifier.plane_to_input_px(dots[["plane_x_mm", "plane_y_mm"]].to_numpy())
        dots["x_px"], dots["y_px"] = px[:, 0], px[:, 1]
        timings["lattice_s"] = time.perf_counter() - t
        t = time.perf_counter()
        meas = []
        for side in sides:
            m = measure(dots[dots["side"] == side])
            if self.side == "both":
                m.insert(0, "side", side)
            meas.append(m)
        measurements = pd.concat(meas, ignore_index=True)
        measurements = apply_profile(measurements, self.profile)
        content = None
        if self.expected is not None:
            from .content import compare

            side = "recto" if self.side == "both" else self.side
            rows, content = compare(dots[dots["side"] == side], self.expected)
            content.update(expect=self.expect_file, page=self.page)
            if self.side == "both":
                rows.insert(0, "side", side)
            measurements = pd.concat([measurements, rows], ignore_index=True) if len(rows) else measurements
        viol = select_violations(measurements)
        timings["measure_s"] = time.perf_counter() - t
        timings["total_s"] = time.perf_counter() - t0
        out_cols = DOT_COLUMNS + (["side"] if self.side == "both" else [])
        summary = self._summary(name, dots, measurements, viol, fits, rectifier, info, timings, note)
        summary["orientation"] = orientation
        summary["notes"] += [f"no {side} braille: {why}" for side, why in absent.items()]
        summary["notes"] += info.get("warnings", [])
        if content is not None:
            summary["content"] = content
            summary["counts"]["wrong_cells"] = content["wrong_cells"]
        dot_plane = dots.set_index("dot_id")[["plane_x_mm", "plane_y_mm"]]
        return InspectionResult(name, dots[out_cols].copy(), measurements, viol, summary, rect, rectifier, found,
                                dot_plane)

    def _why(self, info: dict, found: pd.DataFrame) -> str:
        """'; ' and the likely cause of a sheet with no braille lattice and what to try, or ''."""
        from .dots.diagnose import explain_failure

        why = explain_failure(info, found[["plane_x_mm", "plane_y_mm"]].to_numpy(), self._prior().dot_pitch_mm)
        return f"; {why}" if why else ""

    def _prior(self) -> LatticePrior:
        p = self.profile
        return LatticePrior(nominal_cell_pitch_mm=p.cell_pitch_mm.nominal, nominal_line_pitch_mm=p.line_pitch_mm.nominal)

    def _summary(self, name, dots, meas, viol, fits, rectifier, info, timings, note):
        from importlib.metadata import PackageNotFoundError, version

        def _v(dist):
            try:
                return version(dist)
            except PackageNotFoundError:
                return None

        def stats(kind):
            v = meas.loc[meas["kind"] == kind, "value_mm"]
            if v.empty:
                return None
            return {"n": int(len(v)), "median_mm": float(v.median()), "mean_mm": float(v.mean()),
                    "std_mm": float(v.std(ddof=1)) if len(v) > 1 else 0.0,
                    "min_mm": float(v.min()), "max_mm": float(v.max())}

        by_kind = {k: int((viol["kind"] == k).sum()) for k in KINDS + CONTENT_KINDS}
        assigned = dots[dots["line"] >= 0]
        summary = {
            "sheet": name,
            "standard": self.profile.name,
            "standard_title": self.profile.title,
            "standard_sources": self.profile.sources,
            "standard_file": self.profile.path,
            "side": self.side,
            "pass": bool(len(viol) == 0),
            "counts": {
                "dots": int(len(dots)),
                "unassigned_dots": int((dots["line"] < 0).sum()),
                "cells": int(assigned.groupby(["side", "line", "cell"]).ngroups) if len(assigned) else 0,
                "lines": int(assigned.groupby(["side", "line"]).ngroups) if len(assigned) else 0,
                "measurements": int(len(meas)),
                "violations": int(len(viol)),
                "violations_by_kind": by_kind,
            },
            "lattice": {side: fit.as_dict() for side, fit in fits.items()},
            "measured": {k: stats(k) for k in KINDS},
            "px_per_mm": float(rectifier.px_per_mm),
            "mode": "camera" if rectifier.camera is not None else "scanner",
            "calibration": (self.camera.source if self.camera is not None else None),
            "calibration_rms_px": (self.camera.rms_px if self.camera is not None else None),
            "calibration_time": (self.camera.meta.get("calibration_time") if self.camera is not None else None),
            "detection": info,
            "notes": [note] if note else [],
            "timings_s": {k[:-2]: round(v, 4) for k, v in timings.items()},
            "versions": {"braillecheck": __version__, "python": platform.python_version(), "numpy": np.__version__,
                         "opencv": _v("opencv-python-headless"), "scipy": _v("scipy"),
                         "scikit-image": _v("scikit-image"), "pandas": pd.__version__},
        }
        return summary


def inspect_sheet(image, *, calibration=None, px_per_mm=None, dpi=None, standard="marburg-medium",
                  dot_options: DotOptions | None = None, side: str = "recto") -> InspectionResult:
    """Inspect one sheet. See Inspector for the options."""
    return Inspector(calibration=calibration, px_per_mm=px_per_mm, dpi=dpi, standard=standard,
                     dot_options=dot_options, side=side).inspect(image)
