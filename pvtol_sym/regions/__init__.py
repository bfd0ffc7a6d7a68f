"""Certified regions: linear analysis and exact limit, SDP and SOS certificates, exact checks, sampling.

The layer order is in docs/architecture.md.
"""
