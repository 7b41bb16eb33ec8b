"""braillecheck: metrology-grade Braille print quality inspection.

The pipeline, one module per stage (data flows one way)::

    calibration  -> camera model + inspection plane      (calibration.py, camera.py)
    rectify      -> metric image of the inspection plane  (rectify.py)
    dots         -> dot centres and diameters in mm       (dots/)
    lattice      -> line / cell / dot number per dot      (lattice/)
    measure      -> pitches, diameters, deviations        (measure.py)
    check        -> tolerance violations                  (check.py)
    report       -> CSV, JSON, overlay, HTML              (output.py, report.py)

The Python API (``braillecheck.inspect_sheet``, ``braillecheck.calibrate``)
returns pandas DataFrames; the CLI (``cli.py``) is a thin layer over it.
"""

__version__ = "0.1.0"

from .errors import BrailleCheckError  # noqa: E402,F401


def __getattr__(name):  # lazy public API, keeps `import braillecheck` cheap
    if name in ("inspect_sheet", "InspectionResult"):
        from . import pipeline

        return getattr(pipeline, name)
    if name == "calibrate":
        from .calibration import calibrate

        return calibrate
    if name == "CameraModel":
        from .camera import CameraModel

        return CameraModel
    raise AttributeError(name)
