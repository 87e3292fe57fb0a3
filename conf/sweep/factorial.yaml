# @package _global_
# Every outer loop x every inner loop (the ideal inner loop mu = mu_c as the lower bound), so
# that each loop's contribution is separated: the report shows the outer and inner main effects.
# Loops at their default gains; a few disturbances, 3 seeds.
defaults:
sweep:
  name: factorial
  report: true
controller:
  name: ${controller.outer.kind}+${controller.inner.kind}
hydra:
  mode: MULTIRUN
  sweep:
    dir: outputs/sweeps/${sweep.name}
  sweeper:
    params:
      controller/outer: ${wmr_loops:outer}   # every file of conf/controller/outer/
      controller/inner: ${wmr_loops:inner}   # every file of conf/controller/inner/ (ideal included)
      disturbance: none,step,random,param_mismatch
      seed: 0,1,2
