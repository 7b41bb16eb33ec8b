"""``python -m braillecheck``: the command line, as the ``braillecheck`` script runs it."""

from .cli import run

if __name__ == "__main__":
    run()
