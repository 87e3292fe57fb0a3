"""Core numerics of wmr_exp: model, controllers, simulation and metrics."""
