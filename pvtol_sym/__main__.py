"""``python -m pvtol_sym`` = the ``pvtol-sym`` command."""

import sys

from pvtol_sym.cli import main

sys.exit(main())
