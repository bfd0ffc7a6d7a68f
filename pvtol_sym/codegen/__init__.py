"""The embeddable C controller library (CasADi kernels behind a small C API) and its benchmark.

The layer order is in docs/architecture.md.
"""
