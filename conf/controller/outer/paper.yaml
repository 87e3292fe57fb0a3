# Kinematic loop (15).
kind: paper
k1: 1.0   # 1/s
k2: 1.0   # rad/s
