"""``python -m sph``: the same command line as the ``sph`` script (:func:`sph.cli.main`)."""

import sys

from sph.cli import main

if __name__ == "__main__":
    sys.exit(main())
