# @package _global_
# Tune kanayama_only with the protocol (conf/tune/protocol.yaml).
defaults:
  - protocol
  - override /controller: kanayama_only
tune:
  fixed: []
