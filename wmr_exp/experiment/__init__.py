"""The experiment layer: configs (schemas, Hydra composition), running and writing one run,
its identity and provenance, the run files (parquet, MCAP), sweeps (planning, progress,
aggregation into metrics.parquet). It calls the core and never the products."""
