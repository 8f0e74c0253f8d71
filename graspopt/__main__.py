"""``python -m graspopt``: the same command line as the ``graspopt`` script."""

import sys

from .cli import main

if __name__ == "__main__":  # pragma: no cover - exercised through a subprocess in the tests
    sys.exit(main())
