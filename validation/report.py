"""The whole validation report (also `cca-opt report`).

Usage: python validation/report.py [--out DIR] [--quick|--full].
"""

import sys

from cca_opt.cli import script

if __name__ == "__main__":
    sys.exit(script("report"))
