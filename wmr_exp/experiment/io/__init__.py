"""Input/output: writers for run artefacts (MCAP recordings, Foxglove layouts)."""
