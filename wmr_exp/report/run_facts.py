"""Numbers the claims about the paper's Figs. 5 and 6 need from a drawn run's series."""

from __future__ import annotations

import math

import numpy as np

CHATTER_SAMPLES = 25     # moving-mean length that separates the chattering from the torque's slow part

def run_facts(run: Run, t_transient: float) -> dict[str, float]:
    """Numbers the claims about Figs. 5 and 6 need from a drawn run's series (cheap, vectorised).

    ``v_err_post``, ``omega_err_post``: max over t >= T_tr of |v_c - v| and |omega_c - omega| (m/s, rad/s),
    and ``v_err_t``, ``omega_err_t`` when (s);
    ``tau_env_first``, ``tau_env_last``: the chattering envelope, half the peak-to-peak of the
    torque about its moving mean over CHATTER_SAMPLES samples (N m, the larger wheel), in the
    first second after T_tr and in the last second drawn; ``xi_i_slope``: the least-squares
    slope of xi_i over the second half of what was drawn (until the divergence, for a run that
    diverged; the metric ``xi_i_rate`` is NaN for it).
    """
    s = run.series
    t = s["t"].to_numpy()
    w = t >= t[0] + t_transient
    out = {"t_end": float(t[-1]), "status": run.status}
    if not w.any():
        return out
    for key, err in (("v", (s["v_c"] - s["v"]).to_numpy()[w]), ("omega", (s["omega_c"] - s["omega"]).to_numpy()[w])):
        err = np.abs(err)
        if np.isfinite(err).any():
            i = int(np.nanargmax(err))
            out[f"{key}_err_post"], out[f"{key}_err_t"] = float(err[i]), float(t[w][i])
        else:
            out[f"{key}_err_post"] = out[f"{key}_err_t"] = math.nan
    tw = t[w]
    first = tw <= tw[0] + 1.0
    last = tw >= tw[-1] - 1.0
    env = [0.0, 0.0]
    kernel = np.ones(CHATTER_SAMPLES) / CHATTER_SAMPLES
    for c in ("tau_1", "tau_2"):
        y = s[c].to_numpy()[w]
        if y.size <= CHATTER_SAMPLES:
            continue
        hf = y - np.convolve(y, kernel, mode="same")   # the chattering about a 25 ms moving mean
        for i, sel in enumerate((first, last)):
            v = hf[sel][CHATTER_SAMPLES:-CHATTER_SAMPLES] if sel.sum() > 3 * CHATTER_SAMPLES else hf[sel]
            v = v[np.isfinite(v)]
            if v.size:
                env[i] = max(env[i], 0.5 * float(np.max(v) - np.min(v)))
    out["tau_env_first"], out["tau_env_last"] = env
    half = t >= t[0] + 0.5 * (t[-1] - t[0])    # xi_i's least-squares slope over the second half drawn
    for i in range(3):
        x = s[f"xi_{i}"].to_numpy()[half]
        ok = np.isfinite(x)
        out[f"xi_{i}_slope"] = (float(np.polyfit(t[half][ok], x[ok], 1)[0]) if ok.sum() > 2 and np.ptp(x[ok]) > 0
                                else 0.0 if ok.sum() > 2 else math.nan)
    return out
