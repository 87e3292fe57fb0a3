"""Sweeps: progress, skip-if-done, aggregation into metrics.parquet (Hydra does the launching)."""
