# No disturbance, nominal plant.
