"""Robustness campaigns: specs, chunked runs (local or Dask), Parquet results, analyses (docs/campaigns.md)."""
