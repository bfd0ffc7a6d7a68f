"""``python -m pvtol_sym`` = the ``pvtol-sym`` command."""

import sys

from pvtol_sym.cli.main import main

sys.exit(main())
