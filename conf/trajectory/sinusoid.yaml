# x = x0 + v_x t, y = y0 + A sin(w t).
kind: sinusoid
x0: 1.0
y0: 2.0
v_x: 1.5
A: 1.0
w: 0.5
