"""Errors a user can act on. The CLI prints them as one line and exits with 2."""

from __future__ import annotations


class BrailleCheckError(Exception):
    """A problem with the user's input (a file, an option, a setting).

    The message should name the file or parameter and the problem, in one line. A problem with a
    parameter names it as the library spells it (``light='sideways': ...``) and keeps it in
    `param`; the CLI translates parameter names into its own flags.
    """

    exit_code = 2

    def __init__(self, message: str = "", *, param: str | None = None):
        super().__init__(message)
        self.param = param


class InspectionFailed(BrailleCheckError):
    """The input was fine but the sheet cannot be inspected (e.g. blank sheet).

    This is a legitimate failing verdict, exit code 1.
    """

    exit_code = 1


def no_plane_error(source: str | None) -> BrailleCheckError:
    """The error for a calibration without an inspection plane (`source`: its file, if known)."""
    return BrailleCheckError(f"{source or 'calibration'}: has no inspection plane; calibrate with reference=REF.png, "
                             "or inspect a scan with dpi=N or px_per_mm=N", param="calibration")
