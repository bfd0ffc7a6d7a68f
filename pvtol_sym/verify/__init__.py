"""Verdicts on the paper: the claim record, replays, the paper's regions, Section 4, all claims.

The layer order is in docs/architecture.md.
"""
