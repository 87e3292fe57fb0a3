# @package _global_
# Tune paper_bl (the layer width phi_b tuned too) with the protocol (conf/tune/protocol.yaml).
defaults:
  - protocol
  - override /controller: paper_bl
tune:
  fixed: [controller.inner.iota]   # plain adaptation (22): the dead zone is another preset's
