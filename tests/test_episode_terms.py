"""benchmark.episode_terms: per-episode length, ending and reward-term sums, against hand counts."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env


class _TermsEnv(gym.Env):
    """Each step pays reward_a = 1 and reward_b = -0.5 (plus a non-term key), reward = their sum; an episode started
    with reset seed s (s = 0, 1, ...) terminates after 3 + s steps, unless the time limit (5 steps) cuts it first."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def __init__(self) -> None:
        self.length, self.t = 3, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self.length = 3 + seed
        self.t = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.t += 1
        info = {"reward_a": 1.0, "reward_b": -0.5, "x_position": 7.0}
        return np.zeros(1, np.float32), 0.5, self.t >= self.length, False, info


class _Zero:
    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        return np.zeros((len(observation), 1), np.float32), None


def test_each_episode_has_its_length_ending_and_term_sums():
    from sb3_gr2po.benchmark.episode_terms import play

    # env 0 (seed 0): episodes of 3 steps, terminated; env 1 (seed 1): 4 steps, terminated; env 2 (seed 2): 5 steps,
    # where the time limit of 5 cuts it (terminated and truncated at once count as terminated, as gymnasium has it);
    # env 3 (seed 3): 6 steps wanted, cut to 5 by the time limit: truncated
    env = make_vec_env(lambda: gym.wrappers.TimeLimit(_TermsEnv(), max_episode_steps=5), n_envs=4, seed=0)  # as gym.make
    episodes = play(_Zero(), env, episodes=4)
    by_length = sorted((e["length"], e["terminated"], e["return"], e["terms"]) for e in episodes)
    assert by_length == [
        (3, True, 1.5, {"reward_a": 3.0, "reward_b": -1.5}),
        (4, True, 2.0, {"reward_a": 4.0, "reward_b": -2.0}),
        (5, False, 2.5, {"reward_a": 5.0, "reward_b": -2.5}),
        (5, True, 2.5, {"reward_a": 5.0, "reward_b": -2.5}),
    ]
    # two episodes an env: the sums start again after each episode (not carried over from the first)
    episodes = play(_Zero(), env, episodes=8)
    assert len(episodes) == 8 and all(e["terms"]["reward_a"] == e["length"] for e in episodes)
    with pytest.raises(ValueError, match="episodes must be >= 1"):
        play(_Zero(), env, episodes=0)
