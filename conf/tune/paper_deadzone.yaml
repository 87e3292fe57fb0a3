# @package _global_
# Tune paper_deadzone with the protocol (conf/tune/protocol.yaml).
defaults:
  - protocol
  - override /controller: paper_deadzone
tune:
  fixed: []
