"""Report part: `agreement` (also `cca-opt validate agreement`).

Usage: python validation/agreement.py [--out DIR] [--full].
"""

import sys

from cca_opt.cli import script

if __name__ == "__main__":
    sys.exit(script("validate", "agreement"))
