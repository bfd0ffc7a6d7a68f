"""Simulation: references, the closed loop (adaptive and batch RK4), tracking studies.

The layer order is in docs/architecture.md.
"""
