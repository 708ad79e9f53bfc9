"""Report part: `figures` (also `cca-opt validate figures`).

Usage: python validation/figures.py [--out DIR] [--full].
"""

import sys

from cca_opt.cli import script

if __name__ == "__main__":
    sys.exit(script("validate", "figures"))
