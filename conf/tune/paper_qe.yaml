# @package _global_
# Tune paper_qe with the protocol (conf/tune/protocol.yaml).
defaults:
  - protocol
  - override /controller: paper_qe
tune:
  fixed: [controller.inner.iota]   # plain adaptation (22): the dead zone is another preset's
