"""The scenario: its schema, validation and the one place where it becomes the engine's arrays.

Imports the engine (``core``) and nothing above it: no campaign, no dask, no HTTP.
"""
