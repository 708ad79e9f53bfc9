"""The benchmark (also `cca-opt bench`).

Usage: python validation/bench.py [--encounters N] [--repeats R] [--json PATH].
"""

import sys

from cca_opt.cli import script

if __name__ == "__main__":
    sys.exit(script("bench"))
