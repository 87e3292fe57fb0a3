"""Data of wmr_exp, shipped inside the package as wmr_exp.report_templates (pyproject.toml maps it)."""
