# (15) + ASMC (23) with the dead-zone adaptation (31)-(33).
defaults:
  - outer: paper
  - inner: asmc
  - _self_
name: paper_deadzone
inner:
  adaptation: deadzone
