# x = x0 + A sin(w t), y = y0 + (B/2) sin(2 w t).
kind: figure_eight
A: 3.0
B: 3.0
w: 0.4
x0: 1.0
y0: 2.0
