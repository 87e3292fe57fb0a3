# @package _global_
# The controller presets of sweep.presets (conf/config.yaml), as they are.
sweep:
  controllers: ${sweep.presets}
