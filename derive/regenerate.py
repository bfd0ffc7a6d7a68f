"""Regenerate everything under generated/ (the same as ``pvtol-sym all``; arguments are passed through)."""

from __future__ import annotations

import sys

from pvtol_sym.cli.main import main

if __name__ == "__main__":
    sys.exit(main(["all", *sys.argv[1:]]))
