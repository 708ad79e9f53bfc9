"""The perception study (also `cca-opt perception`).

Usage: python validation/perception.py [--quick|--full] [--out DIR] [--workers N] [--json PATH].
"""

import sys

from cca_opt.cli import script

if __name__ == "__main__":
    sys.exit(script("perception"))
