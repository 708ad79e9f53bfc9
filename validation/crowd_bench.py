"""The crowd benchmark (also `cca-opt crowd-bench`).

Usage: python validation/crowd_bench.py [--quick|--full] [--workers N] [--json PATH].
"""

import sys

from cca_opt.cli import script

if __name__ == "__main__":
    sys.exit(script("crowd-bench"))
