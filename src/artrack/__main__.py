"""``python -m artrack``: the command line, as the ``artrack`` script."""

from .cli.app import run

if __name__ == "__main__":  # pragma: no cover
    run()
