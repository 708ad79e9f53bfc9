"""Report part: `closed-loop` (also `cca-opt validate closed-loop`).

Usage: python validation/closed_loop.py [--out DIR] [--full].
"""

import sys

from cca_opt.cli import script

if __name__ == "__main__":
    sys.exit(script("validate", "closed-loop"))
