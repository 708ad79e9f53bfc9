"""``python -m cca_opt``: the ``cca-opt`` command line."""

import sys

from .cli import main

sys.exit(main())
