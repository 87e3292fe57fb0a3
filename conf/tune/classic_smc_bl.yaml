# @package _global_
# Tune classic_smc_bl (boundary layer phi tuned too) with the protocol (conf/tune/protocol.yaml).
defaults:
  - protocol
  - override /controller: classic_smc_bl
tune:
  fixed: []
