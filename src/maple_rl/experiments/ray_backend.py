"""The Ray Tune sweep backend: each run is one trial (ray is the optional extra `maple-rl[ray]`)."""

from __future__ import annotations

import os
from pathlib import Path

from maple_rl.errors import UserError
from maple_rl.experiments.manifest import RunEntry, read_manifest, set_state
from maple_rl.experiments.runner import RunFn, execute_run


def run_with_ray(runs: list[RunEntry], sweep_dir: Path, preset: str, run_fn: RunFn, workers: int) -> None:
    """Run `runs` as Ray Tune trials, at most `workers` at a time, one CPU each."""
    try:
        from ray import tune
    except ImportError:
        raise UserError("the ray backend needs Ray Tune: install with pip install maple-rl[ray]") from None
    if not runs:
        return
    by_name = {run.name: run for run in runs}
    # Tune starts each trial inside its own trial directory; relative paths in the overrides
    # (e.g. prior.file=priors/stack.yaml) mean the sweep command's directory, as with the local backend.
    cwd = os.getcwd()

    def trial(config: dict) -> None:
        os.chdir(cwd)
        # The trial records its own state in the manifest (file-locked), as local workers do.
        state = execute_run(sweep_dir, by_name[config["run"]], preset, run_fn)
        # Not "done": Tune reserves that key (true stops the trial), so it would not keep the outcome.
        tune.report({"run_state": state})

    tuner = tune.Tuner(
        tune.with_resources(trial, {"cpu": 1}),
        param_space={"run": tune.grid_search(list(by_name))},
        tune_config=tune.TuneConfig(max_concurrent_trials=workers),
        run_config=tune.RunConfig(storage_path=str(sweep_dir / "ray"), name="trials"),
    )
    results = tuner.fit()
    # A trial that died outside execute_run (e.g. it could not unpickle run_fn) never recorded its end.
    first_error = next((str(error).strip().splitlines()[-1] for error in results.errors), "no error reported")
    states = read_manifest(sweep_dir).by_name()
    for name in by_name:
        if states[name].state in ("pending", "running"):
            set_state(
                sweep_dir,
                name,
                "failed",
                error=f"ray trial did not finish ({first_error}); see {sweep_dir}/ray",
            )
