"""Chunked, resumable, optionally distributed execution (Dask)."""
