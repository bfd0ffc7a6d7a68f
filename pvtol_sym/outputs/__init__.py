"""Files: plot style, figures, region figures, reports, the stages of ``pvtol-sym all``.

The layer order is in docs/architecture.md.
"""
