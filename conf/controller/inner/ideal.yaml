# mu = mu_c exactly: the kinematic model alone (outer-loop studies).
kind: ideal
