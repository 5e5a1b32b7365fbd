"""Fidelity to the original code: Stack and Clean Up reward scales, Clean Up's shaping and scene, the
prior's shaping bonus, and the training loop's episode packing, schedule and initialisation."""

from __future__ import annotations

import math

import numpy as np
import pytest

import maple_rl
from maple_rl.sim.tasks.custom_scene import scene_object
from maple_rl.training import apply_overrides, load_preset, train
from maple_rl.training.collector import Collector, build_prior
from maple_rl.training.config import PriorConfig, TrainConfig

UPRIGHT = np.array([1.0, 0.0, 0.0, 0.0])  # wxyz


class ListReplay:
    def __init__(self):
        self.rows = []

    def add(self, *row):
        self.rows.append(row)


class ChosenPrimitive:
    """Always executes primitive `k` with zero parameters; the task policy's softmax is `probs`."""

    def __init__(self, k: int, probs: np.ndarray, param_dim: int) -> None:
        self.k, self.probs, self.param_dim = k, np.asarray(probs, np.float32), param_dim

    def act(self, obs, deterministic=False):
        return self.k, np.zeros(self.param_dim, np.float32), self.probs


class Alternating:
    """toy_point: `move` between x = +0.5 and x = -0.5, 5 low-level steps a move after the first."""

    def __init__(self) -> None:
        self.sign = 1.0

    def act(self, obs, deterministic=False):
        self.sign = -self.sign
        return 0, np.array([0.5 * self.sign, 0.0], np.float32), np.array([1.0, 0.0], np.float32)


def place(env, name: str, pos, quat=UPRIGHT) -> None:
    """Put a scene object at a pose and update the derived quantities (contacts included)."""
    obj = scene_object(env.sim_env, name)
    env.sim_env.sim.data.set_joint_qpos(obj.joints[0], np.concatenate([np.asarray(pos, float), quat]))
    env.sim_env.sim.forward()


# -- reward scales --------------------------------------------------------------------------------
def test_a_scripted_stack_success_pays_the_originals_maximum_of_7_5():
    env = maple_rl.make("stack")
    env.reset(seed=0)
    task_rewards, step = [], 0
    while (plan_step := env.task.plan_step(env.sim_env, step)) is not None:
        _, _, _, _, info = env.step(env.encode(plan_step))
        task_rewards.append(info["task_reward"])
        step += 1
    solved = env.task.success(env.sim_env)
    env.close()
    assert solved
    assert max(task_rewards) == pytest.approx(7.5)  # max(r_reach, r_lift, r_stack) * 5 / 3, r_stack 4.5
    assert env.affordance_penalty == 15.0  # against the same penalty as every task


@pytest.fixture(scope="module")
def cleanup_env():
    env = maple_rl.make("cleanup")
    yield env
    env.close()


def test_a_solved_cleanup_pays_10_with_the_spam_on_the_raised_bin_floor(cleanup_env):
    env = cleanup_env
    env.reset(seed=0)
    spam_half_z = 0.02475
    place(env, "spam", env.sim_env.bin_pos + [0.0, 0.0, 0.015 + spam_half_z + 0.002])
    place(env, "jello", env.sim_env.push_target + [0.0, 0.0, 0.016])
    _, _, _, _, info = env.step(env.encode(env.task.plan_step(env.sim_env, 2)))  # open, far above
    assert info["success"]
    assert info["task_reward"] == pytest.approx(10.0, abs=0.02)  # (in bin 1 + push 1) * 5
    spam_z = env.sim_env.sim.data.body_xpos[env.sim_env.object_body_ids["spam"]][2]
    assert spam_z - spam_half_z == pytest.approx(env.sim_env.table_offset[2] + 0.015, abs=0.002)


def test_cleanup_pays_no_hover_for_an_ungrasped_spam_resting_high(cleanup_env):
    env = cleanup_env
    env.reset(seed=0)
    sim_env = env.sim_env
    jello = sim_env.table_point((0.0, -0.05, 0.015))
    place(env, "jello", jello)
    place(env, "spam", jello + [0.0, 0.0, 0.015 + 0.02475])  # on the jello box, 5.5 cm above the table
    stages = env.task.stage_rewards(sim_env)
    assert stages["grasp"] == stages["lift"] == stages["hover"] == 0.0
    # The pick-and-place part pays only the reach level (0.1 at most), as the fork's.
    place_part = 2 * env.task.reward(stages, env.multipliers) - stages["push"]
    assert place_part == pytest.approx(0.1 * stages["reach"])


