# Section 5: b = 0.25 m, I = 2.5 kg m^2, m = 4 kg; r = 0.05 m (SPEC §1, the paper gives none).
# These are the controller's nominal values; disturbance parts change the plant's true ones.
m: 4.0
I: 2.5
b: 0.25
r: 0.05
q0: [1.0, 1.0, 0.5235987755982988]   # x, y (m), theta (rad) = (1, 1, pi/6)
mu0: [0.0, 0.0]                        # v (m/s), omega (rad/s)
