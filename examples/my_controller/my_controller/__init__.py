"""Controllers of my own for wmr_exp (a worked example, outside the wmr_exp package)."""
