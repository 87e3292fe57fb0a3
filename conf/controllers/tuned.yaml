# @package _global_
# Each preset of sweep.presets beside its tuned version (controller=tuned/NAME, written by
# python -m wmr_exp +tune=NAME or +tune=all), evaluated on the sweep's (held-out) seeds.
sweep:
  controllers: ${wmr_with_tuned:${sweep.presets}}
