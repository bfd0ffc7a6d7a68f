"""Robustness studies: Monte Carlo runs of the mismatched closed loop on dask.distributed, exact bounds, and
what can be certified for an interval of plant mass (:mod:`pvtol_sym.studies.robust`)."""
