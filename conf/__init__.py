"""Data of wmr_exp, shipped inside the package as wmr_exp.conf (pyproject.toml maps it)."""
