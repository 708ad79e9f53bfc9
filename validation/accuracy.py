"""Report part: `accuracy` (also `cca-opt validate accuracy`).

Usage: python validation/accuracy.py [--out DIR] [--full].
"""

import sys

from cca_opt.cli import script

if __name__ == "__main__":
    sys.exit(script("validate", "accuracy"))
