# The paper's kinematic loop (15) with my power-rate torque loop:
#   python -m wmr_exp hydra.searchpath=[pkg://my_controller.conf] controller=power_rate
defaults:
  - outer: paper
  - inner: power_rate
  - _self_
name: power_rate
