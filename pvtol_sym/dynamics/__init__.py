"""Numeric models independent of :mod:`pvtol_sym.symbolic`: numpy and CasADi, and the control-law table.

The layer order is in docs/architecture.md.
"""
