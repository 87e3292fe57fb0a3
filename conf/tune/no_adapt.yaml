# @package _global_
# Tune no_adapt with the protocol (conf/tune/protocol.yaml).
defaults:
  - protocol
  - override /controller: no_adapt
tune:
  fixed: [controller.inner.iota]   # no adaptation: the dead zone does nothing
