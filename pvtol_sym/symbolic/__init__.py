"""The symbolic model (SymPy), the derivation, the paper's printed equations and their comparison.

The layer order is in docs/architecture.md.
"""
