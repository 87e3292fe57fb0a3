# @package _global_
# Tune paper_proj with the protocol (conf/tune/protocol.yaml); xi_max tuned with the gains.
defaults:
  - protocol
  - override /controller: paper_proj
tune:
  fixed: []
