"""The engines' output layout: one row of ``out`` per time-series column (SPEC §7).

``COLUMNS`` is the order; the constants (``X``, ``TAU_1``, ``S_1``, ...) are the row
indices, module-level ints that Numba folds into the compiled engines. ``LOOP_COLUMNS``
are the controller internals a loop may declare it fills, each with the value a loop that
does not fill it leaves there: NaN (no sliding variable, no d_hat) or 0 (no estimate xi_hat).
"""

from math import nan

COLUMNS = ("t", "x", "y", "theta", "x_ref", "y_ref", "theta_ref", "x_e", "y_e", "theta_e",
           "v", "omega", "v_c", "omega_c", "dv_c", "domega_c", "tau_1", "tau_2",
           "s_1", "s_2", "xi_0", "xi_1", "xi_2", "d_hat", "d_1", "d_2")
(T, X, Y, THETA, X_REF, Y_REF, THETA_REF, X_E, Y_E, THETA_E,
 V, OMEGA, V_C, OMEGA_C, DV_C, DOMEGA_C, TAU_1, TAU_2,
 S_1, S_2, XI_0, XI_1, XI_2, D_HAT, D_1, D_2) = range(len(COLUMNS))
assert all(globals()[name.upper()] == i for i, name in enumerate(COLUMNS))

LOOP_COLUMNS = {"s_1": nan, "s_2": nan, "xi_0": 0.0, "xi_1": 0.0, "xi_2": 0.0, "d_hat": nan}
TORQUE_COLUMNS = ("tau_1", "tau_2")  # NaN under the ideal inner loop (no torque)
