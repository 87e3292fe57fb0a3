# @package _global_
# Tune paper_sigma with the protocol (conf/tune/protocol.yaml); sigma_a tuned with the gains.
defaults:
  - protocol
  - override /controller: paper_sigma
tune:
  fixed: []
