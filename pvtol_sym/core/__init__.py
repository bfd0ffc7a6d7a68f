"""Foundation: errors, parameters, exact rational arithmetic, atomic file writing. Imports nothing of the package.

The layer order is in docs/architecture.md.
"""
