"""Data of wmr_exp, shipped inside the package as wmr_exp.pipelines (pyproject.toml maps it)."""
