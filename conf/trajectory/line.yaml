kind: line
v_r: 2.0
x0: 1.0
y0: 2.0
theta0: 1.0471975511965976
