"""Dispatch to the selected outer (kinematic) loop inside the compiled engines."""

from ..jit import scalar
from .kanayama import kanayama_outer
from .paper_kinematic import paper_outer

OUTER_PAPER, OUTER_KANAYAMA = 0, 1


@scalar
def outer_loop(kind, op, x_e, y_e, th_e, v, w, ref, j):
    """(v_c, omega_c, v_c', omega_c') of outer loop ``kind`` with gains ``op`` at reference row j.

    ref rows are (x_r, y_r, theta_r, v_r, v_r', v_r'', omega_r, omega_r').
    """
    v_r, dv_r, ddv_r, w_r, dw_r = ref[j, 3], ref[j, 4], ref[j, 5], ref[j, 6], ref[j, 7]
    if kind == OUTER_PAPER:
        return paper_outer(x_e, y_e, th_e, v, w, v_r, dv_r, ddv_r, w_r, dw_r, op[0], op[1])
    return kanayama_outer(x_e, y_e, th_e, v, w, v_r, dv_r, w_r, dw_r, op[0], op[1], op[2])
