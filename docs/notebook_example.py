"""A notebook session with ``Lab``, cell by cell (``# %%`` marks a cell for Jupyter/VS Code).

Needs a running server (``impb serve``) and its token:

    pip install -e '.[notebook]'           # from a checkout: pandas and matplotlib
    export IMPB_SERVER=http://127.0.0.1:8000 IMPB_TOKEN=$(cat data/token)
    python docs/notebook_example.py
"""

# %% Connect (url and token default to $IMPB_SERVER and $IMPB_TOKEN).
from worker import Lab

lab = Lab()

# %% Does gamma 1.2 or 1.5 work better, and with which noise? 2 x 3 cells x 2 algorithms x 3
# seeds. SAGG-RIAC reads both settings; RandomPolicy reads gamma only, so its cells that differ
# in noise alone are one run: 2 x 3 x 3 + 2 x 3 = 24 runs.
exp = lab.launch(
    "gamma and noise",
    ["SAGG-RIAC", "RandomPolicy"],
    seeds=3,
    settings={"iterations": 2000, "evaluation": {"every": 250, "analysis_goals": 0}},
    grid={"learner.gamma": [1.2, 1.5], "learner.local_noise": [0.02, 0.05, 0.1]},
    tags=["example"],
)
exp.wait(poll=10)

# %% The table by cell: final errors, mean and std over seeds, one row per (algorithm, cell).
summary = exp.summary()
print(summary[["algorithm", "learner.gamma", "learner.local_noise", "done", "error_global_mean"]])

# %% Curves in long format: pivot, group, plot as you like.
curves = lab.curves(experiment=exp.id)
final = curves[curves.space == "global"].groupby(["algorithm", "learner.local_noise"])
print(final["error"].last())
arm_tip = curves[curves.space_label == "arm tip"]  # a space by its label (or "Omega0")
arm_tip.pivot_table(index="iteration", columns="algorithm", values="error").plot(logx=True)

# %% Runs filtered by any setting, sorted by their final global error.
best = lab.runs(experiment_id=exp.id, learner__gamma=1.5, sort="global_error")
print(best[["id", "algorithm", "seed", "learner.local_noise", "error_global"]].head())
every = exp.runs(all_settings=True)  # every setting of each run, a column each
print(every[["id", "iterations", "learner.gamma", "world.reset_angles"]].head())

# %% One run's episode log as numpy arrays (the NPZ export's columns).
log = lab.episodes(int(best.iloc[0]["id"]))
print({k: v.shape for k, v in log.items()})
print(log["strategy_label"][:5], log["goal_space_label"][:5])  # the codes, labelled

# %% More seeds for the whole grid: only the missing runs are queued.
added = exp.extend(seeds=[3, 4])
print(f"{len(added)} runs added")