def test_cleanup_measures_heights_as_the_fork_and_observes_its_14_numbers(cleanup_env):
    env = cleanup_env
    obs, _ = env.reset(seed=0)
    sim_env = env.sim_env
    # The fork's reach keypoint and lift target: 0.15 above the table body's centre (z 0.775).
    assert env.task.keypoints(sim_env)["reach"][0][2] == pytest.approx(0.925)
    spam, jello = (sim_env.sim.data.body_xpos[sim_env.object_body_ids[n]] for n in ("spam", "jello"))
    np.testing.assert_allclose(obs[-14:-8], np.concatenate([spam, jello]), atol=1e-6)


# -- prior shaping --------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def stack_one_primitive():
    env = maple_rl.make("stack", horizon=1, horizon_unit="primitives")
    yield env
    env.close()


def _first_transition(env, k: int, shaping_on: str) -> tuple[float, float]:
    """(stored reward, env reward) of primitive k from the same reset, prior "grasp, reach, release"."""
    cfg = PriorConfig(sequence="grasp, reach, release", shaping_on=shaping_on)
    prior = build_prior(cfg, env.primitive_names)
    probs = np.full(len(env.primitive_names), 1.0 / len(env.primitive_names))
    agent = ChosenPrimitive(k, probs, env.param_dim)
    replay = ListReplay()
    (episode,) = Collector(env, agent, np.random.default_rng(0), prior, cfg).collect(
        1, "primitives", False, replay
    )
    return replay.rows[0][3], episode.ret


def test_action_shaping_pays_alpha_o_for_the_suggested_primitive_only(stack_one_primitive):
    env = stack_one_primitive
    grasp, reach = env.primitive_names.index("grasp"), env.primitive_names.index("reach")
    stored_grasp, env_grasp = _first_transition(env, grasp, "action")
    stored_reach, env_reach = _first_transition(env, reach, "action")
    assert stored_grasp - env_grasp == pytest.approx(4.0)  # the suggestion o_p(0) is grasp
    assert stored_reach - env_reach == pytest.approx(0.0, abs=1e-6)


def test_policy_shaping_does_not_depend_on_the_action(stack_one_primitive):
    env = stack_one_primitive
    k_count = len(env.primitive_names)
    bonuses = [np.subtract(*_first_transition(env, k, "policy")) for k in (0, 2)]
    # cos(uniform softmax, one-hot) = 1 / sqrt(K), whatever primitive ran
    assert bonuses == pytest.approx([4.0 / math.sqrt(k_count)] * 2, rel=1e-5)


def test_shaping_reading_is_validated_and_action_is_the_default():
    assert PriorConfig().shaping_on == "action"
    assert load_preset("thesis_prior").prior.shaping_on == "action"
    with pytest.raises(ValueError, match="prior.shaping_on must be one of action, policy, got 'softmax'"):
        apply_overrides(load_preset("thesis_prior"), {"prior.shaping_on": "softmax"})


# -- training loop --------------------------------------------------------------------------------
def test_collections_run_whole_episodes_and_leave_the_cut_primitive_out():
    horizon, budget = 12, 40
    env = maple_rl.make("toy_point", horizon=horizon, horizon_unit="steps")
    replay = ListReplay()
    episodes = Collector(env, Alternating(), np.random.default_rng(3)).collect(budget, "steps", False, replay)
    steps = [e.low_level_steps for e in episodes]
    # A 5-step move cut by the 12-step horizon is neither stored nor counted in the episode.
    assert len(replay.rows) == sum(len(e.primitives) for e in episodes)
    assert all(s <= horizon for s in steps) and any(s < horizon for s in steps)
    assert sum(row[3] for row in replay.rows) == pytest.approx(sum(e.ret for e in episodes))
    # Each episode started with a whole horizon left; the next one would not have had one.
    assert all(budget - sum(steps[:i]) >= horizon for i in range(len(steps)))
    assert budget - sum(steps) < horizon


def test_a_budget_shorter_than_one_episode_is_refused(tmp_path):
    cfg = apply_overrides(load_preset("smoke"), {"env.task": "toy_point", "eval_steps": "10"})
    with pytest.raises(ValueError, match="eval_steps 10 is shorter than one episode .*at least 40"):
        train(cfg, out=tmp_path)


def test_the_loop_runs_the_originals_epochs_and_entropy_schedule():
    maple, thesis = load_preset("maple"), load_preset("thesis")
    # range(num_epochs + 1) for num_epochs 1000: the last epoch, 1000, is an evaluation epoch.
    assert TrainConfig().epochs == maple.epochs == 1001 and (maple.epochs - 1) % maple.eval_every == 0
    # The thesis retained MAPLE's schedule: parameter target 0 in the high-entropy phase.
    assert thesis.sac.param_entropy_initial == maple.sac.param_entropy_initial == 0.0
