"""The vectorised CFE physics core: numpy (and its numba kernel), batch-first arrays.

Knows nothing of scenarios as documents, files, dask or HTTP.
"""

__version__ = "0.1.0"
