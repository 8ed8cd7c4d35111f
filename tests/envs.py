"""Small envs shared by the tests."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces


class ShapedBoxEnv(gym.Env):
    """
    A Box action space of shape (2, 2): the reward is minus the squared distance of the action to a
    target that the observation shows (a 2x2 'identity' task), 20 steps an episode.
    """

    observation_space = spaces.Box(-1.0, 1.0, (4,), np.float32)
    action_space = spaces.Box(-1.0, 1.0, (2, 2), np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self._t = 0
        self._target = self.np_random.uniform(-0.8, 0.8, (2, 2)).astype(np.float32)
        return self._target.reshape(4).copy(), {}

    def step(self, action):
        assert np.shape(action) == (2, 2), f"the env got an action of shape {np.shape(action)}"
        reward = -float(np.square(np.asarray(action) - self._target).sum())
        self._t += 1
        self._target = self.np_random.uniform(-0.8, 0.8, (2, 2)).astype(np.float32)
        return self._target.reshape(4).copy(), reward, False, self._t >= 20, {}


class TinyImageEnv(gym.Env):
    observation_space = spaces.Box(0, 255, (36, 36, 1), np.uint8)
    action_space = spaces.Discrete(2)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), float(action), bool(self.np_random.random() < 0.1), False, {}
