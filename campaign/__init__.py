"""The campaign: sampling, chunks of samples, output tables, statistics and reports.

Built on ``scenario`` and ``core``; runs chunks on any runner that yields them (``workers`` is
the dask one), so nothing here imports dask.
"""
