"""Dask execution of campaign chunks (only this package imports dask)."""
