# Kanayama 1991 kinematics + a plain velocity loop with no robust term.
defaults:
  - outer: kanayama
  - inner: velocity
  - _self_
name: kanayama_only
