"""A notebook session with ``Lab``, cell by cell (``# %%`` marks a cell for Jupyter/VS Code).

Needs a running server (``impb serve``) and its token:

    pip install 'impb-lab[notebook]'       # pandas, for DataFrames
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
print(summary[["algorithm", "learner.gamma", "learner.local_noise", "done", "global_mean"]])

# %% Curves in long format: pivot, group, plot as you like.
curves = lab.curves(experiment=exp.id)
final = curves[curves.space == "global"].groupby(["algorithm", "cell.learner.local_noise"])
print(final["error"].last())

# %% Runs filtered by any setting, sorted by their final global error.
best = lab.runs(experiment_id=exp.id, learner__gamma=1.5, sort="global_error")
print(best[["id", "algorithm", "seed", "global_error"]].head())

# %% One run's episode log as numpy arrays (the NPZ export's columns).
log = lab.episodes(int(best.iloc[0]["id"]))
print({k: v.shape for k, v in log.items()})

# %% More seeds for the whole grid: only the missing runs are queued.
added = exp.extend(seeds=[3, 4])
print(f"{len(added)} runs added")
