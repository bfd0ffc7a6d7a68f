"""The ``pvtol-sym`` command line."""

from pvtol_sym.cli.main import main

__all__ = ["main"]
