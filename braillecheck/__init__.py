"""braillecheck: metrology-grade Braille print quality inspection.

The pipeline, one module per stage (data flows one way)::

    calibration  -> camera model + inspection plane      (calibration.py, camera.py)
    rectify      -> metric image of the inspection plane  (rectify.py)
    dots         -> dot centres and diameters in mm       (dots/)
    lattice      -> line / cell / dot number per dot      (lattice/)
    measure      -> pitches, diameters, deviations        (measure.py)
    check        -> tolerance violations                  (check.py)
    report       -> CSV, JSON, overlay, HTML              (output.py, report.py)

The Python API (names in ``__all__``) returns pandas DataFrames; the CLI (``cli.py``) is a thin
layer over it::

    import braillecheck as bc

    result = bc.inspect_sheet("page.png", dpi=200, standard="marburg-medium")
    result.dots            # one row per dot: line, cell, dot, x_mm, y_mm, diameter_mm, ...
    result.violations      # the measurements out of tolerance
"""

__version__ = "0.1.0"

from .errors import BrailleCheckError, InspectionFailed  # noqa: E402

#: public name -> module that defines it (imported on first use: ``import braillecheck`` stays cheap)
_API = {
    "Inspector": "pipeline", "inspect_sheet": "pipeline", "InspectionResult": "pipeline",
    "calibrate": "calibration", "CalibrationResult": "calibration",
    "CameraModel": "camera", "load_camera": "camera",
    "Profile": "standards", "load_profile": "standards",
    "DotOptions": "options", "InspectSettings": "options",
    "write_result": "output", "write_report": "report",
}

__all__ = ["BrailleCheckError", "CalibrationResult", "CameraModel", "DotOptions", "InspectSettings",
           "InspectionFailed", "InspectionResult", "Inspector", "Profile", "__version__", "calibrate",
           "inspect_sheet", "load_camera", "load_profile", "write_report", "write_result"]


def __getattr__(name):
    if name in _API:
        from importlib import import_module

        return getattr(import_module(f".{_API[name]}", __name__), name)
    raise AttributeError(f"module 'braillecheck' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
