"""wmr_exp's Hydra launchers (see :mod:`.launcher`)."""
