# @package _global_
# Tune kanayama_only with the protocol (conf/tune/protocol.yaml).
defaults:
  - protocol
  - override /controller: kanayama_only
tune:
  parts: [outer, inner]   # the Kanayama law is this preset's own outer loop: both are searched
