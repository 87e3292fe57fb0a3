"""Presets shipped by packages with wmr_exp loops (see :mod:`.searchpath`)."""
