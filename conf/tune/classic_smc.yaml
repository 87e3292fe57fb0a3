# @package _global_
# Tune classic_smc with the protocol (conf/tune/protocol.yaml).
defaults:
  - protocol
  - override /controller: classic_smc
tune:
  fixed: [controller.inner.phi]   # sign switching: a boundary layer is another controller
