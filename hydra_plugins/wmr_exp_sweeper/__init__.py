"""wmr_exp's Hydra sweeper plugin (see :mod:`.sweeper`)."""
