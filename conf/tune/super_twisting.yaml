# @package _global_
# Tune super_twisting with the protocol (conf/tune/protocol.yaml).
defaults:
  - protocol
  - override /controller: super_twisting
tune:
  fixed: []
