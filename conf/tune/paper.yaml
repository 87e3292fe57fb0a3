# @package _global_
# Tune paper with the protocol (conf/tune/protocol.yaml).
defaults:
  - protocol
  - override /controller: paper
tune:
  fixed: [controller.inner.iota]   # the dead zone is paper_deadzone's
