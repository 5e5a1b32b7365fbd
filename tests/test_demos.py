"""`maple-rl demos`: scripted-plan demonstrations in robomimic's HDF5 layout, at both levels."""

import json

import h5py
import numpy as np
import pytest

import maple_rl
from maple_rl.cli.main import main
from maple_rl.experiments.demos import record_demos, replay_low_level
from maple_rl.sim.registry import reference_sequence
from maple_rl.sim.wrappers import FlatActionWrapper

ROW_KEYS = ("actions", "rewards", "dones", "states")


@pytest.fixture(scope="module")
def lift_demos(tmp_path_factory):
    """Two Lift demos at each level, written through the CLI."""
    folder = tmp_path_factory.mktemp("demos")
    paths = {level: folder / f"lift_{level}.hdf5" for level in ("primitive", "low")}
    for level, path in paths.items():
        assert main(["demos", "lift", "--episodes", "2", "--level", level, "--out", str(path)]) == 0
    return paths


def check_layout(path):
    """robomimic's layout: every row dataset and obs key as long as num_samples, total their sum."""
    with h5py.File(path) as file:
        data = file["data"]
        demos = [data[name] for name in sorted(data)]
        assert sorted(data) == ["demo_0", "demo_1"]
        assert data.attrs["total"] == sum(demo.attrs["num_samples"] for demo in demos)
        env_args = json.loads(data.attrs["env_args"])
        assert env_args["env_name"] == "MapleLift" and env_args["type"] == 1
        for demo in demos:
            rows = demo.attrs["num_samples"]
            assert all(len(demo[key]) == rows for key in ROW_KEYS)
            assert set(demo["obs"]) == set(demo["next_obs"]) >= {"robot0_eef_pos", "object"}
            assert all(len(demo["obs"][key]) == rows for key in demo["obs"])
            assert demo["dones"][-1] == 1 and not demo["dones"][:-1].any()
        arrays = [{key: demo[key][()] for key in ROW_KEYS} | dict(demo.attrs) for demo in demos]
        return env_args, arrays


def test_low_level_demos_replay_through_robosuites_env_step_to_the_stored_states(lift_demos):
    _, demos = check_layout(lift_demos["low"])
    env = maple_rl.make("lift", sim_path="robosuite")
    try:
        for demo in demos:
            assert demo["actions"].shape[1] == 7  # position, axis-angle, gripper
            replayed = replay_low_level(env, demo["seed"], demo["states"][0], demo["actions"])
            np.testing.assert_allclose(replayed[:-1], demo["states"][1:], rtol=0, atol=1e-8)
            assert env.task.success(env.sim_env)  # the last action's state solves the task again
    finally:
        env.close()


def test_pick_place_replay_stays_on_the_stored_states_through_the_grasp(tmp_path):
    # Grasping the can is where rounded goals (float32 actions) once tipped the replay off by 5 cm.
    out = tmp_path / "pick_place.hdf5"
    assert record_demos("pick_place", 1, out, level="low")["demos"] == 1
    env = maple_rl.make("pick_place", sim_path="robosuite")
    try:
        with h5py.File(out) as file:
            demo = file["data/demo_0"]
            states, actions, seed = demo["states"][()], demo["actions"][()], int(demo.attrs["seed"])
        assert actions.dtype == np.float64
        replayed = replay_low_level(env, seed, states[0], actions)
        np.testing.assert_allclose(replayed[:-1], states[1:], rtol=0, atol=1e-8)
        assert env.task.success(env.sim_env)
    finally:
        env.close()


def test_primitive_level_demos_store_maples_flat_action_per_primitive(lift_demos):
    env_args, demos = check_layout(lift_demos["primitive"])
    primitives = env_args["maple_rl"]["primitives"]
    _, low = check_layout(lift_demos["low"])
    env = maple_rl.make("lift", flat_action=True)
    try:
        assert isinstance(env, FlatActionWrapper)
        for demo, low_demo in zip(demos, low, strict=True):
            assert demo["actions"].shape == (demo["num_samples"], env.action_space.shape[0])
            names = [primitives[env.action(row)[0]] for row in demo["actions"]]
            assert names == reference_sequence("lift")  # the plan, up to its first success
            np.testing.assert_array_equal(demo["states"][0], low_demo["states"][0])  # same seeds
            assert demo["num_samples"] < low_demo["num_samples"]  # primitives span several steps
    finally:
        env.close()


def test_robomimic_sequence_dataset_loads_the_demos(lift_demos):
    dataset_module = pytest.importorskip("robomimic.utils.dataset")
    obs_utils = pytest.importorskip("robomimic.utils.obs_utils")
    keys = ["robot0_eef_pos", "object"]
    obs_utils.initialize_obs_utils_with_obs_specs({"obs": {"low_dim": keys}})
    with h5py.File(lift_demos["low"]) as file:
        total = int(file["data"].attrs["total"])
        first_object = file["data/demo_0/obs/object"][:3]
    dataset = dataset_module.SequenceDataset(
        hdf5_path=str(lift_demos["low"]),
        obs_keys=keys,
        dataset_keys=("actions", "rewards", "dones"),
        seq_length=3,
        hdf5_cache_mode="low_dim",
        hdf5_use_swmr=False,
    )
    assert len(dataset) == total
    item = dataset[0]
    assert item["actions"].shape == (3, 7)
    np.testing.assert_allclose(item["obs"]["object"], first_object)


def test_policy_demos_roll_out_a_trained_run_on_its_own_task(tmp_path, smoke_lift_run):
    run = smoke_lift_run
    out = tmp_path / "policy.hdf5"
    result = record_demos("lift", 1, out, policy=run, keep_failures=True)
    assert result["demos"] == result["attempts"] == 1  # failures kept: the first rollout is written
    with h5py.File(out) as file:
        assert json.loads(file["data"].attrs["env_args"])["maple_rl"]["policy"] == str(run)
        demo = file["data/demo_0"]
        assert demo.attrs["num_samples"] == len(demo["actions"]) >= 1
    with pytest.raises(ValueError, match="trained on 'lift', not 'stack'"):
        record_demos("stack", 1, tmp_path / "x.hdf5", policy=run)
    with pytest.raises(ValueError, match="noise perturbs the scripted plan"):
        record_demos("lift", 1, tmp_path / "x.hdf5", policy=run, noise=0.1)


def test_noise_perturbs_the_plans_parameters_and_clutter_reaches_the_scene(tmp_path, lift_demos):
    out = tmp_path / "noisy.hdf5"
    result = record_demos("lift", 1, out, clutter="low", noise=0.05)
    assert result["demos"] == 1 == result["successes"]
    with h5py.File(out) as noisy, h5py.File(lift_demos["primitive"]) as clean:
        assert json.loads(noisy["data"].attrs["env_args"])["maple_rl"]["options"] == {"clutter": "low"}
        noisy_demo, clean_demo = noisy["data/demo_0"], clean["data/demo_0"]
        assert noisy_demo["states"].shape[1] > clean_demo["states"].shape[1]  # the clutter's objects
        rows = min(len(noisy_demo["actions"]), len(clean_demo["actions"]))
        assert not np.allclose(noisy_demo["actions"][:rows], clean_demo["actions"][:rows])


def test_bad_demo_options_are_rejected_with_what_to_fix(tmp_path):
    with pytest.raises(ValueError, match="unknown level"):
        record_demos("lift", 1, tmp_path / "x.hdf5", level="joint")
    with pytest.raises(ValueError, match="noise"):
        record_demos("lift", 1, tmp_path / "x.hdf5", noise=-1.0)
