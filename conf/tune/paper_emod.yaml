# @package _global_
# Tune paper_emod with the protocol (conf/tune/protocol.yaml); sigma_e tuned with the gains.
defaults:
  - protocol
  - override /controller: paper_emod
tune:
  fixed: []
