"""``python -m braillecheck`` and the ``braillecheck`` script: the command line (:func:`braillecheck.cli.run`).

The script's entry point is :func:`run` here, not in ``cli``: importing ``cli`` (typer, rich) takes a few tenths
of a second, more under load, and an interrupt during it printed a traceback instead of the one line every
other interrupt gets.
"""

import sys


def run() -> None:
    try:
        from .cli import run as cli_run
    except KeyboardInterrupt:
        if sys.stderr is not None:
            sys.stderr.write("braillecheck: interrupted\n")
        raise SystemExit(130) from None
    cli_run()


if __name__ == "__main__":
    run()
