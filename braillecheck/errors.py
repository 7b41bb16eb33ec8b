"""Errors a user can act on. The CLI prints them as one line and exits with 2."""


class BrailleCheckError(Exception):
    """A problem with the user's input (a file, an option, a setting).

    The message should name the file or option and the problem, in one line.
    """

    exit_code = 2


class InspectionFailed(BrailleCheckError):
    """The input was fine but the sheet cannot be inspected (e.g. blank sheet).

    This is a legitimate failing verdict, exit code 1.
    """

    exit_code = 1
