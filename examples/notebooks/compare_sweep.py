# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # A sweep in a notebook
#
# Load a sweep folder with `wmr_exp.load_sweep`, plot a comparison the report does not make,
# and open one run's time series. Kept as a jupytext "percent" script: open it in Jupyter
# (jupytext) or run it as plain Python. `WMR_SWEEP` names the sweep folder
# (default: the main job's, `outputs/sweeps/disturbance`, made by `make run`).

# %%
import os

import matplotlib

matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt

import wmr_exp

sweep = wmr_exp.load_sweep(os.environ.get("WMR_SWEEP", "outputs/sweeps/disturbance"))
sweep

# %% [markdown]
# ## One row a run
# `sweep.metrics` is `metrics.parquet` as the report reads it, with the controller and scenario
# labels it uses. Here: the median post-transient tracking error (m·s) of each controller in
# each scenario, over the runs that finished.

# %%
done = sweep.metrics[sweep.metrics["status"].isin(["ok", "lost"])]
table = done.pivot_table(index="scenario", columns="controller_label", values="iae_pos_post", aggfunc="median")
table = table.reindex(index=[s for s in sweep.scenarios if s in table.index],
                      columns=[c for c in sweep.controllers if c in table.columns])
table

# %% [markdown]
# ## A custom comparison
# Tracking error against control effort, one point a run: the trade-off behind the ranking.

# %%
fig, ax = plt.subplots(figsize=(5, 3.5))
for controller, runs in done.groupby("controller_label", sort=False):
    ax.scatter(runs["control_effort"], runs["iae_pos_post"], label=controller, s=18)
ax.set_xlabel("control effort (N²·m²·s)")
ax.set_ylabel("IAE of position, post-transient (m·s)")
ax.legend(fontsize=7)
fig.tight_layout()

# %% [markdown]
# ## One run's time series
# A run's folder is read only when asked: here the reference controller's first run.

# %%
run = sweep.runs(controller=sweep.reference)[0]
series = run.timeseries(["t", "x_e", "y_e", "theta_e"])
print(run.run_dir, run.status, run.config()["controller"]["name"])
fig, ax = plt.subplots(figsize=(5, 3))
for col in ("x_e", "y_e", "theta_e"):
    ax.plot(series["t"], series[col], label=col)
ax.set_xlabel("t (s)")
ax.set_ylabel("tracking error (m, rad)")
ax.legend(fontsize=7)
fig.tight_layout()
