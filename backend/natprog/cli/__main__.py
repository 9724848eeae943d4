"""`python -m natprog.cli`, the same as the `natprog` console script."""

import sys

from natprog.cli import main

if __name__ == "__main__":
    sys.exit(main())
