# The paper's circle: q_r(0) = (1, 2, pi/3), v_r = 2 m/s, omega_r = 1 rad/s.
kind: circle
v_r: 2.0
omega_r: 1.0
x0: 1.0
y0: 2.0
theta0: 1.0471975511965976
