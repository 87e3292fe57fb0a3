"""Hydra config source ``wmr-tuned://DIR``: the tuned presets in DIR as ``controller=tuned/NAME``."""
